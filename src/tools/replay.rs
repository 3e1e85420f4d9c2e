//! Replay's input: messages from a recording or CSV files, checked in full before the first
//! goes out, and the [`Schedule`] that spaces them at the original spacing divided by the
//! [`Speed`]. Publishing them is [`super::replayer`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::contract::{AccelSample, ImpedancePoint, SweepHeader, service};
use crate::formats::mcap::{Input, Recorded};
use crate::formats::sweep_csv::read_sweep_csv;
use crate::formats::tip_csv::{AccelCsv, read_accel_csv_lines};

use super::checks::{check_accel, check_sweep, check_sweep_for, service_id};
use super::error::ToolError;

/// Replay speed: `1` (original pacing), any factor `N` > 0, or `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Time is divided by this factor.
    Factor(f64),
    /// No pacing at all.
    Max,
}

impl std::fmt::Display for Speed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Speed::Factor(x) => write!(f, "{x}x"),
            Speed::Max => write!(f, "max"),
        }
    }
}

impl std::str::FromStr for Speed {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "max" {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 => Ok(Speed::Factor(f)),
            _ => Err(format!(
                "speed {s:?}: give a factor > 0 (1 = original pacing) or max"
            )),
        }
    }
}

/// When each message is due: `start + (t_orig − t0) / speed`, CLOCK_MONOTONIC ns, with every
/// gap between consecutive messages shortened to at most `max_gap_ns` (a 1e9-s gap in a file
/// must not make replay wait for ever). Ask in file order.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    start_ns: u64,
    speed: Speed,
    max_gap_ns: u64,
    last_orig_ns: u64,
    offset_ns: u64,
    /// Gaps shortened so far.
    pub shortened: u64,
}

impl Schedule {
    /// A schedule whose first message (original time `t0_orig_ns`) is due at `start_ns`.
    pub fn new(start_ns: u64, t0_orig_ns: u64, speed: Speed, max_gap_s: f64) -> Self {
        Schedule {
            start_ns,
            speed,
            // `as` saturates: an infinite limit is no limit.
            max_gap_ns: (max_gap_s.max(0.0) * 1e9) as u64,
            last_orig_ns: t0_orig_ns,
            offset_ns: 0,
            shortened: 0,
        }
    }

    /// The due time of the next message, recorded at `t_orig_ns` (`None` at `max` speed: at
    /// once). A stamp before the previous one is due with it.
    pub fn due_ns(&mut self, t_orig_ns: u64) -> Option<u64> {
        let gap = t_orig_ns.saturating_sub(self.last_orig_ns);
        if gap > self.max_gap_ns {
            self.shortened += 1;
        }
        self.offset_ns = self.offset_ns.saturating_add(gap.min(self.max_gap_ns));
        self.last_orig_ns = self.last_orig_ns.max(t_orig_ns);
        match self.speed {
            Speed::Max => None,
            // `as` saturates: a huge offset is due at the end of time, never wraps.
            Speed::Factor(f) => Some(
                self.start_ns
                    .saturating_add((self.offset_ns as f64 / f) as u64),
            ),
        }
    }
}

/// What replay checks in every message before the first goes out, and what it does with a
/// bad one.
#[derive(Debug, Clone, Copy)]
pub struct Checks {
    /// Largest plausible |acceleration|, m/s².
    pub max_accel_mps2: f64,
    /// Leave bad messages out (counted) instead of refusing the input.
    pub skip_bad: bool,
}

/// Checked messages and how many bad ones were left out.
#[derive(Debug, Clone, Default)]
pub struct Checked {
    /// The messages to publish, in order.
    pub items: Vec<Recorded>,
    /// Bad messages left out (`--skip-bad`).
    pub skipped: u64,
}

impl Checked {
    fn take(&mut self, checks: Checks, r: Result<Recorded, String>) -> Result<(), ToolError> {
        match r {
            Ok(r) => self.items.push(r),
            Err(_) if checks.skip_bad => self.skipped += 1,
            Err(e) => {
                return Err(ToolError::Input(format!(
                    "{e} (`--skip-bad` leaves such messages out, counted)"
                )));
            }
        }
        Ok(())
    }
}

/// Accel messages from a tip CSV: `accel_mps2`, and `t_s` when the file has it (otherwise
/// spaced by 1/`rate_hz`). Every sample is checked (time ≥ 0 and never going back, finite
/// acceleration within the limit); `seq` counts the samples kept from 0; `path` names the file
/// and each error its line.
///
/// # Errors
/// The first bad sample, `path:line: what`, unless `checks.skip_bad`.
pub fn accel_items(
    path: &str,
    csv: &AccelCsv,
    sensor_id: u32,
    rate_hz: f64,
    checks: Checks,
) -> Result<Checked, ToolError> {
    let name = service::accel(sensor_id);
    let mut out = Checked {
        items: Vec::with_capacity(csv.accel.len()),
        skipped: 0,
    };
    let mut last_t = 0.0f64;
    for (k, &a) in csv.accel.iter().enumerate() {
        let line = csv.lines.get(k).copied().unwrap_or(k + 1);
        let t_s = csv.times.as_ref().map_or(k as f64 / rate_hz, |t| {
            t.get(k).copied().unwrap_or(f64::NAN)
        });
        let seq = out.items.len() as u64;
        let r = if !(t_s.is_finite() && t_s >= 0.0) {
            Err(format!("{path}:{line}: t_s = {t_s} is not a time ≥ 0"))
        } else if t_s < last_t {
            Err(format!(
                "{path}:{line}: t_s = {t_s} goes back from {last_t}"
            ))
        } else if !(a.is_finite() && a.abs() <= checks.max_accel_mps2) {
            let m = checks.max_accel_mps2;
            Err(format!("{path}:{line}: accel_mps2 = {a} (limit ±{m})"))
        } else {
            last_t = t_s;
            let t_ns = (t_s * 1e9).round() as u64;
            Ok(Recorded {
                service: name.clone(),
                t_orig_ns: t_ns,
                position: format!("line {line}"),
                input: Input::Accel(AccelSample {
                    seq,
                    t_acq_ns: t_ns,
                    accel_mps2: a,
                    sensor_id,
                    flags: 0,
                }),
            })
        };
        out.take(checks, r)?;
    }
    Ok(out)
}

/// The sweeps of several CSV files, one sweep each, as messages: the `n`-th sweep of a bolt
/// gets `seq` n and is due `n × period_s` after the first.
///
/// Each entry is (file name, bolt id, excitation V, the sweep's points).
///
/// # Errors
/// A sweep that fails [`check_sweep`], naming its file.
pub fn sweep_items(
    files: &[(String, u32, f64, Vec<ImpedancePoint>)],
    period_s: f64,
) -> Result<Vec<Recorded>, ToolError> {
    let mut per_bolt: BTreeMap<u32, u64> = BTreeMap::new();
    let mut items = Vec::with_capacity(files.len());
    for (path, bolt, exc, pts) in files {
        let seq = per_bolt.entry(*bolt).or_insert(0);
        let t_ns = (*seq as f64 * period_s * 1e9) as u64;
        let h = SweepHeader {
            seq: *seq,
            t_acq_ns: t_ns,
            bolt_id: *bolt,
            n_points: pts.len() as u32,
            f_start_hz: pts.first().map_or(0.0, |p| p.freq_hz),
            f_stop_hz: pts.last().map_or(0.0, |p| p.freq_hz),
            excitation_v: *exc,
            flags: 0,
            _reserved: 0,
        };
        check_sweep(&h, pts).map_err(|e| ToolError::Input(format!("{path}: {e}")))?;
        *seq += 1;
        items.push(Recorded {
            service: service::impedance(*bolt),
            t_orig_ns: t_ns,
            position: "sweep 1".into(),
            input: Input::Sweep(h, pts.clone()),
        });
    }
    Ok(items)
}

/// The messages of a tip CSV (`accel_mps2`, optional `t_s`) and of sweep CSVs (one sweep
/// each, `# bolt_id = N` required, `# excitation_v` optional), merged in time order.
///
/// # Errors
/// An unreadable or malformed file, naming the file and line; a bad time or sweep.
pub fn csv_items(
    tip_csv: Option<&Path>,
    sweep_csvs: &[PathBuf],
    sensor_id: u32,
    rate_hz: f64,
    sweep_period_s: f64,
    checks: Checks,
) -> Result<Checked, ToolError> {
    let mut out = Checked::default();
    if let Some(p) = tip_csv {
        let csv = read_accel_csv_lines(p)?;
        out = accel_items(&p.display().to_string(), &csv, sensor_id, rate_hz, checks)?;
    }
    let mut sweeps = Vec::with_capacity(sweep_csvs.len());
    for p in sweep_csvs {
        let f = read_sweep_csv(p)?;
        let bolt = f
            .meta("bolt_id")
            .and_then(|v| v.parse::<u32>().ok())
            .ok_or_else(|| {
                ToolError::Input(format!("{}: no valid '# bolt_id = N' line", p.display()))
            })?;
        let exc = f
            .meta("excitation_v")
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(1.0);
        let pts: Vec<ImpedancePoint> = (f.sweep.freq_hz().iter().zip(f.sweep.z_ohm()))
            .map(|(&freq_hz, z)| ImpedancePoint {
                freq_hz,
                z_re_ohm: z.re,
                z_im_ohm: z.im,
            })
            .collect();
        sweeps.push((p.display().to_string(), bolt, exc, pts));
    }
    out.items.extend(sweep_items(&sweeps, sweep_period_s)?);
    merge_by_time(&mut out.items);
    Ok(out)
}

/// Merges messages of several inputs (a tip CSV and sweep CSVs) into one stream in time order;
/// messages with equal times keep their input order, and each input is already in order
/// (checked), so no input is re-sorted.
pub fn merge_by_time(items: &mut [Recorded]) {
    items.sort_by_key(|r| r.t_orig_ns);
}

/// Checks every message of a recording before any is published: accel samples by
/// [`check_accel`] (finite, within the limit, the service's sensor id), sweeps by
/// [`check_sweep_for`] (well formed, the service's bolt id), and per service `seq` strictly
/// increasing and `t_acq_ns` never going back. `file` names the recording in errors, with each
/// message's position.
///
/// # Errors
/// The first bad message, `file: message K on SERVICE: why`, unless `checks.skip_bad`.
pub fn check_inputs(
    file: &str,
    items: Vec<Recorded>,
    checks: Checks,
) -> Result<Checked, ToolError> {
    let mut out = Checked {
        items: Vec::with_capacity(items.len()),
        skipped: 0,
    };
    let mut last: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    for r in items {
        let id = service_id(&r.service);
        let (seq, t, why) = match &r.input {
            Input::Accel(s) => (s.seq, s.t_acq_ns, check_accel(s, id, checks.max_accel_mps2)),
            Input::Sweep(h, pts) => (
                h.seq,
                h.t_acq_ns,
                check_sweep_for(h, pts, id).map_err(|e| format!("bad sweep: {e}")),
            ),
        };
        let why = why.and_then(|()| match last.get(&r.service) {
            Some(&(s0, _)) if seq <= s0 => Err(format!("seq {seq} does not follow {s0}")),
            Some(&(_, t0)) if t < t0 => Err(format!("t_acq_ns {t} goes back from {t0}")),
            _ => Ok(()),
        });
        if why.is_ok() {
            last.insert(r.service.clone(), (seq, t));
        }
        let why = why.map_err(|e| format!("{file}: {} on {}: {e}", r.position, r.service));
        out.take(checks, why.map(|()| r))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schedule_divides_original_spacing_by_the_speed_and_bounds_gaps() {
        let mut s = Schedule::new(1_000, 500, Speed::Factor(4.0), f64::INFINITY);
        assert_eq!(s.due_ns(500), Some(1_000));
        assert_eq!(s.due_ns(4_500), Some(2_000));
        // A stamp before the previous one is due with it, never before.
        assert_eq!(s.due_ns(0), Some(2_000));
        // A gap beyond u64 saturates instead of wrapping.
        let mut slow = Schedule::new(u64::MAX - 10, 0, Speed::Factor(1e-9), f64::INFINITY);
        assert_eq!(slow.due_ns(u64::MAX), Some(u64::MAX));
        assert_eq!(Schedule::new(0, 0, Speed::Max, 5.0).due_ns(123), None);
        // A 1e9-s gap at speed 1 waits max_gap_s = 2 s, and is counted.
        let mut g = Schedule::new(0, 0, Speed::Factor(1.0), 2.0);
        assert_eq!(g.due_ns(1_000_000_000), Some(1_000_000_000));
        assert_eq!(
            g.due_ns(1_000_000_000 + 1_000_000_000_000_000_000),
            Some(3_000_000_000)
        );
        assert_eq!(
            g.due_ns(1_000_000_000 + 1_000_000_000_000_000_000 + 7),
            Some(3_000_000_007)
        );
        assert_eq!(g.shortened, 1);
    }

    #[test]
    fn speed_parses_factors_and_max() {
        assert_eq!("max".parse::<Speed>(), Ok(Speed::Max));
        assert_eq!("2.5".parse::<Speed>(), Ok(Speed::Factor(2.5)));
        assert!("0".parse::<Speed>().is_err());
        assert!("nan".parse::<Speed>().is_err());
        assert_eq!(Speed::Factor(1.0).to_string(), "1x");
    }

    const CHECKS: Checks = Checks {
        max_accel_mps2: 2000.0,
        skip_bad: false,
    };

    fn csv(accel: &[f64], times: Option<&[f64]>) -> AccelCsv {
        AccelCsv {
            accel: accel.to_vec(),
            times: times.map(<[f64]>::to_vec),
            lines: (0..accel.len()).map(|k| k + 2).collect(),
        }
    }

    #[test]
    fn csv_times_are_checked_and_seq_counts_from_zero() {
        let c = accel_items("t.csv", &csv(&[1.0, 2.0], None), 3, 1000.0, CHECKS).unwrap();
        assert_eq!(c.items[1].t_orig_ns, 1_000_000);
        assert_eq!(c.items[1].service, "hubwatch/accel/3");
        let Input::Accel(s) = c.items[1].input else {
            panic!()
        };
        assert_eq!((s.seq, s.sensor_id, s.accel_mps2), (1, 3, 2.0));
        let e = accel_items(
            "t.csv",
            &csv(&[1.0, 2.0], Some(&[0.0, -1.0])),
            0,
            1.0,
            CHECKS,
        );
        assert!(
            e.unwrap_err()
                .to_string()
                .starts_with("t.csv:3: t_s = -1 is not a time ≥ 0")
        );
    }

    #[test]
    fn time_going_back_nan_and_huge_samples_are_refused_by_line_or_skipped_and_counted() {
        let c = csv(
            &[1.0, 2.0, 3.0, f64::NAN, 1e308, 4.0],
            Some(&[0.0, 0.2, 0.1, 0.3, 0.4, 0.5]),
        );
        let e = accel_items("t.csv", &c, 0, 1.0, CHECKS)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "t.csv:4: t_s = 0.1 goes back from 0.2 (`--skip-bad` leaves such messages out, counted)"
        );
        let skip = Checks {
            skip_bad: true,
            ..CHECKS
        };
        let k = accel_items("t.csv", &c, 0, 1.0, skip).unwrap();
        assert_eq!(k.skipped, 3);
        let kept: Vec<(u64, f64)> = k
            .items
            .iter()
            .map(|r| match r.input {
                Input::Accel(s) => (s.seq, s.accel_mps2),
                Input::Sweep(..) => panic!(),
            })
            .collect();
        // Kept in file order, never re-sorted, seq contiguous.
        assert_eq!(kept, vec![(0, 1.0), (1, 2.0), (2, 4.0)]);
    }

    #[test]
    fn recording_checks_name_the_message_for_ids_values_and_seq() {
        let at = |k: u64, seq: u64, a: f64, id: u32| Recorded {
            service: "hubwatch/accel/0".into(),
            t_orig_ns: k,
            position: format!("message {k}"),
            input: Input::Accel(AccelSample {
                seq,
                t_acq_ns: k,
                accel_mps2: a,
                sensor_id: id,
                flags: 0,
            }),
        };
        let ok = vec![at(1, 0, 1.0, 0), at(2, 1, 1.0, 0)];
        assert_eq!(check_inputs("r.mcap", ok, CHECKS).unwrap().items.len(), 2);
        for (bad, want) in [
            (
                at(3, 2, f64::NAN, 0),
                "message 3 on hubwatch/accel/0: accel_mps2 = NaN",
            ),
            (
                at(3, 2, 1e308, 0),
                "message 3 on hubwatch/accel/0: accel_mps2 = 1000000",
            ),
            (
                at(3, 2, 1.0, 7),
                "message 3 on hubwatch/accel/0: sensor_id 7",
            ),
            (
                at(3, 1, 1.0, 0),
                "message 3 on hubwatch/accel/0: seq 1 does not follow 1",
            ),
        ] {
            let items = vec![at(1, 0, 1.0, 0), at(2, 1, 1.0, 0), bad];
            let e = check_inputs("r.mcap", items.clone(), CHECKS)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("r.mcap: {want}")), "{e}");
            let skip = Checks {
                skip_bad: true,
                ..CHECKS
            };
            let k = check_inputs("r.mcap", items, skip).unwrap();
            assert_eq!((k.items.len(), k.skipped), (2, 1));
        }
    }

    #[test]
    fn every_csv_corpus_file_gives_its_error() {
        use crate::formats::props::{corpus, expected};
        use crate::formats::sweep_csv::parse_sweep_csv;
        use crate::formats::tip_csv::parse_accel_csv;
        let cases = expected("csv");
        let files = std::fs::read_dir(corpus("csv")).unwrap().count();
        assert_eq!(cases.len() + 1, files, "a case without its expected error");
        for (file, want) in cases {
            let text = std::fs::read_to_string(corpus("csv").join(&file)).unwrap();
            let got = if file.starts_with("sweep") {
                parse_sweep_csv(&file, &text)
                    .map(|f| format!("ok: {} points", f.sweep.freq_hz().len()))
                    .map_err(|e| e.to_string())
            } else {
                parse_accel_csv(Path::new(&file), &text)
                    .map_err(|e| e.to_string())
                    .and_then(|c| {
                        accel_items(&file, &c, 0, 1000.0, CHECKS).map_err(|e| e.to_string())
                    })
                    .map(|c| format!("ok: {} samples", c.items.len()))
            };
            let got = got.unwrap_or_else(|e| e);
            assert!(got.starts_with(&want), "{file}: got\n{got}\nwant\n{want}");
        }
    }
}
