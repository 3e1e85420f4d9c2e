//! The operator's habits (issue 13): services log through `tracing` at the level
//! `HUBWATCH_LOG` / `RUST_LOG` asks for; `hubwatch list` shows a running set's services with
//! types and port counts; a CSV given where a recording is expected (and the other mix-ups)
//! names the right flag; durations with units work on the commands; `bench --live` measures
//! the real set. Each test has its own prefix; every child is stopped.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::{ChildGuard, Scratch, TestPrefix, run_hubwatch, spawn_hubwatch, wait_until};

/// A set that blocks everywhere (the tests want no core of their own).
const BLOCKING: &str = r#"
[process.estimator]
command = "hubwatch-estimator"
after = ["sensor-sim"]
provides = ["hubwatch/tip"]
wait = "block"
"#;

fn estimator(p: &TestPrefix, cfg: &std::path::Path, log: &[(&str, &str)]) -> ChildGuard {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch-estimator"));
    c.args([
        "--config",
        cfg.to_str().unwrap(),
        "--prefix",
        &p.prefix,
        "--wait",
        "block",
    ])
    .env_remove("HUBWATCH_CONFIG")
    .env_remove("HUBWATCH_LOG")
    .env_remove("RUST_LOG")
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    for (k, v) in log {
        c.env(k, v);
    }
    ChildGuard::spawn("estimator", &mut c)
}

/// Runs the estimator until its node is up, stops it with SIGTERM, returns its stderr.
fn estimator_stderr(log: &[(&str, &str)]) -> String {
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", "");
    let e = estimator(&p, &cfg, log);
    // Wait for its tip service, not just its node: the node is visible one call before the
    // termination handler is installed, and a SIGTERM in that window would kill it (seen once
    // under full-suite load); the service is opened after the handler is in place.
    let probe = hubwatch::transport::create_node(&p.prefix, "probe").expect("probe node");
    let up = wait_until(Duration::from_secs(20), || {
        hubwatch::transport::service_exists(&probe, "hubwatch/tip")
    });
    assert!(up, "the estimator's tip service never came up");
    e.signal(libc::SIGTERM);
    let (status, _, err) = e.finish(Duration::from_secs(20));
    assert!(status.is_some_and(|s| s.success()), "{err}");
    err
}

#[test]
fn a_service_logs_at_the_level_hubwatch_log_asks_for() {
    let debug = estimator_stderr(&[("HUBWATCH_LOG", "debug")]);
    assert!(
        debug
            .lines()
            .any(|l| l.starts_with("DEBUG hubwatch-estimator 0.")),
        "{debug}"
    );
    assert!(
        debug
            .lines()
            .any(|l| l.contains("INFO estimator: stopping;")),
        "{debug}"
    );
    let warn = estimator_stderr(&[("HUBWATCH_LOG", "warn")]);
    assert!(!warn.contains("DEBUG") && !warn.contains("INFO"), "{warn}");
    // Default: info, no debug.
    let default = estimator_stderr(&[]);
    assert!(default.contains("INFO estimator: stopping;"), "{default}");
    assert!(!default.contains("DEBUG"), "{default}");
}

#[test]
fn rust_log_is_the_fallback_and_hubwatch_log_wins() {
    // A configuration that does not exist: the service fails at once, logging an error.
    let run = |env: &[(&str, &str)]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch-classifier"));
        c.args([
            "--config",
            "/nonexistent/hubwatch.toml",
            "--prefix",
            "tlognone_",
        ])
        .env_remove("HUBWATCH_LOG")
        .env_remove("RUST_LOG");
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run(&[("RUST_LOG", "debug")]);
    assert!(e.contains("DEBUG hubwatch-classifier"), "{e}");
    assert!(
        e.contains("ERROR hubwatch-classifier: reading /nonexistent/hubwatch.toml"),
        "{e}"
    );
    let e = run(&[("RUST_LOG", "debug"), ("HUBWATCH_LOG", "error")]);
    assert!(!e.contains("DEBUG") && e.contains("ERROR"), "{e}");
    let e = run(&[("HUBWATCH_LOG", "hubwatch=loud")]);
    assert!(
        e.contains("HUBWATCH_LOG=`hubwatch=loud`: not a log filter"),
        "{e}"
    );
    assert!(
        e.contains("ERROR hubwatch-classifier"),
        "logging at info after a bad filter: {e}"
    );
}

fn list_json(p: &TestPrefix, args: &[&str]) -> Vec<serde_json::Value> {
    let mut a = vec!["list", "--json"];
    a.extend_from_slice(args);
    let (ok, out, err) = run_hubwatch(&p.prefix, &a);
    assert!(ok, "{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn find<'a>(
    all: &'a [serde_json::Value],
    name: &str,
    pattern: &str,
) -> Option<&'a serde_json::Value> {
    all.iter()
        .find(|s| s["name"] == name && s["pattern"] == pattern)
}

#[test]
fn list_shows_the_services_of_a_running_set() {
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", BLOCKING);
    let cfg = cfg.to_str().unwrap();
    let set = spawn_hubwatch(
        "up",
        &p.prefix,
        &["up", "--plain", "--config", cfg, "--duration", "90"],
    );
    let mut all = Vec::new();
    // Ready when the three services publish heartbeats and the launcher listens.
    let ready = wait_until(Duration::from_secs(40), || {
        all = list_json(&p, &[]);
        find(&all, "hubwatch/stats", "publish-subscribe")
            .is_some_and(|s| s["publishers"] == 3 && s["subscribers"] == 1)
            && find(&all, "hubwatch/tip", "publish-subscribe").is_some_and(|s| s["publishers"] == 1)
            && find(&all, "hubwatch/accel/0", "publish-subscribe")
                .is_some_and(|s| s["subscribers"] == 1)
            // The classifier subscribes to the six bolts' sweeps one after the other.
            && [1, 4, 6, 9, 12, 14].iter().all(|b| {
                let name = format!("hubwatch/impedance/{b}");
                find(&all, &name, "publish-subscribe").is_some_and(|s| s["subscribers"] == 1)
                    && find(&all, &name, "event").is_some_and(|s| s["listeners"] == 1)
            })
    });
    assert!(ready, "{all:#?}");
    let accel = find(&all, "hubwatch/accel/0", "publish-subscribe").unwrap();
    assert_eq!(accel["payload_type"], "hubwatch.AccelSample.v1", "{accel}");
    assert_eq!(accel["payload_bytes"], 32, "{accel}");
    assert_eq!(accel["publishers"], 1, "{accel}");
    assert_eq!(accel["subscribers"], 1, "the estimator: {accel}");
    let tip = find(&all, "hubwatch/tip", "publish-subscribe").unwrap();
    assert_eq!(tip["payload_type"], "hubwatch.TipEstimate.v1", "{tip}");
    // Six bolts: a slice service with its header each, and its event service beside it.
    let sweeps: Vec<_> = all
        .iter()
        .filter(|s| s["pattern"] == "publish-subscribe")
        .filter(|s| {
            s["name"]
                .as_str()
                .is_some_and(|n| n.starts_with("hubwatch/impedance/"))
        })
        .collect();
    assert_eq!(sweeps.len(), 6, "{all:#?}");
    for sw in &sweeps {
        assert_eq!(sw["slice"], true, "{sw}");
        assert_eq!(sw["header_type"], "hubwatch.SweepHeader.v1", "{sw}");
        assert_eq!(
            (sw["publishers"].as_u64(), sw["subscribers"].as_u64()),
            (Some(1), Some(1)),
            "{sw}"
        );
    }
    let ev = find(&all, "hubwatch/impedance/4", "event").unwrap();
    assert_eq!(
        (ev["notifiers"].as_u64(), ev["listeners"].as_u64()),
        (Some(1), Some(1)),
        "{ev}"
    );
    // The name filter, with the ROS 2 spelling.
    let only = list_json(&p, &["/hubwatch/impedance"]);
    assert_eq!(only.len(), 12, "{only:#?}");
    // The table labels its columns.
    let (ok, text, _) = run_hubwatch(&p.prefix, &["list"]);
    assert!(ok);
    let head = text.lines().nth(1).unwrap_or_default();
    for col in ["service", "pattern", "pub", "sub", "nodes", "type"] {
        assert!(head.contains(col), "{text}");
    }
    assert!(
        text.lines()
            .any(|l| l.starts_with("hubwatch/tip ") && l.contains("TipEstimate")),
        "{text}"
    );
    set.signal(libc::SIGINT);
    let (status, _, err) = set.finish(Duration::from_secs(30));
    assert!(status.is_some_and(|s| s.success()), "{err}");
    // A stopped set leaves no services behind.
    let gone = wait_until(Duration::from_secs(10), || list_json(&p, &[]).is_empty());
    assert!(gone, "{:#?}", list_json(&p, &[]));
}

#[test]
fn a_file_of_the_wrong_kind_names_the_right_flag() {
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let tip = s.write("tip.csv", "t_s,accel_mps2\n0,0.1\n0.001,0.2\n");
    let sweep = s.write(
        "s4.csv",
        "# hubwatch sweep v1\n# bolt_id = 4\nfreq_hz,z_re_ohm,z_im_ohm\n40000,1,2\n",
    );
    let rec = s.path("r.mcap");
    std::fs::write(&rec, b"\x89MCAP0\r\n\x01not really").unwrap();
    let (tip, sweep, rec) = (
        tip.to_str().unwrap(),
        sweep.to_str().unwrap(),
        rec.to_str().unwrap(),
    );
    let fails = |args: &[&str]| {
        let (ok, _, err) = run_hubwatch(&p.prefix, args);
        assert!(!ok, "{args:?} succeeded");
        err
    };
    let e = fails(&["replay", tip]);
    assert!(
        e.contains(&format!(
            "{tip} is a tip CSV, not an MCAP recording: use `hubwatch replay --tip-csv {tip}`"
        )),
        "{e}"
    );
    let e = fails(&["replay", sweep]);
    assert!(
        e.contains(&format!("`hubwatch replay --sweep-csv {sweep}`")),
        "{e}"
    );
    let e = fails(&["replay", "--tip-csv", rec]);
    assert!(
        e.contains(&format!(
            "is an MCAP recording, not a tip CSV: use `hubwatch replay {rec}`"
        )),
        "{e}"
    );
    let e = fails(&["replay", "--sweep-csv", tip]);
    assert!(
        e.contains("is a tip CSV, not a sweep CSV") && e.contains("--tip-csv"),
        "{e}"
    );
    let e = fails(&["estimate", "--in", rec, "--out", "/dev/null"]);
    assert!(e.contains("is an MCAP recording, not a tip CSV"), "{e}");
    let e = fails(&["classify", tip]);
    assert!(e.contains("is a tip CSV, not a sweep CSV"), "{e}");
}

#[test]
fn durations_with_units_work_on_the_commands() {
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    // simulate: 250 ms at 1 kHz is 250 rows.
    let out = s.path("tip.csv");
    let (ok, _, err) = run_hubwatch(
        &p.prefix,
        &[
            "simulate",
            "tip",
            "--seconds",
            "250ms",
            "--rate-hz",
            "1000",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let rows = text.lines().filter(|l| !l.starts_with('#')).count() - 1;
    assert_eq!(rows, 250, "{}", &text[..text.len().min(400)]);
    // status (the set family): listens 300 ms on a prefix where nothing runs.
    let (ok, out, err) = run_hubwatch(&p.prefix, &["status", "--seconds", "300ms"]);
    assert!(!err.contains("invalid value"), "{out}{err}");
    let _ = ok;
    // hz (the tools): gives up after 1 s without the service, the unit accepted.
    let (ok, _, err) = run_hubwatch(&p.prefix, &["echo", "hubwatch/tip", "--timeout-s", "1s"]);
    assert!(!ok && !err.contains("not a duration"), "{err}");
    // fleet: parsed before any connection.
    let (ok, _, err) = run_hubwatch(
        &p.prefix,
        &[
            "fleet",
            "query",
            "site/hub",
            "--seconds",
            "5 parsecs",
            "--out",
            "/dev/null",
        ],
    );
    assert!(!ok && err.contains("`5 parsecs`: not a duration"), "{err}");
    // A bad duration names the text, and plain seconds still work.
    let (ok, _, err) = run_hubwatch(&p.prefix, &["up", "--duration", "ten"]);
    assert!(
        !ok && err.contains("`ten`: not a duration") && err.contains("--duration"),
        "{err}"
    );
    let (ok, _, err) = run_hubwatch(
        &p.prefix,
        &["simulate", "tip", "--seconds", "0.1", "--out", "/dev/null"],
    );
    assert!(ok, "{err}");
}

#[test]
fn bench_live_measures_the_real_set_per_rate_and_mode() {
    let (ok, out, err) = run_hubwatch(
        "tbenchlive_",
        &[
            "bench",
            "--live",
            "--rates",
            "1000",
            "--modes",
            "block,hybrid",
            "--seconds",
            "1s",
            "--json",
        ],
    );
    assert!(ok, "{err}\n{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2, "{v:#}");
    for (c, mode) in cases.iter().zip(["block", "hybrid"]) {
        assert_eq!(c["mode"], mode, "{c:#}");
        assert_eq!(c["rate_hz"], 1000.0, "{c:#}");
        assert!(c["error"].is_null(), "{c:#}");
        assert!(c["estimates"].as_u64().unwrap() > 0, "{c:#}");
        let names: Vec<&str> = c["cpu"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|p| p["name"].as_str())
            .collect();
        for n in ["up", "sensor-sim", "estimator", "classifier"] {
            assert!(names.contains(&n), "{n}: {c:#}");
        }
        let q = &c["acq_to_est"];
        let (p50, p99, p999, max) = (
            q["p50_ns"].as_u64().unwrap(),
            q["p99_ns"].as_u64().unwrap(),
            q["p999_ns"].as_u64().unwrap(),
            q["max_ns"].as_u64().unwrap(),
        );
        assert!(0 < p50 && p50 <= p99 && p99 <= p999 && p999 <= max, "{q}");
        assert_eq!(q["count"], c["estimates"], "{c:#}");
        assert!(c["estimator_dropped"].is_u64(), "{c:#}");
    }
    // No progress bar in JSON mode or without a terminal.
    assert!(!err.contains("ETA"), "{err}");
}
