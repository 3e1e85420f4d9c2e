//! Live tip accuracy against a truth stream (issue 15.5): the same causal 4th-order
//! Butterworth high-pass on estimate and truth while running ([`CausalBand`]), and the
//! zero-phase band score of the whole record with per-event peak errors at the end
//! ([`BandRecord`]). Pure: the caller feeds matched (estimate, truth) pairs.
//!
//! A causal high-pass has a phase lead near its cut-off, but applied to both signals it moves
//! both alike, so the difference is a fair band error; its first 3/f_c (the start transient)
//! are not scored.

use serde::Serialize;

use super::biquad::{Band, Butterworth};
use super::filter::KalmanError;
use super::metrics::{
    EventStats, Scores, band_trim, dynamic_band, event_peak_errors, event_windows, nrmse_pct,
    peak_error_pct,
};

/// Running band score through the same causal high-pass on estimate and truth.
#[derive(Debug, Clone)]
pub struct CausalBand {
    hp_truth: Butterworth,
    hp_est: Butterworth,
    warmup: u64,
    seen: u64,
    sum_e2: f64,
    sum_t2: f64,
    peak_t: f64,
    peak_e: f64,
}

impl CausalBand {
    /// A 4th-order Butterworth high-pass at `cutoff_hz` on both signals; the first 3/f_c are
    /// not scored.
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] for a cut-off outside (0, rate/2).
    pub fn new(cutoff_hz: f64, rate_hz: f64) -> Result<Self, KalmanError> {
        let hp = Butterworth::new(Band::HighPass, 4, cutoff_hz, rate_hz)?;
        Ok(Self {
            hp_truth: hp.clone(),
            hp_est: hp,
            warmup: band_trim(rate_hz, cutoff_hz) as u64,
            seen: 0,
            sum_e2: 0.0,
            sum_t2: 0.0,
            peak_t: 0.0,
            peak_e: 0.0,
        })
    }

    /// Samples skipped at the start.
    #[must_use]
    pub fn warmup(&self) -> u64 {
        self.warmup
    }

    /// Adds one matched pair (m).
    pub fn add(&mut self, estimate_m: f64, truth_m: f64) {
        let (t, e) = (
            self.hp_truth.process(truth_m),
            self.hp_est.process(estimate_m),
        );
        self.seen += 1;
        if self.seen <= self.warmup {
            return;
        }
        self.sum_e2 += (e - t) * (e - t);
        self.sum_t2 += t * t;
        self.peak_t = self.peak_t.max(t.abs());
        self.peak_e = self.peak_e.max(e.abs());
    }

    /// Samples scored so far (after the warm-up).
    #[must_use]
    pub fn scored(&self) -> u64 {
        self.seen.saturating_sub(self.warmup)
    }

    /// Band peak error and NRMSE so far (`None` before any band signal).
    #[must_use]
    pub fn scores(&self) -> Option<Scores> {
        (self.sum_t2 > 0.0 && self.peak_t > 0.0).then(|| Scores {
            peak_pct: 100.0 * (self.peak_e - self.peak_t) / self.peak_t,
            nrmse_pct: 100.0 * (self.sum_e2 / self.sum_t2).sqrt(),
        })
    }
}

/// The whole record's zero-phase band score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordScores {
    /// Band peak error over the record without 3/f_c at each end, %.
    pub peak_error_pct: f64,
    /// Band NRMSE over the same samples, %.
    pub nrmse_pct: f64,
    /// Per-event band peak errors of the force pulses wholly inside the scored part (`None`
    /// when the force is not a pulse chain or no pulse is inside).
    pub events: Option<EventStats>,
    /// Samples scored.
    pub scored: usize,
}

/// The matched record kept for the end-of-run score (f32: the scores need ~1e-4 relative),
/// at most `cap` samples; later samples are counted, not kept.
#[derive(Debug, Clone, Default)]
pub struct BandRecord {
    truth: Vec<f32>,
    estimate: Vec<f32>,
    force: Vec<f32>,
    cap: usize,
    /// Matched pairs beyond the cap (not scored at the end).
    pub beyond_cap: u64,
}

impl BandRecord {
    /// A record of at most `cap` samples (grown as samples come).
    #[must_use]
    pub fn new(cap: usize) -> Self {
        Self {
            cap,
            ..Self::default()
        }
    }

    /// Samples kept.
    #[must_use]
    pub fn len(&self) -> usize {
        self.truth.len()
    }

    /// Whether nothing is kept.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.truth.is_empty()
    }

    /// Adds one matched pair with the true force (N; 0 between pulses of a chain).
    pub fn push(&mut self, estimate_m: f64, truth_m: f64, force_n: f64) {
        if self.truth.len() >= self.cap {
            self.beyond_cap += 1;
            return;
        }
        self.truth.push(truth_m as f32);
        self.estimate.push(estimate_m as f32);
        self.force.push(force_n as f32);
    }

    /// The zero-phase band score (the scoring of `hubwatch eval tip`): both signals through
    /// the same zero-phase 4th-order Butterworth high-pass, 3/f_c left out at each end,
    /// per-event peaks of a pulse chain. `None` for a record shorter than 4·(3/f_c).
    ///
    /// # Errors
    /// A cut-off outside (0, rate/2).
    pub fn score(&self, rate_hz: f64, cutoff_hz: f64) -> Result<Option<RecordScores>, KalmanError> {
        let trim = band_trim(rate_hz, cutoff_hz);
        let n = self.truth.len();
        if n < 4 * trim.max(1) {
            return Ok(None);
        }
        let wide = |v: &[f32]| v.iter().map(|x| f64::from(*x)).collect::<Vec<f64>>();
        let (truth, estimate, force) = (wide(&self.truth), wide(&self.estimate), wide(&self.force));
        let (tb, eb) = dynamic_band(&truth, &estimate, rate_hz, cutoff_hz)?;
        let (lo, hi) = (trim, n - trim);
        let zeros = force.iter().filter(|f| **f == 0.0).count();
        let events = if zeros * 2 > n {
            EventStats::of(&event_peak_errors(&tb, &eb, &event_windows(&force, lo, hi)))
        } else {
            None
        };
        Ok(Some(RecordScores {
            peak_error_pct: peak_error_pct(&tb[lo..hi], &eb[lo..hi]),
            nrmse_pct: nrmse_pct(&tb[lo..hi], &eb[lo..hi]),
            events,
            scored: hi - lo,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known signal: truth = 1 mm sine at 6 Hz plus a slow 0.05 Hz drift of 5 mm; the
    /// estimate = 1.02 × the sine plus a different drift (−3 mm; both start at zero, so the
    /// causal filter's start transient is a ramp's, gone within the warm-up). Any linear
    /// high-pass that removes the drift leaves a band error of exactly 0.02 × the band truth:
    /// peak +2 % and NRMSE 2 %. The causal scorer and the zero-phase one must both say so.
    #[test]
    fn causal_band_scorer_agrees_with_the_zero_phase_one_on_a_known_signal() {
        let (rate, cutoff, secs) = (1000.0, 6.0 / 3.0, 60.0);
        let n = (rate * secs) as usize;
        let mut causal = CausalBand::new(cutoff, rate).unwrap();
        let mut record = BandRecord::new(n);
        for i in 0..n {
            let t = i as f64 / rate;
            let sine = 1e-3 * (2.0 * std::f64::consts::PI * 6.0 * t).sin();
            let truth = sine + 5e-3 * (2.0 * std::f64::consts::PI * 0.05 * t).sin();
            let est = 1.02 * sine - 3e-3 * (2.0 * std::f64::consts::PI * 0.05 * t).sin();
            causal.add(est, truth);
            record.push(est, truth, 0.0);
        }
        let c = causal.scores().unwrap();
        let z = record.score(rate, cutoff).unwrap().unwrap();
        // 0.05 Hz through a 4th-order high-pass at 2 Hz: (0.05/2)⁴ ≈ 4e-7 of 8 mm, far below
        // the 20 µm band error.
        for (name, peak, nrmse) in [
            ("causal", c.peak_pct, c.nrmse_pct),
            ("zero-phase", z.peak_error_pct, z.nrmse_pct),
        ] {
            assert!((peak - 2.0).abs() < 0.02, "{name} peak {peak}");
            assert!((nrmse - 2.0).abs() < 0.02, "{name} NRMSE {nrmse}");
        }
        assert!((c.nrmse_pct - z.nrmse_pct).abs() < 0.02);
        assert_eq!(causal.scored(), n as u64 - causal.warmup());
        assert!(z.events.is_none());
        // The cap: later pairs are counted, not kept.
        let mut small = BandRecord::new(3);
        for _ in 0..5 {
            small.push(1.0, 1.0, 0.0);
        }
        assert_eq!((small.len(), small.beyond_cap), (3, 2));
    }
}
