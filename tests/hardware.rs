//! Hardware publishers: the Python example (`examples/python/`) against the real binaries.
//!
//! These tests need a Python with `iceoryx2==0.10.0`: `$HUBWATCH_PYTHON`, else `.venv/bin/python`
//! in the crate root (`python3 -m venv .venv && .venv/bin/pip install iceoryx2==0.10.0`). Without
//! one they print why and pass, unless `HUBWATCH_REQUIRE_PYTHON=1` (set in CI), where they fail.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{ChildGuard, TestPrefix, wait_until};
use hubwatch::contract::{ImpedancePoint, Qos, SweepHeader, TipEstimate, service};
use hubwatch::transport::{SliceSubscriber, Subscriber, create_node, service_exists};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A Python that imports iceoryx2 0.10.0, or None (with the reason printed).
fn python() -> Option<PathBuf> {
    let candidate = std::env::var_os("HUBWATCH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(ROOT).join(".venv/bin/python"));
    let ok = Command::new(&candidate)
        .args([
            "-c",
            "import importlib.metadata as m, iceoryx2; assert m.version('iceoryx2') == '0.10.0'",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(candidate);
    }
    let why = format!(
        "no Python with iceoryx2==0.10.0 at {} (set HUBWATCH_PYTHON or run \
         `python3 -m venv .venv && .venv/bin/pip install iceoryx2==0.10.0`)",
        candidate.display()
    );
    if std::env::var("HUBWATCH_REQUIRE_PYTHON").is_ok_and(|v| v == "1") {
        panic!("{why}");
    }
    eprintln!("SKIPPED: {why}");
    None
}

fn example(name: &str) -> PathBuf {
    Path::new(ROOT).join("examples/python").join(name)
}

fn hubwatch(prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch"));
    c.args(args)
        .env("HUBWATCH_PREFIX", prefix)
        .env_remove("HUBWATCH_CONFIG");
    c
}

fn scratch(p: &TestPrefix) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hubwatch-hw-{}", p.prefix));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A deterministic tip CSV of `n` samples: a decaying 6 Hz swing plus a fixed pseudo-noise.
fn write_tip_csv(path: &Path, n: usize, rate_hz: f64) {
    let mut s = String::from("# test input\nt_s,accel_mps2\n");
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    for k in 0..n {
        let t = k as f64 / rate_hz;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let noise = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let a = 3.0 * (2.0 * std::f64::consts::PI * 6.0 * t).sin() * (-t).exp() + noise;
        s.push_str(&format!("{t},{a:e}\n"));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn python_ctypes_structs_match_the_contract() {
    let Some(py) = python() else { return };
    let out = Command::new(&py)
        .arg(example("layout.py"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ours: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = hubwatch("x", &["contract", "--json"]).output().unwrap();
    assert!(c.status.success());
    let contract: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    let ours = ours.as_array().unwrap();
    assert_eq!(ours.len(), 3, "AccelSample, SweepHeader, ImpedancePoint");
    for py_t in ours {
        let name = py_t["rust_name"].as_str().unwrap();
        let layout = contract["layouts"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["rust_name"] == name)
            .unwrap_or_else(|| panic!("{name} not in the contract"));
        let rust_fields: Vec<(String, u64, u64)> = layout["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                (
                    f["name"].as_str().unwrap().to_string(),
                    f["offset"].as_u64().unwrap(),
                    f["size"].as_u64().unwrap(),
                )
            })
            .collect();
        let py_fields: Vec<(String, u64, u64)> = py_t["fields"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                (
                    f["name"].as_str().unwrap().to_string(),
                    f["offset"].as_u64().unwrap(),
                    f["size"].as_u64().unwrap(),
                )
            })
            .collect();
        assert_eq!(py_fields, rust_fields, "{name}: fields, offsets, sizes");
        // Type name, size and alignment as the services declare them.
        let tn = py_t["type_name"].as_str().unwrap();
        let info = contract["services"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|s| [&s["payload"], &s["user_header"]])
            .find(|t| t["type_name"] == tn)
            .unwrap_or_else(|| panic!("type name {tn} not used by any service"));
        assert_eq!(py_t["size"], info["size"], "{name} size");
        assert_eq!(py_t["align"], info["align"], "{name} align");
    }
}

#[test]
fn python_publisher_feeds_the_estimator_and_matches_offline_estimate() {
    let Some(py) = python() else { return };
    const N: usize = 1500;
    const RATE: f64 = 1000.0;
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, N, RATE);
    let cfg = dir.join("cfg.toml");
    // [tip] is spelled out: a file without it gets the serde defaults (sigma_v 0.6), not the
    // embedded hubwatch.toml's values.
    std::fs::write(
        &cfg,
        "[stream]\naccel_rate_hz = 1000.0\nbuffer_s = 1.0\n\n[tip]\npreset = \"blade-1m-tip\"\n\
         filter = \"sskf\"\nsigma_u_n = 1.0\nsigma_v_mps2 = 2.0\n",
    )
    .unwrap();

    // Our own subscriber on hubwatch/tip, connected before anything is published.
    let node = create_node(&p.prefix, "test").unwrap();
    let tip =
        Subscriber::<TipEstimate>::open(&node, service::TIP, &Qos::tip(RATE, 1.0), false).unwrap();
    let est = ChildGuard::spawn(
        "estimator",
        Command::new(env!("CARGO_BIN_EXE_hubwatch-estimator"))
            .args(["--config", cfg.to_str().unwrap(), "--prefix", &p.prefix])
            .args(["--wait", "block"])
            .env_remove("HUBWATCH_CONFIG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    assert!(
        wait_until(Duration::from_secs(20), || service_exists(
            &node,
            "hubwatch/accel/0"
        )),
        "the estimator never opened hubwatch/accel/0"
    );
    let publisher = ChildGuard::spawn(
        "python",
        Command::new(&py)
            .arg(example("publish_csv.py"))
            .args(["--prefix", &p.prefix, "--accel", csv.to_str().unwrap()])
            .args(["--rate-hz", "1000", "--buffer-s", "1.0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let mut got = Vec::with_capacity(N);
    let t0 = Instant::now();
    while got.len() < N && t0.elapsed() < Duration::from_secs(60) {
        match tip.receive().unwrap() {
            Some(e) => got.push(e),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    let (ps, pout, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ps.is_some_and(|s| s.success()), "python: {pout} {perr}");
    assert!(pout.contains("published 1500 accel samples"), "{pout}");
    est.signal(libc::SIGTERM);
    let (es, _, eerr) = est.finish(Duration::from_secs(10));
    assert!(es.is_some_and(|s| s.success()), "estimator: {eerr}");
    assert!(
        eerr.contains("1500 received, 1500 published, 0 lost, 0 invalid"),
        "{eerr}"
    );

    assert_eq!(got.len(), N, "estimates received");
    for (k, e) in got.iter().enumerate() {
        assert_eq!(e.source_seq, k as u64, "source_seq of estimate {k}");
        assert_eq!(e.seq, k as u64, "seq of estimate {k}");
        assert_eq!(e.flags, 0, "estimate {k} flagged");
        assert!(e.t_est_ns >= e.t_acq_ns);
    }
    assert!(got.windows(2).all(|w| w[1].t_acq_ns > w[0].t_acq_ns));

    // The same data offline, with the filter the live set builds from the same config.
    let offline = dir.join("offline.csv");
    let o = hubwatch(
        &p.prefix,
        &[
            "estimate",
            "--in",
            csv.to_str().unwrap(),
            "--out",
            offline.to_str().unwrap(),
            "--rate-hz",
            "1000",
            "--sigma-v-mps2",
            "2.0",
            "--sigma-u-n",
            "1.0",
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&offline).unwrap();
    let defl: Vec<f64> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(defl.len(), N);
    let peak = defl.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(peak > 1e-4, "the swing moved the tip: peak {peak} m");
    for (k, (e, d)) in got.iter().zip(&defl).enumerate() {
        assert_eq!(
            e.deflection_m.to_bits(),
            d.to_bits(),
            "estimate {k}: live {} vs offline {d}",
            e.deflection_m
        );
    }
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn python_publisher_sends_a_sweep_intact() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let csv = dir.join("bolt4.csv");
    let mut s = String::from("# hubwatch sweep v1\n# bolt_id = 4\n# excitation_v = 1.5\n");
    s.push_str("freq_hz,z_re_ohm,z_im_ohm\n");
    for i in 0..401 {
        let f = 40_000.0 + 25.0 * i as f64;
        s.push_str(&format!(
            "{f},{},{}\n",
            20.0 + i as f64 * 0.01,
            -1000.0 - i as f64
        ));
    }
    std::fs::write(&csv, s).unwrap();
    let node = create_node(&p.prefix, "test").unwrap();
    let sub = SliceSubscriber::<ImpedancePoint, SweepHeader>::open(
        &node,
        &service::impedance(4),
        &Qos::impedance(),
        false,
    )
    .unwrap();
    let publisher = ChildGuard::spawn(
        "python",
        Command::new(&py)
            .arg(example("publish_csv.py"))
            .args(["--prefix", &p.prefix, "--sweep", csv.to_str().unwrap()])
            .args(["--linger-s", "2"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    // Read while the publisher lives: its samples go with its data segment.
    let mut got = None;
    wait_until(Duration::from_secs(30), || {
        if let Ok(Some(v)) = sub.receive_with(|h, pts| (*h, pts.to_vec())) {
            got = Some(v);
        }
        got.is_some()
    });
    let (ps, pout, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ps.is_some_and(|s| s.success()), "python: {pout} {perr}");
    let (h, pts) = got.expect("no sweep arrived");
    assert_eq!((h.seq, h.bolt_id, h.n_points), (0, 4, 401));
    assert_eq!(
        (h.f_start_hz, h.f_stop_hz, h.excitation_v),
        (40_000.0, 50_000.0, 1.5)
    );
    assert_eq!(pts.len(), 401);
    assert_eq!(pts[400].freq_hz, 50_000.0);
    assert_eq!(pts[400].z_re_ohm, 20.0 + 400.0 * 0.01);
    assert_eq!(pts[400].z_im_ohm, -1400.0);
    drop(sub);
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn python_publisher_refuses_a_bad_csv_line_and_publishes_nothing() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let csv = dir.join("bad.csv");
    std::fs::write(&csv, "t_s,accel_mps2\n0,1.0\n0.001,oops\n0.002,2.0\n").unwrap();
    let out = Command::new(&py)
        .arg(example("publish_csv.py"))
        .args(["--prefix", &p.prefix, "--accel", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("{}:3: field accel_mps2 = \"oops\"", csv.display())),
        "{err}"
    );
    let node = create_node(&p.prefix, "test").unwrap();
    assert!(
        !service_exists(&node, "hubwatch/accel/0"),
        "service was created"
    );
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// check-source, record, replay (no Python needed)

const TEST_CFG: &str = "[stream]\naccel_rate_hz = 1000.0\nbuffer_s = 1.0\n\n[tip]\n\
    preset = \"blade-1m-tip\"\nfilter = \"sskf\"\nsigma_u_n = 1.0\nsigma_v_mps2 = 2.0\n";

fn write_cfg(dir: &Path) -> PathBuf {
    let cfg = dir.join("cfg.toml");
    std::fs::write(&cfg, TEST_CFG).unwrap();
    cfg
}

/// Offline `hubwatch estimate` deflections of a tip CSV with the filter of [`TEST_CFG`].
fn offline_deflections(prefix: &str, csv: &Path, dir: &Path) -> Vec<f64> {
    let offline = dir.join("offline.csv");
    let o = hubwatch(
        prefix,
        &[
            "estimate",
            "--in",
            csv.to_str().unwrap(),
            "--out",
            offline.to_str().unwrap(),
            "--rate-hz",
            "1000",
            "--sigma-v-mps2",
            "2.0",
            "--sigma-u-n",
            "1.0",
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(&offline)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect()
}

/// Records `csv` replayed by `hubwatch replay --tip-csv` into `out`; returns the recorder's report.
fn record_csv(prefix: &str, cfg: &Path, csv: &Path, out: &Path) -> String {
    let rec = ChildGuard::spawn(
        "record",
        hubwatch(
            prefix,
            &["record", "--out", out.to_str().unwrap(), "hubwatch/accel/0"],
        )
        .args(["--config", cfg.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let node = create_node(prefix, "probe").unwrap();
    assert!(wait_until(Duration::from_secs(20), || service_exists(
        &node,
        "hubwatch/accel/0"
    )));
    drop(node);
    let rp = hubwatch(
        prefix,
        &["replay", "--tip-csv", csv.to_str().unwrap(), "--speed", "4"],
    )
    .args(["--config", cfg.to_str().unwrap(), "--linger-s", "0.5"])
    .output()
    .unwrap();
    let rp_out = String::from_utf8_lossy(&rp.stdout).to_string();
    assert!(
        rp.status.success(),
        "replay: {rp_out} {}",
        String::from_utf8_lossy(&rp.stderr)
    );
    assert!(
        rp_out.contains("replayed 1500 of 1500 message(s) (1500 accel, 0 sweeps)"),
        "{rp_out}"
    );
    rec.signal(libc::SIGINT);
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(20));
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    rout
}

#[test]
fn record_then_replay_is_lossless_and_bit_identical_to_offline_estimate() {
    const N: usize = 1500;
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let cfg = write_cfg(&dir);
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, N, 1000.0);
    let mcap = dir.join("run.mcap");
    let report = record_csv(&p.prefix, &cfg, &csv, &mcap);
    assert!(
        report.contains("hubwatch/accel/0: 1500 recorded, 0 lost, 0 publisher restart(s)"),
        "{report}"
    );
    // Compressed: 1500 × 32 bytes of payload plus per-message MCAP overhead, well under raw size.
    let size = std::fs::metadata(&mcap).unwrap().len();
    assert!(size > 1000 && size < 1500 * 60, "{size} bytes");

    // Replay the recording through the estimator.
    let node = create_node(&p.prefix, "test").unwrap();
    let tip = Subscriber::<TipEstimate>::open(&node, service::TIP, &Qos::tip(1000.0, 1.0), false)
        .unwrap();
    let est = ChildGuard::spawn(
        "estimator",
        Command::new(env!("CARGO_BIN_EXE_hubwatch-estimator"))
            .args(["--config", cfg.to_str().unwrap(), "--prefix", &p.prefix])
            .args(["--wait", "block"])
            .env_remove("HUBWATCH_CONFIG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let rp = ChildGuard::spawn(
        "replay",
        hubwatch(
            &p.prefix,
            &["replay", mcap.to_str().unwrap(), "--speed", "2"],
        )
        .args(["--config", cfg.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let mut got = Vec::with_capacity(N);
    let t0 = Instant::now();
    while got.len() < N && t0.elapsed() < Duration::from_secs(60) {
        match tip.receive().unwrap() {
            Some(e) => got.push(e),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    let (rs, rout, rerr) = rp.finish(Duration::from_secs(30));
    assert!(rs.is_some_and(|s| s.success()), "replay: {rout} {rerr}");
    assert!(rout.contains("replayed 1500 of 1500 message(s)"), "{rout}");
    est.signal(libc::SIGTERM);
    let (es, _, eerr) = est.finish(Duration::from_secs(10));
    assert!(es.is_some_and(|s| s.success()), "estimator: {eerr}");
    assert!(
        eerr.contains("1500 received, 1500 published, 0 lost, 0 invalid"),
        "{eerr}"
    );
    assert_eq!(got.len(), N);
    let defl = offline_deflections(&p.prefix, &csv, &dir);
    assert_eq!(defl.len(), N);
    for (k, (e, d)) in got.iter().zip(&defl).enumerate() {
        assert_eq!(e.source_seq, k as u64);
        assert_eq!(e.deflection_m.to_bits(), d.to_bits(), "estimate {k}");
    }
    drop(tip);
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_refuses_truncated_corrupted_and_unknown_recordings_and_bad_csv() {
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let cfg = write_cfg(&dir);
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, 1500, 1000.0);
    let good = dir.join("good.mcap");
    record_csv(&p.prefix, &cfg, &csv, &good);
    let bytes = std::fs::read(&good).unwrap();

    // A fresh prefix for the bad inputs: nothing may appear on it.
    let q = TestPrefix::new();
    let replay = |file: &Path, extra: &[&str]| {
        let mut c = hubwatch(&q.prefix, &["replay"]);
        if !extra.contains(&"--tip-csv") {
            c.arg(file);
        }
        let o = c
            .args(extra)
            .args([
                "--config",
                cfg.to_str().unwrap(),
                "--wait-subscribers-s",
                "0",
            ])
            .output()
            .unwrap();
        assert!(!o.status.success(), "{} was accepted", file.display());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let truncated = dir.join("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let e = replay(&truncated, &[]);
    assert!(
        e.contains(&format!(
            "{}: corrupt or truncated MCAP at message",
            truncated.display()
        )),
        "{e}"
    );

    let corrupt = dir.join("corrupt.mcap");
    let mut c = bytes.clone();
    let mid = c.len() / 3;
    for b in &mut c[mid..mid + 16] {
        *b ^= 0x5a;
    }
    std::fs::write(&corrupt, &c).unwrap();
    let e = replay(&corrupt, &[]);
    assert!(
        e.contains(&corrupt.display().to_string()) && e.contains("message"),
        "{e}"
    );

    // A well-formed MCAP whose channel carries a schema hubwatch does not know.
    let unknown = dir.join("unknown.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&unknown).unwrap());
        let mut w = mcap::Writer::new(f).unwrap();
        let s = w.add_schema("foo.Bar", "jsonschema", b"{}").unwrap();
        let ch = w
            .add_channel(s, "hubwatch/accel/0", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    let e = replay(&unknown, &[]);
    assert!(
        e.contains(&format!(
            "{}: message 1 on hubwatch/accel/0: unknown schema \"foo.Bar\"",
            unknown.display()
        )),
        "{e}"
    );

    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, "t_s,accel_mps2\n0,1.0\n0.001,oops\n").unwrap();
    let e = replay(&bad_csv, &["--tip-csv", bad_csv.to_str().unwrap()]);
    assert!(
        e.contains(&format!("{}:3", bad_csv.display())) && e.contains("oops"),
        "{e}"
    );

    let node = create_node(&q.prefix, "probe").unwrap();
    assert!(
        !service_exists(&node, "hubwatch/accel/0"),
        "bad input reached shared memory"
    );
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_source_passes_a_good_publisher_and_fails_a_faulty_one() {
    let p = TestPrefix::new();
    let run = |fault: Option<&str>| {
        let mut args = vec![
            "pub",
            "accel",
            "--count",
            "4000",
            "--rate-hz",
            "1000",
            "--wait-subscribers",
            "1",
        ];
        if let Some(f) = fault {
            args.extend(["--fault", f]);
        }
        let publisher = ChildGuard::spawn(
            "pub",
            hubwatch(&p.prefix, &args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        );
        let o = hubwatch(
            &p.prefix,
            // The jitter limit is wide: `hubwatch pub` paces with sleeps on a shared 2-core VM
            // (σ ≈ 0.5 ms seen under parallel tests); jitter is reported, not tested, here.
            &[
                "check-source",
                "hubwatch/accel/0",
                "--seconds",
                "1.5",
                "--rate-hz",
                "1000",
                "--max-jitter-us",
                "100000",
            ],
        )
        .output()
        .unwrap();
        drop(publisher);
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).to_string(),
        )
    };
    let (ok, out) = run(None);
    assert!(ok, "{out}");
    assert!(out.contains("all checks passed"), "{out}");
    let rate_line = out.lines().find(|l| l.starts_with("rate")).unwrap();
    let rate: f64 = rate_line
        .split_whitespace()
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!((rate - 1000.0).abs() < 20.0, "{rate_line}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("seq") && l.contains("0 lost")),
        "{out}"
    );

    let (ok, out) = run(Some("nan"));
    assert!(!ok, "{out}");
    let values = out.lines().find(|l| l.starts_with("values")).unwrap();
    assert!(
        values.contains("FAIL") && values.contains("accel_mps2 = NaN"),
        "{out}"
    );

    // A publisher whose QoS differs (buffer sized for 1 kHz, the set's is for 10 kHz).
    let dir = scratch(&p);
    let cfg = write_cfg(&dir);
    let q = TestPrefix::new();
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &q.prefix,
            &[
                "pub",
                "accel",
                "--count",
                "3000",
                "--rate-hz",
                "1000",
                "--wait-subscribers",
                "1",
            ],
        )
        .env("HUBWATCH_CONFIG", &cfg)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let node = create_node(&q.prefix, "probe").unwrap();
    assert!(wait_until(Duration::from_secs(20), || service_exists(
        &node,
        "hubwatch/accel/0"
    )));
    let o = hubwatch(
        &q.prefix,
        &["check-source", "hubwatch/accel/0", "--seconds", "1"],
    )
    .output()
    .unwrap();
    drop(publisher);
    drop(node);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(!o.status.success(), "{out}");
    let contract = out.lines().find(|l| l.starts_with("contract")).unwrap();
    assert!(
        contract.contains("FAIL") && contract.contains("DoesNotSupportRequestedMinBufferSize"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);

    // Sweeps: a good analyser passes; every 10th sweep non-monotonic fails on its shape.
    let sweeps = |fault: Option<&str>| {
        let mut args = vec![
            "pub",
            "sweep",
            "--bolt",
            "4",
            "--count",
            "40",
            "--rate-hz",
            "20",
            "--wait-subscribers",
            "1",
        ];
        if let Some(f) = fault {
            args.extend(["--fault", f]);
        }
        let publisher = ChildGuard::spawn(
            "pub",
            hubwatch(&p.prefix, &args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        );
        let o = hubwatch(
            &p.prefix,
            &["check-source", "hubwatch/impedance/4", "--seconds", "1.5"],
        )
        .output()
        .unwrap();
        drop(publisher);
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).to_string(),
        )
    };
    let (ok, out) = sweeps(None);
    assert!(ok, "{out}");
    assert!(out.contains("hubwatch.ImpedancePoint.v1"), "{out}");
    let (ok, out) = sweeps(Some("non-monotonic"));
    assert!(!ok, "{out}");
    let values = out.lines().find(|l| l.starts_with("values")).unwrap();
    assert!(
        values.contains("FAIL") && values.contains("does not increase"),
        "{out}"
    );
}

#[test]
fn python_publisher_replaces_sensor_sim_in_up_with_a_recorder_in_the_set() {
    let Some(py) = python() else { return };
    const N: usize = 1200;
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, N, 1000.0);
    let mcap_path = dir.join("up.mcap");
    // The config a user writes (docs/hardware.md): sensor-sim is the Python script, and a
    // recorder runs first so it sees sample 0; the script waits for both subscribers.
    let cfg = dir.join("cfg.toml");
    let toml = format!(
        "{TEST_CFG}\n[process.recorder]\ncommand = \"hubwatch\"\n\
         args = [\"record\", \"--out\", \"{mcap}\", \"hubwatch/accel/0\"]\nheartbeat = false\n\
         restart = \"never\"\n\n[process.sensor-sim]\ncommand = \"{py}\"\n\
         args = [\"{script}\", \"--accel\", \"{csv}\", \"--rate-hz\", \"1000\", \
         \"--subscribers\", \"2\", \"--wait-subscriber-s\", \"30\", \"--linger-s\", \"60\"]\n\
         after = [\"recorder\"]\nprovides = [\"hubwatch/accel/0\"]\nheartbeat = false\n\
         restart = \"never\"\n\n[process.estimator]\ncommand = \"hubwatch-estimator\"\n\
         after = [\"recorder\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n",
        mcap = mcap_path.display(),
        py = py.display(),
        script = example("publish_csv.py").display(),
        csv = csv.display(),
    );
    std::fs::write(&cfg, toml).unwrap();
    let node = create_node(&p.prefix, "test").unwrap();
    let tip = Subscriber::<TipEstimate>::open(&node, service::TIP, &Qos::tip(1000.0, 1.0), false)
        .unwrap();
    let set = ChildGuard::spawn(
        "up",
        Command::new(env!("CARGO_BIN_EXE_hubwatch"))
            .args(["up", "--config", cfg.to_str().unwrap(), "--duration", "30"])
            .env("HUBWATCH_PREFIX", &p.prefix)
            .env_remove("HUBWATCH_CONFIG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let mut got = Vec::with_capacity(N);
    let t0 = Instant::now();
    while got.len() < N && t0.elapsed() < Duration::from_secs(40) {
        match tip.receive().unwrap() {
            Some(e) => got.push(e),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    set.signal(libc::SIGINT);
    let (_, out, err) = set.finish(Duration::from_secs(20));
    assert_eq!(got.len(), N, "estimates from up: {out} {err}");
    for (k, e) in got.iter().enumerate() {
        assert_eq!(e.source_seq, k as u64, "source_seq of estimate {k}");
    }
    // The recorder in the set got every sample, seq 0..N-1.
    let bytes = std::fs::read(&mcap_path).unwrap_or_else(|e| panic!("no recording: {e}; {err}"));
    let seqs: Vec<u64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.channel.topic, "hubwatch/accel/0");
            u64::from_le_bytes(m.data[..8].try_into().unwrap())
        })
        .collect();
    assert_eq!(seqs, (0..N as u64).collect::<Vec<_>>(), "recorded seqs");
    drop(tip);
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweeps_survive_record_and_replay_bit_for_bit() {
    let p = TestPrefix::new();
    let dir = scratch(&p);
    let mcap_path = dir.join("sweeps.mcap");
    let node = create_node(&p.prefix, "test").unwrap();
    let name = service::impedance(4);
    let sub = SliceSubscriber::<ImpedancePoint, SweepHeader>::open(
        &node,
        &name,
        &Qos::impedance(),
        false,
    )
    .unwrap();
    let rec = ChildGuard::spawn(
        "record",
        hubwatch(
            &p.prefix,
            &["record", "--out", mcap_path.to_str().unwrap(), &name],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    // Recorder plus our subscriber: wait for both before the first sweep.
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &p.prefix,
            &[
                "pub",
                "sweep",
                "--bolt",
                "4",
                "--count",
                "6",
                "--rate-hz",
                "10",
                "--points",
                "801",
                "--wait-subscribers",
                "2",
            ],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let mut original = Vec::new();
    wait_until(Duration::from_secs(30), || {
        while let Ok(Some(v)) = sub.receive_with(|h, pts| (*h, pts.to_vec())) {
            original.push(v);
        }
        original.len() >= 6
    });
    let (ps, _, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ps.is_some_and(|s| s.success()), "pub: {perr}");
    rec.signal(libc::SIGINT);
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(20));
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    assert!(
        rout.contains(&format!("{name}: 6 recorded, 0 lost")),
        "{rout}"
    );
    assert_eq!(original.len(), 6);
    drop(sub);
    drop(node);

    // Replay on a fresh prefix.
    let q = TestPrefix::new();
    let node = create_node(&q.prefix, "test").unwrap();
    let sub = SliceSubscriber::<ImpedancePoint, SweepHeader>::open(
        &node,
        &name,
        &Qos::impedance(),
        false,
    )
    .unwrap();
    let rp = ChildGuard::spawn(
        "replay",
        hubwatch(
            &q.prefix,
            &["replay", mcap_path.to_str().unwrap(), "--speed", "4"],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let mut replayed = Vec::new();
    wait_until(Duration::from_secs(30), || {
        while let Ok(Some(v)) = sub.receive_with(|h, pts| (*h, pts.to_vec())) {
            replayed.push(v);
        }
        replayed.len() >= 6
    });
    let (rs, rout, rerr) = rp.finish(Duration::from_secs(30));
    assert!(rs.is_some_and(|s| s.success()), "replay: {rout} {rerr}");
    assert!(
        rout.contains("replayed 6 of 6 message(s) (0 accel, 6 sweeps)"),
        "{rout}"
    );
    assert_eq!(replayed.len(), 6);
    for (k, ((h0, p0), (h1, p1))) in original.iter().zip(&replayed).enumerate() {
        // Everything but the restamped acquisition time is identical.
        assert_eq!(
            SweepHeader { t_acq_ns: 0, ..*h0 },
            SweepHeader { t_acq_ns: 0, ..*h1 },
            "sweep {k} header"
        );
        assert_eq!(p0.len(), 801);
        assert_eq!(p0, p1, "sweep {k} points");
    }
    drop(sub);
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn python_template_publisher_at_10_khz_passes_check_source() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let publisher = ChildGuard::spawn(
        "python",
        Command::new(&py)
            .arg(example("publish_accel.py"))
            .args([
                "--prefix",
                &p.prefix,
                "--count",
                "30000",
                "--rate-hz",
                "10000",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let node = create_node(&p.prefix, "probe").unwrap();
    assert!(wait_until(Duration::from_secs(20), || service_exists(
        &node,
        "hubwatch/accel/0"
    )));
    let o = hubwatch(
        &p.prefix,
        &["check-source", "hubwatch/accel/0", "--seconds", "1.5"],
    )
    .output()
    .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let (_, pout, perr) = publisher.finish(Duration::from_secs(30));
    assert!(o.status.success(), "{out}\n{pout} {perr}");
    assert!(out.contains("all checks passed"), "{out}");
    assert!(out.contains("10000.00 Hz from stamps"), "{out}");
    assert!(pout.contains("published 30000 samples"), "{pout} {perr}");
    drop(node);
}
