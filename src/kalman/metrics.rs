//! Scores of an estimate against truth (SCIENCE conventions): peak error and NRMSE, raw or in
//! the dynamic band (zero-phase 4th-order Butterworth high-pass applied to both signals).

use super::biquad::{Band, Butterworth};
use super::filter::KalmanError;

/// Peak error (max|d̂| − max|d|)/max|d|, %.
#[must_use]
pub fn peak_error_pct(truth: &[f64], estimate: &[f64]) -> f64 {
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    100.0 * (peak(estimate) - peak(truth)) / peak(truth)
}

/// NRMSE rms(d̂ − d)/rms(d), %.
#[must_use]
pub fn nrmse_pct(truth: &[f64], estimate: &[f64]) -> f64 {
    let se: f64 = truth
        .iter()
        .zip(estimate)
        .map(|(t, e)| (e - t) * (e - t))
        .sum();
    let st: f64 = truth.iter().map(|t| t * t).sum();
    100.0 * (se / st).sqrt()
}

/// Both signals high-passed by the same zero-phase 4th-order Butterworth at `cutoff_hz`
/// (SCIENCE §3: ≈ f1/3). The odd extension is 3 time constants of the cut-off long.
///
/// # Errors
/// [`KalmanError::BadConfig`] for a cut-off outside (0, rate/2).
pub fn dynamic_band(
    truth: &[f64],
    estimate: &[f64],
    rate_hz: f64,
    cutoff_hz: f64,
) -> Result<(Vec<f64>, Vec<f64>), KalmanError> {
    let hp = Butterworth::new(Band::HighPass, 4, cutoff_hz, rate_hz)?;
    let pad = (3.0 * rate_hz / cutoff_hz) as usize;
    Ok((hp.filtfilt(truth, pad), hp.filtfilt(estimate, pad)))
}

/// Peak error and NRMSE, %, of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scores {
    /// Peak error, %.
    pub peak_pct: f64,
    /// NRMSE, %.
    pub nrmse_pct: f64,
}

/// Scores in the dynamic band.
///
/// # Errors
/// As [`dynamic_band`].
pub fn dynamic_scores(
    truth: &[f64],
    estimate: &[f64],
    rate_hz: f64,
    cutoff_hz: f64,
) -> Result<Scores, KalmanError> {
    let (t, e) = dynamic_band(truth, estimate, rate_hz, cutoff_hz)?;
    Ok(Scores {
        peak_pct: peak_error_pct(&t, &e),
        nrmse_pct: nrmse_pct(&t, &e),
    })
}

/// Samples to leave out at each end of a band score: 3/f_c of the high-pass, where the
/// zero-phase filter's end transients live (and an event there is half outside the record).
#[must_use]
pub fn band_trim(rate_hz: f64, cutoff_hz: f64) -> usize {
    (3.0 * rate_hz / cutoff_hz).ceil() as usize
}

/// Peak error, %, of each event window `[start, end)` (band signals): one number per event
/// instead of the record maximum, which is one event, not a statistic.
#[must_use]
pub fn event_peak_errors(truth: &[f64], estimate: &[f64], windows: &[(usize, usize)]) -> Vec<f64> {
    windows
        .iter()
        .filter(|(a, b)| a < b && *b <= truth.len() && *b <= estimate.len())
        .map(|&(a, b)| peak_error_pct(&truth[a..b], &estimate[a..b]))
        .filter(|e| e.is_finite())
        .collect()
}

/// The impulse windows of a force record: each from the sample where a pulse starts to the
/// next pulse's start (the last to the end), kept only when inside `[lo, hi)`.
#[must_use]
pub fn event_windows(force_n: &[f64], lo: usize, hi: usize) -> Vec<(usize, usize)> {
    let starts: Vec<usize> = (0..force_n.len())
        .filter(|&i| force_n[i] != 0.0 && (i == 0 || force_n[i - 1] == 0.0))
        .collect();
    starts
        .iter()
        .enumerate()
        .map(|(k, &a)| (a, starts.get(k + 1).copied().unwrap_or(force_n.len())))
        .filter(|&(a, b)| a >= lo && b <= hi)
        .collect()
}

/// Per-event peak errors summarised: the median (signed), the 90th percentile of |error| and
/// the worst event (signed, largest |error|), %.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EventStats {
    /// Events scored.
    pub n: usize,
    /// Median peak error, %.
    pub median_pct: f64,
    /// 90th percentile of |peak error| (nearest rank), %.
    pub p90_abs_pct: f64,
    /// The event with the largest |peak error|, signed, %.
    pub worst_pct: f64,
}

impl EventStats {
    /// Summarises per-event errors; `None` without events.
    #[must_use]
    pub fn of(errors: &[f64]) -> Option<EventStats> {
        if errors.is_empty() {
            return None;
        }
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median_pct = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        let mut abs: Vec<f64> = sorted.iter().map(|e| e.abs()).collect();
        abs.sort_by(f64::total_cmp);
        let rank = ((0.9 * n as f64).ceil() as usize).clamp(1, n);
        let worst_pct = sorted
            .iter()
            .copied()
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap_or(0.0);
        Some(EventStats {
            n,
            median_pct,
            p90_abs_pct: abs[rank - 1],
            worst_pct,
        })
    }
}

/// Share of samples whose error lies within ±2σ of the filter's own σ, % (95.4 % for an
/// honest Gaussian σ).
#[must_use]
pub fn coverage_2sigma_pct(truth: &[f64], estimate: &[f64], sigma: &[f64]) -> f64 {
    let n = truth.len().min(estimate.len()).min(sigma.len());
    if n == 0 {
        return f64::NAN;
    }
    let inside = (0..n)
        .filter(|&i| (estimate[i] - truth[i]).abs() <= 2.0 * sigma[i])
        .count();
    100.0 * inside as f64 / n as f64
}
