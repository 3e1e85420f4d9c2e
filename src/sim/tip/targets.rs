//! The tip accuracy targets (issue 15, refining SCIENCE §10) and how a matrix run over several
//! seeds is judged against them: each cell as mean ± spread over the seeds, each target per
//! filter as "met in k/n", met only when k ≥ 7/8 of n.

use serde::Serialize;

use super::ExcitationKind;
use super::eval::Variant;
use super::matrix::{MatrixReport, MatrixRow};
use crate::model::Preset;

/// Which score a target bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Metric {
    /// |band peak error| over the trimmed record ≤ bound.
    BandPeak,
    /// |median per-event band peak error| ≤ bound (impulse chains).
    EventMedian,
    /// Band NRMSE ≤ bound.
    BandNrmse,
    /// 2σ coverage within [lo, bound].
    Coverage,
}

/// One accuracy target (blade-1m-tip, 5 % noise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Target {
    /// Label as printed.
    pub label: &'static str,
    /// Excitation of the cell.
    pub excitation: ExcitationKind,
    /// Matched or mismatched truth.
    pub matched: bool,
    /// The bounded score.
    pub metric: Metric,
    /// Lower bound, % (coverage only; 0 otherwise).
    pub lo_pct: f64,
    /// Upper bound, %.
    pub bound_pct: f64,
}

impl Target {
    /// The score this target bounds in a row, and whether it is met (`None`: the row has no
    /// such score, e.g. per-event peaks of a chirp).
    #[must_use]
    pub fn judge(&self, row: &MatrixRow) -> Option<(f64, bool)> {
        let x = self.value(row)?;
        Some((x, self.meets(x)))
    }

    fn value(&self, row: &MatrixRow) -> Option<f64> {
        match self.metric {
            Metric::BandPeak => Some(row.band.peak_pct),
            Metric::EventMedian => row.events.map(|e| e.median_pct),
            Metric::BandNrmse => Some(row.band.nrmse_pct),
            Metric::Coverage => Some(row.coverage_pct),
        }
    }

    /// Whether a score meets the bound.
    #[must_use]
    pub fn meets(&self, x: f64) -> bool {
        match self.metric {
            Metric::BandPeak | Metric::EventMedian => x.abs() <= self.bound_pct,
            Metric::BandNrmse => x <= self.bound_pct,
            Metric::Coverage => (self.lo_pct..=self.bound_pct).contains(&x),
        }
    }

    /// How far a score is outside the bound, points (0 when met).
    #[must_use]
    pub fn shortfall(&self, x: f64) -> f64 {
        match self.metric {
            Metric::BandPeak | Metric::EventMedian => (x.abs() - self.bound_pct).max(0.0),
            Metric::BandNrmse => (x - self.bound_pct).max(0.0),
            Metric::Coverage => (self.lo_pct - x).max(x - self.bound_pct).max(0.0),
        }
    }
}

const fn target(
    label: &'static str,
    excitation: ExcitationKind,
    matched: bool,
    metric: Metric,
    bound_pct: f64,
) -> Target {
    Target {
        label,
        excitation,
        matched,
        metric,
        lo_pct: 0.0,
        bound_pct,
    }
}

const fn coverage(label: &'static str, excitation: ExcitationKind) -> Target {
    Target {
        label,
        excitation,
        matched: false,
        metric: Metric::Coverage,
        lo_pct: 93.0,
        bound_pct: 97.0,
    }
}

use ExcitationKind::{Chirp, Impulses};
use Metric::{BandNrmse, BandPeak, EventMedian};

/// The targets, in report order (issue 15: chirp band peak ≤ 1 %; impulse per-event median
/// peak ≤ 1 % matched, ≤ 3 % mismatched; band NRMSE ≤ 3 % / ≤ 5 %; 2σ coverage 93–97 %).
pub const TARGETS: [Target; 10] = [
    target("chirp peak, matched", Chirp, true, BandPeak, 1.0),
    target("chirp peak, mismatched", Chirp, false, BandPeak, 1.0),
    target(
        "impulse event median peak, matched",
        Impulses,
        true,
        EventMedian,
        1.0,
    ),
    target(
        "impulse event median peak, mismatched",
        Impulses,
        false,
        EventMedian,
        3.0,
    ),
    target("chirp NRMSE, matched", Chirp, true, BandNrmse, 3.0),
    target("chirp NRMSE, mismatched", Chirp, false, BandNrmse, 5.0),
    target("impulse NRMSE, matched", Impulses, true, BandNrmse, 3.0),
    target("impulse NRMSE, mismatched", Impulses, false, BandNrmse, 5.0),
    coverage("chirp 2σ coverage, mismatched", Chirp),
    coverage("impulse 2σ coverage, mismatched", Impulses),
];

/// The variants a target check reports (the offline TVKF equals the SSKF).
pub const TARGET_VARIANTS: [Variant; 6] = [
    Variant::Sskf,
    Variant::Gdm,
    Variant::GdmOffline,
    Variant::DmAkf,
    Variant::GmAkf,
    Variant::GmAkfAdaptive,
];

/// Mean, spread (sample standard deviation) and range of one score over the seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedStat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one seed).
    pub spread: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl SeedStat {
    /// Over `xs` (`None` when empty).
    #[must_use]
    pub fn of(xs: &[f64]) -> Option<SeedStat> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = if xs.len() > 1 {
            xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Some(SeedStat {
            mean,
            spread: var.sqrt(),
            min: xs.iter().copied().fold(f64::INFINITY, f64::min),
            max: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One target for one filter over the seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Verdict {
    /// The filter.
    pub variant: Variant,
    /// The score over the seeds.
    pub stat: SeedStat,
    /// Seeds that met the bound.
    pub met_in: usize,
    /// Seeds run.
    pub seeds: usize,
}

impl Verdict {
    /// Met only in at least 7/8 of the seeds.
    #[must_use]
    pub fn met(&self) -> bool {
        8 * self.met_in >= 7 * self.seeds
    }
}

/// A target judged for each variant that ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetCheck {
    /// The target.
    pub target: Target,
    /// Per variant.
    pub cells: Vec<Verdict>,
}

/// The rows of one cell across the seed reports.
pub fn cell<'a>(
    reports: &'a [MatrixReport],
    excitation: ExcitationKind,
    variant: Variant,
    matched: bool,
) -> impl Iterator<Item = &'a MatrixRow> + 'a {
    reports
        .iter()
        .filter_map(move |r| r.find(Preset::Blade1mTip, excitation, variant, matched, 5.0))
}

/// Judges [`TARGETS`] over matrix reports of several seeds.
#[must_use]
pub fn check_targets(reports: &[MatrixReport]) -> Vec<TargetCheck> {
    TARGETS
        .iter()
        .map(|t| TargetCheck {
            target: *t,
            cells: TARGET_VARIANTS
                .iter()
                .filter_map(|&v| {
                    let judged: Vec<(f64, bool)> = cell(reports, t.excitation, v, t.matched)
                        .filter_map(|r| t.judge(r))
                        .collect();
                    let xs: Vec<f64> = judged.iter().map(|j| j.0).collect();
                    SeedStat::of(&xs).map(|stat| Verdict {
                        variant: v,
                        stat,
                        met_in: judged.iter().filter(|j| j.1).count(),
                        seeds: judged.len(),
                    })
                })
                .collect(),
        })
        .collect()
}
