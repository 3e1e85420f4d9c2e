//! Gillijns–De Moor joint input-state estimation for one force and one accelerometer with
//! feedthrough, with drift control.
//!
//! Math note (SCIENCE §4): with rank D = 1, û_k = D⁻¹(y_k − Cx_k) absorbs the whole innovation,
//! so GDM is the inverse system x_{k+1} = (A_d − B_dD⁻¹C)x_k + B_dD⁻¹y_k. Its poles are the
//! invariant zeros of (A_d, B_d, C, D): one sits at z = 1 (the static deflection is invisible
//! to an accelerometer), so the raw estimate random-walks. Drift control is a causal
//! 2nd-order Butterworth high-pass at ≤ f1/10 on deflection and velocity. A zero with
//! |z| > 1 (non-collocated pairs) makes the inverse diverge: construction refuses it.

use nalgebra::{DMatrix, DVector};

use super::biquad::{Band, Biquad};
use super::design::FilterModel;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};

/// Tolerance on |z| − 1 for the invariant zeros. The z = 1 zero comes out of the
/// non-symmetric eigen-solver within ~1e-9 of the unit circle on the 20-state blade; the
/// non-collocated lab beam has zeros up to |z| ≈ 1.9, so 1e-6 separates the two cleanly.
pub const ZERO_RADIUS_TOL: f64 = 1e-6;

/// The inverting filter.
#[derive(Debug, Clone)]
pub struct Gdm {
    a_inv: DMatrix<f64>,
    b_inv: DVector<f64>,
    a_d: DMatrix<f64>,
    c: DVector<f64>,
    d_row: DVector<f64>,
    v_row: DVector<f64>,
    hp_d: Option<Biquad>,
    hp_v: Option<Biquad>,
    sigma_m: f64,
    max_zero_radius: f64,
    x: DVector<f64>,
    tmp: DVector<f64>,
    counters: FilterCounters,
}

/// Largest |z| of the invariant zeros, i.e. of the eigenvalues of A_d − B_dD⁻¹C.
///
/// # Errors
/// [`KalmanError::NoFeedthrough`] when D is zero (no inverse exists).
pub fn max_zero_radius(model: &FilterModel) -> Result<f64, KalmanError> {
    let d = model.dm.d;
    // |D| below 1e-12 (m/s²)/N is zero for any physical accelerometer/force pair (the
    // smallest D in SCIENCE §1 is 0.05).
    if d.is_nan() || d.abs() <= 1e-12 {
        return Err(KalmanError::NoFeedthrough { d });
    }
    let a_inv = &model.dm.a - &model.dm.b * &model.dm.c / d;
    Ok(a_inv
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max))
}

impl Gdm {
    /// Builds the inverse filter with a drift-control high-pass at `hp_cutoff_hz` (`None`: no
    /// high-pass; the estimate then random-walks and σ is that of 60 s of drift).
    ///
    /// # Errors
    /// [`KalmanError::NonMinimumPhase`] for zeros outside the unit circle,
    /// [`KalmanError::NoFeedthrough`] for D = 0, [`KalmanError::BadConfig`] for a bad cut-off.
    pub fn new(
        model: &FilterModel,
        rate_hz: f64,
        hp_cutoff_hz: Option<f64>,
    ) -> Result<Self, KalmanError> {
        let radius = max_zero_radius(model)?;
        if radius > 1.0 + ZERO_RADIUS_TOL {
            return Err(KalmanError::NonMinimumPhase {
                max_zero_radius: radius,
            });
        }
        let d = model.dm.d;
        let a_inv = &model.dm.a - &model.dm.b * &model.dm.c / d;
        let b_inv = &model.dm.b / d;
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let hp = hp_cutoff_hz
            .map(|fc| Biquad::new(Band::HighPass, fc, rate_hz, q))
            .transpose()?;
        let n = model.n_states();
        let mut gdm = Self {
            a_inv,
            b_inv,
            a_d: model.dm.a.clone(),
            c: model.dm.c.transpose(),
            d_row: model.dm.d_row.transpose(),
            v_row: model.dm.v_row.transpose(),
            hp_d: hp,
            hp_v: hp,
            sigma_m: 0.0,
            max_zero_radius: radius,
            x: DVector::zeros(n),
            tmp: DVector::zeros(n),
            counters: FilterCounters::default(),
        };
        gdm.sigma_m = gdm.noise_sigma(model.sigma_v_mps2, rate_hz, hp_cutoff_hz);
        Ok(gdm)
    }

    /// σ of the high-passed deflection due to white sensor noise σ_v: σ_v·‖h‖₂ with h the
    /// impulse response y → HP(d), summed over 30 high-pass time constants (its tail then is
    /// below e⁻³⁰ of the start); without a high-pass, over 60 s of drift.
    fn noise_sigma(&mut self, sigma_v: f64, rate_hz: f64, hp_cutoff_hz: Option<f64>) -> f64 {
        let span_s = hp_cutoff_hz.map_or(60.0, |fc| 30.0 / (std::f64::consts::TAU * fc));
        let n_steps = ((span_s * rate_hz) as usize).clamp(1000, 3_000_000);
        let mut sum = 0.0;
        let mut y = 1.0;
        for _ in 0..n_steps {
            let d = self.d_row.dot(&self.x);
            let h = hp(&mut self.hp_d, d);
            sum += h * h;
            self.tmp.gemv(1.0, &self.a_inv, &self.x, 0.0);
            self.tmp.axpy(y, &self.b_inv, 1.0);
            std::mem::swap(&mut self.x, &mut self.tmp);
            y = 0.0;
        }
        self.reset();
        sigma_v * sum.sqrt()
    }

    /// Largest |z| of the invariant zeros of the model it inverts.
    #[must_use]
    pub fn max_zero_radius(&self) -> f64 {
        self.max_zero_radius
    }
}

fn hp(filter: &mut Option<Biquad>, x: f64) -> f64 {
    filter.as_mut().map_or(x, |f| f.process(x))
}

impl TipFilter for Gdm {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let innovation = accel_mps2 - self.c.dot(&self.x);
        let est = TipEstimate {
            deflection_m: hp(&mut self.hp_d, self.d_row.dot(&self.x)),
            velocity_mps: hp(&mut self.hp_v, self.v_row.dot(&self.x)),
            sigma_m: self.sigma_m,
            innovation_mps2: innovation,
            innovation_var: 0.0,
        };
        self.tmp.gemv(1.0, &self.a_inv, &self.x, 0.0);
        self.tmp.axpy(accel_mps2, &self.b_inv, 1.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.steps += 1;
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        // No measurement: the input estimate is its prior mean, 0.
        let est = TipEstimate {
            deflection_m: hp(&mut self.hp_d, self.d_row.dot(&self.x)),
            velocity_mps: hp(&mut self.hp_v, self.v_row.dot(&self.x)),
            sigma_m: self.sigma_m,
            innovation_mps2: 0.0,
            innovation_var: 0.0,
        };
        self.tmp.gemv(1.0, &self.a_d, &self.x, 0.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
        if let Some(h) = self.hp_d.as_mut() {
            h.reset();
        }
        if let Some(h) = self.hp_v.as_mut() {
            h.reset();
        }
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::Gdm
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        None
    }
}
