//! PNG figures of `hubwatch eval tip --plot DIR`.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use plotters::prelude::*;

use super::sensitivity::Bar;
use crate::plot::{output_path, register_fonts};
use crate::sim::tip_eval::CaseResult;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing: {e}")
}

/// True vs estimated deflection (dynamic band, mm) with the error trace below, like the
/// paper's Figure 10.
///
/// # Errors
/// Directory or drawing failures.
pub(super) fn trace(
    dir: &Path,
    name: &str,
    title: &str,
    r: &CaseResult,
) -> anyhow::Result<PathBuf> {
    register_fonts();
    let path = output_path(dir, name)?;
    draw_trace(&path, title, r)?;
    Ok(path)
}

fn draw_trace(path: &Path, title: &str, r: &CaseResult) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, (1400, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically(520);
    let t_end = r.t_s.last().copied().unwrap_or(1.0);
    let to_mm = |v: &f64| v * 1e3;
    let peak = r
        .truth_band_m
        .iter()
        .chain(&r.estimate_band_m)
        .fold(0.0f64, |m, v| m.max(v.abs()))
        * 1e3
        * 1.1;
    let mut chart = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 22))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, -peak..peak)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("tip deflection (mm)")
        .draw()
        .map_err(err)?;
    let series = |y: &[f64]| {
        r.t_s
            .iter()
            .zip(y)
            .map(|(t, v)| (*t, to_mm(v)))
            .collect::<Vec<_>>()
    };
    chart
        .draw_series(LineSeries::new(
            series(&r.truth_band_m),
            BLACK.stroke_width(2),
        ))
        .map_err(err)?
        .label("true")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(LineSeries::new(
            series(&r.estimate_band_m),
            RED.stroke_width(1),
        ))
        .map_err(err)?
        .label(format!(
            "estimate (peak {:+.2} %, NRMSE {:.2} %)",
            r.band.peak_pct, r.band.nrmse_pct
        ))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    let error: Vec<f64> = r
        .estimate_band_m
        .iter()
        .zip(&r.truth_band_m)
        .map(|(e, t)| e - t)
        .collect();
    let e_peak = error.iter().fold(0.0f64, |m, v| m.max(v.abs())) * 1e3 * 1.1;
    let mut chart = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, -e_peak.max(1e-9)..e_peak.max(1e-9))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("error (mm)")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(series(&error), BLUE))
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// FE frequency error vs element count, log–log, modes 1–4.
///
/// # Errors
/// Directory or drawing failures.
pub(super) fn convergence(dir: &Path, table: &[(usize, [f64; 4])]) -> anyhow::Result<PathBuf> {
    register_fonts();
    let path = output_path(dir, "fe-convergence.png")?;
    draw_convergence(&path, table)?;
    Ok(path)
}

fn draw_convergence(path: &Path, table: &[(usize, [f64; 4])]) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Consistent-mass Hermite FE vs Euler–Bernoulli: relative frequency error",
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((1.0f64..25.0).log_scale(), (1e-12f64..1.0).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("elements N")
        .y_desc("f_FE / f_exact − 1")
        .draw()
        .map_err(err)?;
    let colours = [RED, BLUE, GREEN, MAGENTA];
    for (mode, colour) in colours.into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = table
            .iter()
            .filter(|(_, e)| e[mode] > 1e-13)
            .map(|(n, e)| (*n as f64, e[mode]))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(format!("mode {}", mode + 1))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled())))
            .map_err(err)?;
    }
    let slope: Vec<(f64, f64)> = [2.0f64, 20.0]
        .iter()
        .map(|n| (*n, 1e-2 * (2.0 / n).powi(4)))
        .collect();
    chart
        .draw_series(LineSeries::new(slope, BLACK.stroke_width(1)))
        .map_err(err)?
        .label("slope −4 (O(h⁴))")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Tornado plot: change of the peak error from its baseline at −10 % / +10 % of each parameter.
///
/// # Errors
/// Directory or drawing failures.
pub(super) fn tornado(dir: &Path, sets: &[(String, Vec<Bar>)]) -> anyhow::Result<PathBuf> {
    register_fonts();
    let path = output_path(dir, "tip-sensitivity-tornado.png")?;
    draw_tornado(&path, sets)?;
    Ok(path)
}

fn draw_tornado(path: &Path, sets: &[(String, Vec<Bar>)]) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, (1200, 180 + 260 * sets.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((sets.len(), 1));
    for (panel, (filter, bars)) in panels.iter().zip(sets) {
        let span = bars
            .iter()
            .flat_map(|b| [(b.low - b.base).abs(), (b.high - b.base).abs()])
            .fold(0.1f64, f64::max)
            * 1.15;
        let n = bars.len();
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "{filter}: Δ peak error (points) for truth parameter −10 % (blue) / +10 % (red)"
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(130)
            .build_cartesian_2d(-span..span, 0.0..n as f64)
            .map_err(err)?;
        let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
        chart
            .configure_mesh()
            .y_labels(n * 2 + 1)
            .y_label_formatter(&|y| {
                let i = (*y - 0.5).round();
                if (y - 0.5 - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                    labels[n - 1 - i as usize].clone()
                } else {
                    String::new()
                }
            })
            .x_desc("Δ peak error (percentage points)")
            .draw()
            .map_err(err)?;
        for (i, b) in bars.iter().enumerate() {
            let y = (n - 1 - i) as f64;
            chart
                .draw_series([Rectangle::new(
                    [(0.0, y + 0.15), (b.low - b.base, y + 0.85)],
                    BLUE.mix(0.7).filled(),
                )])
                .map_err(err)?;
            chart
                .draw_series([Rectangle::new(
                    [(0.0, y + 0.15), (b.high - b.base, y + 0.85)],
                    RED.mix(0.5).filled(),
                )])
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
