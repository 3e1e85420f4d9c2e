//! Integration tests for the bolt path: the live entry points allocate nothing per sweep, the
//! shipped calibration classifies the CX-100 scenario and regenerates from its documented
//! command, and the bolt commands work end to end through the real binary.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};

mod alloc_support;
use alloc_support::allocations_during;

use hubwatch::bolts::{BoltClassifier, BoltStatusCode, Calibration, ClassifierConfig};
use hubwatch::impedance::{EstimatorConfig, MAX_SWEEP_POINTS, SweepBuffer};
use hubwatch::sim::bolts::hub::{HubScenario, HubScenarioConfig};

#[test]
fn counting_sees_an_allocation() {
    // The counter itself must work, or the zero below means nothing.
    alloc_support::assert_counter_sees_an_allocation();
}

#[test]
fn live_path_is_allocation_free_and_scenario_reads_right() {
    let cal = Calibration::default_shipped().unwrap();
    let mut clf = BoltClassifier::new(ClassifierConfig::default(), cal.clone()).unwrap();
    let gn = ClassifierConfig {
        estimator: EstimatorConfig {
            gauss_newton_passes: 1,
            ..EstimatorConfig::default()
        },
        ..ClassifierConfig::default()
    };
    let mut clf_gn = BoltClassifier::new(gn, cal).unwrap();
    let mut hub = HubScenario::new(HubScenarioConfig::default()).unwrap();
    let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let ids = hub.bolt_ids().to_vec();
    let mut wrong = 0;
    let (allocs, ()) = allocations_during(|| {
        for k in 0..40u32 {
            // 0, 6, …, 234 s: tight, bolt 4 loose, bolts 4 and 9 loose, retightened.
            let t_s = 6.0 * f64::from(k);
            for &id in &ids {
                let truth = hub.sweep_into(id, t_s, &mut buf).unwrap();
                let r = clf.classify(id, buf.freq_hz(), buf.z_ohm());
                let g = clf_gn.classify(id, buf.freq_hz(), buf.z_ohm());
                let expect = if truth.torque_ftlb <= 0.0 {
                    BoltStatusCode::Red
                } else if truth.torque_ftlb >= 25.0 {
                    BoltStatusCode::Green
                } else {
                    continue; // on a ramp
                };
                wrong += usize::from(r.status != expect) + usize::from(g.status != expect);
            }
        }
    });
    assert_eq!(
        allocs, 0,
        "allocations on the live path (simulate + classify, with and without Gauss-Newton)"
    );
    assert_eq!(wrong, 0);
}

/// A scratch directory removed on drop, even when the test fails.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("hubwatch-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `hubwatch ARGS` and returns stdout; panics with stderr on failure.
fn hubwatch(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "hubwatch {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn shipped_calibration_regenerates_from_its_documented_command() {
    // The commands as docs/bolts.md gives them, with the sweep directory and the output
    // moved into a scratch directory.
    let doc = std::fs::read_to_string(repo("docs/bolts.md")).unwrap();
    let line = |start: &str| -> Vec<String> {
        let l = doc
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("docs/bolts.md has no line starting `{start}`"));
        l.split_whitespace().skip(1).map(str::to_string).collect()
    };
    let simulate = line("hubwatch simulate bolts ");
    let calibrate = line("hubwatch calibrate --in /tmp/bolts-cal ");
    let dir = Scratch::new("bolts-regen");
    let sweeps = dir.0.join("bolts-cal").display().to_string();
    let out = dir.0.join("default.toml").display().to_string();
    let swap = |args: &[String]| -> Vec<String> {
        args.iter()
            .map(|a| match a.as_str() {
                "/tmp/bolts-cal" => sweeps.clone(),
                "calibration/default.toml" => out.clone(),
                _ => a.clone(),
            })
            .collect()
    };
    let run = |args: Vec<String>| hubwatch(&args.iter().map(String::as_str).collect::<Vec<_>>());
    run(swap(&simulate));
    run(swap(&calibrate));
    let made = std::fs::read_to_string(&out)
        .unwrap()
        .replace(&sweeps, "/tmp/bolts-cal");
    let shipped = std::fs::read_to_string(repo("calibration/default.toml")).unwrap();
    assert_eq!(
        made, shipped,
        "calibration/default.toml does not regenerate"
    );
}

#[test]
fn simulate_calibrate_classify_end_to_end() {
    let dir = Scratch::new("bolts-cli");
    let sweeps = dir.0.join("sweeps");
    let s = sweeps.display().to_string();
    let text = hubwatch(&["simulate", "bolts", "--seed", "3", "--out", &s]);
    assert!(text.starts_with("wrote 42 sweeps"), "{text}");
    let cal_path = dir.0.join("cal.toml");
    let c = cal_path.display().to_string();
    hubwatch(&["calibrate", "--in", &s, "--out", &c]);
    let cal = Calibration::from_toml(&std::fs::read_to_string(&cal_path).unwrap()).unwrap();
    // Seven washers at 4 % scatter: the slope within 10 % of the simulator's ≈ 0.0843 %/ft-lb
    // for ζ_e (0.963 × 0.0875 %), ample for 28 points.
    assert!(
        (cal.damping_per_ftlb / 0.000_843 - 1.0).abs() < 0.10,
        "{}",
        cal.damping_per_ftlb
    );
    let loose = sweeps.join("w00_t0_r0.csv").display().to_string();
    let tight = sweeps.join("w03_t20_r0.csv").display().to_string();
    let text = hubwatch(&["classify", "--calibration", &c, &loose, &tight]);
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[1].contains(" red "), "{text}");
    assert!(lines[2].contains(" green "), "{text}");
    // A bad file is named with its line.
    let bad = dir.0.join("bad.csv");
    std::fs::write(&bad, "freq_hz,z_re_ohm,z_im_ohm\n1,2,x\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .args(["classify", "--calibration", &c, &bad.display().to_string()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.csv:2: bad z_im_ohm `x`"), "{err}");
}
