//! `hubwatch eval tip`: the evaluation matrix, the SCIENCE §10 target check, sensitivity.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use super::plots;
use crate::kalman::{FilterKind, TipFilterConfig, build, build_from_model};
use crate::model::{Mismatch, Preset};
use crate::sim::tip::{ExcitationKind, Hold};
use crate::sim::tip_eval::{Case, CaseResult, Prepared, prepare, score};

/// `hubwatch eval tip`
#[derive(Debug, Args)]
pub struct EvalTipArgs {
    /// Write PNG figures (Figure-10-style traces, FE convergence, tornado) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also run the one-at-a-time ±10 % sensitivity study.
    #[arg(long)]
    pub sensitivity: bool,
    /// Only the SCIENCE §10 cells (blade tip/tip, chirp and impulses, 5 % noise, no TVKF).
    #[arg(long)]
    pub quick: bool,
    /// RNG seed of every truth run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Force interpolation of the mismatched truth: foh (continuous) or zoh (staircase).
    #[arg(long, default_value = "foh")]
    pub truth_hold: Hold,
    /// Exact sub-steps per sample of the mismatched truth.
    #[arg(long, default_value_t = 10)]
    pub truth_oversample: usize,
}

/// A filter as evaluated: the family plus its drift-control setting.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Variant {
    Sskf,
    Tvkf,
    /// Real-time GDM with the causal high-pass at f1/10.
    Gdm,
    /// GDM without the causal high-pass (offline; drift removed by the scoring band).
    GdmOffline,
}

impl Variant {
    fn name(self) -> &'static str {
        match self {
            Variant::Sskf => "sskf",
            Variant::Tvkf => "tvkf",
            Variant::Gdm => "gdm",
            Variant::GdmOffline => "gdm-offline",
        }
    }

    fn configure(self, case: &mut Case) {
        case.filter = match self {
            Variant::Sskf => FilterKind::Sskf,
            Variant::Tvkf => FilterKind::Tvkf,
            Variant::Gdm | Variant::GdmOffline => FilterKind::Gdm,
        };
        case.hp_cutoff_hz = if self == Variant::GdmOffline {
            Some(0.0)
        } else {
            None
        };
    }
}

/// One row of the matrix.
struct Row {
    preset: Preset,
    excitation: ExcitationKind,
    variant: Variant,
    matched: bool,
    noise_pct: f64,
    result: CaseResult,
    step_ns: f64,
}

/// Steps a filter over a prepared case, timing the loop.
fn run_timed(p: &Prepared, case: &Case) -> anyhow::Result<(CaseResult, f64)> {
    let fc: TipFilterConfig = case.filter_config(p.truth.sigma_v_mps2);
    let mut filter = build_from_model(&fc, &p.model)?;
    let mut est = Vec::with_capacity(p.truth.accel_mps2.len());
    let mut sigma = 0.0;
    let start = Instant::now();
    for &y in &p.truth.accel_mps2 {
        let e = filter.step(y)?;
        est.push(e.deflection_m);
        sigma = e.sigma_m;
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / p.truth.accel_mps2.len().max(1) as f64;
    Ok((score(p, est, sigma)?, ns))
}

impl EvalTipArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Simulation, filter or plotting failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let presets: &[Preset] = if self.quick {
            &[Preset::Blade1mTip]
        } else {
            &[Preset::Blade1mTip, Preset::Blade1m]
        };
        let excitations: &[ExcitationKind] = if self.quick {
            &[ExcitationKind::Chirp, ExcitationKind::Impulses]
        } else {
            &[
                ExcitationKind::Chirp,
                ExcitationKind::Impulses,
                ExcitationKind::Sine,
                ExcitationKind::Random,
            ]
        };
        let variants: &[Variant] = if self.quick {
            &[Variant::Sskf, Variant::Gdm, Variant::GdmOffline]
        } else {
            &[
                Variant::Sskf,
                Variant::Tvkf,
                Variant::Gdm,
                Variant::GdmOffline,
            ]
        };
        let noises: &[f64] = if self.quick { &[5.0] } else { &[5.0, 1.0] };
        writeln!(
            out,
            "tip-deflection evaluation: 1 kHz, 40 s, seed {}; mismatched truth = 20 elements, E +1 %, {:?}×{} force;",
            self.seed, self.truth_hold, self.truth_oversample
        )?;
        writeln!(
            out,
            "dynamic band = zero-phase 4th-order Butterworth high-pass at f1/3 on truth and estimate\n"
        )?;
        writeln!(
            out,
            "| preset | excitation | filter | truth | noise % | band peak % | band NRMSE % | raw peak % | raw NRMSE % | ns/step |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|---|---|---|---|")?;
        let mut rows = Vec::new();
        for &preset in presets {
            for &excitation in excitations {
                for &noise_pct in noises {
                    for matched in [true, false] {
                        let mut case = Case::science(excitation, FilterKind::Sskf, matched);
                        case.preset = preset;
                        case.noise_pct = noise_pct;
                        case.seed = self.seed;
                        case.hold = self.truth_hold;
                        case.oversample = self.truth_oversample;
                        let p = prepare(&case)
                            .with_context(|| format!("preparing {preset} {excitation}"))?;
                        for &variant in variants {
                            variant.configure(&mut case);
                            let (result, step_ns) = run_timed(&p, &case)?;
                            writeln!(
                                out,
                                "| {preset} | {excitation} | {} | {} | {noise_pct} | {:+.2} | {:.2} | {:+.2} | {:.1} | {:.0} |",
                                variant.name(),
                                if matched { "matched" } else { "mismatched" },
                                result.band.peak_pct,
                                result.band.nrmse_pct,
                                result.raw.peak_pct,
                                result.raw.nrmse_pct,
                                step_ns
                            )?;
                            rows.push(Row {
                                preset,
                                excitation,
                                variant,
                                matched,
                                noise_pct,
                                result,
                                step_ns,
                            });
                        }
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
        match build(&lab) {
            Err(e) => writeln!(
                out,
                "\nlab-beam (non-collocated) gdm at 10 kHz: refused: {e}"
            )?,
            Ok(_) => writeln!(out, "\nlab-beam gdm at 10 kHz: built (unexpected)")?,
        }
        self.targets(out, &rows)?;
        if let Some(dir) = &self.plot {
            self.plots(out, dir, &rows)?;
        }
        if self.sensitivity {
            let tornado = sensitivity(out, self.seed)?;
            if let Some(dir) = &self.plot {
                let path = plots::tornado(dir, &tornado)?;
                writeln!(out, "wrote {}", path.display())?;
            }
        }
        Ok(())
    }

    fn targets(&self, out: &mut dyn Write, rows: &[Row]) -> anyhow::Result<()> {
        let find = |e: ExcitationKind, v: Variant, m: bool| {
            rows.iter().find(|r| {
                r.preset == Preset::Blade1mTip
                    && r.excitation == e
                    && r.variant == v
                    && r.matched == m
                    && r.noise_pct == 5.0
            })
        };
        writeln!(
            out,
            "\nSCIENCE §10 targets (blade-1m-tip, 5 % noise, dynamic band):"
        )?;
        let checks: [(&str, ExcitationKind, bool, bool, f64); 6] = [
            (
                "chirp peak, matched",
                ExcitationKind::Chirp,
                true,
                true,
                1.0,
            ),
            (
                "chirp peak, mismatched",
                ExcitationKind::Chirp,
                false,
                true,
                1.0,
            ),
            (
                "impulse peak, matched",
                ExcitationKind::Impulses,
                true,
                true,
                1.0,
            ),
            (
                "impulse peak, mismatched",
                ExcitationKind::Impulses,
                false,
                true,
                4.0,
            ),
            (
                "impulse NRMSE, matched",
                ExcitationKind::Impulses,
                true,
                false,
                4.0,
            ),
            (
                "impulse NRMSE, mismatched",
                ExcitationKind::Impulses,
                false,
                false,
                9.0,
            ),
        ];
        for (label, e, matched, peak, bound) in checks {
            let mut cells = Vec::new();
            for v in [Variant::Sskf, Variant::Gdm, Variant::GdmOffline] {
                if let Some(r) = find(e, v, matched) {
                    let x = if peak {
                        r.result.band.peak_pct
                    } else {
                        r.result.band.nrmse_pct
                    };
                    let ok = if peak { x.abs() <= bound } else { x <= bound };
                    cells.push(format!(
                        "{} {:+.2} % {}",
                        v.name(),
                        x,
                        if ok { "meets" } else { "MISSES" }
                    ));
                }
            }
            writeln!(out, "  {label} (≤ {bound} %): {}", cells.join("; "))?;
        }
        for (label, e) in [("chirp NRMSE", ExcitationKind::Chirp)] {
            for (m, bound) in [(true, 4.0), (false, 9.0)] {
                let cells: Vec<String> = [Variant::Sskf, Variant::Gdm, Variant::GdmOffline]
                    .iter()
                    .filter_map(|v| find(e, *v, m))
                    .map(|r| {
                        format!(
                            "{} {:.2} % {}",
                            r.variant.name(),
                            r.result.band.nrmse_pct,
                            if r.result.band.nrmse_pct <= bound {
                                "meets"
                            } else {
                                "MISSES"
                            }
                        )
                    })
                    .collect();
                writeln!(
                    out,
                    "  {label}, {} (≤ {bound} %): {}",
                    if m { "matched" } else { "mismatched" },
                    cells.join("; ")
                )?;
            }
        }
        let cost: Vec<String> = [Variant::Sskf, Variant::Tvkf, Variant::Gdm]
            .iter()
            .filter_map(|v| {
                rows.iter()
                    .filter(|r| r.variant == *v)
                    .map(|r| r.step_ns)
                    .reduce(f64::min)
                    .map(|ns| format!("{} {:.0} ns", v.name(), ns))
            })
            .collect();
        writeln!(
            out,
            "  fastest step cost in this run (20 states, includes the Box<dyn> call): {}",
            cost.join(", ")
        )?;
        Ok(())
    }

    fn plots(
        &self,
        out: &mut dyn Write,
        dir: &std::path::Path,
        rows: &[Row],
    ) -> anyhow::Result<()> {
        for (e, v) in [
            (ExcitationKind::Chirp, Variant::Sskf),
            (ExcitationKind::Chirp, Variant::GdmOffline),
            (ExcitationKind::Impulses, Variant::GdmOffline),
            (ExcitationKind::Impulses, Variant::Sskf),
        ] {
            if let Some(r) = rows.iter().find(|r| {
                r.preset == Preset::Blade1mTip
                    && r.excitation == e
                    && r.variant == v
                    && !r.matched
                    && r.noise_pct == 5.0
            }) {
                let name = format!("tip-{}-{}-mismatched.png", e, v.name());
                let title = format!(
                    "blade-1m-tip, {e}, {}, mismatched truth, 5 % noise (dynamic band)",
                    v.name()
                );
                let path = plots::trace(dir, &name, &title, &r.result)?;
                writeln!(out, "wrote {}", path.display())?;
            }
        }
        let path = plots::convergence(dir, &super::convergence_table()?)?;
        writeln!(out, "wrote {}", path.display())?;
        Ok(())
    }
}

/// Builds a one-parameter mismatch from a percentage.
type MismatchOf = fn(f64) -> Mismatch;

/// One tornado bar: parameter, peak error at −10 % and +10 %, baseline.
pub(super) struct Bar {
    pub label: String,
    pub low: f64,
    pub high: f64,
    pub base: f64,
}

/// One-at-a-time ±10 % changes of the truth against the filter model (blade-1m, 0.79 m
/// sensor, chirp, 20-element FOH truth), for SSKF and offline GDM.
fn sensitivity(out: &mut dyn Write, seed: u64) -> anyhow::Result<Vec<(String, Vec<Bar>)>> {
    writeln!(
        out,
        "\nsensitivity: blade-1m (force and accelerometer at 0.79 m), chirp, 5 % noise, 20-element truth;"
    )?;
    writeln!(
        out,
        "one parameter of the truth at ±10 %, dynamic-band peak error %\n"
    )?;
    writeln!(
        out,
        "| filter | parameter | −10 % | baseline | +10 % | swing (points) |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|")?;
    let mut all = Vec::new();
    for variant in [Variant::Sskf, Variant::GdmOffline] {
        let run_with = |mismatch: Mismatch, noise_pct: f64| -> anyhow::Result<f64> {
            let mut case = Case::science(ExcitationKind::Chirp, FilterKind::Sskf, false);
            case.preset = Preset::Blade1m;
            case.seed = seed;
            case.mismatch = mismatch;
            case.noise_pct = noise_pct;
            variant.configure(&mut case);
            let p = prepare(&case)?;
            Ok(run_timed(&p, &case)?.0.band.peak_pct)
        };
        let base = run_with(Mismatch::default(), 5.0)?;
        let mut bars = Vec::new();
        let params: [(&str, MismatchOf); 4] = [
            ("E", |p| Mismatch {
                e_pct: p,
                ..Default::default()
            }),
            ("mass", |p| Mismatch {
                mass_pct: p,
                ..Default::default()
            }),
            ("damping", |p| Mismatch {
                damping_pct: p,
                ..Default::default()
            }),
            ("accel position", |p| Mismatch {
                accel_pos_pct: p,
                ..Default::default()
            }),
        ];
        for (label, make) in params {
            let low = run_with(make(-10.0), 5.0)?;
            let high = run_with(make(10.0), 5.0)?;
            bars.push(Bar {
                label: label.into(),
                low,
                high,
                base,
            });
        }
        bars.push(Bar {
            label: "noise".into(),
            low: run_with(Mismatch::default(), 4.5)?,
            high: run_with(Mismatch::default(), 5.5)?,
            base,
        });
        bars.sort_by(|a, b| (b.high - b.low).abs().total_cmp(&(a.high - a.low).abs()));
        for b in &bars {
            writeln!(
                out,
                "| {} | {} | {:+.2} | {:+.2} | {:+.2} | {:.2} |",
                variant.name(),
                b.label,
                b.low,
                b.base,
                b.high,
                (b.high - b.low).abs()
            )?;
        }
        all.push((variant.name().to_string(), bars));
    }
    Ok(all)
}
