//! The tip-deflection evaluation: one case = truth run + filter run + scores
//! (SCIENCE §10 conditions by default), the filter [`Variant`]s the matrix compares, the
//! matrix itself ([`super::matrix::run_matrix`]) and its targets ([`super::targets`]).
//! No clocks are read here: a caller that wants step timings passes a clock in.

use serde::Serialize;

use super::{ExcitationKind, Hold, SimError, TipSimConfig, TruthRecord, simulate};
use crate::kalman::config::Tuning;
pub use crate::kalman::metrics::event_windows;
use crate::kalman::metrics::{
    EventStats, Scores, band_trim, coverage_2sigma_pct, dynamic_band, event_peak_errors, nrmse_pct,
    peak_error_pct,
};
use crate::kalman::{FilterKind, FilterModel, KalmanError, TipFilterConfig, build_from_model};
use crate::model::{InputHold, Mismatch, Preset};

/// Errors of an evaluation case.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The truth simulation failed.
    #[error("truth simulation")]
    Sim(#[from] SimError),
    /// The filter could not be built or stepped.
    #[error("filter")]
    Kalman(#[from] KalmanError),
}

/// One cell of the evaluation matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Rig preset (filter model and truth base).
    pub preset: Preset,
    /// Excitation.
    pub excitation: ExcitationKind,
    /// Filter.
    pub filter: FilterKind,
    /// Matched truth (same mesh, no mismatch) or mismatched (finer mesh + `mismatch`).
    pub matched: bool,
    /// Sensor noise, % of RMS true acceleration.
    pub noise_pct: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Run length, s.
    pub seconds: f64,
    /// RNG seed.
    pub seed: u64,
    /// Truth mesh when mismatched.
    pub truth_elements: usize,
    /// Parameter mismatch when mismatched.
    pub mismatch: Mismatch,
    /// Truth sub-steps per sample when mismatched (matched runs use 1 and ZOH, exactly the
    /// filter's assumption).
    pub oversample: usize,
    /// Force interpolation of the mismatched truth.
    pub hold: Hold,
    /// GDM drift-control cut-off, Hz (`None`: f1/10; `Some(0.0)`: off, for offline scoring).
    pub hp_cutoff_hz: Option<f64>,
    /// Chirp start and end (and random-force band edge), Hz.
    pub band_hz: (f64, f64),
    /// The filter model's input hold.
    pub input_hold: InputHold,
    /// The filter's rate-free tuning (spectral densities; preset, filter, rate, hold and the
    /// sensor density are set from the case and its truth run).
    pub tuning: Tuning,
}

impl Case {
    /// SCIENCE §10 conditions: blade tip/tip, 1 kHz, 40 s, 5 % noise, mismatch = 20
    /// elements and E +1 %.
    #[must_use]
    pub fn science(excitation: ExcitationKind, filter: FilterKind, matched: bool) -> Self {
        Self {
            preset: Preset::Blade1mTip,
            excitation,
            filter,
            matched,
            noise_pct: 5.0,
            rate_hz: 1000.0,
            seconds: 40.0,
            seed: 1,
            truth_elements: 20,
            mismatch: Mismatch {
                e_pct: 1.0,
                ..Mismatch::default()
            },
            oversample: 10,
            hold: Hold::Foh,
            hp_cutoff_hz: None,
            band_hz: (0.5, 50.0),
            input_hold: InputHold::default(),
            tuning: Tuning::default(),
        }
    }

    /// The truth-run configuration of this case.
    #[must_use]
    pub fn truth_config(&self) -> TipSimConfig {
        TipSimConfig {
            preset: self.preset,
            excitation: self.excitation,
            rate_hz: self.rate_hz,
            seconds: self.seconds,
            seed: self.seed,
            noise_pct: self.noise_pct,
            truth_elements: if self.matched {
                None
            } else {
                Some(self.truth_elements)
            },
            mismatch: if self.matched {
                Mismatch::default()
            } else {
                self.mismatch
            },
            oversample: if self.matched { 1 } else { self.oversample },
            hold: if self.matched { Hold::Zoh } else { self.hold },
            f_lo_hz: self.band_hz.0,
            f_hi_hz: self.band_hz.1,
            ..TipSimConfig::default()
        }
    }

    /// The filter configuration, given the sensor σ the truth run used.
    #[must_use]
    pub fn filter_config(&self, sigma_v_mps2: f64) -> TipFilterConfig {
        let mut c = TipFilterConfig {
            preset: self.preset,
            filter: self.filter,
            rate_hz: self.rate_hz,
            hp_cutoff_hz: self.hp_cutoff_hz,
            input_hold: self.input_hold,
            ..TipFilterConfig::default()
        };
        self.tuning.apply(&mut c);
        c.set_sensor_sigma(sigma_v_mps2.max(1e-9));
        c
    }
}

/// Result of one case.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// Dynamic-band scores (zero-phase 4th-order Butterworth high-pass at f1/3 on both),
    /// over the record without `trim` samples at each end.
    pub band: Scores,
    /// Samples left out at each end of the band scores (3/f_c, [`band_trim`]).
    pub trim: usize,
    /// Per-event band peak errors of an impulse chain (events wholly inside the trimmed
    /// record); `None` for other excitations.
    pub events: Option<EventStats>,
    /// Share of samples with |raw error| ≤ 2σ (the filter's own σ), %, over the trimmed
    /// record.
    pub coverage_pct: f64,
    /// Mean normalised innovation squared e²/(CP⁻Cᵀ + R) over the trimmed record (1 for a
    /// consistent filter; `None` for GDM, whose input estimate absorbs the innovation, and
    /// before a filter run).
    pub nis: Option<f64>,
    /// Raw scores.
    pub raw: Scores,
    /// The high-pass cut-off used, Hz.
    pub band_cutoff_hz: f64,
    /// True deflection, m.
    pub truth_m: Vec<f64>,
    /// True deflection in the dynamic band, m.
    pub truth_band_m: Vec<f64>,
    /// Estimated deflection in the dynamic band, m.
    pub estimate_band_m: Vec<f64>,
    /// Estimated deflection, m.
    pub estimate_m: Vec<f64>,
    /// Estimated σ, m (last sample).
    pub sigma_m: f64,
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Sensor σ of the run, m/s².
    pub sigma_v_mps2: f64,
}

/// The truth run and filter design of a case, ready to be stepped.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The truth record.
    pub truth: TruthRecord,
    /// The filter configuration (σ_v from the truth run).
    pub filter_config: TipFilterConfig,
    /// The filter's design model.
    pub model: FilterModel,
}

impl Prepared {
    /// The same truth with the filter model redesigned for another input hold.
    ///
    /// # Errors
    /// Model failures.
    pub fn with_hold(&self, hold: InputHold) -> Result<Prepared, EvalError> {
        let filter_config = TipFilterConfig {
            input_hold: hold,
            ..self.filter_config.clone()
        };
        let model = FilterModel::new(&filter_config)?;
        Ok(Prepared {
            truth: self.truth.clone(),
            filter_config,
            model,
        })
    }
}

/// Simulates the truth and designs the filter model of a case.
///
/// # Errors
/// Truth or model failures.
pub fn prepare(case: &Case) -> Result<Prepared, EvalError> {
    let truth = simulate(&case.truth_config())?;
    let filter_config = case.filter_config(truth.sigma_v_mps2);
    let model = FilterModel::new(&filter_config)?;
    Ok(Prepared {
        truth,
        filter_config,
        model,
    })
}

/// Scores an estimate (deflection and σ per sample) of a prepared case: the band scores over
/// the record without 3/f_c at each end, the per-event peaks of an impulse chain, raw scores,
/// 2σ coverage.
///
/// # Errors
/// A band cut-off the sample rate cannot represent.
pub fn score(p: &Prepared, estimate_m: Vec<f64>, sigma_m: &[f64]) -> Result<CaseResult, EvalError> {
    let rate_hz = p.filter_config.rate_hz;
    let band_cutoff_hz = p.model.freq_hz[0] / 3.0;
    let truth = &p.truth.deflection_m;
    let (tb, eb) = dynamic_band(truth, &estimate_m, rate_hz, band_cutoff_hz)?;
    let n = tb.len();
    let trim = band_trim(rate_hz, band_cutoff_hz).min(n / 4);
    let (lo, hi) = (trim, n - trim);
    let impulses = p.truth.force_n.len() == n && is_impulse_chain(&p.truth.force_n);
    let events = if impulses {
        let windows = event_windows(&p.truth.force_n, lo, hi);
        EventStats::of(&event_peak_errors(&tb, &eb, &windows))
    } else {
        None
    };
    Ok(CaseResult {
        band: Scores {
            peak_pct: peak_error_pct(&tb[lo..hi], &eb[lo..hi]),
            nrmse_pct: nrmse_pct(&tb[lo..hi], &eb[lo..hi]),
        },
        trim,
        events,
        nis: None,
        coverage_pct: coverage_2sigma_pct(&truth[lo..hi], &estimate_m[lo..hi], &sigma_m[lo..hi]),
        raw: Scores {
            peak_pct: peak_error_pct(truth, &estimate_m),
            nrmse_pct: nrmse_pct(truth, &estimate_m),
        },
        band_cutoff_hz,
        truth_band_m: tb,
        estimate_band_m: eb,
        truth_m: truth.clone(),
        estimate_m,
        sigma_m: sigma_m.last().copied().unwrap_or(0.0),
        t_s: p.truth.t_s.clone(),
        sigma_v_mps2: p.truth.sigma_v_mps2,
    })
}

/// Whether a force record is a chain of separate pulses (zero between them).
fn is_impulse_chain(force_n: &[f64]) -> bool {
    let zeros = force_n.iter().filter(|f| **f == 0.0).count();
    zeros * 2 > force_n.len()
}

/// Runs one case: truth, filter, scores.
///
/// # Errors
/// Truth or filter failures.
pub fn run(case: &Case) -> Result<CaseResult, EvalError> {
    let p = prepare(case)?;
    Ok(run_prepared(&p, case, &|| 0)?.0)
}

/// Steps the case's filter over a prepared truth run and scores it; `clock_ns` (any monotonic
/// nanosecond clock, or `|| 0`) times the filter loop. Returns the result and ns per step.
///
/// # Errors
/// Filter design or step failures, a band cut-off the rate cannot represent.
pub fn run_prepared(
    p: &Prepared,
    case: &Case,
    clock_ns: &dyn Fn() -> u64,
) -> Result<(CaseResult, f64), EvalError> {
    let fc: TipFilterConfig = case.filter_config(p.truth.sigma_v_mps2);
    let mut filter = build_from_model(&fc, &p.model)?;
    let mut est = Vec::with_capacity(p.truth.accel_mps2.len());
    let mut sigma = Vec::with_capacity(p.truth.accel_mps2.len());
    let mut nis = Vec::with_capacity(p.truth.accel_mps2.len());
    let start = clock_ns();
    for &y in &p.truth.accel_mps2 {
        let e = filter.step(y)?;
        est.push(e.deflection_m);
        sigma.push(e.sigma_m);
        nis.push(if e.innovation_var > 0.0 {
            e.innovation_mps2 * e.innovation_mps2 / e.innovation_var
        } else {
            f64::NAN
        });
    }
    let ns = clock_ns().saturating_sub(start) as f64 / p.truth.accel_mps2.len().max(1) as f64;
    let mut result = score(p, est, &sigma)?;
    let (lo, hi) = (result.trim, nis.len() - result.trim);
    let mean = nis[lo..hi].iter().sum::<f64>() / (hi - lo).max(1) as f64;
    result.nis = mean.is_finite().then_some(mean);
    Ok((result, ns))
}

/// A filter as evaluated: the family plus its drift-control setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Variant {
    /// Steady-state Kalman filter.
    Sskf,
    /// Time-varying Kalman filter.
    Tvkf,
    /// Real-time GDM with the causal high-pass at f1/10.
    Gdm,
    /// GDM without the causal high-pass (offline; drift removed by the scoring band).
    GdmOffline,
    /// Augmented filter with a dummy displacement measurement (real time, no high-pass).
    DmAkf,
    /// Augmented filter with a band-limited (Gauss–Markov) force (real time).
    GmAkf,
    /// GM-AKF with its force level chosen per sample from a bank (real time).
    GmAkfAdaptive,
}

impl Variant {
    /// Every variant, in table order.
    pub const ALL: [Variant; 7] = [
        Variant::Sskf,
        Variant::Tvkf,
        Variant::Gdm,
        Variant::GdmOffline,
        Variant::DmAkf,
        Variant::GmAkf,
        Variant::GmAkfAdaptive,
    ];

    /// The name used in tables and figure file names.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Variant::Sskf => "sskf",
            Variant::Tvkf => "tvkf",
            Variant::Gdm => "gdm",
            Variant::GdmOffline => "gdm-offline",
            Variant::DmAkf => "dm-akf",
            Variant::GmAkf => "gm-akf",
            Variant::GmAkfAdaptive => "gm-akf-adaptive",
        }
    }

    /// Sets the case's filter family and drift-control cut-off for this variant.
    pub fn configure(self, case: &mut Case) {
        case.filter = match self {
            Variant::Sskf => FilterKind::Sskf,
            Variant::Tvkf => FilterKind::Tvkf,
            Variant::Gdm | Variant::GdmOffline => FilterKind::Gdm,
            Variant::DmAkf => FilterKind::DmAkf,
            Variant::GmAkf => FilterKind::GmAkf,
            Variant::GmAkfAdaptive => FilterKind::GmAkfAdaptive,
        };
        case.hp_cutoff_hz = if self == Variant::GdmOffline {
            Some(0.0)
        } else {
            None
        };
    }
}

#[cfg(test)]
#[path = "eval_tests.rs"]
mod tests;
