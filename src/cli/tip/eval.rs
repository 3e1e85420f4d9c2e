//! `hubwatch eval tip`: runs [`crate::sim::tip::matrix`] and the sensitivity study, prints
//! their tables, writes the figures.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::model::InputHold;
use crate::model::analytic::ConvergenceTable;
use crate::plot::tip as plots;
use crate::sim::tip::Hold;
use crate::sim::tip::matrix::{
    FIGURE_CELLS, MatrixReport, MatrixRow, MatrixSpec, fastest_steps, noise_pct_at, oversample_at,
};
use crate::sim::tip::rates::{RateRow, rate_rows};
use crate::sim::tip::sensitivity::{FilterSensitivity, sensitivity};
use crate::sim::tip::targets::{Metric, SeedStat, check_targets};

/// `hubwatch eval tip`
#[derive(Debug, Args)]
pub struct EvalTipArgs {
    /// Write PNG figures (Figure-10-style traces, FE convergence, tornado) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also run the one-at-a-time ±10 % sensitivity study.
    #[arg(long)]
    pub sensitivity: bool,
    /// Only the target cells (blade tip/tip, chirp and impulses, 5 % noise, no TVKF).
    #[arg(long)]
    pub quick: bool,
    /// RNG seeds of the truth runs: one (`3`), a range (`1-8`) or a list (`1,4,9`). Each cell
    /// is printed as mean ± spread over them, each target as met in k/n (met: k ≥ 7/8 n).
    #[arg(long, alias = "seed", default_value = "1", value_parser = parse_seeds)]
    pub seeds: Seeds,
    /// Force interpolation of the mismatched truth: foh (continuous) or zoh (staircase).
    #[arg(long, default_value = "foh")]
    pub truth_hold: Hold,
    /// Exact sub-steps per sample of the mismatched truth.
    #[arg(long, default_value_t = 10)]
    pub truth_oversample: usize,
    /// The filter models' input hold: zoh (force held over a sample) or foh (linear between
    /// samples; GDM always runs zoh).
    #[arg(long, default_value = "zoh")]
    pub input_hold: InputHold,
    /// Sample rates, Hz, comma-separated (`1000,10000,50000`): the matrix at each with the
    /// same rate-free `[tip]` tuning, the accelerometer's noise density kept (5 % at 1 kHz is
    /// 5·√(rate/1 kHz) % per sample), then how far each cell moves from the first rate.
    #[arg(long, default_value = "1000", value_parser = parse_rates)]
    pub rates: Rates,
    /// The configuration whose `[tip]` noise tuning the filters use (default: the embedded
    /// hubwatch.toml, the live set's).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// A list of sample rates (`--rates`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rates(pub Vec<f64>);

/// Parses `--rates`: `R` or `R,S,…`, each 1–50 000 Hz (1–8 rates).
///
/// # Errors
/// A message naming the value and the accepted form.
pub fn parse_rates(s: &str) -> Result<Rates, String> {
    let (lo, hi) = crate::model::discrete::RATE_RANGE_HZ;
    let bad = || format!("rates {s:?}: expected R or R,S,… with each {lo}–{hi} Hz (1–8 rates)");
    let rates: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    if rates.is_empty() || rates.len() > 8 || rates.iter().any(|r| !(lo..=hi).contains(r)) {
        return Err(bad());
    }
    Ok(Rates(rates))
}

/// A list of seeds (`--seeds`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Seeds(pub Vec<u64>);

/// Parses `--seeds`: `N`, `A-B` or `N,M,…` (1–64 seeds).
///
/// # Errors
/// A message naming the value and the accepted forms.
pub fn parse_seeds(s: &str) -> Result<Seeds, String> {
    let bad = || format!("seeds {s:?}: expected N, A-B (A ≤ B, at most 64 seeds) or N,M,…");
    let seeds: Vec<u64> = if let Some((a, b)) = s.split_once('-') {
        let (a, b) = (a.trim().parse::<u64>(), b.trim().parse::<u64>());
        match (a, b) {
            (Ok(a), Ok(b)) if a <= b && b - a < 64 => (a..=b).collect(),
            _ => return Err(bad()),
        }
    } else {
        s.split(',')
            .map(|x| x.trim().parse::<u64>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?
    };
    if seeds.is_empty() || seeds.len() > 64 {
        return Err(bad());
    }
    Ok(Seeds(seeds))
}

impl EvalTipArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Simulation, filter or plotting failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = crate::config::Config::load(self.config.as_deref())?;
        let origin = Instant::now();
        let clock = || origin.elapsed().as_nanos() as u64;
        let runs = crate::sim::tip::matrix::truth_runs(self.quick)
            * self.seeds.0.len()
            * self.rates.0.len();
        let bar = crate::cli::progress::Bar::new(runs as u64, "eval tip", !self.quick || runs > 8);
        let done = std::sync::atomic::AtomicU64::new(0);
        let tick = || {
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            bar.set(n, &format!("{n} of {runs} truth runs"));
        };
        let mut by_rate = Vec::new();
        for (k, &rate_hz) in self.rates.0.iter().enumerate() {
            let spec = MatrixSpec {
                quick: self.quick,
                seed: self.seeds.0[0],
                truth_hold: self.truth_hold,
                truth_oversample: self.truth_oversample,
                keep_traces: self.plot.is_some() && k == 0,
                input_hold: self.input_hold,
                rate_hz,
                tuning: cfg.tip.tuning(),
            };
            let reports =
                crate::sim::tip::matrix::run_seeds_with(&spec, &self.seeds.0, &clock, &tick)?;
            if k > 0 {
                writeln!(out)?;
            }
            print_matrix(out, &reports, &self.seeds.0)?;
            print_targets(out, &reports)?;
            if k == 0
                && let Some(dir) = &self.plot
            {
                write_figures(out, dir, &reports[0])?;
            }
            by_rate.push(reports);
        }
        bar.finish();
        if by_rate.len() > 1 {
            print_rates(out, &self.rates.0, &rate_rows(&by_rate))?;
        }
        if self.sensitivity {
            let study = sensitivity(self.seeds.0[0])?;
            print_sensitivity(out, &study)?;
            if let Some(dir) = &self.plot {
                let path = plots::tornado(dir, &study)?;
                writeln!(out, "wrote {}", path.display())?;
            }
        }
        Ok(())
    }
}

/// One score over the seeds: the value for one seed, mean ± spread for several.
fn cell(xs: &[f64], signed: bool, digits: usize) -> String {
    match SeedStat::of(xs) {
        None => "–".into(),
        Some(s) if xs.len() == 1 && signed => format!("{:+.digits$}", s.mean),
        Some(s) if xs.len() == 1 => format!("{:.digits$}", s.mean),
        Some(s) if signed => format!("{:+.digits$} ± {:.digits$}", s.mean, s.spread),
        Some(s) => format!("{:.digits$} ± {:.digits$}", s.mean, s.spread),
    }
}

fn seeds_label(seeds: &[u64]) -> String {
    match seeds {
        [one] => format!("seed {one}"),
        [first, .., last] if (last - first) as usize + 1 == seeds.len() => {
            format!("seeds {first}–{last}, mean ± spread (sample SD)")
        }
        _ => format!("seeds {seeds:?}, mean ± spread (sample SD)"),
    }
}

fn print_matrix(
    out: &mut dyn Write,
    reports: &[MatrixReport],
    seeds: &[u64],
) -> anyhow::Result<()> {
    let spec = &reports[0].spec;
    writeln!(
        out,
        "tip-deflection evaluation: {} Hz, 40 s, {}; filter input hold {}; mismatched truth = 20 elements, E +1 %, {:?}×{} force;",
        spec.rate_hz,
        seeds_label(seeds),
        spec.input_hold,
        spec.truth_hold,
        oversample_at(spec.truth_oversample, spec.rate_hz)
    )?;
    let t = spec.tuning;
    writeln!(
        out,
        "tuning (rate-free): force PSD {:e} N²/Hz, force walk {:e} N/√s, dummy {:e} m·√s, GM force σ {:e} N to {:e} Hz, model error {:e}; \
         noise % is at 1 kHz, the density kept ({:.2}× per sample here)",
        t.force_psd_n2_per_hz,
        t.force_walk_n_per_rts,
        t.dummy_sigma_m_rts,
        t.force_sigma_n,
        t.force_bandwidth_hz,
        t.model_error_ratio,
        noise_pct_at(1.0, spec.rate_hz)
    )?;
    writeln!(
        out,
        "dynamic band = zero-phase 4th-order Butterworth high-pass at f1/3 on truth and estimate, scored without\n\
         3/f_c at each end; events = per-impulse band peak errors (median, p90 of |e|, worst); 2σ cov = share of\n\
         samples with |raw error| ≤ 2σ (filter's own σ); NIS = mean innovation²/predicted variance (1 if honest)\n"
    )?;
    writeln!(
        out,
        "| preset | excitation | filter | truth | noise % | band peak % | band NRMSE % | event median % | event p90 % | event worst % | raw peak % | raw NRMSE % | 2σ cov % | NIS | ns/step |"
    )?;
    writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for (i, r) in reports[0].rows.iter().enumerate() {
        let same: Vec<&MatrixRow> = reports.iter().filter_map(|rep| rep.rows.get(i)).collect();
        let col = |f: &dyn Fn(&MatrixRow) -> Option<f64>| -> Vec<f64> {
            same.iter().filter_map(|r| f(r)).collect()
        };
        let ns = col(&|r| Some(r.step_ns))
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            r.preset,
            r.excitation,
            r.variant.name(),
            if r.matched { "matched" } else { "mismatched" },
            r.noise_pct,
            cell(&col(&|r| Some(r.band.peak_pct)), true, 2),
            cell(&col(&|r| Some(r.band.nrmse_pct)), false, 2),
            cell(&col(&|r| r.events.map(|e| e.median_pct)), true, 2),
            cell(&col(&|r| r.events.map(|e| e.p90_abs_pct)), false, 2),
            cell(&col(&|r| r.events.map(|e| e.worst_pct)), true, 2),
            cell(&col(&|r| Some(r.raw.peak_pct)), true, 2),
            cell(&col(&|r| Some(r.raw.nrmse_pct)), false, 1),
            cell(&col(&|r| Some(r.coverage_pct)), false, 1),
            cell(&col(&|r| r.nis), false, 3),
            ns
        )?;
    }
    match &reports[0].lab_beam_refusal {
        Some(e) => writeln!(
            out,
            "\nlab-beam (non-collocated) gdm at 10 kHz: refused: {e}"
        )?,
        None => writeln!(out, "\nlab-beam gdm at 10 kHz: built (unexpected)")?,
    }
    Ok(())
}

fn print_targets(out: &mut dyn Write, reports: &[MatrixReport]) -> anyhow::Result<()> {
    writeln!(
        out,
        "\ntargets (blade-1m-tip, 5 % noise; met = in at least 7/8 of the seeds):"
    )?;
    for check in check_targets(reports) {
        let t = &check.target;
        let bound = match t.metric {
            Metric::Coverage => format!("{}–{} %", t.lo_pct, t.bound_pct),
            _ => format!("≤ {} %", t.bound_pct),
        };
        let cells: Vec<String> = check
            .cells
            .iter()
            .map(|v| {
                let x = if v.seeds > 1 {
                    format!(
                        "{:+.2} ± {:.2} % (seeds {:+.2} … {:+.2})",
                        v.stat.mean, v.stat.spread, v.stat.min, v.stat.max
                    )
                } else {
                    format!("{:+.2} %", v.stat.mean)
                };
                let short = t.shortfall(v.stat.mean);
                let verdict = if v.met() {
                    "meets".to_string()
                } else if short > 0.0 {
                    format!("MISSES: mean off by {short:.2} points")
                } else {
                    "MISSES: mean within, too few seeds".to_string()
                };
                format!(
                    "{} {x} met in {}/{} → {verdict}",
                    v.variant.name(),
                    v.met_in,
                    v.seeds
                )
            })
            .collect();
        writeln!(out, "  {} ({bound}): {}", t.label, cells.join("; "))?;
    }
    let cost: Vec<String> = fastest_steps(&reports[0])
        .iter()
        .map(|(v, ns)| format!("{} {ns:.0} ns", v.name()))
        .collect();
    writeln!(
        out,
        "  fastest step cost in this run (20 states, includes the Box<dyn> call and the guard): {}",
        cost.join(", ")
    )?;
    Ok(())
}

fn print_rates(out: &mut dyn Write, rates: &[f64], rows: &[RateRow]) -> anyhow::Result<()> {
    let heads: Vec<String> = rates.iter().map(|r| format!("{} Hz", r)).collect();
    writeln!(
        out,
        "\nrate-free tuning: the same [tip] configuration at {}; mean over the seeds, and the largest \
         shift from {} Hz (target: within 1 point)\n",
        heads.join(", "),
        rates[0]
    )?;
    writeln!(
        out,
        "| preset | excitation | filter | truth | noise % (1 kHz) | metric | {} | max shift | ≤ 1 point |",
        heads.join(" | ")
    )?;
    writeln!(
        out,
        "|---|---|---|---|---|---|{}---|---|",
        "---|".repeat(rates.len())
    )?;
    for r in rows {
        let means: Vec<String> = r.means.iter().map(|m| format!("{m:+.2}")).collect();
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {} |",
            r.preset,
            r.excitation,
            r.variant.name(),
            if r.matched { "matched" } else { "mismatched" },
            r.noise_pct,
            r.metric.label(),
            means.join(" | "),
            r.max_shift,
            if r.within(1.0) { "yes" } else { "NO" }
        )?;
    }
    Ok(())
}

fn print_sensitivity(out: &mut dyn Write, study: &[FilterSensitivity]) -> anyhow::Result<()> {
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
    for set in study {
        for b in &set.bars {
            writeln!(
                out,
                "| {} | {} | {:+.2} | {:+.2} | {:+.2} | {:.2} |",
                set.variant.name(),
                b.label,
                b.low,
                b.base,
                b.high,
                b.swing()
            )?;
        }
    }
    Ok(())
}

fn write_figures(out: &mut dyn Write, dir: &Path, report: &MatrixReport) -> anyhow::Result<()> {
    let traces = FIGURE_CELLS
        .iter()
        .filter_map(|cell| report.traces.iter().find(|(e, v, _)| (*e, *v) == *cell));
    for (e, v, result) in traces {
        let name = format!("tip-{}-{}-mismatched.png", e, v.name());
        let title = format!(
            "blade-1m-tip, {e}, {}, mismatched truth, 5 % noise (dynamic band)",
            v.name()
        );
        let path = plots::trace(dir, &name, &title, result)?;
        writeln!(out, "wrote {}", path.display())?;
    }
    let path = plots::convergence(dir, &ConvergenceTable::blade()?)?;
    writeln!(out, "wrote {}", path.display())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_as_one_a_range_or_a_list() {
        assert_eq!(parse_seeds("3"), Ok(Seeds(vec![3])));
        assert_eq!(parse_seeds("1-8"), Ok(Seeds((1..=8).collect())));
        assert_eq!(parse_seeds("1, 4,9"), Ok(Seeds(vec![1, 4, 9])));
        for bad in ["", "8-1", "1-100", "x", "1-", "1,,2"] {
            let e = parse_seeds(bad).unwrap_err();
            assert!(e.contains(&format!("{bad:?}")), "{bad}: {e}");
        }
    }
}
