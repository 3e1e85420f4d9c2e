//! Kalman filters for blade-tip deflection from one accelerometer with an unknown input force.
//!
//! Four filters share the [`TipFilter`] trait and are built from a [`TipFilterConfig`]
//! (the `[tip]` section of `hubwatch.toml`) by [`build`]:
//! [`Sskf`] (steady-state, DARE gain, drift-free), [`Tvkf`] (time-varying, Joseph form),
//! [`Gdm`] (joint input-state inversion with a drift-control high-pass; refuses
//! non-minimum-phase pairs) and [`DmAkf`] (augmented force state plus a dummy displacement
//! measurement: real time, no high-pass). [`SskfN`] is the SSKF with static sizes.
//! A step takes one acceleration sample (m/s²) and allocates nothing; a non-finite sample is rejected with [`KalmanError::NonFiniteSample`], counted, and leaves
//! the state untouched; [`TipFilter::skip`] predicts through a missing sample.
//!
//! # Live use
//! ```
//! use hubwatch::kalman::{TipFilterConfig, build};
//! let config: TipFilterConfig = toml::from_str("filter = \"sskf\"\nrate_hz = 1000.0").unwrap();
//! let mut filter = build(&config).unwrap(); // allocates; do it before the loop
//! for accel_mps2 in [0.1, -0.2, f64::NAN, 0.3] {
//!     match filter.step(accel_mps2) {
//!         Ok(est) => assert!(est.deflection_m.is_finite() && est.sigma_m > 0.0),
//!         Err(_) => { /* counted in filter.counters().rejected; state untouched */ }
//!     }
//! }
//! let _predicted = filter.skip(); // one missing sample (seq gap)
//! assert_eq!(filter.counters().rejected, 1);
//! ```
//!
//! # Glossary (math names are used inside this module only)
//! A_d, B_d: ZOH state and input matrices; C, D: accelerometer row and feedthrough;
//! Q, R, S: process, output and cross covariances; Ã, Q̃: their decorrelated forms;
//! P⁻/P⁺: prior/posterior covariance; K: Kalman gain; d_row: tip-deflection row.
#![forbid(unsafe_code)]

pub mod biquad;
pub mod dare;
pub mod design;
pub mod dmakf;
pub mod fixed;
pub mod gdm;
pub mod metrics;
pub mod sskf;
pub mod tvkf;

#[cfg(test)]
mod tests;

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

pub use design::FilterModel;
pub use dmakf::DmAkf;
pub use fixed::SskfN;
pub use gdm::Gdm;
pub use sskf::Sskf;
pub use tvkf::Tvkf;

use crate::model::{ModelError, Preset};

/// Errors of filter design and filter steps.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KalmanError {
    /// The model could not be built or discretised.
    #[error("filter model")]
    Model(#[from] ModelError),
    /// A configuration value is out of range (`field` names it).
    #[error("tip filter config: {field} = {value} is out of range")]
    BadConfig {
        /// Config field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The measurement is NaN or infinite; the state was not changed.
    #[error("non-finite acceleration sample {value}")]
    NonFiniteSample {
        /// The sample.
        value: f64,
    },
    /// The innovation variance is not positive and finite; the prior was kept.
    #[error("innovation variance {variance} is not positive")]
    InnovationVariance {
        /// CPCᵀ + R.
        variance: f64,
    },
    /// The doubling iteration for the DARE did not converge.
    #[error("DARE doubling did not converge")]
    DareDiverged,
    /// The DARE solution's balanced residual is above the acceptance bound.
    #[error("DARE residual {residual:e} exceeds 1e-9 (balanced coordinates)")]
    DareResidual {
        /// Relative residual.
        residual: f64,
    },
    /// Inversion asked of a sensor/force pair with zeros outside the unit circle.
    #[error(
        "sensor/force pair is non-minimum-phase (max |zero| = {max_zero_radius:.4}); inversion would diverge"
    )]
    NonMinimumPhase {
        /// Largest zero radius.
        max_zero_radius: f64,
    },
    /// Inversion asked of a model without feedthrough.
    #[error("feedthrough D = {d} is zero; the force cannot be inverted from acceleration")]
    NoFeedthrough {
        /// The feedthrough.
        d: f64,
    },
    /// The filter name is not sskf, tvkf, gdm or dm-akf.
    #[error("unknown filter (expected sskf, tvkf, gdm or dm-akf)")]
    UnknownFilter,
}

/// One estimate, for the sample just given.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TipEstimate {
    /// Tip deflection, m.
    pub deflection_m: f64,
    /// Tip velocity, m/s.
    pub velocity_mps: f64,
    /// One-σ uncertainty of the deflection, m (model-based).
    pub sigma_m: f64,
    /// Innovation y − Cx⁻, m/s² (0 for a skipped sample).
    pub innovation_mps2: f64,
}

/// Counters a service reports in its heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FilterCounters {
    /// Samples processed.
    pub steps: u64,
    /// Samples rejected (non-finite, failed update).
    pub rejected: u64,
    /// Missing samples predicted through.
    pub skipped: u64,
}

/// A per-sample tip-deflection filter.
pub trait TipFilter: Send + fmt::Debug {
    /// Processes one acceleration sample.
    ///
    /// # Errors
    /// [`KalmanError::NonFiniteSample`] for NaN/inf input, [`KalmanError::InnovationVariance`]
    /// for a failed update; in both cases the state is unchanged and the rejection counted.
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError>;
    /// Propagates through one missing sample (a sequence gap) and returns the prediction.
    fn skip(&mut self) -> TipEstimate;
    /// Returns to the initial state.
    fn reset(&mut self);
    /// Steps, rejections and skips so far.
    fn counters(&self) -> FilterCounters;
    /// Which filter this is.
    fn kind(&self) -> FilterKind;
    /// The current Kalman gain, if the filter has one.
    fn gain(&self) -> Option<&DVector<f64>>;
}

pub(crate) fn check_sample(
    accel_mps2: f64,
    counters: &mut FilterCounters,
) -> Result<(), KalmanError> {
    if accel_mps2.is_finite() {
        Ok(())
    } else {
        counters.rejected += 1;
        Err(KalmanError::NonFiniteSample { value: accel_mps2 })
    }
}

/// Filter family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// Steady-state Kalman filter.
    #[default]
    Sskf,
    /// Time-varying Kalman filter, Joseph form.
    Tvkf,
    /// Gillijns–De Moor input-state inversion with drift control.
    Gdm,
    /// Augmented (force random-walk) filter with a dummy displacement measurement.
    DmAkf,
}

impl FilterKind {
    /// All kinds.
    pub const ALL: [FilterKind; 4] = [
        FilterKind::Sskf,
        FilterKind::Tvkf,
        FilterKind::Gdm,
        FilterKind::DmAkf,
    ];

    /// The name used on the command line and in TOML.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Sskf => "sskf",
            FilterKind::Tvkf => "tvkf",
            FilterKind::Gdm => "gdm",
            FilterKind::DmAkf => "dm-akf",
        }
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for FilterKind {
    type Err = KalmanError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "aug" => Ok(FilterKind::Gdm),
            _ => FilterKind::ALL
                .into_iter()
                .find(|k| k.name() == s)
                .ok_or(KalmanError::UnknownFilter),
        }
    }
}

/// Tip-filter parameters: the `[tip]` section of `hubwatch.toml`.
///
/// ```toml
/// [tip]
/// preset = "blade-1m-tip"   # lab-beam | blade-1m | blade-1m-tip | smd-2dof
/// filter = "sskf"           # sskf | tvkf | gdm | dm-akf
/// rate_hz = 1000.0          # sample rate, 1 Hz – 50 kHz
/// sigma_u_n = 1.0           # assumed RMS of the unknown force, N (> 0)
/// sigma_v_mps2 = 0.6        # accelerometer noise σ, m/s² (> 0)
/// model_error_ratio = 1e-3  # q_f/σ_u of the model-error forces (≥ 0)
/// # n_elements = 5          # override the preset mesh
/// # modes = 6               # keep only the first k modes
/// # calibrate_f1_hz = 5.9   # model updating: fit E to this f1
/// # hp_cutoff_hz = 0.6      # GDM drift-control high-pass (default f1/10, 0 = off)
/// input_walk_n = 3.0        # DM-AKF force random-walk σ per sample, N
/// dummy_sigma_m = 0.1       # DM-AKF dummy-deflection σ, m (4–10× the expected peak)
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TipFilterConfig {
    /// Model preset.
    pub preset: Preset,
    /// Filter family.
    pub filter: FilterKind,
    /// Sample rate, Hz (1 – 50 000).
    pub rate_hz: f64,
    /// Assumed RMS of the unknown force, N (> 0).
    pub sigma_u_n: f64,
    /// Accelerometer noise σ, m/s² (> 0). Default 0.6: 5 % of the RMS tip acceleration of
    /// the 1 N chirp on `blade-1m-tip` (`hubwatch simulate tip` prints it).
    pub sigma_v_mps2: f64,
    /// Model-error force intensity relative to σ_u (q_f/σ_u, ≥ 0; SCIENCE §2 uses 1e-3).
    pub model_error_ratio: f64,
    /// Override of the preset's element count (beams only).
    pub n_elements: Option<usize>,
    /// Keep only the first k modes (modal reduction, consistent feedthrough).
    pub modes: Option<usize>,
    /// Model updating: scale E so that the first natural frequency is this, Hz.
    pub calibrate_f1_hz: Option<f64>,
    /// DM-AKF: σ of the force random walk per sample, N (> 0).
    pub input_walk_n: f64,
    /// DM-AKF: σ of the dummy zero-deflection measurement, m (> 0; 4–10× the expected peak).
    pub dummy_sigma_m: f64,
    /// GDM drift-control high-pass cut-off, Hz (default f1/10; 0 turns it off, which only
    /// suits offline use where a zero-phase high-pass follows: the raw inverse random-walks).
    pub hp_cutoff_hz: Option<f64>,
}

impl Default for TipFilterConfig {
    fn default() -> Self {
        Self {
            preset: Preset::Blade1mTip,
            filter: FilterKind::Sskf,
            rate_hz: 1000.0,
            sigma_u_n: 1.0,
            sigma_v_mps2: 0.6,
            model_error_ratio: 1e-3,
            n_elements: None,
            modes: None,
            calibrate_f1_hz: None,
            input_walk_n: 3.0,
            dummy_sigma_m: 0.1,
            hp_cutoff_hz: None,
        }
    }
}

impl TipFilterConfig {
    /// Cheap range checks (no model is built), naming the offending key.
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] with the field name and value.
    pub fn validate(&self) -> Result<(), KalmanError> {
        let (lo, hi) = crate::model::discrete::RATE_RANGE_HZ;
        let checks = [
            ("rate_hz", self.rate_hz, (lo..=hi).contains(&self.rate_hz)),
            ("sigma_u_n", self.sigma_u_n, self.sigma_u_n > 0.0),
            ("sigma_v_mps2", self.sigma_v_mps2, self.sigma_v_mps2 > 0.0),
            (
                "model_error_ratio",
                self.model_error_ratio,
                self.model_error_ratio >= 0.0,
            ),
            (
                "n_elements",
                self.n_elements.unwrap_or(1) as f64,
                self.n_elements.is_none_or(|n| (1..=200).contains(&n)),
            ),
            (
                "modes",
                self.modes.unwrap_or(1) as f64,
                self.modes.is_none_or(|k| k >= 1),
            ),
            (
                "calibrate_f1_hz",
                self.calibrate_f1_hz.unwrap_or(1.0),
                self.calibrate_f1_hz.is_none_or(|f| f > 0.0),
            ),
            (
                "hp_cutoff_hz",
                self.hp_cutoff_hz.unwrap_or(0.0),
                self.hp_cutoff_hz
                    .is_none_or(|f| f >= 0.0 && f < 0.5 * self.rate_hz),
            ),
        ];
        for (field, value, ok) in checks {
            if !(ok && value.is_finite()) {
                return Err(KalmanError::BadConfig { field, value });
            }
        }
        Ok(())
    }
}

/// Designs the configured filter (allocation happens here, never in `step`).
///
/// # Errors
/// Configuration, model, DARE and inversion errors.
pub fn build(config: &TipFilterConfig) -> Result<Box<dyn TipFilter>, KalmanError> {
    config.validate()?;
    let model = FilterModel::new(config)?;
    build_from_model(config, &model)
}

/// As [`build`], for an already-built design model.
///
/// # Errors
/// DARE and inversion errors.
pub fn build_from_model(
    config: &TipFilterConfig,
    model: &FilterModel,
) -> Result<Box<dyn TipFilter>, KalmanError> {
    Ok(match config.filter {
        FilterKind::Sskf => Box::new(Sskf::new(model)?),
        FilterKind::Tvkf => {
            let n = model.n_states();
            Box::new(Tvkf::new(model, DMatrix::zeros(n, n))?)
        }
        FilterKind::Gdm => {
            let cutoff = config.hp_cutoff_hz.unwrap_or(model.freq_hz[0] / 10.0);
            Box::new(Gdm::new(
                model,
                config.rate_hz,
                (cutoff > 0.0).then_some(cutoff),
            )?)
        }
        FilterKind::DmAkf => Box::new(DmAkf::new(
            model,
            config.input_walk_n,
            config.dummy_sigma_m,
        )?),
    })
}
