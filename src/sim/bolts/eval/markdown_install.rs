//! Markdown of the install-time sections of the bolt evaluation: the per-washer install
//! reference and the temperature swing, with and without compensation.
#![forbid(unsafe_code)]

use std::fmt::{self, Write};

use super::BoltsEval;
use super::markdown::{SCORE_HEADER, labelled, table};
use crate::sim::bolts::campaign::Score;

pub(super) fn print_reference(out: &mut dyn Write, r: &BoltsEval) -> fmt::Result {
    let x = &r.reference;
    let c = &x.calibration;
    let s_ref = c.reference_residual_std.unwrap_or(f64::NAN);
    let (first, last) = (
        x.seeds.first().copied().unwrap_or(0),
        x.seeds.last().copied().unwrap_or(0),
    );
    writeln!(
        out,
        "\n## Past the scatter ceiling: install references (scatter {:.1} %)\n\n\
         Every washer is swept once at {} ft-lb when installed; its later damping readings are multiplied by \
         expected / measured damping of that sweep (`hubwatch calibrate --reference`), and a referenced bolt's band \
         uses the residual the lab campaign leaves after referencing: s_ref = {:.4} % (s_ref/b = {:.2} ft-lb) \
         against s = {:.4} % ({:.2} ft-lb). Test sweeps are identical with and without; {} hubs x 6 per seed.\n",
        100.0 * r.washer.damping_scatter,
        x.reference_torque_ftlb,
        100.0 * s_ref,
        s_ref / c.damping_per_ftlb,
        100.0 * c.residual_std,
        c.residual_std / c.damping_per_ftlb,
        x.n_hubs
    )?;
    let mut header = vec!["campaign"];
    header.extend(SCORE_HEADER);
    let (p0, p1) = x.pooled();
    let mut rows = Vec::new();
    if let Some((a, b)) = x.per_seed.first() {
        rows.push(labelled(&format!("seed {first}, without reference"), a));
        rows.push(labelled(&format!("seed {first}, with reference"), b));
    }
    rows.push(labelled(
        &format!("seeds {first}-{last} pooled, without"),
        &p0,
    ));
    rows.push(labelled(&format!("seeds {first}-{last} pooled, with"), &p1));
    table(out, &header, &rows)?;
    let range = |f: &dyn Fn(&Score) -> f64| {
        let v: Vec<f64> = x.per_seed.iter().map(|(_, b)| f(b)).collect();
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (alo, ahi) = range(&|s| 100.0 * s.accuracy());
    let (rlo, rhi) = range(&|s| s.rmse_ftlb());
    let under: Vec<String> = x
        .per_seed
        .iter()
        .map(|(_, b)| b.under_calls.to_string())
        .collect();
    writeln!(
        out,
        "\nWith reference, per seed: nominal accuracy {alo:.2}-{ahi:.2} %, RMSE {rlo:.3}-{rhi:.3} ft-lb, \
         under-calls {}.",
        under.join(", ")
    )?;
    for (name, s) in [("without", &p0), ("with", &p1)] {
        let (lo, hi) = super::reference::wilson_interval(s.under_calls, s.n_valid(), 1.96);
        let p = s.under_calls as f64 / s.n_valid().max(1) as f64;
        writeln!(
            out,
            "\nUnder-call rate {name} reference, seeds {first}-{last} pooled: {}/{} = {:.4} % \
             (Wilson 95 %: {:.4}-{:.4} %); false green {}.",
            s.under_calls,
            s.n_valid(),
            100.0 * p,
            100.0 * lo,
            100.0 * hi,
            s.false_green
        )?;
    }
    Ok(())
}

pub(super) fn print_temperature(out: &mut dyn Write, r: &BoltsEval) -> fmt::Result {
    let t = &r.temperature;
    let pt = r.washer.pzt_temperature;
    let tc = t
        .compensated
        .temperature
        .unwrap_or(crate::bolts::TemperatureCompensation {
            damping_per_c0_rel: f64::NAN,
            slope_per_c0_rel: f64::NAN,
            c0_rel_range: [f64::NAN; 2],
        });
    writeln!(
        out,
        "\n## Temperature: the PZT at {:.0} ± 20 °C\n\n\
         Patch constants linear in temperature (docs/bolts.md, Temperature): ε33T {:+.2} %/°C, |d31| {:+.2} %/°C, s11E {:+.2} %/°C, \
         η {:+.2} %/°C, δ {:+.2} %/°C; the washer itself does not change. \"plain\": the one-temperature calibration. \
         \"compensated\": ζ = a + bT + c1·x + c2·x·T with x = C0/C0_ref − 1 from the same sweep's edges, fitted on the \
         lab campaign at 0, 10, 20, 30, 40 °C: c1 = {:.3e}, c2 = {:.3e} /ft-lb, x seen {:+.3}…{:+.3}.\n",
        pt.reference_c,
        100.0 * pt.eps33t_per_c,
        100.0 * pt.d31_per_c,
        100.0 * pt.s11e_per_c,
        100.0 * pt.mech_loss_per_c,
        100.0 * pt.dielectric_loss_per_c,
        tc.damping_per_c0_rel,
        tc.slope_per_c0_rel,
        tc.c0_rel_range[0],
        tc.c0_rel_range[1]
    )?;
    let rows: Vec<Vec<String>> = t
        .rows
        .iter()
        .map(|(temp, p, c)| {
            vec![
                format!("{temp:.0} °C"),
                format!(
                    "{:.2} % / {:.2} %",
                    100.0 * p.accuracy(),
                    100.0 * c.accuracy()
                ),
                format!("{:.3} / {:.3} ft-lb", p.rmse_ftlb(), c.rmse_ftlb()),
                format!("{:+.3} / {:+.3} ft-lb", p.bias_ftlb(), c.bias_ftlb()),
                format!("{} / {}", p.n_invalid, c.n_invalid),
                format!("{} / {}", p.red_green_status(), c.red_green_status()),
            ]
        })
        .collect();
    writeln!(
        out,
        "Fixed temperature, no reference, {} hubs x 6 (plain / compensated):\n",
        t.n_hubs_row
    )?;
    table(
        out,
        &[
            "patch temperature",
            "nominal accuracy",
            "torque RMSE",
            "bias of T̂",
            "invalid",
            "red<->green",
        ],
        &rows,
    )?;
    writeln!(
        out,
        "\nTemperature drawn U(0, 40) °C per sweep (install references too), {} hubs x 6:\n",
        t.n_hubs_swing
    )?;
    let mut header = vec!["calibration"];
    header.extend(SCORE_HEADER);
    let names = [
        ["plain, no reference", "plain, with reference"],
        ["compensated, no reference", "compensated, with reference"],
    ];
    let rows: Vec<Vec<String>> = (0..2)
        .flat_map(|i| (0..2).map(move |j| (i, j)))
        .map(|(i, j)| labelled(names[i][j], &t.swing[i][j]))
        .collect();
    table(out, &header, &rows)
}
