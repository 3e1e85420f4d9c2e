//! The rate axis of the tip evaluation: one rate-free configuration scored at several sample
//! rates (issue 15.3), and how far each cell moves from the first rate. Pure: takes the
//! per-rate matrix reports, returns rows; printing is the caller's.

use serde::Serialize;

use super::ExcitationKind;
use super::eval::Variant;
use super::matrix::{MatrixReport, MatrixRow};
use super::targets::SeedStat;
use crate::model::Preset;

/// A score compared across rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum RateMetric {
    /// Dynamic-band peak error, %.
    BandPeak,
    /// Dynamic-band NRMSE, %.
    BandNrmse,
    /// Median per-event band peak error (impulse chains), %.
    EventMedian,
    /// 2σ coverage, %.
    Coverage,
}

impl RateMetric {
    /// Every metric, in table order.
    pub const ALL: [RateMetric; 4] = [
        RateMetric::BandPeak,
        RateMetric::BandNrmse,
        RateMetric::EventMedian,
        RateMetric::Coverage,
    ];

    /// Table label.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            RateMetric::BandPeak => "band peak %",
            RateMetric::BandNrmse => "band NRMSE %",
            RateMetric::EventMedian => "event median %",
            RateMetric::Coverage => "2σ cov %",
        }
    }

    /// The metric of one cell (`None` when the cell has none, e.g. events of a chirp).
    #[must_use]
    pub fn of(self, r: &MatrixRow) -> Option<f64> {
        match self {
            RateMetric::BandPeak => Some(r.band.peak_pct),
            RateMetric::BandNrmse => Some(r.band.nrmse_pct),
            RateMetric::EventMedian => r.events.map(|e| e.median_pct),
            RateMetric::Coverage => Some(r.coverage_pct),
        }
    }
}

/// One cell's metric at every rate.
#[derive(Debug, Clone, Serialize)]
pub struct RateRow {
    /// Rig preset.
    pub preset: Preset,
    /// Excitation.
    pub excitation: ExcitationKind,
    /// Filter variant.
    pub variant: Variant,
    /// Matched truth.
    pub matched: bool,
    /// Noise, % of the RMS true acceleration at 1 kHz (the density is kept across rates).
    pub noise_pct: f64,
    /// The metric.
    pub metric: RateMetric,
    /// Mean over seeds at each rate, in the order of the rates given.
    pub means: Vec<f64>,
    /// Largest |mean − mean at the first rate|, points.
    pub max_shift: f64,
}

impl RateRow {
    /// Whether every rate is within `points` of the first.
    #[must_use]
    pub fn within(&self, points: f64) -> bool {
        self.max_shift <= points
    }
}

/// The cells of `by_rate[0]` compared over the rates: `by_rate[k]` holds the per-seed reports
/// of the k-th rate, all run with the same matrix axes.
#[must_use]
pub fn rate_rows(by_rate: &[Vec<MatrixReport>]) -> Vec<RateRow> {
    let Some(first) = by_rate.first().and_then(|r| r.first()) else {
        return Vec::new();
    };
    let mut rows = Vec::new();
    for (i, cell) in first.rows.iter().enumerate() {
        for metric in RateMetric::ALL {
            let means: Vec<f64> = by_rate
                .iter()
                .filter_map(|reports| {
                    let xs: Vec<f64> = reports
                        .iter()
                        .filter_map(|rep| rep.rows.get(i))
                        .filter_map(|r| metric.of(r))
                        .collect();
                    SeedStat::of(&xs).map(|s| s.mean)
                })
                .collect();
            if means.len() != by_rate.len() {
                continue;
            }
            let max_shift = means
                .iter()
                .map(|m| (m - means[0]).abs())
                .fold(0.0, f64::max);
            rows.push(RateRow {
                preset: cell.preset,
                excitation: cell.excitation,
                variant: cell.variant,
                matched: cell.matched,
                noise_pct: cell.noise_pct,
                metric,
                means,
                max_shift,
            });
        }
    }
    rows
}
