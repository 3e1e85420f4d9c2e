//! Gauss–Markov augmented Kalman filter (GM-AKF): the unknown force is a stationary
//! band-limited process (a 2nd-order Butterworth low-pass of white noise, σ_F and f_u),
//! augmented to the beam's *continuous* state and discretised jointly
//! ([`crate::model::gauss_markov`]): no hold assumption, rate-free continuous-time tuning,
//! bounded low-frequency force content; steady-state gain from the doubling DARE.
//!
//! Math note: z = [x; u; u̇], z' = Φz + w, Var w = Q (Van Loan of A_aug, W); one output
//! y = [C, D, 0]z + v, Var v = σ_v². No dummy measurement: A_aug is stable, so (Φ, H) is
//! detectable and the DARE has a stabilising solution without one. Per sample:
//! e = y − h·z⁻, z⁺ = z⁻ + Ke, z⁻' = Φz⁺ = Φ(I − Kh)z⁻ + ΦKy.

use nalgebra::{DMatrix, DVector};

use super::design::FilterModel;
use super::dmakf::solve_dare;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};
use crate::model::GaussMarkovModel;

/// The Gauss–Markov augmented filter.
#[derive(Debug, Clone)]
pub struct GmAkf {
    /// Φ(I − Kh).
    pub(super) phi_cl: DMatrix<f64>,
    /// ΦK.
    pub(super) gamma: DVector<f64>,
    pub(super) phi: DMatrix<f64>,
    pub(super) h: DVector<f64>,
    k: DVector<f64>,
    pub(super) d_a: DVector<f64>,
    pub(super) v_a: DVector<f64>,
    pub(super) d_k: f64,
    pub(super) v_k: f64,
    /// The innovation's steady-state variance hP⁻hᵀ + σ_v², (m/s²)².
    pub(super) s_acc: f64,
    pub(super) sigma_m: f64,
    /// Stationary force σ of the model and the posterior force σ, N.
    force_sigma: (f64, f64),
    residual: f64,
    z: DVector<f64>,
    tmp: DVector<f64>,
    counters: FilterCounters,
}

impl GmAkf {
    /// Designs the filter for a force of stationary σ `force_sigma_n` and bandwidth
    /// `force_bandwidth_hz` on `model` (its continuous model, sensor σ and model-error ratio).
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] naming `force_sigma_n` / `force_bandwidth_hz`, a model
    /// without its continuous form, discretisation and DARE failures.
    pub fn new(
        model: &FilterModel,
        force_sigma_n: f64,
        force_bandwidth_hz: f64,
        model_error_ratio: f64,
    ) -> Result<Self, KalmanError> {
        let rate_hz = 1.0 / model.dm.dt_s;
        for (field, value, ok) in [
            ("force_sigma_n", force_sigma_n, force_sigma_n > 0.0),
            (
                "force_bandwidth_hz",
                force_bandwidth_hz,
                force_bandwidth_hz > 0.0 && force_bandwidth_hz < 0.5 * rate_hz,
            ),
            (
                "model_error_ratio",
                model_error_ratio,
                model_error_ratio >= 0.0,
            ),
        ] {
            if !(ok && value.is_finite()) {
                return Err(KalmanError::BadConfig { field, value });
            }
        }
        let cm = model
            .continuous
            .as_ref()
            .ok_or(KalmanError::Model(crate::model::ModelError::NotABeam))?;
        let gm = GaussMarkovModel::new(cm, force_sigma_n, force_bandwidth_hz, model_error_ratio)?;
        let (phi, q) = gm.discretise(rate_hz)?;
        let na = gm.n_states();
        let h = DMatrix::from_row_slice(1, na, gm.h.as_slice());
        let r = DMatrix::from_element(1, 1, model.sigma_v_mps2 * model.sigma_v_mps2);
        let (p, residual) = solve_dare(model, &phi, &q, &h, &r)?;
        let p = (&p + p.transpose()) * 0.5;
        let h_col = gm.h.transpose();
        let s_acc = (gm.h.clone() * &p * &h_col)[(0, 0)] + r[(0, 0)];
        if !(s_acc.is_finite() && s_acc > 0.0) {
            return Err(KalmanError::InnovationVariance { variance: s_acc });
        }
        let k = &p * &h_col / s_acc;
        let i_kh = DMatrix::identity(na, na) - &k * gm.h.clone();
        let phi_cl = &phi * &i_kh;
        let gamma = &phi * &k;
        let p_post = &i_kh * &p;
        let d_a = gm.d_row.transpose();
        let v_a = gm.v_row.transpose();
        let var = (d_a.transpose() * &p_post * &d_a)[(0, 0)];
        let n = na - 2;
        Ok(Self {
            phi_cl,
            gamma,
            phi,
            d_k: d_a.dot(&k),
            v_k: v_a.dot(&k),
            h: h_col,
            k,
            d_a,
            v_a,
            s_acc,
            sigma_m: var.max(0.0).sqrt(),
            force_sigma: (force_sigma_n, p_post[(n, n)].max(0.0).sqrt()),
            residual,
            z: DVector::zeros(na),
            tmp: DVector::zeros(na),
            counters: FilterCounters::default(),
        })
    }

    /// Relative DARE residual in the coordinates it was solved in.
    #[must_use]
    pub fn dare_residual(&self) -> f64 {
        self.residual
    }

    /// The force predicted for the next sample, N (the force state of the prior).
    #[must_use]
    pub fn force_n(&self) -> f64 {
        self.z[self.z.len() - 2]
    }

    /// The model's stationary force σ and the steady-state posterior force σ, N.
    #[must_use]
    pub fn force_sigma_n(&self) -> (f64, f64) {
        self.force_sigma
    }
}

impl TipFilter for GmAkf {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let e = accel_mps2 - self.h.dot(&self.z);
        let est = TipEstimate {
            deflection_m: self.d_a.dot(&self.z) + self.d_k * e,
            velocity_mps: self.v_a.dot(&self.z) + self.v_k * e,
            sigma_m: self.sigma_m,
            innovation_mps2: e,
            innovation_var: self.s_acc,
        };
        self.tmp.gemv(1.0, &self.phi_cl, &self.z, 0.0);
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
        self.tmp.gemv(1.0, &self.phi, &self.z, 0.0);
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
        FilterKind::GmAkf
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        Some(&self.k)
    }
}

#[cfg(test)]
#[path = "gmakf_tests.rs"]
mod tests;
