//! `hubwatch up --metrics`: the endpoint scraped over HTTP and parsed by a real OpenMetrics
//! parser (the `prometheus_client` package from PyPI, in `.venv`); while the set runs the
//! counters move, and after it stops (`--metrics-linger`) they equal `--summary-json`.

mod common;
mod python_support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{Scratch, TestPrefix, free_port, spawn_hubwatch, wait_until};
use serde_json::Value;

/// Fetches the URL and parses it with prometheus_client's OpenMetrics parser; prints
/// `[[name, labels, value], …]` as JSON.
const SCRAPE: &str = r#"
import json, sys, urllib.request
from prometheus_client.openmetrics.parser import text_string_to_metric_families
text = urllib.request.urlopen(sys.argv[1], timeout=5).read().decode()
out = [[s.name, s.labels, s.value] for f in text_string_to_metric_families(text) for s in f.samples]
print(json.dumps(out))
"#;

fn python() -> Option<PathBuf> {
    python_support::python_with("prometheus_client.openmetrics.parser")
}

/// The parsed samples, or None when the scrape failed.
fn scrape(py: &Path, url: &str) -> Option<Vec<(String, Value, f64)>> {
    let o = Command::new(py).args(["-c", SCRAPE, url]).output().ok()?;
    if !o.status.success() {
        return None;
    }
    let v: Vec<(String, Value, f64)> = serde_json::from_slice(&o.stdout).ok()?;
    Some(v)
}

fn sample(s: &[(String, Value, f64)], name: &str, label: (&str, &str)) -> Option<f64> {
    s.iter()
        .find(|(n, l, _)| n == name && l[label.0] == label.1)
        .map(|(_, _, v)| *v)
}

const SCENARIO: &str = r#"
[stream]
sweep_period_s = 0.3
[process.estimator]
command = "hubwatch-estimator"
after = ["sensor-sim"]
provides = ["hubwatch/tip"]
wait = "block"
"#;

#[test]
fn the_metrics_parse_and_equal_the_summary() {
    let Some(py) = python() else { return };
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", SCENARIO);
    let sum = s.path("sum.json");
    let addr = format!("127.0.0.1:{}", free_port());
    let url = format!("http://{addr}/metrics");
    let set = spawn_hubwatch(
        "up",
        &p.prefix,
        &[
            "up",
            "--plain",
            "--config",
            cfg.to_str().unwrap(),
            "--summary-json",
            sum.to_str().unwrap(),
            "--duration",
            "4s",
            "--metrics",
            &addr,
            "--metrics-linger",
            "30s",
        ],
    );
    // While it runs: the estimator's counter moves, the bolts report.
    let mut live = Vec::new();
    let moving = wait_until(Duration::from_secs(20), || {
        live = scrape(&py, &url).unwrap_or_default();
        sample(
            &live,
            "hubwatch_process_received_total",
            ("process", "estimator"),
        )
        .unwrap_or(0.0)
            > 0.0
            && sample(&live, "hubwatch_bolt_status", ("bolt", "4")) == Some(1.0)
            // CPU % needs two readings of /proc a second apart: wait for it, not a duration.
            && live
                .iter()
                .any(|(n, _, _)| n == "hubwatch_process_cpu_percent")
    });
    assert!(moving, "no live estimator counts / green bolt 4: {live:?}");
    for name in [
        "hubwatch_process_cpu_percent",
        "hubwatch_process_latency_seconds",
        "hubwatch_tip_window_rms_meters",
    ] {
        assert!(
            live.iter().any(|(n, _, _)| n == name),
            "no {name}: {live:?}"
        );
    }
    // After the stop: the same numbers as the summary.
    assert!(
        wait_until(Duration::from_secs(30), || sum.exists()),
        "no summary"
    );
    // The file may be caught half written: read it until it parses.
    let mut summary = Value::Null;
    let parsed = wait_until(Duration::from_secs(10), || {
        let text = std::fs::read_to_string(&sum).unwrap_or_default();
        serde_json::from_str(&text).is_ok_and(|v| {
            summary = v;
            true
        })
    });
    assert!(parsed, "summary never parsed");
    let equal = |samples: &[(String, Value, f64)]| {
        let procs = summary["processes"].as_array().unwrap();
        let counts = procs.iter().all(|pr| {
            let name = pr["name"].as_str().unwrap();
            ["received", "published", "dropped", "invalid", "restarts"]
                .iter()
                .all(|k| {
                    sample(
                        samples,
                        &format!("hubwatch_process_{k}_total"),
                        ("process", name),
                    ) == pr[*k].as_f64()
                })
        });
        let bolts = summary["bolts"].as_array().unwrap().iter().all(|b| {
            let id = b["bolt_id"].to_string();
            // The wire codes of docs/contract.md; -1 stale, 0 no data.
            let code = match b["status"].as_str().unwrap() {
                "green" => 1.0,
                "yellow" => 2.0,
                "red" => 3.0,
                "invalid" => 4.0,
                "stale" => -1.0,
                _ => 0.0,
            };
            sample(samples, "hubwatch_bolt_status", ("bolt", &id)) == Some(code)
                && sample(samples, "hubwatch_bolt_torque_ftlb", ("bolt", &id))
                    == b["torque_ftlb"].as_f64()
        });
        let tip = samples
            .iter()
            .find(|(n, _, _)| n == "hubwatch_tip_estimates_total")
            .map(|(_, _, v)| *v)
            == summary["tip_estimates"].as_f64();
        counts && bolts && tip
    };
    let mut last = Vec::new();
    let same = wait_until(Duration::from_secs(10), || {
        last = scrape(&py, &url).unwrap_or_default();
        equal(&last)
    });
    assert!(
        same,
        "metrics differ from the summary:\n{summary:#}\n{last:?}"
    );
    assert!(
        summary["processes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["received"].as_f64() > Some(0.0) || p["name"] == "sensor-sim")
    );
    set.signal(libc::SIGINT);
    let (st, _, err) = set.finish(Duration::from_secs(10));
    assert!(st.is_some(), "{err}");
    if let Some(d) = summary["log_dir"].as_str() {
        let _ = std::fs::remove_dir_all(d);
    }
}
