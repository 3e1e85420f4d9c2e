//! Steady-state Kalman filter: constant DARE gain, drift-free, one gemv per sample.
//!
//! Math note: with x⁻ the prior, e = y − Cx⁻ and K the DARE gain,
//! x⁺ = x⁻ + Ke and x⁻' = Ãx⁺ + SR⁻¹y = Φx⁻ + Γy with Φ = Ã(I − KC), Γ = ÃK + SR⁻¹.
//! The deflection is read from x⁺: d = d_row·x⁻ + (d_row·K)e.

use nalgebra::{DMatrix, DVector};

use super::dare::{self, DareSolution};
use super::design::FilterModel;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};

/// The steady-state filter.
#[derive(Debug, Clone)]
pub struct Sskf {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    a_d: DMatrix<f64>,
    c: DVector<f64>,
    d_row: DVector<f64>,
    v_row: DVector<f64>,
    d_k: f64,
    v_k: f64,
    sigma_m: f64,
    s_inn: f64,
    x: DVector<f64>,
    tmp: DVector<f64>,
    counters: FilterCounters,
    design: DareSolution,
}

impl Sskf {
    /// Designs the filter: solves and checks the DARE.
    ///
    /// # Errors
    /// DARE failures ([`KalmanError::DareDiverged`], [`KalmanError::DareResidual`]).
    pub fn new(model: &FilterModel) -> Result<Self, KalmanError> {
        let balance = model.modal_balance.as_ref().map(|(t, ti)| (t, ti));
        let sol = dare::solve(
            &model.a_tilde,
            &model.dm.c,
            &model.q_tilde,
            model.r,
            model.vel_scale,
            balance,
        )?;
        let n = model.n_states();
        let c = model.dm.c.transpose();
        let kc = &sol.k * model.dm.c.clone();
        let phi = &model.a_tilde * (DMatrix::identity(n, n) - kc);
        let gamma = &model.a_tilde * &sol.k + &model.s / model.r;
        let d_row = model.dm.d_row.transpose();
        let v_row = model.dm.v_row.transpose();
        let pct = &sol.p * &d_row;
        let p_post_dd = d_row.dot(&pct) - d_row.dot(&sol.k) * (c.dot(&pct));
        let s_inn = c.dot(&(&sol.p * &c)) + model.r;
        Ok(Self {
            s_inn,
            d_k: d_row.dot(&sol.k),
            v_k: v_row.dot(&sol.k),
            sigma_m: p_post_dd.max(0.0).sqrt(),
            phi,
            gamma,
            a_d: model.dm.a.clone(),
            c,
            d_row,
            v_row,
            x: DVector::zeros(n),
            tmp: DVector::zeros(n),
            counters: FilterCounters::default(),
            design: sol,
        })
    }

    /// The DARE solution behind the gain.
    #[must_use]
    pub fn design(&self) -> &DareSolution {
        &self.design
    }
}

impl TipFilter for Sskf {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let innovation = accel_mps2 - self.c.dot(&self.x);
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x) + self.d_k * innovation,
            velocity_mps: self.v_row.dot(&self.x) + self.v_k * innovation,
            sigma_m: self.sigma_m,
            innovation_mps2: innovation,
            innovation_var: self.s_inn,
        };
        self.tmp.gemv(1.0, &self.phi, &self.x, 0.0);
        self.tmp.axpy(accel_mps2, &self.gamma, 1.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.steps += 1;
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x),
            velocity_mps: self.v_row.dot(&self.x),
            sigma_m: self.sigma_m,
            innovation_mps2: 0.0,
            innovation_var: self.s_inn,
        };
        self.tmp.gemv(1.0, &self.a_d, &self.x, 0.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::Sskf
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        Some(&self.design.k)
    }
}
