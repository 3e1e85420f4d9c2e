//! Rational-fraction-polynomial fit of one mode on complex FRF data (SCIENCE §6).
//!
//! Model, with `ω' = f/f_c` and `u = (f − f_c)/f_half` the window coordinate:
//! ```text
//! H(f) ≈ (b0 + b1 u + b2 u²) / (a0 − ω'² + i a1 ω'),   a0 = 1 + α  (a0, a1 real; b complex)
//! ```
//! The denominator is the real quadratic `s² + a1 s + a0` at `s = iω'`, so
//! `ζ = a1 / (2√a0)` and `f_n = f_c √a0`. The numerator is a complex quadratic in the
//! centred `u` (well conditioned on `[−1, 1]`, unlike powers of `s` over a narrow band); it
//! absorbs the capacitive background and neighbouring-mode residuals. For PZT admittance the
//! fit runs on `Y/(iω)` so that the `iωC` background is a constant (same poles).
//!
//! Levy's linearisation `H·D − N = 0` is solved by weighted least squares (8 real unknowns,
//! normal equations on the stack, Cholesky), then Sanathanan–Koerner passes re-weight each
//! point by `1/|D_prev|`, which turns the equation error into the output error `H − N/D`.
//! Nothing allocates.
#![forbid(unsafe_code)]

use nalgebra::{Complex, SMatrix, SVector};

use super::InvalidReason;

/// Unknowns: α, a1, Re b0, Im b0, Re b1, Im b1, Re b2, Im b2.
const NP: usize = 8;

/// Result of [`fit_rfp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RfpFit {
    /// Natural frequency of the fitted pole, Hz.
    pub natural_freq_hz: f64,
    /// Fitted damping ratio (fraction).
    pub damping_ratio: f64,
    /// 1σ uncertainty of the damping ratio from the residual and the normal matrix.
    pub damping_std: f64,
    /// RMS fit residual per real component, relative to the largest |H| in the window.
    pub residual_rel: f64,
    /// Points used.
    pub n_points: usize,
    /// Sanathanan–Koerner passes run (after the Levy start).
    pub passes: u32,
}

/// Which samples and how to read them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RfpWindow {
    /// First index used.
    pub lo: usize,
    /// One past the last index used.
    pub hi: usize,
    /// Use every `stride`-th sample (≥ 1).
    pub stride: usize,
    /// Centre frequency (a peak estimate), Hz.
    pub center_hz: f64,
    /// Fit `H/(iω)` instead of `H` (PZT admittance: removes the `iωC` slope).
    pub divide_by_iw: bool,
}

/// Fits one mode to `h[lo..hi]` (every `stride`-th point).
///
/// # Errors
/// [`InvalidReason::TooFewPoints`] with fewer than 8 usable points,
/// [`InvalidReason::FitFailed`] if the normal equations are singular or the result is not
/// finite, [`InvalidReason::NonPhysicalFit`] if the denominator has no oscillatory pole
/// (`a0 ≤ 0` or `a1 ≤ 0`).
pub fn fit_rfp(
    freq_hz: &[f64],
    h: &[Complex<f64>],
    win: RfpWindow,
    max_passes: u32,
    gn_passes: u32,
) -> Result<RfpFit, InvalidReason> {
    let hi = win.hi.min(freq_hz.len()).min(h.len());
    let lo = win.lo.min(hi);
    let stride = win.stride.max(1);
    let n_used = (hi - lo).div_ceil(stride);
    if n_used < NP {
        return Err(InvalidReason::TooFewPoints { n: n_used, min: NP });
    }
    let fc = win.center_hz;
    let f_half = (freq_hz[hi - 1] - freq_hz[lo]).max(f64::MIN_POSITIVE) * 0.5;
    let f_mid = 0.5 * (freq_hz[hi - 1] + freq_hz[lo]);
    let value = |i: usize| -> Complex<f64> {
        if win.divide_by_iw {
            // h / (iω) = (Im h, −Re h) / ω without a complex division.
            let inv_w = 1.0 / (2.0 * std::f64::consts::PI * freq_hz[i]);
            Complex::new(h[i].im * inv_w, -h[i].re * inv_w)
        } else {
            h[i]
        }
    };
    let mut hmax = 0.0f64;
    let mut i = lo;
    while i < hi {
        hmax = hmax.max(value(i).norm_sqr());
        i += stride;
    }
    let hmax = hmax.sqrt();
    if !(hmax > 0.0 && hmax.is_finite()) {
        return Err(InvalidReason::FitFailed);
    }
    let inv_scale = 1.0 / hmax;

    let mut x = SVector::<f64, NP>::zeros();
    let mut x_prev = x;
    let mut have_prev = false;
    let mut passes = 0u32;
    let mut last_ata = SMatrix::<f64, NP, NP>::zeros();
    for pass in 0..=max_passes {
        // Math note: the rows of h(α + i a1 ω') − (b0 + b1 u + b2 u²) = h(ω'² − 1) are
        //   Re: [h_r, −ω' h_i, −1, 0, −u, 0, −u², 0],  Im: [h_i, ω' h_r, 0, −1, 0, −u, 0, −u²]
        // (unknowns α, a1, b0r, b0i, b1r, b1i, b2r, b2i). Their weighted normal matrix is
        // fixed by a few moments: (α, a1) is diagonal (the cross term cancels), the real and
        // imaginary numerator blocks do not couple, and each is the Hankel matrix of Σw u^k.
        // 26 sums per point instead of 88 products.
        let mut sk = [0.0f64; 5];
        let (mut p, mut q, mut r, mut t, mut uu, mut vv) = (
            [0.0f64; 3],
            [0.0f64; 3],
            [0.0f64; 3],
            [0.0f64; 3],
            [0.0f64; 3],
            [0.0f64; 3],
        );
        let (mut h2, mut h2w, mut h2e) = (0.0f64, 0.0f64, 0.0f64);
        let mut i = lo;
        while i < hi {
            let f = freq_hz[i];
            let wp = f / fc;
            let u = (f - f_mid) / f_half;
            let hk = value(i) * inv_scale;
            let w = if have_prev {
                let d = Complex::new(1.0 + x[0] - wp * wp, x[1] * wp);
                1.0 / d.norm_sqr()
            } else {
                1.0
            };
            let e = wp * wp - 1.0;
            let habs2 = hk.norm_sqr();
            h2 += w * habs2;
            h2w += w * wp * wp * habs2;
            h2e += w * habs2 * e;
            let pw = [w, w * u, w * u * u];
            sk[0] += pw[0];
            sk[1] += pw[1];
            sk[2] += pw[2];
            sk[3] += pw[2] * u;
            sk[4] += pw[2] * u * u;
            for j in 0..3 {
                p[j] += pw[j] * hk.re;
                q[j] += pw[j] * hk.im;
                r[j] += pw[j] * wp * hk.im;
                t[j] += pw[j] * wp * hk.re;
                uu[j] += pw[j] * hk.re * e;
                vv[j] += pw[j] * hk.im * e;
            }
            i += stride;
        }
        let mut ata = SMatrix::<f64, NP, NP>::zeros();
        let mut atb = SVector::<f64, NP>::zeros();
        ata[(0, 0)] = h2;
        ata[(1, 1)] = h2w;
        atb[0] = h2e;
        for j in 0..3 {
            let (br, bi) = (2 + 2 * j, 3 + 2 * j);
            ata[(0, br)] = -p[j];
            ata[(0, bi)] = -q[j];
            ata[(1, br)] = r[j];
            ata[(1, bi)] = -t[j];
            atb[br] = -uu[j];
            atb[bi] = -vv[j];
            for k in 0..3 {
                ata[(br, 2 + 2 * k)] = sk[j + k];
                ata[(bi, 3 + 2 * k)] = sk[j + k];
            }
        }
        for a in 0..NP {
            for b in 0..a {
                ata[(a, b)] = ata[(b, a)];
            }
        }
        let chol = ata.cholesky().ok_or(InvalidReason::FitFailed)?;
        let xn = chol.solve(&atb);
        if !xn.iter().all(|v| v.is_finite()) {
            return Err(InvalidReason::FitFailed);
        }
        let da1 = (xn[1] - x[1]).abs();
        let dalpha = (xn[0] - x[0]).abs();
        x_prev = x;
        x = xn;
        last_ata = ata;
        passes = pass;
        // Converged when a1 moves less than 1e-8 of itself (ζ to 1e-8 relative, five orders
        // below the 0.1 % noise floor of the best sweeps) and α by less than 1e-11 (f_n to
        // 5e-12 relative).
        if have_prev && da1 <= 1e-8 * x[1].abs() && dalpha <= 1e-11 {
            break;
        }
        have_prev = true;
    }
    // Residual of the final solution with the final pass's weights (for the uncertainty).
    let mut last_rss = 0.0;
    let mut i = lo;
    while i < hi {
        let f = freq_hz[i];
        let wp = f / fc;
        let u = (f - f_mid) / f_half;
        let hk = value(i) * inv_scale;
        let wt = if passes > 0 {
            let d = Complex::new(1.0 + x_prev[0] - wp * wp, x_prev[1] * wp);
            1.0 / d.norm_sqr()
        } else {
            1.0
        };
        let d = Complex::new(x[0] - (wp * wp - 1.0), x[1] * wp);
        let num = Complex::new(x[2], x[3])
            + Complex::new(x[4], x[5]) * u
            + Complex::new(x[6], x[7]) * (u * u);
        last_rss += wt * (hk * d - num).norm_sqr();
        i += stride;
    }
    // Optional Gauss–Newton passes on the output error h − N/D (the least-squares
    // estimate proper; SK's re-weighted equation error leaves a bias that grows with noise).
    // A pass that does not lower the cost is rejected and ends the refinement.
    if gn_passes > 0 {
        let g = |x: &SVector<f64, NP>| {
            gn_normal(
                freq_hz, &value, lo, hi, stride, fc, f_mid, f_half, inv_scale, x,
            )
        };
        let ((mut jtj, mut cost), mut jtr) = g(&x);
        for _ in 0..gn_passes {
            let Some(ch) = jtj.cholesky() else { break };
            let xn = x + ch.solve(&jtr);
            let ((jn, cn), rn) = g(&xn);
            if cn.is_nan() || cn >= cost || !xn.iter().all(|v| v.is_finite()) {
                break;
            }
            (x, jtj, cost, jtr) = (xn, jn, cn, rn);
        }
        last_ata = jtj;
        last_rss = cost;
    }
    let a0 = 1.0 + x[0];
    let a1 = x[1];
    if !(a0 > 0.0 && a1 > 0.0) {
        return Err(InvalidReason::NonPhysicalFit {
            damping_ratio: if a0 > 0.0 {
                a1 / (2.0 * a0.sqrt())
            } else {
                f64::NAN
            },
        });
    }
    let zeta = a1 / (2.0 * a0.sqrt());
    let dof = (2 * n_used).saturating_sub(NP).max(1) as f64;
    let sigma2 = last_rss / dof;
    let mut g = SVector::<f64, NP>::zeros();
    g[0] = -a1 / (4.0 * a0 * a0.sqrt());
    g[1] = 1.0 / (2.0 * a0.sqrt());
    let var = last_ata
        .cholesky()
        .map(|c| sigma2 * g.dot(&c.solve(&g)))
        .unwrap_or(f64::INFINITY);
    Ok(RfpFit {
        natural_freq_hz: fc * a0.sqrt(),
        damping_ratio: zeta,
        damping_std: var.max(0.0).sqrt(),
        residual_rel: (last_rss / (2.0 * n_used as f64)).sqrt(),
        n_points: n_used,
        passes,
    })
}

/// Gauss–Newton normal matrix `JᵀJ`, cost `Σ|h − N/D|²` and gradient `Jᵀr` at `x`
/// (Re and Im of each point are two real rows), column by column: the reference for the
/// moment form [`gn_normal`].
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
fn gn_normal_direct(
    freq_hz: &[f64],
    value: &impl Fn(usize) -> Complex<f64>,
    lo: usize,
    hi: usize,
    stride: usize,
    fc: f64,
    f_mid: f64,
    f_half: f64,
    inv_scale: f64,
    x: &SVector<f64, NP>,
) -> ((SMatrix<f64, NP, NP>, f64), SVector<f64, NP>) {
    let mut jtj = SMatrix::<f64, NP, NP>::zeros();
    let mut jtr = SVector::<f64, NP>::zeros();
    let mut cost = 0.0;
    let mut i = lo;
    while i < hi {
        let f = freq_hz[i];
        let wp = f / fc;
        let u = (f - f_mid) / f_half;
        let hk = value(i) * inv_scale;
        let d = Complex::new(1.0 + x[0] - wp * wp, x[1] * wp);
        let num = Complex::new(x[2], x[3])
            + Complex::new(x[4], x[5]) * u
            + Complex::new(x[6], x[7]) * (u * u);
        let inv_d = d.inv();
        let m = num * inv_d;
        let r = hk - m;
        cost += r.norm_sqr();
        // Columns of ∂m/∂x: −N/D², −iω'N/D², then (1, i, u, iu, u², iu²)/D.
        let md = -m * inv_d;
        let one = inv_d;
        let cols = [
            md,
            md * Complex::new(0.0, wp),
            one,
            one * Complex::new(0.0, 1.0),
            one * u,
            one * Complex::new(0.0, u),
            one * (u * u),
            one * Complex::new(0.0, u * u),
        ];
        for a in 0..NP {
            jtr[a] += cols[a].re * r.re + cols[a].im * r.im;
            for b in a..NP {
                jtj[(a, b)] += cols[a].re * cols[b].re + cols[a].im * cols[b].im;
            }
        }
        i += stride;
    }
    for a in 0..NP {
        for b in 0..a {
            jtj[(a, b)] = jtj[(b, a)];
        }
    }
    ((jtj, cost), jtr)
}

/// Gauss–Newton normal matrix `JᵀJ`, cost `Σ|h − N/D|²` and gradient `Jᵀr` at `x`.
///
/// Math note: with `q = 1/D`, `m = Nq` and `A = ∂m/∂α = −mq`, the columns of `∂m/∂x` are
/// `A, iω'A, q, iq, uq, iuq, u²q, iu²q`. Their real inner products `Re(c̄_a c_b)` reduce to
/// moments of `|A|²`, `P = Āq` and `|q|²`: (α, a1) is diagonal, `⟨A, u^j q⟩ = Re P u^j`,
/// `⟨A, iu^j q⟩ = −Im P u^j`, `⟨iω'A, u^j q⟩ = ω' Im P u^j`, `⟨iω'A, iu^j q⟩ = ω' Re P u^j`, and
/// both numerator blocks are the Hankel matrix of `Σ|q|² u^k` with no coupling between them.
/// 29 sums per point instead of 44 complex products (checked against the column-by-column
/// form in the tests).
#[allow(clippy::too_many_arguments)]
fn gn_normal(
    freq_hz: &[f64],
    value: &impl Fn(usize) -> Complex<f64>,
    lo: usize,
    hi: usize,
    stride: usize,
    fc: f64,
    f_mid: f64,
    f_half: f64,
    inv_scale: f64,
    x: &SVector<f64, NP>,
) -> ((SMatrix<f64, NP, NP>, f64), SVector<f64, NP>) {
    let (mut a2, mut a2w, mut cost, mut ar, mut ai) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut q2 = [0.0f64; 5];
    let (mut pr, mut pi, mut wpi, mut wpr, mut qr, mut qi) = (
        [0.0f64; 3],
        [0.0f64; 3],
        [0.0f64; 3],
        [0.0f64; 3],
        [0.0f64; 3],
        [0.0f64; 3],
    );
    let mut i = lo;
    while i < hi {
        let f = freq_hz[i];
        let wp = f / fc;
        let u = (f - f_mid) / f_half;
        let hk = value(i) * inv_scale;
        let d = Complex::new(1.0 + x[0] - wp * wp, x[1] * wp);
        let num = Complex::new(x[2], x[3])
            + Complex::new(x[4], x[5]) * u
            + Complex::new(x[6], x[7]) * (u * u);
        let q = d.inv();
        let m = num * q;
        let r = hk - m;
        cost += r.norm_sqr();
        let a = -m * q;
        let an = a.norm_sqr();
        a2 += an;
        a2w += wp * wp * an;
        let p = a.conj() * q;
        let ar_c = a.conj() * r;
        ar += ar_c.re;
        ai += wp * ar_c.im;
        let qn = q.norm_sqr();
        let qrc = q.conj() * r;
        let uj = [1.0, u, u * u];
        for j in 0..3 {
            pr[j] += p.re * uj[j];
            pi[j] += p.im * uj[j];
            wpi[j] += wp * p.im * uj[j];
            wpr[j] += wp * p.re * uj[j];
            qr[j] += qrc.re * uj[j];
            qi[j] += qrc.im * uj[j];
        }
        q2[0] += qn;
        q2[1] += qn * u;
        q2[2] += qn * u * u;
        q2[3] += qn * u * u * u;
        q2[4] += qn * u * u * u * u;
        i += stride;
    }
    let mut jtj = SMatrix::<f64, NP, NP>::zeros();
    let mut jtr = SVector::<f64, NP>::zeros();
    jtj[(0, 0)] = a2;
    jtj[(1, 1)] = a2w;
    jtr[0] = ar;
    jtr[1] = ai;
    for j in 0..3 {
        let (br, bi) = (2 + 2 * j, 3 + 2 * j);
        jtj[(0, br)] = pr[j];
        jtj[(0, bi)] = -pi[j];
        jtj[(1, br)] = wpi[j];
        jtj[(1, bi)] = wpr[j];
        jtr[br] = qr[j];
        jtr[bi] = qi[j];
        for k in 0..3 {
            jtj[(br, 2 + 2 * k)] = q2[j + k];
            jtj[(bi, 3 + 2 * k)] = q2[j + k];
        }
    }
    for a in 0..NP {
        for b in 0..a {
            jtj[(a, b)] = jtj[(b, a)];
        }
    }
    ((jtj, cost), jtr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn receptance(f: f64, zeta: f64) -> Complex<f64> {
        Complex::new(1.0 - f * f, 2.0 * zeta * f).inv()
    }

    #[test]
    fn gauss_newton_moment_form_matches_columns() {
        let f: Vec<f64> = (0..50).map(|i| 0.95 + 0.002 * f64::from(i)).collect();
        let h: Vec<Complex<f64>> = f
            .iter()
            .map(|&x| receptance(x, 0.02) + Complex::new(0.1, -0.2))
            .collect();
        let value = |i: usize| h[i];
        let x =
            SVector::<f64, NP>::from_column_slice(&[0.01, 0.03, 0.2, -0.1, 0.05, 0.3, -0.02, 0.01]);
        let ((j1, c1), r1) = gn_normal(&f, &value, 0, 50, 1, 1.0, 1.0, 0.05, 0.5, &x);
        let ((j2, c2), r2) = gn_normal_direct(&f, &value, 0, 50, 1, 1.0, 1.0, 0.05, 0.5, &x);
        // Same sums in another order: agreement to round-off (1e-12 of the largest entry).
        let scale = j2.amax();
        assert!((j1 - j2).amax() <= 1e-12 * scale, "{}", (j1 - j2).amax());
        assert!((r1 - r2).amax() <= 1e-12 * r2.amax().max(1.0));
        assert!((c1 - c2).abs() <= 1e-12 * c2);
    }

    #[test]
    fn degenerate_data_fail_with_a_reason() {
        let f: Vec<f64> = (0..40).map(|i| 0.9 + 0.005 * f64::from(i)).collect();
        let win = RfpWindow {
            lo: 0,
            hi: 40,
            stride: 1,
            center_hz: 1.0,
            divide_by_iw: false,
        };
        // All-zero data: nothing to scale, no fit.
        let zero = vec![Complex::new(0.0, 0.0); 40];
        assert_eq!(fit_rfp(&f, &zero, win, 8, 0), Err(InvalidReason::FitFailed));
        // Constant data: the denominator is unidentifiable (singular normal equations) or the
        // fit is non-physical; either way no damping comes out.
        let flat = vec![Complex::new(1.0, 0.5); 40];
        let r = fit_rfp(&f, &flat, win, 8, 0);
        eprintln!("flat: {r:?}");
        assert!(r.is_err());
        // Too few points in the window.
        let short = RfpWindow { hi: 5, ..win };
        assert!(matches!(
            fit_rfp(&f, &flat, short, 8, 0),
            Err(InvalidReason::TooFewPoints { n: 5, .. })
        ));
    }

    #[test]
    fn noiseless_sdof_is_exact() {
        for &zeta in &[0.002, 0.01, 0.05, 0.1] {
            let f: Vec<f64> = (0..201)
                .map(|i| 1.0 + 4.0 * zeta * (f64::from(i) / 100.0 - 1.0))
                .collect();
            let h: Vec<Complex<f64>> = f.iter().map(|&x| receptance(x, zeta)).collect();
            let win = RfpWindow {
                lo: 0,
                hi: f.len(),
                stride: 1,
                center_hz: 1.0,
                divide_by_iw: false,
            };
            let fit = fit_rfp(&f, &h, win, 10, 0).unwrap();
            // Receptance is exactly in the model class: round-off only (1e-9 relative).
            assert!(
                (fit.damping_ratio / zeta - 1.0).abs() < 1e-9,
                "{zeta}: {}",
                fit.damping_ratio
            );
            assert!((fit.natural_freq_hz - 1.0).abs() < 1e-9);
        }
    }

    /// SCIENCE §6 / §10 set-up: 401 points over f_n ± 5 bandwidths, random grid offset,
    /// complex white noise of std ε·|H|peak on Re and Im, ε = 1 %, 300 trials; all 401
    /// points are fitted. Target: |bias| ≤ 0.2 %, std ≤ 0.5 % of ζ. Measured: −0.11 / 0.30 %
    /// (a ±3-bandwidth window gives −0.14 / 0.35 %, ±2 gives −0.21 / 0.44 %).
    #[test]
    fn rfp_at_one_percent_noise_meets_target() {
        let (mean, std) = one_percent_noise(0);
        eprintln!(
            "RFP 1 % noise: bias {:+.3} %, std {:.3} %",
            100.0 * mean,
            100.0 * std
        );
        assert!(mean.abs() <= 0.002, "bias {mean}");
        assert!(std <= 0.005, "std {std}");
    }

    /// The same set-up with 3 Gauss–Newton passes (least squares on the output error).
    #[test]
    fn rfp_gauss_newton_at_one_percent_noise_meets_target() {
        let (mean, std) = one_percent_noise(3);
        eprintln!(
            "RFP + GN 1 % noise: bias {:+.3} %, std {:.3} %",
            100.0 * mean,
            100.0 * std
        );
        assert!(mean.abs() <= 0.002, "bias {mean}");
        assert!(std <= 0.005, "std {std}");
    }

    fn one_percent_noise(gn: u32) -> (f64, f64) {
        let zeta = 0.02;
        let eps = 0.01;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let trials = 300;
        let (mut s1, mut s2) = (0.0, 0.0);
        let bw = 2.0 * zeta;
        let df = 10.0 * bw / 400.0;
        let hpk = 1.0 / (2.0 * zeta);
        for _ in 0..trials {
            let off: f64 = rand::Rng::gen_range(&mut rng, 0.0..1.0);
            let f: Vec<f64> = (0..401)
                .map(|i| 1.0 - 5.0 * bw + (f64::from(i) + off - 0.5) * df)
                .collect();
            let h: Vec<Complex<f64>> = f
                .iter()
                .map(|&x| {
                    let n1: f64 = StandardNormal.sample(&mut rng);
                    let n2: f64 = StandardNormal.sample(&mut rng);
                    receptance(x, zeta) + Complex::new(n1, n2) * (eps * hpk)
                })
                .collect();
            let lo = f.partition_point(|&x| x < 1.0 - 5.0 * bw);
            let hi = f.partition_point(|&x| x < 1.0 + 5.0 * bw);
            let win = RfpWindow {
                lo,
                hi,
                stride: 1,
                center_hz: 1.0,
                divide_by_iw: false,
            };
            let z = fit_rfp(&f, &h, win, 10, gn).unwrap().damping_ratio / zeta - 1.0;
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / f64::from(trials);
        let std = (s2 / f64::from(trials) - mean * mean).sqrt();
        (mean, std)
    }
}
