//! Hardware publishers: the Python example (`examples/python/`) against the real binaries.
//!
//! These tests need a Python with `iceoryx2==0.10.0`: `$HUBWATCH_PYTHON`, else `.venv/bin/python`
//! in the crate root (`python3 -m venv .venv && .venv/bin/pip install iceoryx2==0.10.0`). Without
//! one they print why and pass, unless `HUBWATCH_REQUIRE_PYTHON=1` (set in CI), where they fail.

mod common;
mod python_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{
    ChildGuard, Scratch, TestPrefix, collect, hubwatch, run_hubwatch, spawn_estimator,
    spawn_hubwatch, wait_until,
};
use hubwatch::contract::{
    AccelSample, ImpedancePoint, Qos, ServiceKind, SweepHeader, TipEstimate, service,
};
use hubwatch::latency::now_ns;
use hubwatch::transport::{Publisher, SliceSubscriber, Subscriber, create_node, service_exists};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn python() -> Option<PathBuf> {
    python_support::python_passing(
        "import importlib.metadata as m, iceoryx2; assert m.version('iceoryx2') == '0.10.0'",
        "iceoryx2==0.10.0",
    )
}

fn example(name: &str) -> PathBuf {
    Path::new(ROOT).join("examples/python").join(name)
}

/// Receives up to `n` tip estimates, waiting at most `limit`.
fn estimates(tip: &Subscriber<TipEstimate>, n: usize, limit: Duration) -> Vec<TipEstimate> {
    collect(limit, n, || tip.receive().unwrap())
}

/// Receives up to `n` sweeps, waiting at most `limit`.
fn sweeps_from(
    sub: &SliceSubscriber<ImpedancePoint, SweepHeader>,
    n: usize,
    limit: Duration,
) -> Vec<(SweepHeader, Vec<ImpedancePoint>)> {
    collect(limit, n, || {
        sub.receive_with(|h, pts| (*h, pts.to_vec())).unwrap()
    })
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
    let n = contract["layouts"].as_array().unwrap().len();
    assert_eq!(ours.len(), n, "every type of the contract, generated");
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
            .find(|t| t["type_name"] == tn);
        match info {
            Some(info) => {
                assert_eq!(py_t["size"], info["size"], "{name} size");
                assert_eq!(py_t["align"], info["align"], "{name} align");
            }
            // The fleet's types travel on Zenoh, not on an iceoryx2 service: their size is the
            // layout's, and they hold u64 fields, so 8-byte aligned.
            None => {
                assert!(
                    ["TipSummary", "Alarm"].contains(&name),
                    "type name {tn} not used by any service"
                );
                assert_eq!(py_t["size"], layout["size"], "{name} size");
                assert_eq!(py_t["align"], 8, "{name} align");
            }
        }
    }
}

#[test]
fn python_publisher_feeds_the_estimator_and_matches_offline_estimate() {
    let Some(py) = python() else { return };
    const N: usize = 1500;
    const RATE: f64 = 1000.0;
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, N, RATE);
    let cfg = write_cfg(dir);

    // Our own subscriber on hubwatch/tip, connected before anything is published.
    let node = create_node(&p.prefix, "test").unwrap();
    let tip =
        Subscriber::<TipEstimate>::open(&node, service::TIP, &Qos::tip(RATE, 1.0), false).unwrap();
    let est = spawn_estimator(&p.prefix, &cfg);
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
    let got = estimates(&tip, N, Duration::from_secs(60));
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
    let defl = offline_deflections(&p.prefix, &csv, dir);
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
}

#[test]
fn python_publisher_sends_a_sweep_intact() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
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
}

#[test]
fn python_publisher_refuses_a_bad_csv_line_and_publishes_nothing() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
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
}

// ---------------------------------------------------------------------------------------------
// check-source, record, replay (no Python needed)

const TEST_CFG: &str = "[stream]\naccel_rate_hz = 1000.0\nbuffer_s = 1.0\n\n[tip]\n\
    preset = \"blade-1m-tip\"\nfilter = \"sskf\"\nforce_psd_n2_per_hz = 2e-3\naccel_noise_mps2_per_rthz = 0.08944271909999159\n";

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
            "--force-psd-n2-per-hz",
            "2e-3",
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

/// Records `csv` replayed by `hubwatch replay --tip-csv` into `out`; returns the recorder's
/// report of `hubwatch/accel/0` (`record --json`).
fn record_csv(prefix: &str, cfg: &Path, csv: &Path, out: &Path) -> Value {
    let (cfg, csv, out) = (
        cfg.to_str().unwrap(),
        csv.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let rec = spawn_hubwatch(
        "record",
        prefix,
        &[
            "record",
            "--out",
            out,
            "--json",
            "--config",
            cfg,
            "hubwatch/accel/0",
        ],
    );
    let node = create_node(prefix, "probe").unwrap();
    assert!(wait_until(Duration::from_secs(20), || service_exists(
        &node,
        "hubwatch/accel/0"
    )));
    drop(node);
    let replay = ["replay", "--tip-csv", csv, "--speed", "4", "--config", cfg];
    let (ok, rp_out, rp_err) =
        run_hubwatch(prefix, &[&replay[..], &["--linger-s", "0.5"]].concat());
    assert!(ok, "replay: {rp_out} {rp_err}");
    assert!(
        rp_out.contains("replayed 1500 of 1500 message(s) (1500 accel, 0 sweeps)"),
        "{rp_out}"
    );
    rec.signal(libc::SIGINT);
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(20));
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    let reports: Value = serde_json::from_str(&rout).unwrap_or_else(|e| panic!("{e}: {rout}"));
    assert_eq!(reports[0]["service"], "hubwatch/accel/0", "{rout}");
    reports[0].clone()
}

#[test]
fn record_then_replay_is_lossless_and_bit_identical_to_offline_estimate() {
    const N: usize = 1500;
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
    let cfg = write_cfg(dir);
    let csv = dir.join("tip.csv");
    write_tip_csv(&csv, N, 1000.0);
    let mcap = dir.join("run.mcap");
    let r = record_csv(&p.prefix, &cfg, &csv, &mcap);
    assert_eq!(
        (&r["written"], &r["lost"], &r["restarts"]),
        (&Value::from(1500), &Value::from(0), &Value::from(0)),
        "{r}"
    );
    // Compressed: 1500 × 32 bytes of payload plus per-message MCAP overhead, well under raw size.
    let size = std::fs::metadata(&mcap).unwrap().len();
    assert!(size > 1000 && size < 1500 * 60, "{size} bytes");

    // Replay the recording through the estimator.
    let node = create_node(&p.prefix, "test").unwrap();
    let tip = Subscriber::<TipEstimate>::open(&node, service::TIP, &Qos::tip(1000.0, 1.0), false)
        .unwrap();
    let est = spawn_estimator(&p.prefix, &cfg);
    let rp = spawn_hubwatch(
        "replay",
        &p.prefix,
        &[
            "replay",
            mcap.to_str().unwrap(),
            "--speed",
            "2",
            "--config",
            cfg.to_str().unwrap(),
        ],
    );
    let got = estimates(&tip, N, Duration::from_secs(60));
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
    let defl = offline_deflections(&p.prefix, &csv, dir);
    assert_eq!(defl.len(), N);
    for (k, (e, d)) in got.iter().zip(&defl).enumerate() {
        assert_eq!(e.source_seq, k as u64);
        assert_eq!(e.deflection_m.to_bits(), d.to_bits(), "estimate {k}");
    }
    drop(tip);
    drop(node);
}

#[test]
fn replay_refuses_truncated_corrupted_and_unknown_recordings_and_bad_csv() {
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
    let cfg = write_cfg(dir);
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

    // A well-formed recording whose one sweep has a frequency that goes back.
    let bad_sweep = dir.join("bad-sweep.mcap");
    {
        use hubwatch::formats::mcap::{Encoding, McapWriter, Stamps};
        let mut w = McapWriter::create(&bad_sweep, Encoding::RawLe).unwrap();
        let ch = w
            .add_service("hubwatch/impedance/4", ServiceKind::Impedance)
            .unwrap();
        let pt = |f: f64| ImpedancePoint {
            freq_hz: f,
            z_re_ohm: 1.0,
            z_im_ohm: 1.0,
        };
        let pts = [pt(1.0), pt(3.0), pt(2.0)];
        let h = SweepHeader {
            bolt_id: 4,
            n_points: 3,
            f_start_hz: 1.0,
            f_stop_hz: 2.0,
            excitation_v: 1.0,
            ..Default::default()
        };
        let st = Stamps {
            seq: 0,
            log_time_ns: 1,
            publish_time_ns: 1,
        };
        w.write_sweep(ch, st, &h, &pts).unwrap();
        w.finish().unwrap();
    }
    let e = replay(&bad_sweep, &[]);
    assert!(
        e.contains(&format!(
            "{}: message 1 on hubwatch/impedance/4: bad sweep: freq_hz does not increase at point 2",
            bad_sweep.display()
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
    for svc in ["hubwatch/accel/0", "hubwatch/impedance/4"] {
        assert!(!service_exists(&node, svc), "bad input reached {svc}");
    }
    drop(node);
}

/// Runs `check-source --json --rate-hz 1000` on hubwatch/accel/0 while this test publishes
/// `samples` (once check-source has subscribed); returns (exit success, report).
fn check_accel_samples(p: &TestPrefix, samples: &[AccelSample]) -> (bool, Value) {
    let node = create_node(&p.prefix, "test").unwrap();
    // The set's QoS (embedded default: 10 kHz, 1 s of buffer), as check-source opens it.
    let qos = ServiceKind::Accel.qos(10_000.0, 1.0);
    let publ = Publisher::<AccelSample>::open(&node, "hubwatch/accel/0", &qos).unwrap();
    let args = [
        "check-source",
        "hubwatch/accel/0",
        "--seconds",
        "3",
        "--rate-hz",
        "1000",
    ];
    let check = spawn_hubwatch(
        "check-source",
        &p.prefix,
        &[&args[..], &["--json"]].concat(),
    );
    assert!(
        wait_until(Duration::from_secs(20), || publ.subscriber_count() == 1),
        "check-source never subscribed"
    );
    for s in samples {
        publ.send(*s).unwrap();
    }
    let (st, out, err) = check.finish(Duration::from_secs(30));
    let v = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out} {err}"));
    (st.is_some_and(|s| s.success()), v)
}

/// `n` samples stamped exactly 1 ms apart, all in the past (so none is "in the future").
fn samples_at_1khz(n: u64) -> Vec<AccelSample> {
    let t0 = now_ns() - (n + 1_000) * 1_000_000;
    (0..n)
        .map(|k| AccelSample {
            seq: k,
            t_acq_ns: t0 + k * 1_000_000,
            accel_mps2: (k as f64 * 0.01).sin(),
            sensor_id: 0,
            flags: 0,
        })
        .collect()
}

fn check<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["checks"]
        .as_array()
        .and_then(|c| c.iter().find(|c| c["name"] == name))
        .unwrap_or_else(|| panic!("no check {name} in {report}"))
}

#[test]
fn check_source_passes_a_good_publisher_and_fails_a_faulty_one() {
    let p = TestPrefix::new();
    // Stamps exactly 1 ms apart: the rate from stamps is 1000 Hz to rounding, the jitter 0.
    let (ok, r) = check_accel_samples(&p, &samples_at_1khz(1000));
    assert!(ok, "{r}");
    assert_eq!(r["received"], 1000, "{r}");
    assert!(
        (r["rate_hz"].as_f64().unwrap() - 1000.0).abs() < 1e-9,
        "{r}"
    );
    assert!(r["jitter_us"].as_f64().unwrap().abs() < 1e-9, "{r}");
    assert!(
        check(&r, "seq")["detail"]
            .as_str()
            .unwrap()
            .starts_with("seq 0..999: 0 lost")
    );

    // One NaN and one missing sample: values and seq fail, and say where.
    let mut bad = samples_at_1khz(1000);
    bad[500].accel_mps2 = f64::NAN;
    bad.remove(700);
    let (ok, r) = check_accel_samples(&TestPrefix::new(), &bad);
    assert!(!ok, "{r}");
    let values = check(&r, "values");
    assert_eq!(values["pass"], false, "{r}");
    assert!(
        values["detail"]
            .as_str()
            .unwrap()
            .contains("first: seq 500: accel_mps2 = NaN"),
        "{r}"
    );
    let seq = check(&r, "seq");
    assert_eq!(seq["pass"], false, "{r}");
    assert!(
        seq["detail"]
            .as_str()
            .unwrap()
            .contains("1 lost in 1 gap(s)"),
        "{r}"
    );
    assert_eq!(check(&r, "stamps")["pass"], true, "{r}");

    // A publisher whose QoS differs (buffer sized for 1 kHz, the set's is for 10 kHz).
    let scratch = Scratch::new(&p);
    let cfg = write_cfg(&scratch.dir);
    let q = TestPrefix::new();
    let pub_args = ["pub", "accel", "--count", "3000", "--rate-hz", "1000"];
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &q.prefix,
            &[&pub_args[..], &["--wait-subscribers", "1"]].concat(),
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
    let args = [
        "check-source",
        "hubwatch/accel/0",
        "--seconds",
        "1",
        "--json",
    ];
    let (ok, out, err) = run_hubwatch(&q.prefix, &args);
    drop(publisher);
    drop(node);
    assert!(!ok, "{out}");
    let r: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out} {err}"));
    let contract = check(&r, "contract");
    assert_eq!(contract["pass"], false, "{r}");
    assert!(
        contract["detail"]
            .as_str()
            .unwrap()
            .contains("DoesNotSupportRequestedMinBufferSize"),
        "{r}"
    );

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
        ];
        args.extend(["--wait-subscribers", "1"]);
        if let Some(f) = fault {
            args.extend(["--fault", f]);
        }
        let publisher = spawn_hubwatch("pub", &p.prefix, &args);
        let check_args = ["check-source", "hubwatch/impedance/4", "--seconds", "1.5"];
        let (ok, out, err) = run_hubwatch(&p.prefix, &[&check_args[..], &["--json"]].concat());
        drop(publisher);
        let r: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out} {err}"));
        (ok, r)
    };
    let (ok, r) = sweeps(None);
    assert!(ok, "{r}");
    assert!(
        check(&r, "contract")["detail"]
            .as_str()
            .unwrap()
            .starts_with("hubwatch.ImpedancePoint.v1"),
        "{r}"
    );
    let (ok, r) = sweeps(Some("non-monotonic"));
    assert!(!ok, "{r}");
    let values = check(&r, "values");
    assert_eq!(values["pass"], false, "{r}");
    assert!(
        values["detail"]
            .as_str()
            .unwrap()
            .contains("does not increase"),
        "{r}"
    );
}

#[test]
fn python_publisher_replaces_sensor_sim_in_up_with_a_recorder_in_the_set() {
    let Some(py) = python() else { return };
    const N: usize = 1200;
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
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
    let up = ["up", "--config", cfg.to_str().unwrap(), "--duration", "30"];
    let set = spawn_hubwatch("up", &p.prefix, &up);
    let got = estimates(&tip, N, Duration::from_secs(40));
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
            // A standard CDR recording: ROS 2 topic spelling, the CDR header, then the bytes.
            assert_eq!(m.channel.topic, "/hubwatch/accel/0");
            assert_eq!(m.channel.message_encoding, "cdr");
            assert_eq!(m.data[..4], [0, 1, 0, 0]);
            u64::from_le_bytes(m.data[4..12].try_into().unwrap())
        })
        .collect();
    assert_eq!(seqs, (0..N as u64).collect::<Vec<_>>(), "recorded seqs");
    drop(tip);
    drop(node);
}

#[test]
fn sweeps_survive_record_and_replay_bit_for_bit() {
    let p = TestPrefix::new();
    let scratch = Scratch::new(&p);
    let dir = &scratch.dir;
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
    let rec = spawn_hubwatch(
        "record",
        &p.prefix,
        &[
            "record",
            "--out",
            mcap_path.to_str().unwrap(),
            "--json",
            &name,
        ],
    );
    // Recorder plus our subscriber: wait for both before the first sweep.
    let mut args = vec![
        "pub",
        "sweep",
        "--bolt",
        "4",
        "--count",
        "6",
        "--rate-hz",
        "10",
    ];
    args.extend(["--points", "801", "--wait-subscribers", "2"]);
    let publisher = spawn_hubwatch("pub", &p.prefix, &args);
    let original = sweeps_from(&sub, 6, Duration::from_secs(30));
    let (ps, _, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ps.is_some_and(|s| s.success()), "pub: {perr}");
    rec.signal(libc::SIGINT);
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(20));
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    let r: Value = serde_json::from_str(&rout).unwrap_or_else(|e| panic!("{e}: {rout}"));
    assert_eq!(
        (&r[0]["service"], &r[0]["written"]),
        (&Value::from(name.as_str()), &Value::from(6))
    );
    assert_eq!(r[0]["lost"], 0, "{r}");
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
    let replay = ["replay", mcap_path.to_str().unwrap(), "--speed", "4"];
    let rp = spawn_hubwatch("replay", &q.prefix, &replay);
    let replayed = sweeps_from(&sub, 6, Duration::from_secs(30));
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
    let args = [
        "check-source",
        "hubwatch/accel/0",
        "--seconds",
        "1.5",
        "--json",
    ];
    let (ok, out, err) = run_hubwatch(&p.prefix, &args);
    let (_, pout, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ok, "{out} {err}\n{pout} {perr}");
    let r: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    // The template stamps each sample with its own deadline t0 + k/rate: the rate from stamps
    // is exact, whatever the machine's load did to the sending times.
    assert!(
        (r["rate_hz"].as_f64().unwrap() - 10_000.0).abs() < 1e-6,
        "{r}"
    );
    assert!(pout.contains("published 30000 samples"), "{pout} {perr}");
    drop(node);
}
