//! `hubwatch eval tip`: the evaluation matrix, the SCIENCE §10 target check, sensitivity.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use super::plots;
use super::sensitivity::sensitivity;
use crate::kalman::{FilterKind, TipFilterConfig, build, build_from_model};
use crate::model::Preset;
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
pub(super) enum Variant {
    Sskf,
    Tvkf,
    /// Real-time GDM with the causal high-pass at f1/10.
    Gdm,
    /// GDM without the causal high-pass (offline; drift removed by the scoring band).
    GdmOffline,
    /// Augmented filter with a dummy displacement measurement (real time, no high-pass).
    DmAkf,
}

impl Variant {
    pub(super) fn name(self) -> &'static str {
        match self {
            Variant::Sskf => "sskf",
            Variant::Tvkf => "tvkf",
            Variant::Gdm => "gdm",
            Variant::GdmOffline => "gdm-offline",
            Variant::DmAkf => "dm-akf",
        }
    }

    pub(super) fn configure(self, case: &mut Case) {
        case.filter = match self {
            Variant::Sskf => FilterKind::Sskf,
            Variant::Tvkf => FilterKind::Tvkf,
            Variant::Gdm | Variant::GdmOffline => FilterKind::Gdm,
            Variant::DmAkf => FilterKind::DmAkf,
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
pub(super) fn run_timed(p: &Prepared, case: &Case) -> anyhow::Result<(CaseResult, f64)> {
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
            &[
                Variant::Sskf,
                Variant::Gdm,
                Variant::GdmOffline,
                Variant::DmAkf,
            ]
        } else {
            &[
                Variant::Sskf,
                Variant::Tvkf,
                Variant::Gdm,
                Variant::GdmOffline,
                Variant::DmAkf,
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
            for v in [
                Variant::Sskf,
                Variant::Gdm,
                Variant::GdmOffline,
                Variant::DmAkf,
            ] {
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
                let cells: Vec<String> = [
                    Variant::Sskf,
                    Variant::Gdm,
                    Variant::GdmOffline,
                    Variant::DmAkf,
                ]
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
        let cost: Vec<String> = [Variant::Sskf, Variant::Tvkf, Variant::Gdm, Variant::DmAkf]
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
            (ExcitationKind::Impulses, Variant::DmAkf),
            (ExcitationKind::Chirp, Variant::DmAkf),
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
