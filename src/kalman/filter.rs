//! The filter interface every tip filter implements ([`TipFilter`]), what a step returns
//! ([`TipEstimate`], [`FilterCounters`]), the filter families ([`FilterKind`]) and the error
//! type of filter design and steps ([`KalmanError`]). Depends on nothing else in `kalman`.

use std::fmt;
use std::str::FromStr;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::model::ModelError;

/// Errors of filter design and filter steps.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KalmanError {
    /// The model could not be built or discretised.
    #[error("filter model")]
    Model(#[from] ModelError),
    /// A round-1 per-sample noise key (`sigma_u_n`, `sigma_v_mps2`, `input_walk_n`,
    /// `dummy_sigma_m`): settings are spectral densities now.
    #[error(
        "tip filter config: per-sample noise keys (sigma_u_n, sigma_v_mps2, input_walk_n, \
         dummy_sigma_m) are refused: use force_psd_n2_per_hz, accel_noise_mps2_per_rthz, \
         force_walk_n_per_rts, dummy_sigma_m_rts"
    )]
    PerSampleKey,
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
    /// A finite sample beyond the accelerometer's full scale (`[tip] full_scale_mps2`); the
    /// state was not changed.
    #[error("acceleration sample {value:e} m/s² is beyond the full scale ±{full_scale} m/s²")]
    OutOfRange {
        /// The sample.
        value: f64,
        /// The configured full scale, m/s².
        full_scale: f64,
    },
    /// The estimate was non-finite or beyond the plausible deflection
    /// (`[tip] guard_deflection_m`): the filter was reset to its initial state.
    #[error(
        "implausible deflection estimate {deflection_m:e} m (guard ±{limit_m} m): filter reset"
    )]
    StateGuard {
        /// The estimate that tripped the guard, m.
        deflection_m: f64,
        /// The guard, m.
        limit_m: f64,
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
    /// The Lyapunov equation of a covariance analysis (the DM-AKF's σ, a Newton step of a
    /// DARE) did not settle: a pole of the truth or the filter on or outside the unit circle,
    /// an overflow, or matrices whose sizes disagree.
    #[error("covariance analysis: {what}")]
    Lyapunov {
        /// What did not hold.
        what: &'static str,
    },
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
    /// The filter name is not sskf, tvkf, gdm, dm-akf, gm-akf or gm-akf-adaptive.
    #[error("unknown filter (expected sskf, tvkf, gdm, dm-akf, gm-akf or gm-akf-adaptive)")]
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
    /// The innovation's predicted variance CP⁻Cᵀ + R, (m/s²)² (0 where the filter has none:
    /// GDM's input estimate absorbs the whole innovation; TVKF skips). innovation²/this is the
    /// NIS.
    pub innovation_var: f64,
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
    /// Finite samples refused as beyond the full scale ([`KalmanError::OutOfRange`]).
    pub out_of_range: u64,
    /// Resets by the state guard ([`KalmanError::StateGuard`]).
    pub guard_resets: u64,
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
    /// Augmented filter with a band-limited (Gauss–Markov) force, discretised jointly.
    GmAkf,
    /// GM-AKF with its force level chosen per sample from a bank by covariance matching.
    GmAkfAdaptive,
}

impl FilterKind {
    /// All kinds.
    pub const ALL: [FilterKind; 6] = [
        FilterKind::Sskf,
        FilterKind::Tvkf,
        FilterKind::Gdm,
        FilterKind::DmAkf,
        FilterKind::GmAkf,
        FilterKind::GmAkfAdaptive,
    ];

    /// The name used on the command line and in TOML.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Sskf => "sskf",
            FilterKind::Tvkf => "tvkf",
            FilterKind::Gdm => "gdm",
            FilterKind::DmAkf => "dm-akf",
            FilterKind::GmAkf => "gm-akf",
            FilterKind::GmAkfAdaptive => "gm-akf-adaptive",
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
