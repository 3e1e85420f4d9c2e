//! Multi-process transport tests: the real `hubwatch` binary on both sides of iceoryx2.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::{ChildGuard, TestPrefix, wait_until};
use hubwatch::contract::{Qos, TipEstimate};
use hubwatch::transport::{Publisher, cleanup, create_node};

fn hubwatch(prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch"));
    c.args(args)
        .env("HUBWATCH_PREFIX", prefix)
        .env_remove("HUBWATCH_CONFIG");
    c
}

fn json_lines(out: &str) -> Vec<serde_json::Value> {
    out.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad line {l}: {e}")))
        .collect()
}

#[test]
fn ten_thousand_accel_samples_cross_processes_without_loss() {
    let p = TestPrefix::new();
    let echo = ChildGuard::spawn(
        "echo",
        hubwatch(
            &p.prefix,
            &[
                "echo",
                "hubwatch/accel/0",
                "--count",
                "10000",
                "--json",
                "--timeout-s",
                "60",
            ],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &p.prefix,
            &[
                "pub",
                "accel",
                "--count",
                "10000",
                "--rate-hz",
                "20000",
                "--wait-subscribers",
                "1",
            ],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let (ps, pout, perr) = publisher.finish(Duration::from_secs(60));
    assert!(ps.is_some_and(|s| s.success()), "pub: {pout} {perr}");
    let (es, eout, eerr) = echo.finish(Duration::from_secs(30));
    assert!(es.is_some_and(|s| s.success()), "echo: {eerr}");
    let msgs = json_lines(&eout);
    assert_eq!(msgs.len(), 10_000);
    let seqs: Vec<u64> = msgs.iter().map(|m| m["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "gap or reorder");
    assert_eq!((seqs[0], seqs[9_999]), (0, 9_999));
    assert!(
        msgs.iter()
            .all(|m| m["accel_mps2"].as_f64().is_some_and(f64::is_finite))
    );
    drop(p);
}

#[test]
fn sweeps_of_1601_points_cross_processes_intact() {
    let p = TestPrefix::new();
    let echo = ChildGuard::spawn(
        "echo",
        hubwatch(
            &p.prefix,
            &[
                "echo",
                "hubwatch/impedance/4",
                "--count",
                "20",
                "--json",
                "--timeout-s",
                "60",
            ],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &p.prefix,
            &[
                "pub",
                "sweep",
                "--bolt",
                "4",
                "--points",
                "1601",
                "--count",
                "20",
                "--rate-hz",
                "20",
                "--wait-subscribers",
                "1",
            ],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    // 20 sweeps/s: the impedance buffer holds 8 sweeps (drop oldest), so a subscriber slower
    // than the publisher loses sweeps by design; a debug-build echo printing 1601 points as
    // JSON on a loaded machine needs the slack.
    let (ps, _, perr) = publisher.finish(Duration::from_secs(60));
    assert!(ps.is_some_and(|s| s.success()), "pub: {perr}");
    let (es, eout, eerr) = echo.finish(Duration::from_secs(30));
    assert!(es.is_some_and(|s| s.success()), "echo: {eerr}");
    let msgs = json_lines(&eout);
    assert_eq!(msgs.len(), 20);
    for (i, m) in msgs.iter().enumerate() {
        assert_eq!(m["seq"].as_u64(), Some(i as u64));
        assert_eq!(m["n_points"].as_u64(), Some(1601));
        let pts = m["points"].as_array().unwrap();
        assert_eq!(pts.len(), 1601);
        let f: Vec<f64> = pts.iter().map(|q| q["freq_hz"].as_f64().unwrap()).collect();
        assert!(f.windows(2).all(|w| w[1] > w[0]));
        assert!((f[0] - 40e3).abs() < 1e-9 && (f[1600] - 60e3).abs() < 1e-6);
    }
}

#[test]
fn sigterm_makes_a_blocked_subscriber_exit_cleanly_within_a_second() {
    let p = TestPrefix::new();
    let node = create_node(&p.prefix, "test").unwrap();
    let tip =
        Publisher::<TipEstimate>::open(&node, "hubwatch/tip", &Qos::tip(10_000.0, 1.0)).unwrap();
    let mut echo = ChildGuard::spawn(
        "echo",
        hubwatch(&p.prefix, &["echo", "hubwatch/tip"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );
    assert!(
        wait_until(Duration::from_secs(20), || tip.subscriber_count() == 1),
        "echo never subscribed"
    );
    std::thread::sleep(Duration::from_millis(100)); // let it settle into the WaitSet
    let t0 = std::time::Instant::now();
    echo.signal(libc::SIGTERM);
    let status = echo.wait_timeout(Duration::from_secs(1));
    assert!(status.is_some(), "still running 1 s after SIGTERM");
    assert!(
        status.is_some_and(|s| s.success()),
        "exit status {status:?}"
    );
    assert!(t0.elapsed() < Duration::from_secs(1));
    let (alive, dead) = cleanup::node_counts(&p.prefix).unwrap();
    assert_eq!((alive, dead), (1, 0), "only the test's own node may remain");
}

#[test]
fn hz_reports_rate_from_stamps_and_counts_gaps() {
    let p = TestPrefix::new();
    let hz = ChildGuard::spawn(
        "hz",
        hubwatch(
            &p.prefix,
            &["hz", "hubwatch/accel/0", "--seconds", "4", "--json"],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let publisher = ChildGuard::spawn(
        "pub",
        hubwatch(
            &p.prefix,
            &[
                "pub",
                "accel",
                "--count",
                "2000",
                "--rate-hz",
                "1000",
                "--wait-subscribers",
                "1",
            ],
        )
        .stdout(Stdio::null())
        .stderr(Stdio::piped()),
    );
    let (ps, _, perr) = publisher.finish(Duration::from_secs(30));
    assert!(ps.is_some_and(|s| s.success()), "{perr}");
    let (hs, hout, herr) = hz.finish(Duration::from_secs(30));
    assert!(hs.is_some_and(|s| s.success()), "{herr}");
    let r: serde_json::Value = serde_json::from_str(&hout).unwrap();
    let s = &r["sources"][0];
    assert_eq!(s["received"].as_u64(), Some(2000));
    assert_eq!(s["lost"].as_u64(), Some(0));
    let rate = s["rate_hz"].as_f64().unwrap();
    // Absolute-deadline pacing keeps the mean rate exact; stamps are taken just after each
    // deadline, so only the first and last stamps' scheduling noise (≪ 1 % of 2 s) remains.
    assert!((rate - 1000.0).abs() < 10.0, "rate {rate}");
}
