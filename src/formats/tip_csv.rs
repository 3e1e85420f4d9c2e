//! The tip CSV formats (`docs/csv.md`, "Tip CSV"): the truth file `hubwatch simulate tip`
//! writes (`t_s,force_n,deflection_m,velocity_mps,accel_true_mps2,accel_mps2`), the estimate
//! file `hubwatch estimate` writes (`t_s,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags`),
//! and the reader of any CSV with an `accel_mps2` column (and optionally `t_s`).
//!
//! Lines starting with `#` and blank lines are comments. Errors name the file and the 1-based
//! line: `path:line: what was wrong`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::kalman::TipEstimate;
use crate::sim::tip::{TipSimConfig, TruthRecord};

/// Errors reading or writing a tip CSV.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TipCsvError {
    /// The file could not be read, created or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Only comments and blank lines.
    #[error("{}: no header line", path.display())]
    NoHeader {
        /// The file.
        path: PathBuf,
    },
    /// The header lacks a column the reader needs.
    #[error("{}: header has no {column} column", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A field of a needed column does not parse as a number.
    #[error("{}:{line}: field {column} = {text:?} is not a number", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Column name from the header.
        column: String,
        /// The field as written.
        text: String,
    },
    /// A line has a different field count than the header.
    #[error("{}:{line}: expected {expected} fields, found {found}", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Header field count.
        expected: usize,
        /// This line's field count.
        found: usize,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TipCsvError + '_ {
    move |source| TipCsvError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The comment line that opens a truth CSV: what generated it, from which parameters (truth
/// mesh, mismatch, force hold and oversampling included, so a run can be repeated).
#[must_use]
pub fn truth_comment(config: &TipSimConfig, rec: &TruthRecord) -> String {
    let m = &config.mismatch;
    let elements = config
        .truth_elements
        .map_or_else(|| "preset".to_string(), |n| n.to_string());
    format!(
        "# hubwatch simulate tip: preset={} excitation={} rate_hz={} seed={} channel={} sigma_v_mps2={:e} \
         truth_elements={elements} mismatch_e_pct={} mismatch_mass_pct={} mismatch_damping_pct={} \
         mismatch_accel_pos_pct={} hold={} oversample={}",
        config.preset,
        config.excitation,
        config.rate_hz,
        config.seed,
        config.channel,
        rec.sigma_v_mps2,
        m.e_pct,
        m.mass_pct,
        m.damping_pct,
        m.accel_pos_pct,
        match config.hold {
            crate::sim::tip::Hold::Zoh => "zoh",
            crate::sim::tip::Hold::Foh => "foh",
        },
        config.oversample
    )
}

/// Writes a truth record as a truth CSV.
///
/// # Errors
/// [`TipCsvError::Io`] naming the file.
pub fn write_truth_csv(
    path: &Path,
    config: &TipSimConfig,
    rec: &TruthRecord,
) -> Result<(), TipCsvError> {
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut w = std::io::BufWriter::new(file);
    let mut body = || -> std::io::Result<()> {
        writeln!(w, "{}", truth_comment(config, rec))?;
        writeln!(
            w,
            "t_s,force_n,deflection_m,velocity_mps,accel_true_mps2,accel_mps2"
        )?;
        for i in 0..rec.t_s.len() {
            writeln!(
                w,
                "{},{:e},{:e},{:e},{:e},{:e}",
                rec.t_s[i],
                rec.force_n[i],
                rec.deflection_m[i],
                rec.velocity_mps[i],
                rec.accel_true_mps2[i],
                rec.accel_mps2[i]
            )?;
        }
        w.flush()
    };
    body().map_err(io(path))
}

/// The columns replay and `estimate` read from a tip CSV, with the line of each sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AccelCsv {
    /// `accel_mps2`, one per data line.
    pub accel: Vec<f64>,
    /// `t_s`, when the file has the column.
    pub times: Option<Vec<f64>>,
    /// The 1-based line of each sample, for errors.
    pub lines: Vec<usize>,
}

/// Reads the `accel_mps2` column (and `t_s` if present) of a tip CSV.
///
/// # Errors
/// [`TipCsvError`] naming the file, and the line for a malformed one.
pub fn read_accel_csv(path: &Path) -> Result<(Vec<f64>, Option<Vec<f64>>), TipCsvError> {
    let c = read_accel_csv_lines(path)?;
    Ok((c.accel, c.times))
}

/// Reads a tip CSV keeping each sample's line (see [`parse_accel_csv`]).
///
/// # Errors
/// [`TipCsvError`] naming the file, and the line for a malformed one.
pub fn read_accel_csv_lines(path: &Path) -> Result<AccelCsv, TipCsvError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    parse_accel_csv(path, &text)
}

/// Parses tip CSV `text` (read from `path`, which names it in errors). Memory is bounded by
/// the text: one value (two with `t_s`) and one line number per line.
///
/// # Errors
/// [`TipCsvError`] naming the file, and the line for a malformed one.
pub fn parse_accel_csv(path: &Path, text: &str) -> Result<AccelCsv, TipCsvError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(TipCsvError::NoHeader {
            path: path.to_path_buf(),
        });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let Some(col_a) = names.iter().position(|n| *n == "accel_mps2") else {
        return Err(TipCsvError::MissingColumn {
            path: path.to_path_buf(),
            column: "accel_mps2",
        });
    };
    let col_t = names.iter().position(|n| *n == "t_s");
    let mut accel = Vec::new();
    let mut times = Vec::new();
    let mut at = Vec::new();
    for (i, line) in lines {
        // No per-line allocation: walk the fields once, parse only the columns we need.
        let (mut n_fields, mut a, mut t) = (0usize, None, None);
        for (c, field) in line.split(',').enumerate() {
            n_fields += 1;
            if c == col_a || Some(c) == col_t {
                let field = field.trim();
                let v = field.parse::<f64>().map_err(|_| TipCsvError::NotANumber {
                    path: path.to_path_buf(),
                    line: i + 1,
                    column: names[c].to_string(),
                    text: field.to_string(),
                })?;
                if c == col_a {
                    a = Some(v);
                } else {
                    t = Some(v);
                }
            }
        }
        if n_fields != names.len() {
            return Err(TipCsvError::FieldCount {
                path: path.to_path_buf(),
                line: i + 1,
                expected: names.len(),
                found: n_fields,
            });
        }
        accel.push(a.unwrap_or(f64::NAN));
        at.push(i + 1);
        if let Some(v) = t {
            times.push(v);
        }
    }
    Ok(AccelCsv {
        accel,
        times: col_t.map(|_| times),
        lines: at,
    })
}

/// One row of an estimate CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateRow {
    /// Sample time, s.
    pub t_s: f64,
    /// The estimate (or the prediction through a rejected sample).
    pub estimate: TipEstimate,
    /// Flags (`TipEstimate.flags` of the contract: bit 0 = sample rejected, predicted through).
    pub flags: u32,
}

/// Writes an estimate CSV: the comment line, the header, one row per sample.
///
/// # Errors
/// [`TipCsvError::Io`] naming the file.
pub fn write_estimate_csv(
    path: &Path,
    comment: &str,
    rows: &[EstimateRow],
) -> Result<(), TipCsvError> {
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut w = std::io::BufWriter::new(file);
    let mut body = || -> std::io::Result<()> {
        writeln!(w, "# {comment}")?;
        writeln!(
            w,
            "t_s,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags"
        )?;
        // ryu writes the shortest text that parses back to the same f64, several times faster
        // than `{:e}`; one reused line buffer keeps the loop allocation-free.
        let mut fmt = ryu::Buffer::new();
        let mut line = String::with_capacity(160);
        for r in rows {
            let e = &r.estimate;
            line.clear();
            for v in [
                r.t_s,
                e.deflection_m,
                e.velocity_mps,
                e.sigma_m,
                e.innovation_mps2,
            ] {
                line.push_str(fmt.format(v));
                line.push(',');
            }
            line.push_str(itoa(r.flags, &mut [0u8; 10]));
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        w.flush()
    };
    body().map_err(io(path))
}

/// Decimal text of `v` in `buf`, without allocating.
fn itoa(mut v: u32, buf: &mut [u8; 10]) -> &str {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    std::str::from_utf8(&buf[i..]).unwrap_or("0")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_comment_records_mesh_mismatch_hold_and_oversampling() {
        let config = TipSimConfig {
            truth_elements: Some(20),
            mismatch: crate::model::Mismatch {
                e_pct: 1.0,
                mass_pct: -2.0,
                ..Default::default()
            },
            hold: crate::sim::tip::Hold::Foh,
            oversample: 10,
            ..TipSimConfig::default()
        };
        let rec = TruthRecord {
            sigma_v_mps2: 0.5,
            ..Default::default()
        };
        let line = truth_comment(&config, &rec);
        for part in [
            "truth_elements=20",
            "mismatch_e_pct=1 ",
            "mismatch_mass_pct=-2 ",
            "mismatch_damping_pct=0 ",
            "mismatch_accel_pos_pct=0 ",
            "hold=foh",
            "oversample=10",
            "sigma_v_mps2=5e-1",
        ] {
            assert!(line.contains(part), "{part:?} not in {line}");
        }
        let plain = truth_comment(&TipSimConfig::default(), &rec);
        assert!(
            plain.contains("truth_elements=preset") && plain.contains("hold=zoh"),
            "{plain}"
        );
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("hubwatch-tipcsv-{}-{name}", std::process::id()))
    }

    #[test]
    fn a_malformed_line_is_an_error_naming_file_and_line() {
        let path = temp("bad.csv");
        std::fs::write(&path, "# comment\nt_s,accel_mps2\n0.0,1.5\n0.001,oops\n").unwrap();
        let msg = read_accel_csv(&path).unwrap_err().to_string();
        assert_eq!(
            msg,
            format!(
                "{}:4: field accel_mps2 = \"oops\" is not a number",
                path.display()
            )
        );
        std::fs::write(&path, "t_s,accel_mps2\n0.0\n").unwrap();
        let msg = read_accel_csv(&path).unwrap_err().to_string();
        assert_eq!(
            msg,
            format!("{}:2: expected 2 fields, found 1", path.display())
        );
        std::fs::write(&path, "t_s,force_n\n0.0,1.0\n").unwrap();
        let msg = read_accel_csv(&path).unwrap_err().to_string();
        assert_eq!(
            msg,
            format!("{}: header has no accel_mps2 column", path.display())
        );
        std::fs::write(&path, "# only a comment\n\n").unwrap();
        let msg = read_accel_csv(&path).unwrap_err().to_string();
        assert_eq!(msg, format!("{}: no header line", path.display()));
        std::fs::remove_file(&path).unwrap();
        assert!(
            read_accel_csv(&path)
                .unwrap_err()
                .to_string()
                .starts_with(&format!("{}: ", path.display()))
        );
    }

    #[test]
    fn estimate_rows_round_trip_exactly() {
        let path = temp("est.csv");
        let rows: Vec<EstimateRow> = (0..5)
            .map(|i| EstimateRow {
                t_s: i as f64 * 1e-3,
                estimate: TipEstimate {
                    deflection_m: 1.0 / (i as f64 + 3.0),
                    velocity_mps: -0.1 * i as f64,
                    sigma_m: 2e-4,
                    innovation_mps2: f64::MIN_POSITIVE * i as f64,
                    innovation_var: 1.0,
                },
                flags: [0, 1, 12, 0, 4_000_000_000][i],
            })
            .collect();
        write_estimate_csv(&path, "test", &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let body: Vec<&str> = text.lines().skip(2).collect();
        for (r, line) in rows.iter().zip(&body) {
            let f: Vec<&str> = line.split(',').collect();
            // ryu prints the shortest text that parses back to the same bits.
            assert_eq!(f[1].parse::<f64>().unwrap(), r.estimate.deflection_m);
            assert_eq!(f[4].parse::<f64>().unwrap(), r.estimate.innovation_mps2);
            assert_eq!(f[5].parse::<u32>().unwrap(), r.flags);
        }
        std::fs::remove_file(&path).unwrap();
    }
}
