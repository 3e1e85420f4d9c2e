//! Markdown rendering of the evaluation report (what `hubwatch eval bolts` prints): tables
//! from the result structs only, no computation.
#![forbid(unsafe_code)]

use std::fmt::{self, Write};

use super::{BoltsEval, Cx100Report, EstimatorRow};
use crate::bolts::Calibration;
use crate::sim::bolts::campaign::Score;

/// Writes the whole report.
///
/// # Errors
/// Only those of `out`.
pub fn write_report(out: &mut dyn Write, r: &BoltsEval) -> fmt::Result {
    print_estimators_and_calibration(out, r)?;
    print_campaigns(out, r)?;
    print_cx100(out, &r.cx100)?;
    super::markdown_install::print_reference(out, r)?;
    super::markdown_install::print_temperature(out, r)
}

fn score_cells(s: &Score) -> Vec<String> {
    vec![
        s.n.to_string(),
        s.n_invalid.to_string(),
        format!("{:.2} %", 100.0 * s.accuracy()),
        format!("{:.3} ft-lb", s.rmse_ftlb()),
        format!("{:+.3} ft-lb", s.bias_ftlb()),
        format!("{:.2} %", 100.0 * s.coverage()),
        format!("{:.2} %", 100.0 * s.status_accuracy()),
        s.red_green_status().to_string(),
        s.false_green.to_string(),
        s.under_calls.to_string(),
    ]
}

pub(super) const SCORE_HEADER: [&str; 10] = [
    "readings",
    "invalid",
    "nominal accuracy",
    "torque RMSE",
    "bias",
    "coverage",
    "status accuracy",
    "red<->green (status)",
    "false green",
    "under-calls (status)",
];

pub(super) fn labelled(label: &str, s: &Score) -> Vec<String> {
    let mut row = vec![label.to_string()];
    row.extend(score_cells(s));
    row
}

/// One-paragraph summary of a calibration (`calibrate` prints it too).
#[must_use]
pub fn describe_calibration(c: &Calibration) -> String {
    let half = c.band_halfwidth() / c.damping_per_ftlb;
    let at2 = c.inverse(0.02);
    format!(
        "calibration: zeta = {:.4} % + {:.5} %/ft-lb * T, s = {:.4} % (s/b = {:.2} ft-lb), n = {}, T {}-{} ft-lb\n\
         band +-{} s = +-{:.2} ft-lb; 2 % damping reads {:.1} ft-lb ({:.1}-{:.1}); worst loose bolt {:.3} % (paper check: < 1.25 %)",
        100.0 * c.damping_intercept,
        100.0 * c.damping_per_ftlb,
        100.0 * c.residual_std,
        c.residual_std / c.damping_per_ftlb,
        c.n_points,
        c.torque_min_ftlb,
        c.torque_max_ftlb,
        c.band_sigmas,
        half,
        at2.torque_ftlb,
        at2.lo_ftlb,
        at2.hi_ftlb,
        100.0 * c.loose_damping_max
    )
}

/// Writes a Markdown table: header cells, the `|---|` rule, then the rows.
pub(super) fn table(out: &mut dyn Write, header: &[&str], rows: &[Vec<String>]) -> fmt::Result {
    writeln!(out, "| {} |", header.join(" | "))?;
    writeln!(out, "|{}", "---|".repeat(header.len()))?;
    for r in rows {
        writeln!(out, "| {} |", r.join(" | "))?;
    }
    Ok(())
}

fn pct(x: f64) -> String {
    format!("{:+.2} %", 100.0 * x)
}

fn confusion(out: &mut dyn Write, title: &str, m: &[[usize; 3]; 3]) -> fmt::Result {
    writeln!(out, "\n{title} (rows: true class, columns: reported)\n")?;
    let rows: Vec<Vec<String>> = ["green", "yellow", "red"]
        .iter()
        .zip(m)
        .map(|(name, r)| {
            vec![
                name.to_string(),
                r[0].to_string(),
                r[1].to_string(),
                r[2].to_string(),
            ]
        })
        .collect();
    table(out, &["true \\ reported", "green", "yellow", "red"], &rows)
}

fn score_table(out: &mut dyn Write, s: &Score) -> fmt::Result {
    let row = vec![
        s.n.to_string(),
        s.n_invalid.to_string(),
        format!("{:.2} %", 100.0 * s.accuracy()),
        format!("{:.3} ft-lb", s.rmse_ftlb()),
        format!("{:.2} %", 100.0 * s.coverage()),
        format!("{:.2} %", 100.0 * s.status_accuracy()),
        s.red_green_status().to_string(),
        s.red_green_nominal().to_string(),
        s.under_calls.to_string(),
    ];
    let header = [
        "readings",
        "invalid",
        "nominal accuracy",
        "torque RMSE",
        "interval coverage",
        "status accuracy",
        "red<->green (status)",
        "red<->green (nominal)",
        "under-calls (status)",
    ];
    table(out, &header, &[row])?;
    confusion(out, "Nominal class", &s.nominal)?;
    confusion(out, "Status (worse class over the interval)", &s.status)
}

fn print_estimators_and_calibration(out: &mut dyn Write, r: &BoltsEval) -> fmt::Result {
    let (w, o, sw) = (&r.washer, &r.options, r.washer.sweep);
    writeln!(
        out,
        "# hubwatch eval bolts{}\n",
        if o.quick { " --quick" } else { "" }
    )?;
    writeln!(
        out,
        "Washer damping scatter {:.1} % (1σ, multiplicative), frequency scatter {:.1} %, noise {:.1} % of |Z| on Re and Im, \
         {} points over {:.0}-{:.0} kHz; calibration seed {}, test seed {}.",
        100.0 * w.damping_scatter,
        100.0 * w.freq_scatter,
        100.0 * w.noise_rel,
        sw.n_points,
        sw.f_start_hz / 1e3,
        sw.f_stop_hz / 1e3,
        o.seed_cal,
        o.seed_test
    )?;
    writeln!(
        out,
        "\n## Damping estimators vs exact ζ_e\n\n{} test washers x torques 0, 5, …, 25 ft-lb, one sweep each; \
         relative error of ζ. \"worst mean\" is the largest per-torque mean error.\n",
        r.estimator_washers
    )?;
    let dash = |a: &EstimatorRow, v: f64| if a.n > 0 { pct(v) } else { "-".into() };
    let rows: Vec<Vec<String>> = r
        .estimators
        .iter()
        .map(|a| {
            vec![
                a.name.to_string(),
                format!("{:.1} %", 100.0 * a.noise_rel),
                dash(a, a.mean()),
                format!("{:.2} %", 100.0 * a.std()),
                dash(a, a.worst_mean),
                a.failed.to_string(),
            ]
        })
        .collect();
    table(
        out,
        &[
            "estimator",
            "noise",
            "bias",
            "std",
            "worst mean",
            "no result",
        ],
        &rows,
    )?;
    let c = &r.calibration;
    writeln!(
        out,
        "\n## Calibration (seed {}: {} washers x torques {:?} ft-lb x {} repeats, {} invalid)\n",
        c.campaign.seed,
        c.campaign.washers,
        c.campaign.torques_ftlb,
        c.campaign.repeats,
        c.n_invalid
    )?;
    writeln!(
        out,
        "{}",
        describe_calibration(&c.calibration).replace('\n', "\n\n")
    )?;
    if let Some(same) = c.shipped_matches {
        let verb = if same { "matches" } else { "differs from" };
        writeln!(out, "\nShipped calibration/default.toml {verb} this fit.")?;
    }
    Ok(())
}

fn print_campaigns(out: &mut dyn Write, r: &BoltsEval) -> fmt::Result {
    writeln!(
        out,
        "\n## Hub torque campaign (seed {}: {} hubs x 6 fresh washers, T ~ U(0, 25) ft-lb, one sweep each; \
         scatter {:.1} %)\n",
        r.hub.seed,
        r.hub.n_hubs,
        100.0 * r.washer.damping_scatter
    )?;
    score_table(out, &r.hub_score)?;
    writeln!(
        out,
        "\n## Accuracy against washer scatter (calibration seed {} recalibrated at each level, test seed {}, \
         {} hubs x 6)\n",
        r.options.seed_cal, r.options.seed_test, r.scatter_hubs
    )?;
    let rows: Vec<Vec<String>> = r
        .scatter_rows
        .iter()
        .map(|x| {
            let s = &x.score;
            vec![
                format!("{:.0} %", 100.0 * x.scatter),
                format!("{:.2} ft-lb", x.s_over_b_ftlb),
                format!("{:.2} %", 100.0 * s.accuracy()),
                format!("{:.3} ft-lb", s.rmse_ftlb()),
                format!("{:.2} %", 100.0 * s.coverage()),
                format!("{:.2} %", 100.0 * s.status_accuracy()),
                s.red_green_status().to_string(),
                s.under_calls.to_string(),
            ]
        })
        .collect();
    let header = [
        "damping scatter (1σ)",
        "s/b",
        "nominal accuracy",
        "torque RMSE",
        "coverage",
        "status accuracy",
        "red<->green (status)",
        "under-calls",
    ];
    table(out, &header, &rows)?;
    Ok(())
}

fn print_cx100(out: &mut dyn Write, c: &Cx100Report) -> fmt::Result {
    let ids = &c.scenario.bolt_ids;
    writeln!(
        out,
        "\n## CX-100 scenario (bolts {ids:?} at 25 ft-lb; bolt 4 loosened at 60 s, bolt 9 at 120 s, both retightened at 180 s; \
         10 s ramps; a sweep per bolt every {} s)\n",
        c.scenario.sweep_period_s
    )?;
    score_table(out, &c.score)?;
    writeln!(
        out,
        "\nMean amplitude damage index per bolt (steady parts of each phase; 1 = loose reference)\n"
    )?;
    let mut header = vec!["phase".to_string()];
    header.extend(ids.iter().map(|id| format!("bolt {id}")));
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = c
        .damage
        .chunks(ids.len().max(1))
        .map(|ph| {
            let mut row = vec![ph[0].phase.to_string()];
            row.extend(ph.iter().map(|d| format!("{:.3}", d.mean())));
            row
        })
        .collect();
    table(out, &header, &rows)?;
    writeln!(
        out,
        "\nPark et al. metrics of Re(Y) against each bolt's baseline sweep at 5 s, one sweep per phase \
         (30, 95, 155, 215 s): RMSD % / MAPD % / CCD\n"
    )?;
    let f = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
    let rows: Vec<Vec<String>> = c
        .park
        .iter()
        .map(|p| {
            let mut row = vec![p.phase.to_string()];
            row.extend(
                p.metrics
                    .iter()
                    .map(|&(a, b, d)| format!("{} / {} / {}", f(a), f(b), f(d))),
            );
            row
        })
        .collect();
    table(out, &header, &rows)?;
    writeln!(
        out,
        "\nStatus changes over the scenario (the true class changes {} times): \
         {} without hysteresis, {} with `hysteresis_sweeps = 2` (red↔green {}, under-calls {}).",
        c.true_changes,
        c.light_changes,
        c.light_changes_hysteresis,
        c.score_hysteresis.red_green_status(),
        c.score_hysteresis.under_calls
    )?;
    writeln!(
        out,
        "\nLoose (< 6 ft-lb) readings shown green: {}.",
        c.loose_green
    )?;
    Ok(())
}
