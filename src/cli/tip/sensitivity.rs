//! `hubwatch eval tip --sensitivity`: the paper's planned V&V study, one parameter at a time.

use std::io::Write;

use super::eval::{Variant, run_timed};
use crate::kalman::FilterKind;
use crate::model::{Mismatch, Preset};
use crate::sim::tip::ExcitationKind;
use crate::sim::tip_eval::{Case, prepare};

/// Builds a one-parameter mismatch from a percentage.
type MismatchOf = fn(f64) -> Mismatch;

/// One tornado bar: parameter, peak error at −10 % and +10 %, baseline.
pub(crate) struct Bar {
    pub label: String,
    pub low: f64,
    pub high: f64,
    pub base: f64,
}

/// One-at-a-time ±10 % changes of the truth against the filter model (blade-1m, 0.79 m
/// sensor, chirp, 20-element FOH truth), for SSKF and offline GDM.
pub(super) fn sensitivity(
    out: &mut dyn Write,
    seed: u64,
) -> anyhow::Result<Vec<(String, Vec<Bar>)>> {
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
    for variant in [Variant::Sskf, Variant::GdmOffline, Variant::DmAkf] {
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
