//! The scale figure of docs/scale-out.md (`hubwatch fleet plot BENCH.json`): hub → fleet
//! latency p50/p99 of summaries and alarms, and bytes per second per hub, against the hub
//! count, with the targets drawn in. Rendering only, from [`ScalePoint`]s (the CLI
//! maps `fleet bench` rows onto them).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::tip::PlotError;
use super::{output_path, register_fonts};

/// One hub count's measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalePoint {
    /// Hubs.
    pub hubs: usize,
    /// Summary latency p50, ms.
    pub tip_p50_ms: f64,
    /// Summary latency p99, ms.
    pub tip_p99_ms: f64,
    /// Alarm latency p50, ms.
    pub alarm_p50_ms: f64,
    /// Alarm latency p99, ms.
    pub alarm_p99_ms: f64,
    /// Bytes per second per hub on the wire.
    pub bytes_per_s_per_hub: f64,
}

fn err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Draws `fleet-scale.png` into `dir`.
///
/// # Errors
/// No points, or directory or drawing failures.
pub fn scale(dir: &Path, pts: &[ScalePoint]) -> Result<PathBuf, PlotError> {
    if pts.is_empty() {
        return Err(PlotError::Draw("no bench rows to plot".into()));
    }
    register_fonts();
    let path = output_path(dir, "fleet-scale.png")?;
    draw(&path, pts)?;
    Ok(path)
}

fn draw(path: &Path, pts: &[ScalePoint]) -> Result<(), PlotError> {
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (left, right) = root.split_horizontally(640);
    let max_n = pts.iter().map(|p| p.hubs).max().unwrap_or(1).max(2) as f64 * 1.5;
    let x = (0.8f64..max_n).log_scale();
    let lat_max = pts
        .iter()
        .map(|p| p.tip_p99_ms.max(p.alarm_p99_ms))
        .fold(50.0f64, f64::max)
        * 2.0;
    let mut c = ChartBuilder::on(&left)
        .caption("hub → fleet latency", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x.clone(), (0.01f64..lat_max).log_scale())
        .map_err(err)?;
    c.configure_mesh()
        .x_label_formatter(&|x| format!("{x:.0}"))
        .x_desc("hubs")
        .y_desc("latency, ms")
        .draw()
        .map_err(err)?;
    type Pick = fn(&ScalePoint) -> f64;
    let series: [(&str, Pick, RGBColor); 4] = [
        ("summary p50", |p| p.tip_p50_ms, BLUE),
        ("summary p99", |p| p.tip_p99_ms, CYAN),
        ("alarm p50", |p| p.alarm_p50_ms, RED),
        ("alarm p99", |p| p.alarm_p99_ms, MAGENTA),
    ];
    for (label, pick, colour) in series {
        let line: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.hubs as f64, pick(p).max(0.01)))
            .collect();
        c.draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
        c.draw_series(line.iter().map(|p| Circle::new(*p, 4, colour.filled())))
            .map_err(err)?;
    }
    c.draw_series(LineSeries::new(
        [(0.8, 50.0), (max_n, 50.0)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?
    .label("alarm p99 target 50 ms")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    let b_max = pts
        .iter()
        .map(|p| p.bytes_per_s_per_hub)
        .fold(4000.0f64, f64::max)
        * 1.2;
    let mut b = ChartBuilder::on(&right)
        .caption("bytes per second per hub", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, 0f64..b_max)
        .map_err(err)?;
    b.configure_mesh()
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .x_desc("hubs")
        .y_desc("B/s per hub (router rx)")
        .draw()
        .map_err(err)?;
    let line: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p.hubs as f64, p.bytes_per_s_per_hub))
        .collect();
    b.draw_series(LineSeries::new(line.clone(), BLUE.stroke_width(2)))
        .map_err(err)?
        .label("measured")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
    b.draw_series(line.iter().map(|p| Circle::new(*p, 4, BLUE.filled())))
        .map_err(err)?;
    b.draw_series(LineSeries::new(
        [(0.8, 4000.0), (max_n, 4000.0)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?
    .label("target 4 kB/s")
    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    b.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_figure_is_a_png_of_its_size_and_empty_input_is_refused() {
        let dir = std::env::temp_dir().join(format!("hubwatch-plot-fleet-{}", std::process::id()));
        let p = |hubs, ms: f64, b| ScalePoint {
            hubs,
            tip_p50_ms: ms,
            tip_p99_ms: 4.0 * ms,
            alarm_p50_ms: ms,
            alarm_p99_ms: 5.0 * ms,
            bytes_per_s_per_hub: b,
        };
        let f = scale(
            &dir,
            &[p(1, 0.3, 2100.0), p(10, 0.6, 2000.0), p(100, 9.0, 2150.0)],
        )
        .expect("drawn");
        let bytes = std::fs::read(&f).expect("written");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24.
        assert_eq!(&bytes[16..24], &[0, 0, 4, 176, 0, 0, 1, 244]);
        assert!(scale(&dir, &[]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
