//! Augmented Kalman filter with a dummy displacement measurement (DM-AKF, Naets et al.
//! 2015): real-time joint input-state estimation without the phase lead of a high-pass.
//!
//! Math note: z = [x; u] with a random-walk force u' = u + η, Var η = q_u (per sample):
//! A_a = [[A_d, B_d], [0, 1]], Q_a = blockdiag(Q_m, q_u). Two outputs: the accelerometer
//! y = [C, D]z + v and the dummy 0 = [d_row, 0]z + v_d with σ_d at the *dynamic* deflection
//! amplitude (SCIENCE §3: 4–10× the peak). The dummy row makes the static mode (the invariant
//! zero at z = 1 that lets GDM drift) observable, so a steady-state gain exists; it is solved
//! by the same doubling DARE with G₀ = HᵀR⁻¹H. Per sample:
//! e = [y − h_a·z⁻, −d_a·z⁻], z⁺ = z⁻ + Ke, z⁻' = A_a z⁺ = Φz⁻ + Γy with Φ = A_a(I − KH).
//!
//! Its σ is not the DARE's: the walk and the dummy are tracking devices (a force that wanders
//! without bound, a deflection measured as zero), so P⁺ describes an imagined world and its
//! σ was 3–6× the real error (2σ coverage 100 %). The reported σ is the stationary σ of
//! *this gain's* error when the force is the stated band-limited process of `[tip]`
//! (`force_sigma_n`, `force_bandwidth_hz`: the Gauss–Markov model of
//! [`crate::model::gauss_markov`]) and the sensor noise is σ_v ([`super::covariance`]).

use nalgebra::{DMatrix, DVector};

use super::covariance::{SteadyFilter, Truth, lyapunov, stationary_error_sigma};
use super::dare::{DARE_RESIDUAL_MAX, doubling_g};
use super::design::FilterModel;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};
use crate::model::GaussMarkovModel;

/// The dummy-measurement augmented filter.
#[derive(Debug, Clone)]
pub struct DmAkf {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    a_a: DMatrix<f64>,
    h_acc: DVector<f64>,
    /// The accelerometer innovation's steady-state variance, (m/s²)².
    s_acc: f64,
    d_a: DVector<f64>,
    v_a: DVector<f64>,
    /// d_a·K and v_a·K for the two innovations.
    d_k: [f64; 2],
    v_k: [f64; 2],
    k_acc: DVector<f64>,
    /// The σ it reports: this gain's error σ under the stated force statistics, m.
    sigma_m: f64,
    /// The σ of its own random-walk model (P⁺ of the DARE), m.
    walk_sigma_m: f64,
    residual: f64,
    dt_s: f64,
    z: DVector<f64>,
    tmp: DVector<f64>,
    counters: FilterCounters,
}

impl DmAkf {
    /// Designs the filter for a force random walk of σ `input_walk_n` per sample and a dummy
    /// deflection measurement of σ `dummy_sigma_m`; its σ is the error σ of that gain when
    /// the force has the statistics `force` (σ_F, N, and bandwidth, Hz).
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] for non-positive σs or a bandwidth outside (0, f_s/2), a
    /// model without its continuous form, DARE and covariance-analysis failures.
    pub fn new(
        model: &FilterModel,
        input_walk_n: f64,
        dummy_sigma_m: f64,
        force: ForceStats,
    ) -> Result<Self, KalmanError> {
        let nyquist = 0.5 / model.dm.dt_s;
        for (field, value, ok) in [
            ("force_walk_n_per_rts", input_walk_n, input_walk_n > 0.0),
            ("dummy_sigma_m_rts", dummy_sigma_m, dummy_sigma_m > 0.0),
            ("force_sigma_n", force.sigma_n, force.sigma_n > 0.0),
            (
                "force_bandwidth_hz",
                force.bandwidth_hz,
                force.bandwidth_hz > 0.0 && force.bandwidth_hz < nyquist,
            ),
        ] {
            if !(value.is_finite() && ok) {
                return Err(KalmanError::BadConfig { field, value });
            }
        }
        let n = model.n_states();
        let na = n + 1;
        let dm = &model.dm;
        let mut a_a = DMatrix::zeros(na, na);
        a_a.view_mut((0, 0), (n, n)).copy_from(&dm.a);
        a_a.view_mut((0, n), (n, 1)).copy_from(&dm.b);
        a_a[(n, n)] = 1.0;
        // Model-error forces only (the unknown force is now a state): Q − σ_u²B_dB_dᵀ.
        let q_m = &model.q - &dm.b * dm.b.transpose() * (model.sigma_u_n * model.sigma_u_n);
        let mut q_a = DMatrix::zeros(na, na);
        q_a.view_mut((0, 0), (n, n)).copy_from(&q_m);
        q_a[(n, n)] = input_walk_n * input_walk_n;
        let mut h = DMatrix::zeros(2, na);
        h.view_mut((0, 0), (1, n)).copy_from(&dm.c);
        h[(0, n)] = dm.d;
        h.view_mut((1, 0), (1, n)).copy_from(&dm.d_row);
        let r = DMatrix::from_diagonal(&DVector::from_row_slice(&[
            model.sigma_v_mps2 * model.sigma_v_mps2,
            dummy_sigma_m * dummy_sigma_m,
        ]));
        let (p, residual) = solve_dare(model, &a_a, &q_a, &h, &r)?;
        let p = (&p + p.transpose()) * 0.5;
        let s = &h * &p * h.transpose() + &r;
        let s_acc = s[(0, 0)];
        let s_inv = s.try_inverse().ok_or(KalmanError::DareDiverged)?;
        let k = &p * h.transpose() * s_inv;
        let phi = &a_a * (DMatrix::identity(na, na) - &k * &h);
        let gamma = (&a_a * &k).column(0).into_owned();
        let mut d_a = DVector::zeros(na);
        d_a.rows_mut(0, n).copy_from(&dm.d_row.transpose());
        let mut v_a = DVector::zeros(na);
        v_a.rows_mut(0, n).copy_from(&dm.v_row.transpose());
        let dk = d_a.transpose() * &k;
        let vk = v_a.transpose() * &k;
        let p_post = &p - &k * &h * &p;
        let walk_var = (d_a.transpose() * &p_post * &d_a)[(0, 0)];
        let d_k = [dk[(0, 0)], dk[(0, 1)]];
        let h_acc = h.row(0).transpose();
        // d̂ = d_a·z⁻ + d_k₀(y − h_a·z⁻) − d_k₁·d_a·z⁻ = c·z⁻ + d_k₀·y.
        let c = &d_a * (1.0 - d_k[1]) - &h_acc * d_k[0];
        let sigma_m = error_sigma(model, force, &phi, &gamma, &c, d_k[0])?;
        Ok(Self {
            phi,
            gamma,
            a_a,
            h_acc,
            s_acc,
            d_k,
            v_k: [vk[(0, 0)], vk[(0, 1)]],
            k_acc: k.column(0).into_owned(),
            d_a,
            v_a,
            sigma_m,
            walk_sigma_m: walk_var.max(0.0).sqrt(),
            residual,
            dt_s: model.dm.dt_s,
            z: DVector::zeros(na),
            tmp: DVector::zeros(na),
            counters: FilterCounters::default(),
        })
    }

    /// Relative DARE residual in the (modal-balanced) coordinates it was solved in.
    #[must_use]
    pub fn dare_residual(&self) -> f64 {
        self.residual
    }

    /// The deflection σ every estimate carries ([`TipEstimate::sigma_m`]), m.
    #[must_use]
    pub fn step_sigma_m(&self) -> f64 {
        self.sigma_m
    }

    /// The deflection σ of the filter's own random-walk model (the DARE's P⁺), m: what round
    /// 1 reported; [`TipEstimate::sigma_m`] is the error σ under the stated force statistics.
    #[must_use]
    pub fn walk_model_sigma_m(&self) -> f64 {
        self.walk_sigma_m
    }

    /// The memory of the recursion, s: −Δt/ln ρ(Φ) with ρ the largest pole radius of the
    /// closed loop Φ = A_a(I − KH): how long an error (the drift the sensor noise drives)
    /// takes to be forgotten (1/e).
    #[must_use]
    pub fn memory_s(&self) -> f64 {
        let rho = self
            .phi
            .complex_eigenvalues()
            .iter()
            .map(|c| c.norm())
            .fold(0.0, f64::max);
        -self.dt_s / rho.ln()
    }

    /// Estimated force of the last update, N.
    #[must_use]
    pub fn force_n(&self) -> f64 {
        self.z[self.z.len() - 1]
    }
}

/// The statistics of the real force the DM-AKF's σ is stated for (`[tip] force_sigma_n`,
/// `force_bandwidth_hz`): white noise through a 2nd-order Butterworth low-pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceStats {
    /// Stationary RMS of the force, N.
    pub sigma_n: f64,
    /// Corner of its spectrum, Hz.
    pub bandwidth_hz: f64,
}

/// The stationary deflection-error σ of the steady-state recursion (Φ, Γ, c, k) when the
/// truth is the model's continuous beam driven by a Gauss–Markov force of statistics `force`
/// and white sensor noise σ_v.
fn error_sigma(
    model: &FilterModel,
    force: ForceStats,
    phi: &DMatrix<f64>,
    gamma: &DVector<f64>,
    c: &DVector<f64>,
    k: f64,
) -> Result<f64, KalmanError> {
    let cm = model
        .continuous
        .as_ref()
        .ok_or(KalmanError::Model(crate::model::ModelError::NotABeam))?;
    let gm = GaussMarkovModel::new(cm, force.sigma_n, force.bandwidth_hz, 0.0)?;
    let (f, q) = gm.discretise(1.0 / model.dm.dt_s)?;
    let (h, g) = (gm.h.transpose(), gm.d_row.transpose());
    stationary_error_sigma(
        Truth {
            f: &f,
            q: &q,
            h: &h,
            g: &g,
            sigma_v: model.sigma_v_mps2,
        },
        SteadyFilter { phi, gamma, c, k },
    )
}

/// Solves the augmented DARE for (A_a, H, Q_a, R) and returns P⁻ (physical coordinates) and
/// its relative residual in the coordinates it was solved in.
///
/// Math note: first in the modal-balanced coordinates of the beam (force state unscaled);
/// the force state's variance (N²) is many decades from the modal states', so after that
/// solve every state is rescaled to unit prior variance and the DARE is solved and checked
/// again there (a diagonal balancing from the solution itself).
pub(super) fn solve_dare(
    model: &FilterModel,
    a_a: &DMatrix<f64>,
    q_a: &DMatrix<f64>,
    h: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, f64), KalmanError> {
    let (n, na) = (model.n_states(), a_a.nrows());
    // R is diagonal (independent accelerometer and dummy noise).
    let r_inv = DMatrix::from_diagonal(&r.diagonal().map(|v| 1.0 / v));
    let (t, t_inv) = match &model.modal_balance {
        Some((t, ti)) => {
            let mut ta = DMatrix::identity(na, na);
            let mut tia = DMatrix::identity(na, na);
            ta.view_mut((0, 0), (n, n)).copy_from(t);
            tia.view_mut((0, 0), (n, n)).copy_from(ti);
            (ta, tia)
        }
        None => (DMatrix::identity(na, na), DMatrix::identity(na, na)),
    };
    let solve =
        |t: &DMatrix<f64>, t_inv: &DMatrix<f64>| -> Result<(DMatrix<f64>, f64), KalmanError> {
            let (a_s, h_s, q_s) = (t * a_a * t_inv, h * t_inv, t * q_a * t.transpose());
            let (mut p_s, _) = doubling_g(&a_s, h_s.transpose() * &r_inv * &h_s, &q_s)?;
            let mut res = residual(&a_s, &h_s, &q_s, r, &p_s)?;
            // Newton (Hewer) steps: with the gain of the current P held, the Riccati map is
            // the Lyapunov equation P = A_cl P A_clᵀ + A K R Kᵀ Aᵀ + Q (Joseph form), whose
            // solution converges quadratically where plain Riccati steps crawl at the rate
            // of the slowest closed-loop pole; kept only while they improve the residual.
            for _ in 0..3 {
                if res <= DARE_RESIDUAL_MAX * 0.01 {
                    break;
                }
                let s = &h_s * &p_s * h_s.transpose() + r;
                let s_inv = s.try_inverse().ok_or(KalmanError::DareDiverged)?;
                let k = &p_s * h_s.transpose() * s_inv;
                let a_cl = &a_s * (DMatrix::identity(na, na) - &k * &h_s);
                let w = &a_s * (&k * r * k.transpose()) * a_s.transpose() + &q_s;
                let Ok(next) = lyapunov(a_cl, (&w + w.transpose()) * 0.5) else {
                    break;
                };
                let r_next = residual(&a_s, &h_s, &q_s, r, &next)?;
                if r_next.is_nan() || r_next >= res {
                    break;
                }
                (p_s, res) = (next, r_next);
            }
            // A few Riccati steps from the doubling solution remove its round-off when the
            // residual sits near the bound; kept only while they improve it.
            for _ in 0..20 {
                if res <= DARE_RESIDUAL_MAX * 0.01 {
                    break;
                }
                let s = &h_s * &p_s * h_s.transpose() + r;
                let s_inv = s.try_inverse().ok_or(KalmanError::DareDiverged)?;
                let next =
                    &a_s * (&p_s - &p_s * h_s.transpose() * s_inv * &h_s * &p_s) * a_s.transpose()
                        + &q_s;
                let next = (&next + next.transpose()) * 0.5;
                let r_next = residual(&a_s, &h_s, &q_s, r, &next)?;
                if r_next.is_nan() || r_next >= res {
                    break;
                }
                (p_s, res) = (next, r_next);
            }
            Ok((t_inv * p_s * t_inv.transpose(), res))
        };
    let (mut p, _) = solve(&t, &t_inv)?;
    let mut residual = f64::INFINITY;
    // Rebalance from the latest solution and solve again, up to three times, keeping the best
    // (a weak dummy measurement leaves the force state's variance decades from the rest, and one
    // rebalancing can stop just above the residual bound).
    for _ in 0..3 {
        let p_s = &t * &p * t.transpose();
        let scale = DVector::from_fn(na, |i, _| 1.0 / p_s[(i, i)].max(f64::MIN_POSITIVE).sqrt());
        let t2 = DMatrix::from_diagonal(&scale) * &t;
        let t2_inv = &t_inv * DMatrix::from_diagonal(&scale.map(|v| 1.0 / v));
        let (p_next, r) = solve(&t2, &t2_inv)?;
        if r < residual {
            (p, residual) = (p_next, r);
        }
        if residual <= DARE_RESIDUAL_MAX * 0.01 {
            break;
        }
    }
    if residual.is_nan() || residual > DARE_RESIDUAL_MAX {
        return Err(KalmanError::DareResidual { residual });
    }
    Ok((p, residual))
}

/// ‖A(P − PHᵀ(HPHᵀ + R)⁻¹HP)Aᵀ + Q − P‖_F / ‖P‖_F.
fn residual(
    a: &DMatrix<f64>,
    h: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<f64, KalmanError> {
    let s = h * p * h.transpose() + r;
    let s_inv = s.try_inverse().ok_or(KalmanError::DareDiverged)?;
    let p_post = p - p * h.transpose() * s_inv * h * p;
    Ok((a * p_post * a.transpose() + q - p).norm() / p.norm())
}

impl TipFilter for DmAkf {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let e_acc = accel_mps2 - self.h_acc.dot(&self.z);
        let e_dummy = -self.d_a.dot(&self.z);
        let est = TipEstimate {
            deflection_m: self.d_a.dot(&self.z) + self.d_k[0] * e_acc + self.d_k[1] * e_dummy,
            velocity_mps: self.v_a.dot(&self.z) + self.v_k[0] * e_acc + self.v_k[1] * e_dummy,
            sigma_m: self.sigma_m,
            innovation_mps2: e_acc,
            innovation_var: self.s_acc,
        };
        self.tmp.gemv(1.0, &self.phi, &self.z, 0.0);
        self.tmp.axpy(accel_mps2, &self.gamma, 1.0);
        std::mem::swap(&mut self.z, &mut self.tmp);
        self.counters.steps += 1;
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        let est = TipEstimate {
            deflection_m: self.d_a.dot(&self.z),
            velocity_mps: self.v_a.dot(&self.z),
            sigma_m: self.sigma_m,
            innovation_mps2: 0.0,
            innovation_var: self.s_acc,
        };
        self.tmp.gemv(1.0, &self.a_a, &self.z, 0.0);
        std::mem::swap(&mut self.z, &mut self.tmp);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.z.fill(0.0);
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::DmAkf
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        Some(&self.k_acc)
    }
}
