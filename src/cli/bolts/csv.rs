//! Sweep CSV (format in `docs/csv.md`, "Sweep CSV"): `# key = value` metadata lines, the
//! header `freq_hz,z_re_ohm,z_im_ohm`, one point per line. Errors name the file and line.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, bail};

use crate::impedance::{MAX_SWEEP_POINTS, SweepBuffer};

/// The first line of every sweep CSV.
pub const SWEEP_CSV_MAGIC: &str = "# hubwatch sweep v1";
/// The column header of every sweep CSV.
pub const SWEEP_CSV_HEADER: &str = "freq_hz,z_re_ohm,z_im_ohm";

/// Appends one sweep CSV (metadata, header, points) to `text`.
pub fn write_sweep_csv(text: &mut String, meta: &[(&str, String)], sweep: &SweepBuffer) {
    text.push_str(SWEEP_CSV_MAGIC);
    text.push('\n');
    for (k, v) in meta {
        let _ = writeln!(text, "# {k} = {v}");
    }
    text.push_str(SWEEP_CSV_HEADER);
    text.push('\n');
    for (f, z) in sweep.freq_hz().iter().zip(sweep.z_ohm()) {
        // `{}` prints the shortest representation that reads back to the same f64.
        let _ = writeln!(text, "{f},{},{}", z.re, z.im);
    }
}

/// A parsed sweep file.
#[derive(Debug, Clone)]
pub struct SweepFile {
    /// `# key = value` metadata in file order.
    pub meta: Vec<(String, String)>,
    /// The points.
    pub sweep: SweepBuffer,
}

impl SweepFile {
    /// A metadata value.
    #[must_use]
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.meta
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Parses sweep CSV text; `name` is used in error messages.
///
/// # Errors
/// A message naming the file and line: a missing header, a wrong field count, a number that
/// does not parse, or more than [`MAX_SWEEP_POINTS`] points.
pub fn parse_sweep_csv(name: &str, text: &str) -> anyhow::Result<SweepFile> {
    let mut meta = Vec::new();
    let mut sweep = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let mut header = false;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            if let Some((k, v)) = c.split_once('=') {
                meta.push((k.trim().to_string(), v.trim().to_string()));
            }
            continue;
        }
        if !header {
            if line != SWEEP_CSV_HEADER {
                bail!("{name} line {ln}: expected header `{SWEEP_CSV_HEADER}`, found `{line}`");
            }
            header = true;
            continue;
        }
        let mut it = line.split(',');
        let mut next = |what: &str| -> anyhow::Result<f64> {
            let s = it
                .next()
                .with_context(|| format!("{name} line {ln}: missing {what}"))?;
            s.trim()
                .parse::<f64>()
                .with_context(|| format!("{name} line {ln}: bad {what} `{}`", s.trim()))
        };
        let (f, re, im) = (next("freq_hz")?, next("z_re_ohm")?, next("z_im_ohm")?);
        if it.next().is_some() {
            bail!("{name} line {ln}: more than 3 fields");
        }
        sweep
            .push(f, re, im)
            .map_err(|e| anyhow::anyhow!("{name} line {ln}: {e}"))?;
    }
    if !header {
        bail!("{name}: no `{SWEEP_CSV_HEADER}` header");
    }
    Ok(SweepFile { meta, sweep })
}

/// Reads and parses one sweep file.
///
/// # Errors
/// When the file cannot be read or does not parse (see [`parse_sweep_csv`]).
pub fn read_sweep_csv(path: &Path) -> anyhow::Result<SweepFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse_sweep_csv(&path.display().to_string(), &text)
}
