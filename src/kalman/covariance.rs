//! Covariance analysis of a steady-state filter against a reference truth: the stationary
//! variance of the deflection error a filter *actually* makes when the world is a stated
//! process, whatever noise model its gain was designed on (Gelb, *Applied Optimal
//! Estimation*, 1974, §7.2, "sensitivity analysis" of a suboptimal filter).
//!
//! Math note: the truth is z' = Fz + w, Var w = Q_t, y = h_t·z + v, Var v = σ_v², deflection
//! d = g·z; the filter is any steady-state linear recursion ẑ' = Φẑ + Γy with the read-out
//! d̂ = c·ẑ + k·y (the prior-state form every filter here steps in). The joint state
//! X = [z; ẑ] obeys X' = MX + n with M = [[F, 0], [Γh_t, Φ]] and
//! Var n = [[Q_t, 0], [0, σ_v²ΓΓᵀ]] (w and v independent), and the error
//! e = d − d̂ = aᵀX − k·v with a = [g − k·h_t; −c]. X does not depend on the current v, so
//! Var e = aᵀΠa + k²σ_v² with Π = MΠMᵀ + Var n, the discrete Lyapunov equation, solved by
//! doubling (Π ← Π + AΠAᵀ, A ← A²: after j steps Π holds 2ʲ terms of Σ MⁱVar n Mⁱᵀ), which
//! converges when every pole of M (the truth's and the filter's) is inside the unit circle.

use nalgebra::{DMatrix, DVector};

use super::filter::KalmanError;

/// The reference truth of a covariance analysis.
#[derive(Debug, Clone, Copy)]
pub struct Truth<'a> {
    /// F, the truth's state transition per sample.
    pub f: &'a DMatrix<f64>,
    /// Q_t, the covariance of its process noise per sample.
    pub q: &'a DMatrix<f64>,
    /// h_t, the accelerometer row (reading = h_t·z + v).
    pub h: &'a DVector<f64>,
    /// g, the deflection row.
    pub g: &'a DVector<f64>,
    /// σ_v, the accelerometer noise per sample, m/s².
    pub sigma_v: f64,
}

/// A steady-state filter in prior-state form: ẑ' = Φẑ + Γy, d̂ = c·ẑ + k·y.
#[derive(Debug, Clone, Copy)]
pub struct SteadyFilter<'a> {
    /// Φ, the closed-loop transition of the prior state.
    pub phi: &'a DMatrix<f64>,
    /// Γ, the measurement's gain into the next prior.
    pub gamma: &'a DVector<f64>,
    /// c, the deflection read-out of the prior state.
    pub c: &'a DVector<f64>,
    /// k, the deflection read-out of the current measurement.
    pub k: f64,
}

/// Doubling steps at most: 2⁹⁰ samples, far past any pole a stable model can have.
const MAX_DOUBLINGS: usize = 90;

/// The stationary σ of the deflection error d − d̂ of `filter` when the world is `truth`.
///
/// # Errors
/// [`KalmanError::Lyapunov`] if the sizes disagree or the doubling does not settle (a pole of
/// the truth or the filter on or outside the unit circle).
pub fn stationary_error_sigma(
    truth: Truth<'_>,
    filter: SteadyFilter<'_>,
) -> Result<f64, KalmanError> {
    let (nt, nf) = (truth.f.nrows(), filter.phi.nrows());
    let square = truth.f.is_square() && filter.phi.is_square() && truth.q.shape() == (nt, nt);
    if !square
        || truth.h.len() != nt
        || truth.g.len() != nt
        || filter.gamma.len() != nf
        || filter.c.len() != nf
    {
        return Err(KalmanError::Lyapunov {
            what: "the truth's and the filter's matrix sizes disagree",
        });
    }
    let m = nt + nf;
    let mut a_k = DMatrix::zeros(m, m);
    a_k.view_mut((0, 0), (nt, nt)).copy_from(truth.f);
    a_k.view_mut((nt, 0), (nf, nt))
        .copy_from(&(filter.gamma * truth.h.transpose()));
    a_k.view_mut((nt, nt), (nf, nf)).copy_from(filter.phi);
    let sv2 = truth.sigma_v * truth.sigma_v;
    let mut pi = DMatrix::zeros(m, m);
    pi.view_mut((0, 0), (nt, nt)).copy_from(truth.q);
    pi.view_mut((nt, nt), (nf, nf))
        .copy_from(&(filter.gamma * filter.gamma.transpose() * sv2));
    let mut a = DVector::zeros(m);
    a.rows_mut(0, nt).copy_from(&(truth.g - truth.h * filter.k));
    a.rows_mut(nt, nf).copy_from(&(-filter.c));
    let pi = lyapunov(a_k, pi)?;
    let var = (a.transpose() * &pi * &a)[(0, 0)] + filter.k * filter.k * sv2;
    if !var.is_finite() {
        return Err(KalmanError::Lyapunov {
            what: "the error variance is not finite",
        });
    }
    Ok(var.max(0.0).sqrt())
}

/// The solution Π of the discrete Lyapunov equation Π = MΠMᵀ + W by doubling
/// (Π ← Π + AΠAᵀ, A ← A², starting from A = M, Π = W: after j steps Π = Σ_{i<2ʲ} MⁱWMⁱᵀ).
///
/// # Errors
/// [`KalmanError::Lyapunov`] if it does not settle within 2⁹⁰ terms (a pole of M on or
/// outside the unit circle) or overflows.
pub fn lyapunov(m: DMatrix<f64>, w: DMatrix<f64>) -> Result<DMatrix<f64>, KalmanError> {
    let (mut a_k, mut pi) = (m, w);
    for _ in 0..MAX_DOUBLINGS {
        let added = &a_k * &pi * a_k.transpose();
        let (step, total) = (added.norm(), pi.norm());
        pi += added;
        pi = (&pi + pi.transpose()) * 0.5;
        a_k = &a_k * &a_k;
        if !(step.is_finite() && total.is_finite()) {
            return Err(KalmanError::Lyapunov {
                what: "the doubling overflowed (a pole on or outside the unit circle)",
            });
        }
        // Settled: the last doubling added a negligible share and A has died out.
        if step <= 1e-15 * total && a_k.amax() < 1e-6 {
            return Ok(pi);
        }
    }
    Err(KalmanError::Lyapunov {
        what: "the doubling did not settle (a pole on or outside the unit circle)",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar random walk seen in white noise has a closed-form steady-state Kalman filter;
    /// the covariance analysis of that filter against its own model must give the filter's
    /// own posterior σ (the Riccati solution), and against a truth twice as noisy the
    /// closed-form error variance of the same gain.
    #[test]
    fn a_scalar_filter_against_its_own_model_and_a_noisier_world() {
        let (q, r) = (0.3_f64, 2.0_f64);
        // P⁻ solves P = P − P²/(P + r) + q: P² − qP − qr = 0.
        let p = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
        let gain = p / (p + r);
        let p_post = (1.0 - gain) * p;
        // Prior form: ẑ' = (1 − K)ẑ + Ky; the estimate of z_k is the posterior (1 − K)ẑ + Ky.
        let phi = DMatrix::from_element(1, 1, 1.0 - gain);
        let gamma = DVector::from_element(1, gain);
        let c = DVector::from_element(1, 1.0 - gain);
        let f = DMatrix::from_element(1, 1, 1.0);
        let qm = DMatrix::from_element(1, 1, q);
        let one = DVector::from_element(1, 1.0);
        let filter = SteadyFilter {
            phi: &phi,
            gamma: &gamma,
            c: &c,
            k: gain,
        };
        let own = Truth {
            f: &f,
            q: &qm,
            h: &one,
            g: &one,
            sigma_v: r.sqrt(),
        };
        // A random walk is not stationary, but its error with a stable gain is; the joint
        // M has a pole at 1 (the truth) so the analysis must refuse it...
        let err = stationary_error_sigma(own, filter).unwrap_err();
        assert!(err.to_string().contains("did not settle"), "{err}");
        // ...and accept a walk with a tiny leak, whose error matches the Riccati σ.
        let leak = 1.0 - 1e-9;
        let f_leak = DMatrix::from_element(1, 1, leak);
        let near = stationary_error_sigma(Truth { f: &f_leak, ..own }, filter).unwrap();
        assert!(
            (near - p_post.sqrt()).abs() < 1e-6 * p_post.sqrt(),
            "{near} vs {}",
            p_post.sqrt()
        );
        // Error of the same gain when the sensor noise is 4r: e⁺ = (1−K)e⁻ − Kv,
        // e⁻' = e⁺ + w ⇒ E⁻ = ((1−K)²E⁻ + K²·4r) + q ⇒ E⁻ = (q + 4rK²)/(1 − (1−K)²).
        let e_prior = (q + 4.0 * r * gain * gain) / (1.0 - (1.0 - gain).powi(2));
        let e_post = (1.0 - gain).powi(2) * e_prior + gain * gain * 4.0 * r;
        let noisier = stationary_error_sigma(
            Truth {
                f: &f_leak,
                sigma_v: 2.0 * r.sqrt(),
                ..own
            },
            filter,
        )
        .unwrap();
        assert!((noisier - e_post.sqrt()).abs() < 1e-6 * e_post.sqrt());
    }

    #[test]
    fn mismatched_dimensions_are_refused() {
        let f = DMatrix::identity(2, 2) * 0.5;
        let q = DMatrix::identity(2, 2);
        let v2 = DVector::from_element(2, 1.0);
        let v3 = DVector::from_element(3, 1.0);
        let phi = DMatrix::identity(3, 3) * 0.5;
        let truth = Truth {
            f: &f,
            q: &q,
            h: &v2,
            g: &v2,
            sigma_v: 1.0,
        };
        let bad = SteadyFilter {
            phi: &phi,
            gamma: &v2,
            c: &v3,
            k: 0.0,
        };
        let err = stationary_error_sigma(truth, bad).unwrap_err();
        assert!(err.to_string().contains("sizes disagree"), "{err}");
    }
}
