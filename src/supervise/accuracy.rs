//! The live tip accuracy the launcher reports (issue 15.5): raw, through the same causal
//! band-pass on estimate and truth while running, and the zero-phase band score of the whole
//! record at shutdown with per-event peak errors, and the 2σ coverage of the filter's own σ;
//! every number says which it is, and the report names the filter, the truth and the band.

use serde::Serialize;

use crate::config::Config;
use crate::kalman::live_score::{BandRecord, CausalBand};
use crate::kalman::metrics::EventStats;

use super::monitor::TipAccuracy;

/// Matched samples kept for the end-of-run zero-phase score: 2²² (7 min at 10 kHz, 32 MiB);
/// later ones are scored live (raw and causal band) but not at the end.
pub const RECORD_CAP: usize = 1 << 22;

/// The live scorers of one set.
#[derive(Debug, Clone)]
pub struct LiveTipScore {
    causal: CausalBand,
    record: BandRecord,
    /// (samples with |error| ≤ 2σ, samples scored), after the causal band's warm-up.
    coverage: (u64, u64),
    rate_hz: f64,
    cutoff_hz: f64,
    filter: String,
    preset: String,
    truth: String,
}

impl LiveTipScore {
    /// Scorers for the set `cfg` describes: the band is the dynamic band of `eval tip` (a
    /// 4th-order Butterworth high-pass at f1/3 of the filter's model) at the stream rate.
    /// `None` when the filter's model cannot be built (the estimator will say why).
    #[must_use]
    pub fn from_config(cfg: &Config) -> Option<Self> {
        let spec = crate::kalman::design::model_spec(&cfg.tip).ok()?;
        let sys = spec.second_order().ok()?;
        let f1 = *crate::model::modes(&sys.k, &sys.m)
            .ok()?
            .freq_hz()
            .first()?;
        let rate_hz = cfg.stream.accel_rate_hz;
        let cutoff_hz = f1 / 3.0;
        let t = &cfg.sim.tip;
        let truth = format!(
            "simulator (hubwatch/truth/tip): {} with {} elements, E {:+} %, {} excitation, {:?} force, {} % noise",
            t.preset,
            t.truth_elements
                .map_or_else(|| "the preset's".to_string(), |n| n.to_string()),
            t.mismatch.e_pct,
            t.excitation,
            t.hold,
            t.noise_pct
        );
        Some(Self {
            causal: CausalBand::new(cutoff_hz, rate_hz).ok()?,
            record: BandRecord::new(RECORD_CAP),
            coverage: (0, 0),
            rate_hz,
            cutoff_hz,
            filter: cfg.tip.filter.to_string(),
            preset: cfg.tip.preset.to_string(),
            truth,
        })
    }

    /// Adds one estimate and its σ matched with its truth sample (deflection m, force N).
    pub fn add(&mut self, estimate_m: f64, sigma_m: f64, truth_m: f64, force_n: f64) {
        self.causal.add(estimate_m, truth_m);
        self.record.push(estimate_m, truth_m, force_n);
        // The same warm-up as the band scores: the causal scorer counts it.
        if self.causal.scored() > 0 && sigma_m.is_finite() {
            self.coverage.1 += 1;
            self.coverage.0 += u64::from((estimate_m - truth_m).abs() <= 2.0 * sigma_m);
        }
    }

    /// The report, with the zero-phase score of the record computed now.
    #[must_use]
    pub fn report(&self, raw: &TipAccuracy) -> TipAccuracyReport {
        let causal = self.causal.scores().map(|s| ScoreBlock {
            scale: "band",
            how: "causal: the same 4th-order Butterworth high-pass on estimate and truth while running, first 3/f_c not scored",
            peak_error_pct: s.peak_pct,
            nrmse_pct: s.nrmse_pct,
            scored: self.causal.scored(),
            events: None,
        });
        let zero = self
            .record
            .score(self.rate_hz, self.cutoff_hz)
            .ok()
            .flatten()
            .map(|s| ScoreBlock {
                scale: "band",
                how: "zero-phase over the whole record at shutdown (as eval tip), 3/f_c trimmed at each end; events = per-pulse band peak errors",
                peak_error_pct: s.peak_error_pct,
                nrmse_pct: s.nrmse_pct,
                scored: s.scored as u64,
                events: s.events,
            });
        TipAccuracyReport {
            filter: self.filter.clone(),
            preset: self.preset.clone(),
            rate_hz: self.rate_hz,
            truth: self.truth.clone(),
            band: format!(
                "4th-order Butterworth high-pass at {:.3} Hz (f1/3 of the filter's model)",
                self.cutoff_hz
            ),
            band_cutoff_hz: self.cutoff_hz,
            matched: raw.matched,
            raw: raw_block(raw),
            causal_band: causal,
            zero_phase_band: zero,
            coverage_2sigma: (self.coverage.1 > 0).then(|| Coverage {
                how: "share of matched samples after the first 3/f_c whose raw error is within ±2σ of the filter's own σ (95.45 % for an honest Gaussian σ)",
                pct: 100.0 * self.coverage.0 as f64 / self.coverage.1 as f64,
                scored: self.coverage.1,
            }),
            record_beyond_cap: self.record.beyond_cap,
        }
    }
}

fn raw_block(raw: &TipAccuracy) -> ScoreBlock {
    ScoreBlock {
        scale: "raw",
        how: "whole deflection, no band filter (the quasi-static part is unobservable from an accelerometer)",
        peak_error_pct: raw.peak_error_pct,
        nrmse_pct: raw.nrmse_pct,
        scored: raw.matched,
        events: None,
    }
}

/// One accuracy figure and what it is.
#[derive(Debug, Clone, Serialize)]
pub struct ScoreBlock {
    /// `raw` or `band`.
    pub scale: &'static str,
    /// How it was computed.
    pub how: &'static str,
    /// (max|estimate| − max|truth|)/max|truth|, %.
    pub peak_error_pct: f64,
    /// rms(estimate − truth)/rms(truth), %.
    pub nrmse_pct: f64,
    /// Samples scored.
    pub scored: u64,
    /// Per-event band peak errors (zero-phase block, pulse chains).
    pub events: Option<EventStats>,
}

/// The 2σ coverage of the filter's σ over the run.
#[derive(Debug, Clone, Serialize)]
pub struct Coverage {
    /// How it was computed.
    pub how: &'static str,
    /// Share inside ±2σ, %.
    pub pct: f64,
    /// Samples scored.
    pub scored: u64,
}

/// `tip_accuracy` of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct TipAccuracyReport {
    /// The estimator's filter (`[tip] filter`).
    pub filter: String,
    /// The filter's model preset.
    pub preset: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the truth came from (`none` without a truth stream).
    pub truth: String,
    /// The band of the band scores.
    pub band: String,
    /// Its cut-off, Hz.
    pub band_cutoff_hz: f64,
    /// Estimates matched with a truth sample.
    pub matched: u64,
    /// Raw score.
    pub raw: ScoreBlock,
    /// Causal band score (`None` before the warm-up ended or without truth).
    pub causal_band: Option<ScoreBlock>,
    /// Zero-phase band score of the record (`None` for a record under 4·3/f_c).
    pub zero_phase_band: Option<ScoreBlock>,
    /// 2σ coverage of the raw error by the filter's σ (`None` before the warm-up ended).
    pub coverage_2sigma: Option<Coverage>,
    /// Matched samples after the record cap (in raw and causal, not in zero-phase).
    pub record_beyond_cap: u64,
}

impl TipAccuracyReport {
    /// The report of a set without live scorers: raw only.
    #[must_use]
    pub fn raw_only(raw: &TipAccuracy) -> Self {
        Self {
            filter: String::new(),
            preset: String::new(),
            rate_hz: 0.0,
            truth: if raw.matched > 0 {
                "hubwatch/truth/tip".into()
            } else {
                "none".into()
            },
            band: String::new(),
            band_cutoff_hz: 0.0,
            matched: raw.matched,
            raw: raw_block(raw),
            causal_band: None,
            zero_phase_band: None,
            coverage_2sigma: None,
            record_beyond_cap: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coverage counts the samples after the warm-up whose error is inside ±2σ: errors of
    /// 1σ and 3σ in turn give 50 %, and the warm-up samples are not counted.
    #[test]
    fn coverage_counts_errors_inside_two_sigma_after_the_warm_up() {
        let cfg = Config::load(None).unwrap();
        let mut s = LiveTipScore::from_config(&cfg).unwrap();
        let warm = s.causal.warmup();
        let n = warm + 1000;
        for i in 0..n {
            let e = if i % 2 == 0 { 1e-3 } else { 3e-3 };
            s.add(0.01 + e, 1e-3, 0.01, 0.0);
        }
        let raw = TipAccuracy::default();
        let c = s.report(&raw).coverage_2sigma.unwrap();
        assert_eq!(c.scored, 1000);
        assert!((c.pct - 50.0).abs() < 1e-9, "{}", c.pct);
    }
}
