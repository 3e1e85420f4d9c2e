//! Issue 11 #3: one huge finite sample must not poison the tip filter. A sample beyond the
//! accelerometer's full scale is refused (counted invalid with its reason, never fed to the
//! filter); a state that blows up anyway (full scale set absurdly high) trips the state guard:
//! reset, counted, flagged `TIP_FLAG_RESET | TIP_FLAG_GUARD`. Clean input afterwards gives
//! finite estimates that rejoin a run that never saw the bad samples. Checked through the
//! estimator core and through `hubwatch estimate` on a CSV.

use std::path::PathBuf;
use std::process::Command;

use hubwatch::contract::{AccelSample, TIP_FLAG_GAP, TIP_FLAG_GUARD, TIP_FLAG_RESET};
use hubwatch::kalman::{self, KalmanError, TipFilterConfig};
use hubwatch::services::estimator::{EstimatorCore, EstimatorSetup, Invalid, Outcome};
use hubwatch::sim::tip::{ExcitationKind, TipSimConfig, simulate};

const RATE_HZ: f64 = 1000.0;
const T0_NS: u64 = 1_000_000_000;
/// Where the two bad samples go (1 s into an 8 s chirp).
const BAD: usize = 1000;

fn accel() -> Vec<f64> {
    let cfg = TipSimConfig {
        excitation: ExcitationKind::Chirp,
        rate_hz: RATE_HZ,
        seconds: 8.0,
        seed: 5,
        ..TipSimConfig::default()
    };
    simulate(&cfg).unwrap().accel_mps2
}

fn filter_config(full_scale_mps2: f64) -> TipFilterConfig {
    TipFilterConfig {
        rate_hz: RATE_HZ,
        full_scale_mps2,
        ..TipFilterConfig::default()
    }
}

/// Every sample through a fresh core, in order, one slot each.
fn run_core(samples: &[f64], fcfg: &TipFilterConfig) -> Vec<Outcome> {
    let setup = EstimatorSetup {
        sensor_id: 0,
        rate_hz: RATE_HZ,
        stale_after_ns: 500_000_000,
    };
    let mut core = EstimatorCore::new(setup, kalman::build(fcfg).unwrap(), T0_NS);
    let dt_ns = (1e9 / RATE_HZ) as u64;
    let outs: Vec<Outcome> = samples
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let t = T0_NS + i as u64 * dt_ns;
            let s = AccelSample {
                seq: i as u64,
                t_acq_ns: t,
                accel_mps2: a,
                sensor_id: 0,
                flags: 0,
            };
            core.on_sample(&s, 1, t)
        })
        .collect();
    let c = core.counters();
    assert_eq!(c.received, samples.len() as u64);
    assert_eq!(c.published + c.invalid, c.received);
    outs
}

fn deflection(o: &Outcome) -> Option<f64> {
    match o {
        Outcome::Estimate(e) => Some(e.deflection_m),
        Outcome::Invalid(_) => None,
    }
}

/// The largest |difference| to the clean run over the last 2 s, relative to the clean run's
/// peak over the same stretch.
fn rejoined(outs: &[Outcome], clean: &[Outcome]) -> f64 {
    let tail = outs.len() - 2 * RATE_HZ as usize;
    let (mut diff, mut peak) = (0.0f64, 0.0f64);
    for (o, c) in outs[tail..].iter().zip(&clean[tail..]) {
        let (d, c) = (deflection(o).unwrap(), deflection(c).unwrap());
        diff = diff.max((d - c).abs());
        peak = peak.max(c.abs());
    }
    diff / peak
}

#[test]
fn samples_beyond_full_scale_are_refused_with_their_reason() {
    let clean_in = accel();
    let mut bad_in = clean_in.clone();
    bad_in[BAD] = 1e308;
    bad_in[BAD + 1] = -1e200;
    let fcfg = filter_config(2000.0);
    let clean = run_core(&clean_in, &fcfg);
    let outs = run_core(&bad_in, &fcfg);
    for (k, v) in [(BAD, 1e308), (BAD + 1, -1e200)] {
        assert_eq!(
            outs[k],
            Outcome::Invalid(Invalid::Filter(KalmanError::OutOfRange {
                value: v,
                full_scale: 2000.0
            })),
            "sample {k}"
        );
    }
    let est = |k: usize| match outs[k] {
        Outcome::Estimate(e) => e,
        o => panic!("sample {k}: {o:?}"),
    };
    // Predicted through like a missing sample: a gap, no reset.
    assert_eq!(est(BAD + 2).flags, TIP_FLAG_GAP);
    for k in (0..outs.len()).filter(|&k| k != BAD && k != BAD + 1) {
        let e = est(k);
        assert!(
            e.deflection_m.is_finite() && e.deflection_m.abs() < 0.1,
            "sample {k}: {e:?}"
        );
    }
    // Two samples predicted instead of measured: the estimate rejoins the clean run.
    let off = rejoined(&outs, &clean);
    assert!(
        off < 1e-3,
        "last 2 s differ from the clean run by {off:e} of its peak"
    );
}

#[test]
fn a_blown_up_state_is_reset_counted_flagged_and_recovers() {
    let clean_in = accel();
    let mut bad_in = clean_in.clone();
    bad_in[BAD] = 1e200;
    // Full scale too high to stop it: the state guard must.
    let fcfg = filter_config(1e300);
    let clean = run_core(&clean_in, &fcfg);
    let outs = run_core(&bad_in, &fcfg);
    let tripped: Vec<usize> = (0..outs.len())
        .filter(|&k| {
            matches!(
                outs[k],
                Outcome::Invalid(Invalid::Filter(KalmanError::StateGuard { .. }))
            )
        })
        .collect();
    // The bad sample's own estimate already is ~1e200 m: the guard trips on it, once.
    assert_eq!(tripped, vec![BAD]);
    let Outcome::Estimate(next) = outs[BAD + 1] else {
        panic!("sample {}: {:?}", BAD + 1, outs[BAD + 1]);
    };
    assert_eq!(next.flags, TIP_FLAG_GAP | TIP_FLAG_RESET | TIP_FLAG_GUARD);
    let later_flags: Vec<u32> = outs[BAD + 2..]
        .iter()
        .map(|o| match o {
            Outcome::Estimate(e) => e.flags,
            o => panic!("{o:?}"),
        })
        .collect();
    assert!(later_flags.iter().all(|&f| f == 0));
    for (k, o) in outs.iter().enumerate().filter(|(k, _)| *k != BAD) {
        let d = deflection(o).unwrap();
        assert!(d.is_finite() && d.abs() < 0.1, "sample {k}: {d}");
    }
    // From its initial state, the filter converges back onto the clean run.
    let off = rejoined(&outs, &clean);
    assert!(
        off < 1e-2,
        "last 2 s differ from the clean run by {off:e} of its peak"
    );
}

struct TempFiles(Vec<PathBuf>);

impl Drop for TempFiles {
    fn drop(&mut self) {
        for p in &self.0 {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// `hubwatch estimate` on a CSV; returns the (deflection, flags) rows and the report line.
fn estimate_csv(
    input: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> (Vec<(f64, u32)>, String) {
    let run = Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .args(["estimate", "--rate-hz", "1000", "--in"])
        .arg(input)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(out).unwrap();
    let rows = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].parse().unwrap(), f[5].parse().unwrap())
        })
        .collect();
    (rows, String::from_utf8_lossy(&run.stdout).into_owned())
}

#[test]
fn estimate_on_a_csv_refuses_huge_samples_and_recovers() {
    let dir = std::env::temp_dir();
    let pid = std::process::id();
    let input = dir.join(format!("hubwatch-guard-{pid}-in.csv"));
    let out = dir.join(format!("hubwatch-guard-{pid}-out.csv"));
    let _files = TempFiles(vec![input.clone(), out.clone()]);
    let mut csv = String::from("t_s,accel_mps2\n");
    for (i, a) in accel().iter().enumerate() {
        let a = match i {
            BAD => "1e308".to_string(),
            k if k == BAD + 1 => "1e200".to_string(),
            _ => format!("{a:e}"),
        };
        csv.push_str(&format!("{},{a}\n", i as f64 / RATE_HZ));
    }
    std::fs::write(&input, csv).unwrap();

    let (rows, report) = estimate_csv(&input, &out, &[]);
    assert!(
        report.contains("8000 samples (2 rejected, 2 beyond full scale, 0 guard resets)"),
        "{report}"
    );
    assert_eq!((rows[BAD].1, rows[BAD + 1].1), (TIP_FLAG_GAP, TIP_FLAG_GAP));
    assert_eq!(rows.iter().filter(|r| r.1 != 0).count(), 2);
    assert!(rows.iter().all(|r| r.0.is_finite() && r.0.abs() < 0.1));

    // With the full scale out of the way, 1e200 reaches the filter and the guard resets it.
    let (rows, report) = estimate_csv(&input, &out, &["--full-scale-mps2", "1e300"]);
    assert!(
        report.contains("(1 rejected, 1 beyond full scale, 1 guard resets)"),
        "{report}"
    );
    assert_eq!(rows[BAD].1, TIP_FLAG_GAP);
    assert_eq!(
        rows[BAD + 1].1,
        TIP_FLAG_GAP | TIP_FLAG_RESET | TIP_FLAG_GUARD
    );
    assert!(rows.iter().all(|r| r.0.is_finite() && r.0.abs() < 0.1));
}
