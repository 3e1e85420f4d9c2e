//! Red/yellow/green classification and the live-path entry point [`BoltClassifier`].
//!
//! Policy (SCIENCE §8):
//! 1. `invalid` with a reason when the sweep is unusable or C0 drifted;
//! 2. **nominal** class = class of the torque point estimate T̂;
//! 3. **status** = the worse class over the interval `[T_lo, T_hi]`, i.e. the class of
//!    `T_lo`, so a loose bolt is never called green;
//! 4. per-bolt hysteresis (optional): a worse status shows at once; a better one only after
//!    `hysteresis_sweeps + 1` consecutive readings agree.
//!
//! The paper's 1.25 % loose-bolt damping is reported as a check flag, not used as a red rule
//! (ζ(6 ft-lb) ≈ 1.1 % here, so it would paint 6–7.8 ft-lb bolts red).
#![forbid(unsafe_code)]

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::calibration::Calibration;
use super::damage::amplitude_index;
use super::status::{BoltState, BoltStatusCode, Thresholds};
use crate::impedance::{DampingEstimator, EstimatorConfig, InvalidReason};

/// The paper's loose-bolt damping (every loose bolt read below it): a check, not a rule.
pub const LOOSE_DAMPING_CHECK: f64 = 0.0125;

/// Classifier settings (`[bolts.classifier]` in TOML).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifierConfig {
    /// Torque thresholds.
    pub thresholds: Thresholds,
    /// Extra agreeing readings needed before the status improves (0 = no hysteresis).
    pub hysteresis_sweeps: u32,
    /// Bolt states held (ids are registered on first sight up to this many), 1–4096.
    pub max_bolts: usize,
    /// Mark sweeps whose capacitance drifted from the calibration as invalid.
    pub check_c0: bool,
    /// Damping estimator settings.
    pub estimator: EstimatorConfig,
}

impl Default for ClassifierConfig {
    fn default() -> Self {
        Self {
            thresholds: Thresholds::default(),
            hysteresis_sweeps: 0,
            max_bolts: 64,
            check_c0: true,
            estimator: EstimatorConfig::default(),
        }
    }
}

/// Classifier construction errors.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ClassifierError {
    /// Thresholds not ordered `0 ≤ red_below ≤ green_above`.
    #[error(
        "bad thresholds: red below {red_below_ftlb} ft-lb, green above {green_above_ftlb} ft-lb"
    )]
    BadThresholds {
        /// Red threshold.
        red_below_ftlb: f64,
        /// Green threshold.
        green_above_ftlb: f64,
    },
    /// An estimator setting is out of range.
    #[error(transparent)]
    Estimator(#[from] crate::impedance::EstimatorConfigError),
    /// `max_bolts` is 0 or above 4096.
    #[error("max_bolts {max_bolts} outside 1-4096")]
    BadMaxBolts {
        /// Configured value.
        max_bolts: usize,
    },
}

/// One classified sweep. Numeric fields are 0 when `status` is invalid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoltReading {
    /// Bolt id.
    pub bolt_id: u32,
    /// Status after hysteresis (what the light shows).
    pub status: BoltStatusCode,
    /// Status of this sweep alone (worse class over the interval).
    pub raw_status: BoltStatusCode,
    /// Class of the torque point estimate.
    pub nominal: BoltStatusCode,
    /// T̂, ft-lb.
    pub torque_ftlb: f64,
    /// Interval lower end, ft-lb.
    pub torque_lo_ftlb: f64,
    /// Interval upper end, ft-lb.
    pub torque_hi_ftlb: f64,
    /// Damping ratio (fraction), after the bolt's install-reference factor if it has one.
    pub damping_ratio: f64,
    /// Its 1σ uncertainty.
    pub damping_std: f64,
    /// Amplitude damage index (1 loose → 0 tight).
    pub damage_index: f64,
    /// Conductance peak frequency, Hz.
    pub peak_freq_hz: f64,
    /// T̂ outside the calibrated range.
    pub extrapolated: bool,
    /// Damping at or below the paper's 1.25 % loose-bolt level (a check, not a rule).
    pub loose_check: bool,
    /// Wire reason code, 0 when valid ([`InvalidReason::code`]).
    pub reason: u32,
    /// The typed reason when invalid.
    pub invalid: Option<InvalidReason>,
}

impl BoltReading {
    fn invalid(bolt_id: u32, why: InvalidReason) -> Self {
        Self {
            bolt_id,
            status: BoltStatusCode::Invalid,
            raw_status: BoltStatusCode::Invalid,
            nominal: BoltStatusCode::Invalid,
            torque_ftlb: 0.0,
            torque_lo_ftlb: 0.0,
            torque_hi_ftlb: 0.0,
            damping_ratio: 0.0,
            damping_std: 0.0,
            damage_index: 0.0,
            peak_freq_hz: 0.0,
            extrapolated: false,
            loose_check: false,
            reason: why.code(),
            invalid: Some(why),
        }
    }

    /// Short text of the reason code ("ok" when valid).
    #[must_use]
    pub fn reason_text(&self) -> &'static str {
        InvalidReason::code_text(self.reason)
    }
}

/// Sweep → damping → torque interval → status, with per-bolt state. Allocation-free after
/// [`BoltClassifier::new`]. A bolt with an install reference in the calibration
/// ([`Calibration::references`]) has its damping multiplied by the reference factor and
/// uses the referenced band; temperature terms, when the calibration has them, use the
/// sweep's own capacitance. The caller only loads the calibration file.
#[derive(Debug, Clone)]
pub struct BoltClassifier {
    cfg: ClassifierConfig,
    cal: Calibration,
    est: DampingEstimator,
    states: Vec<BoltState>,
}

impl BoltClassifier {
    /// Builds the classifier: estimator workspace and room for `max_bolts` bolt states.
    ///
    /// # Errors
    /// [`ClassifierError::BadThresholds`], [`ClassifierError::BadMaxBolts`],
    /// [`ClassifierError::Estimator`] (names the field).
    pub fn new(cfg: ClassifierConfig, cal: Calibration) -> Result<Self, ClassifierError> {
        let t = cfg.thresholds;
        if !(t.red_below_ftlb >= 0.0
            && t.green_above_ftlb >= t.red_below_ftlb
            && t.green_above_ftlb.is_finite())
        {
            return Err(ClassifierError::BadThresholds {
                red_below_ftlb: t.red_below_ftlb,
                green_above_ftlb: t.green_above_ftlb,
            });
        }
        if cfg.max_bolts == 0 || cfg.max_bolts > 4096 {
            return Err(ClassifierError::BadMaxBolts {
                max_bolts: cfg.max_bolts,
            });
        }
        cfg.estimator.validate()?;
        Ok(Self {
            cfg,
            cal,
            est: DampingEstimator::new(cfg.estimator),
            states: Vec::with_capacity(cfg.max_bolts),
        })
    }

    /// The calibration in use.
    #[must_use]
    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ClassifierConfig {
        &self.cfg
    }

    /// Per-bolt states, in order of first sight.
    #[must_use]
    pub fn states(&self) -> &[BoltState] {
        &self.states
    }

    /// Forgets all per-bolt state (keeps the storage).
    pub fn reset(&mut self) {
        self.states.clear();
    }

    fn state_index(&mut self, bolt_id: u32) -> Option<usize> {
        if let Some(i) = self.states.iter().position(|s| s.bolt_id == bolt_id) {
            return Some(i);
        }
        if self.states.len() < self.cfg.max_bolts {
            let mut st = BoltState::new(bolt_id);
            st.reference_factor = self.cal.reference(bolt_id).map(|r| r.factor);
            self.states.push(st);
            return Some(self.states.len() - 1);
        }
        None
    }

    /// Classifies one sweep of `bolt_id`. Never fails: an unusable sweep gives a reading with
    /// status invalid and its reason.
    pub fn classify(
        &mut self,
        bolt_id: u32,
        freq_hz: &[f64],
        z_ohm: &[Complex<f64>],
    ) -> BoltReading {
        let Some(si) = self.state_index(bolt_id) else {
            return BoltReading::invalid(bolt_id, InvalidReason::UnknownBolt { bolt_id });
        };
        let result = self.est.estimate(freq_hz, z_ohm).and_then(|e| {
            let rel = e.c0_f / self.cal.c0_ref_f - 1.0;
            if self.cfg.check_c0 && (rel.is_nan() || rel.abs() > self.cal.c0_drift_limit) {
                Err(InvalidReason::DriftedC0 {
                    rel_change: rel,
                    limit: self.cal.c0_drift_limit,
                })
            } else {
                Ok(e)
            }
        });
        let e = match result {
            Ok(e) => e,
            Err(why) => {
                let st = &mut self.states[si];
                st.n_invalid += 1;
                st.last_reason = why.code();
                return BoltReading::invalid(bolt_id, why);
            }
        };
        // An install reference removes the washer's own damping scatter (see
        // `calibration::reference`); the temperature terms use the capacitance of this sweep.
        let factor = self.states[si].reference_factor;
        let zeta = factor.map_or(e.damping_ratio, |k| k * e.damping_ratio);
        let t = self
            .cal
            .inverse_at(zeta, self.cal.c0_rel(e.c0_f), factor.is_some());
        let (nominal, raw) = self.cfg.thresholds.nominal_and_status(&t);
        let st = &mut self.states[si];
        st.n_valid += 1;
        let shown = st.update(raw, self.cfg.hysteresis_sweeps);
        BoltReading {
            bolt_id,
            status: shown.into(),
            raw_status: raw.into(),
            nominal: nominal.into(),
            torque_ftlb: t.torque_ftlb,
            torque_lo_ftlb: t.lo_ftlb,
            torque_hi_ftlb: t.hi_ftlb,
            damping_ratio: zeta,
            damping_std: factor.map_or(e.damping_std, |k| k * e.damping_std),
            damage_index: amplitude_index(e.resonant_peak_s, self.cal.loose_resonant_peak_s)
                .unwrap_or(0.0),
            peak_freq_hz: e.peak_freq_hz,
            extrapolated: t.extrapolated,
            loose_check: zeta <= LOOSE_DAMPING_CHECK,
            reason: 0,
            invalid: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_config() {
        let cal = Calibration::default_shipped().unwrap();
        let cfg = ClassifierConfig {
            thresholds: Thresholds {
                red_below_ftlb: 10.0,
                green_above_ftlb: 5.0,
            },
            ..Default::default()
        };
        assert!(matches!(
            BoltClassifier::new(cfg, cal.clone()),
            Err(ClassifierError::BadThresholds { .. })
        ));
        let cfg = ClassifierConfig {
            max_bolts: 0,
            ..Default::default()
        };
        assert!(matches!(
            BoltClassifier::new(cfg, cal.clone()),
            Err(ClassifierError::BadMaxBolts { .. })
        ));
        let estimator = EstimatorConfig {
            min_snr: 0.0,
            ..EstimatorConfig::default()
        };
        let e = BoltClassifier::new(
            ClassifierConfig {
                estimator,
                ..Default::default()
            },
            cal.clone(),
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "estimator.min_snr = 0 outside 1-1000000");
        let cfg = ClassifierConfig {
            max_bolts: 1,
            ..Default::default()
        };
        let mut c = BoltClassifier::new(cfg, cal.clone()).unwrap();
        let _ = c.classify(1, &[], &[]);
        let r = c.classify(2, &[], &[]);
        assert_eq!(r.invalid, Some(InvalidReason::UnknownBolt { bolt_id: 2 }));
        assert_eq!(r.status.code(), 4, "invalid in hubwatch.BoltStatus.v2");
        assert_eq!(r.reason, 17);
    }

    #[test]
    fn config_toml_defaults_and_typos() {
        let c: ClassifierConfig = toml::from_str("").unwrap();
        assert_eq!(c, ClassifierConfig::default());
        let c: ClassifierConfig =
            toml::from_str("hysteresis_sweeps = 2\n[thresholds]\nred_below_ftlb = 5.0\n[estimator]\nmethod = \"half-power\"\n")
                .unwrap();
        assert_eq!(c.hysteresis_sweeps, 2);
        assert_eq!(c.thresholds.red_below_ftlb, 5.0);
        assert_eq!(c.thresholds.green_above_ftlb, 14.0);
        assert_eq!(c.estimator.method, crate::impedance::Method::HalfPower);
        assert!(toml::from_str::<ClassifierConfig>("hysteresis = 2\n").is_err());
        let text = toml::to_string(&ClassifierConfig::default()).unwrap();
        eprintln!("{text}");
        assert_eq!(
            toml::from_str::<ClassifierConfig>(&text).unwrap(),
            ClassifierConfig::default()
        );
    }
}
