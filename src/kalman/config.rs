//! [`TipFilterConfig`]: the `[tip]` section of `hubwatch.toml`, with its range checks.

use serde::{Deserialize, Serialize};

use super::filter::{FilterKind, KalmanError};
use crate::model::Preset;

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
/// input_hold = "zoh"        # the force between samples: zoh (held) | foh (linear)
/// full_scale_mps2 = 2000.0  # accelerometer full scale: a larger |sample| is refused
/// guard_deflection_m = 10.0 # an estimate beyond this (or non-finite) resets the filter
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
    /// How the filter model assumes the force varies between samples: `zoh` (held, the
    /// default) or `foh` (linearly, in the state ξ = x − Γ₁u, [`crate::model::foh`]). FOH wins
    /// the mismatched peak cells but loses band NRMSE (docs/accuracy.md), so it is not the
    /// default.
    pub input_hold: crate::model::InputHold,
    /// Accelerometer full scale, m/s² (> 0): a finite sample with a larger magnitude is
    /// refused and counted, never fed to the filter. Default 2000 m/s² (≈ 200 g, above most
    /// vibration accelerometers' range); set it to the sensor's datasheet range.
    pub full_scale_mps2: f64,
    /// State guard, m (> 0): an estimate with a larger |deflection|, or any non-finite
    /// estimate, resets the filter (counted, flagged). Default 10 m: ten blade lengths.
    pub guard_deflection_m: f64,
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
            input_hold: crate::model::InputHold::Zoh,
            full_scale_mps2: 2000.0,
            guard_deflection_m: 10.0,
        }
    }
}

impl TipFilterConfig {
    /// The input hold the filter model is built with: `input_hold`, except that GDM always
    /// uses ZOH (the FOH model has an invariant zero on the unit circle, |z| = 1, so its
    /// inversion would not be stable).
    #[must_use]
    pub fn effective_hold(&self) -> crate::model::InputHold {
        if self.filter == FilterKind::Gdm {
            crate::model::InputHold::Zoh
        } else {
            self.input_hold
        }
    }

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
                "full_scale_mps2",
                self.full_scale_mps2,
                self.full_scale_mps2 > 0.0,
            ),
            (
                "guard_deflection_m",
                self.guard_deflection_m,
                self.guard_deflection_m > 0.0,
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
