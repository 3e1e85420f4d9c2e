//! The tip evaluation matrix: presets × excitations × noise levels × matched/mismatched truth
//! × filter variants, each cell one seeded truth run scored in the dynamic band (trimmed ends,
//! per-event peaks), raw, and by 2σ coverage; [`run_seeds`] runs it over several seeds in
//! parallel. The targets are [`super::targets`]. Returns report structs; printing is the
//! caller's.

use serde::Serialize;

use super::ExcitationKind;
use super::Hold;
use super::eval::{Case, CaseResult, EvalError, Variant, prepare, run_prepared};
use crate::kalman::config::Tuning;
use crate::kalman::metrics::{EventStats, Scores};
use crate::kalman::{FilterKind, KalmanError, TipFilterConfig, build};
use crate::model::{InputHold, Preset};

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatrixSpec {
    /// Only the SCIENCE §10 cells (blade tip/tip, chirp and impulses, 5 % noise, no TVKF).
    pub quick: bool,
    /// RNG seed of every truth run.
    pub seed: u64,
    /// Force interpolation of the mismatched truth.
    pub truth_hold: Hold,
    /// Exact sub-steps per sample of the mismatched truth.
    pub truth_oversample: usize,
    /// Keep the traces of the [`FIGURE_CELLS`] for plotting.
    pub keep_traces: bool,
    /// The filter models' input hold (GDM always runs ZOH: FOH puts an invariant zero on the
    /// unit circle, so its inversion would not be stable).
    pub input_hold: InputHold,
    /// Sample rate of the truth and the filters, Hz (1 kHz is SCIENCE §10's).
    pub rate_hz: f64,
    /// The filters' rate-free tuning (`[tip]`'s spectral densities).
    pub tuning: Tuning,
}

/// The sensor noise of a run at `rate_hz` for a noise level stated at 1 kHz: the accelerometer
/// keeps its noise density, so the per-sample σ grows as √(rate/1 kHz).
#[must_use]
pub fn noise_pct_at(noise_pct_1k: f64, rate_hz: f64) -> f64 {
    noise_pct_1k * (rate_hz / 1000.0).sqrt()
}

/// Truth sub-steps per sample at `rate_hz` for a count stated at 1 kHz: the sub-step length
/// is kept (at least one sub-step).
#[must_use]
pub fn oversample_at(oversample_1k: usize, rate_hz: f64) -> usize {
    ((oversample_1k as f64 * 1000.0 / rate_hz).ceil() as usize).max(1)
}

/// One cell of the matrix.
#[derive(Debug, Clone, Serialize)]
pub struct MatrixRow {
    /// Rig preset.
    pub preset: Preset,
    /// Excitation.
    pub excitation: ExcitationKind,
    /// Filter variant.
    pub variant: Variant,
    /// Matched (true) or mismatched truth.
    pub matched: bool,
    /// Sensor noise, % of the RMS true acceleration.
    pub noise_pct: f64,
    /// Dynamic-band scores.
    #[serde(skip)]
    pub band: Scores,
    /// Raw scores.
    #[serde(skip)]
    pub raw: Scores,
    /// Per-event band peak errors (impulse chains).
    pub events: Option<EventStats>,
    /// 2σ coverage of the raw error, %.
    pub coverage_pct: f64,
    /// Mean NIS (1 when the innovation variance is honest).
    pub nis: Option<f64>,
    /// Filter loop cost, ns per step (0 without a clock).
    pub step_ns: f64,
}

/// The figure cells (blade-1m-tip, 5 % noise, mismatched truth): excitation and variant.
pub const FIGURE_CELLS: [(ExcitationKind, Variant); 6] = [
    (ExcitationKind::Chirp, Variant::Sskf),
    (ExcitationKind::Chirp, Variant::GdmOffline),
    (ExcitationKind::Impulses, Variant::GdmOffline),
    (ExcitationKind::Impulses, Variant::Sskf),
    (ExcitationKind::Impulses, Variant::DmAkf),
    (ExcitationKind::Chirp, Variant::DmAkf),
];

/// The whole matrix.
#[derive(Debug, Clone)]
pub struct MatrixReport {
    /// The specification it ran.
    pub spec: MatrixSpec,
    /// Every cell, in table order.
    pub rows: Vec<MatrixRow>,
    /// Traces of the figure cells (when asked for), in matrix order.
    pub traces: Vec<(ExcitationKind, Variant, CaseResult)>,
    /// Why GDM refuses the non-collocated lab beam at 10 kHz (`None`: it did not refuse).
    pub lab_beam_refusal: Option<KalmanError>,
}

impl MatrixReport {
    /// The row of one cell, if it ran.
    #[must_use]
    pub fn find(
        &self,
        preset: Preset,
        excitation: ExcitationKind,
        variant: Variant,
        matched: bool,
        noise_pct: f64,
    ) -> Option<&MatrixRow> {
        self.rows.iter().find(|r| {
            r.preset == preset
                && r.excitation == excitation
                && r.variant == variant
                && r.matched == matched
                && r.noise_pct == noise_pct
        })
    }
}

/// The axes of the matrix a spec selects.
fn axes(
    quick: bool,
) -> (
    &'static [Preset],
    &'static [ExcitationKind],
    &'static [Variant],
    &'static [f64],
) {
    if quick {
        (
            &[Preset::Blade1mTip],
            &[ExcitationKind::Chirp, ExcitationKind::Impulses],
            &[
                Variant::Sskf,
                Variant::Gdm,
                Variant::GdmOffline,
                Variant::DmAkf,
                Variant::GmAkf,
                Variant::GmAkfAdaptive,
            ],
            &[5.0],
        )
    } else {
        (
            &[Preset::Blade1mTip, Preset::Blade1m],
            &[
                ExcitationKind::Chirp,
                ExcitationKind::Impulses,
                ExcitationKind::Sine,
                ExcitationKind::Random,
            ],
            &Variant::ALL,
            &[5.0, 1.0],
        )
    }
}

/// Runs the matrix; `clock_ns` times each filter loop (pass `&|| 0` for no timing).
///
/// # Errors
/// Truth, model or filter failures of any cell.
pub fn run_matrix(
    spec: &MatrixSpec,
    clock_ns: &(dyn Fn() -> u64 + Sync),
) -> Result<MatrixReport, EvalError> {
    run_matrix_with(spec, clock_ns, &|| {})
}

/// The number of truth runs (preset × excitation × noise × matched/mismatched) of one seed's
/// matrix: the unit of [`run_seeds_with`]'s progress.
pub fn truth_runs(quick: bool) -> usize {
    let (presets, excitations, _, noises) = axes(quick);
    presets.len() * excitations.len() * noises.len() * 2
}

/// [`run_matrix`], calling `on_truth()` after each truth run's variants are scored.
///
/// # Errors
/// As [`run_matrix`].
pub fn run_matrix_with(
    spec: &MatrixSpec,
    clock_ns: &(dyn Fn() -> u64 + Sync),
    on_truth: &(dyn Fn() + Sync),
) -> Result<MatrixReport, EvalError> {
    let (presets, excitations, variants, noises) = axes(spec.quick);
    let mut rows = Vec::new();
    let mut traces = Vec::new();
    for &preset in presets {
        for &excitation in excitations {
            for &noise_pct in noises {
                for matched in [true, false] {
                    let mut case = Case::science(excitation, FilterKind::Sskf, matched);
                    case.preset = preset;
                    case.noise_pct = noise_pct_at(noise_pct, spec.rate_hz);
                    case.rate_hz = spec.rate_hz;
                    case.seed = spec.seed;
                    case.hold = spec.truth_hold;
                    case.oversample = oversample_at(spec.truth_oversample, spec.rate_hz);
                    case.input_hold = spec.input_hold;
                    case.tuning = spec.tuning;
                    let p = prepare(&case)?;
                    // GDM inverts the model, and the FOH model has an invariant zero on the
                    // unit circle: GDM always runs on the ZOH model.
                    let p_zoh = (spec.input_hold != InputHold::Zoh)
                        .then(|| p.with_hold(InputHold::Zoh))
                        .transpose()?;
                    for &variant in variants {
                        variant.configure(&mut case);
                        let gdm = matches!(variant, Variant::Gdm | Variant::GdmOffline);
                        case.input_hold = if gdm { InputHold::Zoh } else { spec.input_hold };
                        let pp = if gdm {
                            p_zoh.as_ref().unwrap_or(&p)
                        } else {
                            &p
                        };
                        let (result, step_ns) = run_prepared(pp, &case, clock_ns)?;
                        let figure = preset == Preset::Blade1mTip
                            && !matched
                            && noise_pct == 5.0
                            && FIGURE_CELLS.contains(&(excitation, variant));
                        rows.push(MatrixRow {
                            preset,
                            excitation,
                            variant,
                            matched,
                            noise_pct,
                            band: result.band,
                            raw: result.raw,
                            events: result.events,
                            coverage_pct: result.coverage_pct,
                            nis: result.nis,
                            step_ns,
                        });
                        if figure && spec.keep_traces {
                            traces.push((excitation, variant, result));
                        }
                    }
                    on_truth();
                }
            }
        }
    }
    let lab = TipFilterConfig {
        preset: Preset::LabBeam,
        filter: FilterKind::Gdm,
        rate_hz: 10_000.0,
        ..Default::default()
    };
    Ok(MatrixReport {
        spec: *spec,
        rows,
        traces,
        lab_beam_refusal: build(&lab).err(),
    })
}

/// The fastest step per variant over the matrix (sskf, tvkf, gdm, dm-akf, gm-akf, gm-akf-adaptive), ns.
#[must_use]
pub fn fastest_steps(report: &MatrixReport) -> Vec<(Variant, f64)> {
    [
        Variant::Sskf,
        Variant::Tvkf,
        Variant::Gdm,
        Variant::DmAkf,
        Variant::GmAkf,
        Variant::GmAkfAdaptive,
    ]
    .iter()
    .filter_map(|&v| {
        report
            .rows
            .iter()
            .filter(|r| r.variant == v)
            .map(|r| r.step_ns)
            .reduce(f64::min)
            .map(|ns| (v, ns))
    })
    .collect()
}

/// The matrix once per seed, in parallel (one thread per seed, at most the machine's
/// parallelism at a time); the reports in seed order. `spec.seed` is replaced by each seed;
/// traces are kept for the first seed only.
///
/// # Errors
/// The first failure of any seed.
pub fn run_seeds(
    spec: &MatrixSpec,
    seeds: &[u64],
    clock_ns: &(dyn Fn() -> u64 + Sync),
) -> Result<Vec<MatrixReport>, EvalError> {
    run_seeds_with(spec, seeds, clock_ns, &|| {})
}

/// [`run_seeds`], calling `on_truth()` after each truth run of any seed (from the worker
/// threads; [`truth_runs`] per seed in all).
///
/// # Errors
/// As [`run_seeds`].
pub fn run_seeds_with(
    spec: &MatrixSpec,
    seeds: &[u64],
    clock_ns: &(dyn Fn() -> u64 + Sync),
    on_truth: &(dyn Fn() + Sync),
) -> Result<Vec<MatrixReport>, EvalError> {
    let workers = std::thread::available_parallelism().map_or(1, usize::from);
    let mut reports = Vec::with_capacity(seeds.len());
    for chunk in seeds.chunks(workers.max(1)) {
        let results: Vec<Result<MatrixReport, EvalError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = chunk
                .iter()
                .map(|&seed| {
                    let spec = MatrixSpec {
                        seed,
                        keep_traces: spec.keep_traces && seed == seeds[0],
                        ..*spec
                    };
                    scope.spawn(move || run_matrix_with(&spec, clock_ns, on_truth))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        for r in results {
            reports.push(r?);
        }
    }
    Ok(reports)
}
