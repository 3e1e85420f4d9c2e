//! [`TipFilterConfig`]: the `[tip]` section of `hubwatch.toml`, with its range checks.

use serde::{Deserialize, Serialize};

use super::filter::{FilterKind, KalmanError};
use crate::model::Preset;

/// Tip-filter parameters: the `[tip]` section of `hubwatch.toml`.
///
/// ```toml
/// [tip]
/// preset = "blade-1m-tip"   # lab-beam | blade-1m | blade-1m-tip | smd-2dof
/// filter = "sskf"           # sskf | tvkf | gdm | dm-akf | gm-akf | gm-akf-adaptive
/// rate_hz = 1000.0          # sample rate, 1 Hz – 50 kHz
/// force_psd_n2_per_hz = 2e-3            # unknown force: one-sided white PSD, N²/Hz (> 0)
/// accel_noise_mps2_per_rthz = 0.0268     # accelerometer noise density, m/s²/√Hz (> 0)
/// model_error_ratio = 1e-3  # q_f/σ_u of the model-error forces (≥ 0)
/// # n_elements = 5          # override the preset mesh
/// # modes = 6               # keep only the first k modes
/// # calibrate_f1_hz = 5.9   # model updating: fit E to this f1
/// # hp_cutoff_hz = 0.6      # GDM drift-control high-pass (default f1/10, 0 = off)
/// force_walk_n_per_rts = 300.0           # DM-AKF force random walk, N/√s
/// dummy_sigma_m_rts = 3.16e-2            # DM-AKF dummy-deflection noise, m·√s
/// force_sigma_n = 0.707                  # force stationary σ, N (GM-AKF model, DM-AKF σ)
/// force_bandwidth_hz = 50.0              # force bandwidth (Butterworth corner), Hz
/// force_adapt_s = 0.003                  # gm-akf-adaptive: innovation-power time constant, s
/// input_hold = "zoh"        # the force between samples: zoh (held) | foh (linear)
/// full_scale_mps2 = 2000.0  # accelerometer full scale: a larger |sample| is refused
/// guard_deflection_m = 10.0 # an estimate beyond this (or non-finite) resets the filter
/// ```
///
/// Every noise setting is a continuous-time spectral density, converted to the per-sample
/// value at `rate_hz` inside the filter design (docs/accuracy.md, "Rate-free tuning"), so one
/// configuration means the same filter at 1, 10 or 50 kHz: σ_u² = G_u·f_s/2,
/// σ_v = n_a·√(f_s/2), q_u = w²/f_s (random walk), σ_d = s_d·√f_s (dummy measurement);
/// the GM-AKF's force (σ_F, f_u) is continuous-time by construction (joint Van Loan).
/// The round-1 per-sample keys (`sigma_u_n`, `sigma_v_mps2`, `input_walk_n`,
/// `dummy_sigma_m`) are refused with the converted value in the message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TipFilterConfig {
    /// Model preset.
    pub preset: Preset,
    /// Filter family.
    pub filter: FilterKind,
    /// Sample rate, Hz (1 – 50 000).
    pub rate_hz: f64,
    /// The unknown force's one-sided power spectral density, N²/Hz (> 0), white up to the
    /// Nyquist frequency: per sample σ_u² = G_u·f_s/2. Default 2e-3: σ_u = 1 N at 1 kHz.
    pub force_psd_n2_per_hz: f64,
    /// Accelerometer noise density, m/s²/√Hz (> 0): per sample σ_v = n_a·√(f_s/2) (a σ stated
    /// at a bandwidth B is n_a = σ/√B). Default 0.0268: σ_v = 0.6 m/s² at 1 kHz, 5 % of the
    /// RMS tip acceleration of the 1 N chirp on `blade-1m-tip`.
    pub accel_noise_mps2_per_rthz: f64,
    /// Model-error force intensity relative to σ_u (q_f/σ_u, ≥ 0; SCIENCE §2 uses 1e-3).
    pub model_error_ratio: f64,
    /// Override of the preset's element count (beams only).
    pub n_elements: Option<usize>,
    /// Keep only the first k modes (modal reduction, consistent feedthrough).
    pub modes: Option<usize>,
    /// Model updating: scale E so that the first natural frequency is this, Hz.
    pub calibrate_f1_hz: Option<f64>,
    /// DM-AKF: intensity of the force random walk, N/√s (> 0): per sample q_u = w²/f_s.
    pub force_walk_n_per_rts: f64,
    /// DM-AKF: noise density of the dummy zero-deflection measurement, m·√s (> 0): per sample
    /// σ_d = s_d·√f_s (a continuous measurement averaged over one sample).
    pub dummy_sigma_m_rts: f64,
    /// GM-AKF (and the force the DM-AKF's σ is stated for, [`crate::kalman::covariance`]):
    /// the force's stationary σ, N (> 0): the RMS of a force modelled as white noise
    /// through a 2nd-order Butterworth low-pass at `force_bandwidth_hz`
    /// ([`crate::model::gauss_markov`]). Default 0.707 N: the RMS of the simulator's 1 N
    /// chirp (0.5–50 Hz), whose one-sided PSD (0.0101 N²/Hz) the model's (0.0090) matches.
    pub force_sigma_n: f64,
    /// GM-AKF: the force's bandwidth, Hz (0 < f_u < f_s/2): the corner of its Butterworth
    /// shaping filter. Default 50 Hz: the top of the simulator's excitation band.
    pub force_bandwidth_hz: f64,
    /// GM-AKF-adaptive: time constant of the exponentially weighted innovation power that
    /// selects the force level from the bank ([`crate::kalman::gmakf_adaptive`]), seconds
    /// (> 0; per sample α = 1 − e^{−1/(τ f_s)}: rate-free). Default 3 ms: shorter than the
    /// simulator's 8 ms pulses, so the level rises within a pulse (0.01, 0.03, 0.1, 1 s scored
    /// worse; docs/accuracy.md, "An adaptive force level").
    pub force_adapt_s: f64,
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
    /// Round-1 per-sample key, refused (see [`TipFilterConfig::validate`]).
    #[serde(default, skip_serializing)]
    pub sigma_u_n: Option<f64>,
    /// Round-1 per-sample key, refused.
    #[serde(default, skip_serializing)]
    pub sigma_v_mps2: Option<f64>,
    /// Round-1 per-sample key, refused.
    #[serde(default, skip_serializing)]
    pub input_walk_n: Option<f64>,
    /// Round-1 per-sample key, refused.
    #[serde(default, skip_serializing)]
    pub dummy_sigma_m: Option<f64>,
}

impl Default for TipFilterConfig {
    fn default() -> Self {
        Self {
            preset: Preset::Blade1mTip,
            filter: FilterKind::Sskf,
            rate_hz: 1000.0,
            force_psd_n2_per_hz: 2e-3,
            accel_noise_mps2_per_rthz: 0.6 / 500f64.sqrt(),
            model_error_ratio: 1e-3,
            n_elements: None,
            modes: None,
            calibrate_f1_hz: None,
            force_walk_n_per_rts: 300.0,
            dummy_sigma_m_rts: 3.16e-2,
            force_sigma_n: 0.707,
            force_bandwidth_hz: 50.0,
            force_adapt_s: 0.003,
            hp_cutoff_hz: None,
            input_hold: crate::model::InputHold::Zoh,
            full_scale_mps2: 2000.0,
            guard_deflection_m: 10.0,
            sigma_u_n: None,
            sigma_v_mps2: None,
            input_walk_n: None,
            dummy_sigma_m: None,
        }
    }
}

/// The rate-free noise tuning of a filter (the spectral-density keys of `[tip]`), for running
/// one configuration at several rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tuning {
    /// `force_psd_n2_per_hz`.
    pub force_psd_n2_per_hz: f64,
    /// `model_error_ratio`.
    pub model_error_ratio: f64,
    /// `force_walk_n_per_rts`.
    pub force_walk_n_per_rts: f64,
    /// `dummy_sigma_m_rts`.
    pub dummy_sigma_m_rts: f64,
    /// `force_sigma_n`.
    pub force_sigma_n: f64,
    /// `force_bandwidth_hz`.
    pub force_bandwidth_hz: f64,
    /// `force_adapt_s`.
    pub force_adapt_s: f64,
}

impl Default for Tuning {
    fn default() -> Self {
        TipFilterConfig::default().tuning()
    }
}

impl Tuning {
    /// Writes this tuning into a configuration.
    pub fn apply(&self, c: &mut TipFilterConfig) {
        c.force_psd_n2_per_hz = self.force_psd_n2_per_hz;
        c.model_error_ratio = self.model_error_ratio;
        c.force_walk_n_per_rts = self.force_walk_n_per_rts;
        c.dummy_sigma_m_rts = self.dummy_sigma_m_rts;
        c.force_sigma_n = self.force_sigma_n;
        c.force_bandwidth_hz = self.force_bandwidth_hz;
        c.force_adapt_s = self.force_adapt_s;
    }
}

/// A per-sample value and the spectral density that gives it at `rate_hz`.
pub mod rate_free {
    /// σ_u (N per sample) of a one-sided white force PSD G_u (N²/Hz): σ_u² = G_u·f_s/2.
    #[must_use]
    pub fn sigma_u_n(psd_n2_per_hz: f64, rate_hz: f64) -> f64 {
        (psd_n2_per_hz * rate_hz / 2.0).sqrt()
    }
    /// The force PSD whose per-sample σ at `rate_hz` is `sigma_u_n`.
    #[must_use]
    pub fn force_psd(sigma_u_n: f64, rate_hz: f64) -> f64 {
        2.0 * sigma_u_n * sigma_u_n / rate_hz
    }
    /// σ_v (m/s² per sample) of a noise density n_a (m/s²/√Hz) over the Nyquist band.
    #[must_use]
    pub fn sigma_v_mps2(density: f64, rate_hz: f64) -> f64 {
        density * (rate_hz / 2.0).sqrt()
    }
    /// The noise density whose per-sample σ at `rate_hz` is `sigma_v_mps2`.
    #[must_use]
    pub fn accel_density(sigma_v_mps2: f64, rate_hz: f64) -> f64 {
        sigma_v_mps2 / (rate_hz / 2.0).sqrt()
    }
    /// Random-walk step σ (N per sample) of an intensity w (N/√s): √(w²/f_s).
    #[must_use]
    pub fn walk_n(intensity_n_per_rts: f64, rate_hz: f64) -> f64 {
        intensity_n_per_rts / rate_hz.sqrt()
    }
    /// The walk intensity whose per-sample step at `rate_hz` is `walk_n`.
    #[must_use]
    pub fn walk_intensity(walk_n: f64, rate_hz: f64) -> f64 {
        walk_n * rate_hz.sqrt()
    }
    /// Dummy-measurement σ (m per sample) of a noise density s_d (m·√s): s_d·√f_s.
    #[must_use]
    pub fn dummy_m(density_m_rts: f64, rate_hz: f64) -> f64 {
        density_m_rts * rate_hz.sqrt()
    }
    /// The dummy density whose per-sample σ at `rate_hz` is `dummy_m`.
    #[must_use]
    pub fn dummy_density(dummy_m: f64, rate_hz: f64) -> f64 {
        dummy_m / rate_hz.sqrt()
    }
}

impl TipFilterConfig {
    /// The rate-free noise tuning of this configuration.
    #[must_use]
    pub fn tuning(&self) -> Tuning {
        Tuning {
            force_psd_n2_per_hz: self.force_psd_n2_per_hz,
            model_error_ratio: self.model_error_ratio,
            force_walk_n_per_rts: self.force_walk_n_per_rts,
            dummy_sigma_m_rts: self.dummy_sigma_m_rts,
            force_sigma_n: self.force_sigma_n,
            force_bandwidth_hz: self.force_bandwidth_hz,
            force_adapt_s: self.force_adapt_s,
        }
    }

    /// Per-sample σ of the unknown force at `rate_hz`, N.
    #[must_use]
    pub fn sigma_u_per_sample(&self) -> f64 {
        rate_free::sigma_u_n(self.force_psd_n2_per_hz, self.rate_hz)
    }

    /// Per-sample accelerometer σ at `rate_hz`, m/s².
    #[must_use]
    pub fn sigma_v_per_sample(&self) -> f64 {
        rate_free::sigma_v_mps2(self.accel_noise_mps2_per_rthz, self.rate_hz)
    }

    /// Per-sample σ of the DM-AKF force random walk at `rate_hz`, N.
    #[must_use]
    pub fn walk_per_sample(&self) -> f64 {
        rate_free::walk_n(self.force_walk_n_per_rts, self.rate_hz)
    }

    /// Per-sample σ of the DM-AKF dummy measurement at `rate_hz`, m.
    #[must_use]
    pub fn dummy_per_sample(&self) -> f64 {
        rate_free::dummy_m(self.dummy_sigma_m_rts, self.rate_hz)
    }

    /// Sets the accelerometer density from a σ measured per sample at `rate_hz` (a truth
    /// run's σ_v: its bandwidth is the Nyquist band).
    pub fn set_sensor_sigma(&mut self, sigma_v_mps2: f64) {
        self.accel_noise_mps2_per_rthz = rate_free::accel_density(sigma_v_mps2, self.rate_hz);
    }

    /// The refusal of a round-1 per-sample key: what to write instead, with the value it
    /// would be at `rate_hz`.
    #[must_use]
    pub fn per_sample_key(&self) -> Option<(&'static str, String)> {
        let r = self.rate_hz;
        let (key, v, new, conv) = if let Some(v) = self.sigma_u_n {
            (
                "sigma_u_n",
                v,
                "force_psd_n2_per_hz",
                rate_free::force_psd(v, r),
            )
        } else if let Some(v) = self.sigma_v_mps2 {
            (
                "sigma_v_mps2",
                v,
                "accel_noise_mps2_per_rthz",
                rate_free::accel_density(v, r),
            )
        } else if let Some(v) = self.input_walk_n {
            (
                "input_walk_n",
                v,
                "force_walk_n_per_rts",
                rate_free::walk_intensity(v, r),
            )
        } else if let Some(v) = self.dummy_sigma_m {
            (
                "dummy_sigma_m",
                v,
                "dummy_sigma_m_rts",
                rate_free::dummy_density(v, r),
            )
        } else {
            return None;
        };
        Some((
            key,
            format!(
                "{v} is a per-sample value, which changes meaning with the sample rate; \
             write {new} = {conv:.4e} instead (the same filter at rate_hz = {r} Hz; \
             docs/accuracy.md, \"Rate-free tuning\")"
            ),
        ))
    }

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
    /// [`KalmanError::PerSampleKey`] for a round-1 per-sample key ([`Self::per_sample_key`]
    /// has the message), [`KalmanError::BadConfig`] with the field name and value.
    pub fn validate(&self) -> Result<(), KalmanError> {
        if self.per_sample_key().is_some() {
            return Err(KalmanError::PerSampleKey);
        }
        let (lo, hi) = crate::model::discrete::RATE_RANGE_HZ;
        let checks = [
            ("rate_hz", self.rate_hz, (lo..=hi).contains(&self.rate_hz)),
            (
                "force_psd_n2_per_hz",
                self.force_psd_n2_per_hz,
                self.force_psd_n2_per_hz > 0.0,
            ),
            (
                "accel_noise_mps2_per_rthz",
                self.accel_noise_mps2_per_rthz,
                self.accel_noise_mps2_per_rthz > 0.0,
            ),
            (
                "force_walk_n_per_rts",
                self.force_walk_n_per_rts,
                self.force_walk_n_per_rts > 0.0,
            ),
            (
                "dummy_sigma_m_rts",
                self.dummy_sigma_m_rts,
                self.dummy_sigma_m_rts > 0.0,
            ),
            (
                "force_sigma_n",
                self.force_sigma_n,
                self.force_sigma_n > 0.0,
            ),
            (
                "force_bandwidth_hz",
                self.force_bandwidth_hz,
                self.force_bandwidth_hz > 0.0
                    && (!matches!(self.filter, FilterKind::GmAkf | FilterKind::GmAkfAdaptive)
                        || self.force_bandwidth_hz < 0.5 * self.rate_hz),
            ),
            (
                "force_adapt_s",
                self.force_adapt_s,
                self.force_adapt_s > 0.0,
            ),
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
