//! `hubwatch bench --live`: the real process set (`hubwatch up` as a child, under its own
//! prefix) at each stream rate × estimator wait mode, measured from outside: CPU share of every
//! process from `/proc/<pid>/stat` over the measurement window, acquisition → estimate latency
//! from the estimates' own stamps (`t_est_ns − t_acq_ns`, every estimate of the window), and
//! the losses (the estimator's `dropped` from the summary, `source_seq` gaps seen here). The
//! evidence for the default wait mode in `hubwatch.toml` (docs/performance.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use serde::Serialize;

use super::e2e::{estimator_dropped, start_set};
use super::peer::unique_prefix;
use super::sys::proc_cpu_s;
use crate::contract::{ProcessStats, TipEstimate, name_text, service};
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::run::Wake;
use crate::transport::{Activity, Inputs, Subscriber, WaitMode, create_node, run_loop};

/// Seconds of each case before the window opens (start-up, filter design, first connections).
pub const WARMUP_S: f64 = 1.5;

/// One process's CPU over the window.
#[derive(Debug, Clone, Serialize)]
pub struct ProcCpu {
    /// Process name (`up` for the launcher itself).
    pub name: String,
    /// Its pid.
    pub pid: u32,
    /// User + system time over wall time, % of one core.
    pub cpu_pct: f64,
}

/// One rate × wait mode.
#[derive(Debug, Clone, Serialize)]
pub struct LiveCase {
    /// Stream rate, Hz.
    pub rate_hz: f64,
    /// The estimator's wait mode.
    pub mode: WaitMode,
    /// Length of the measurement window, s.
    pub window_s: f64,
    /// CPU per process over the window, launcher first.
    pub cpu: Vec<ProcCpu>,
    /// Acquisition → estimate (estimator's stamps), every estimate of the window.
    pub acq_to_est: Percentiles,
    /// Estimates received in the window.
    pub estimates: u64,
    /// Samples the estimator counted lost (`seq` gaps on its input), whole run.
    pub estimator_dropped: Option<u64>,
    /// Estimates this process missed (`source_seq` gaps on `hubwatch/tip`) in the window.
    pub tip_gaps_seen: u64,
    /// Why the case failed, if it did (the other fields are then empty).
    pub error: Option<String>,
}

impl LiveCase {
    /// The CPU % of process `name`, if it was seen.
    pub fn cpu_of(&self, name: &str) -> Option<f64> {
        self.cpu.iter().find(|p| p.name == name).map(|p| p.cpu_pct)
    }
}

/// What a live run measured.
#[derive(Debug, Clone, Serialize)]
pub struct LiveReport {
    /// The command line.
    pub command: String,
    /// CPUs online.
    pub cpus: usize,
    /// Load average (1 min) at the start: the machine may be shared.
    pub loadavg_1m: Option<f64>,
    /// The cases, rate-major.
    pub cases: Vec<LiveCase>,
}

fn loadavg_1m() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The configuration of one case: the embedded default with `prefix`, the rate and the
/// estimator's wait mode (a `[process.*]` table is replaced whole, so it is written out).
pub fn case_config(prefix: &str, rate_hz: f64, mode: WaitMode) -> String {
    format!(
        "[global]\nprefix = \"{prefix}\"\n\n[stream]\naccel_rate_hz = {rate_hz:.1}\n\n\
         [process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\n\
         provides = [\"hubwatch/tip\"]\nwait = \"{mode}\"\nrestart = \"on-failure\"\n"
    )
}

/// Counts estimates and records their latency inside the window (no allocation per sample).
struct Window {
    hist: LatencyHistogram,
    received: u64,
    gaps: u64,
    last: Option<u64>,
}

impl Window {
    fn add(&mut self, e: &TipEstimate, inside: bool) {
        if inside && let Some(l) = self.last {
            self.gaps += e.source_seq.saturating_sub(l + 1);
        }
        self.last = Some(e.source_seq);
        if inside {
            self.received += 1;
            self.hist.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
        }
    }
}

/// CPU seconds of every pid at once.
fn cpu_now(pids: &BTreeMap<String, u32>) -> BTreeMap<String, f64> {
    pids.iter()
        .filter_map(|(n, &p)| proc_cpu_s(p).map(|t| (n.clone(), t)))
        .collect()
}

/// One case: the set at `rate_hz` with the estimator in `mode`, measured for `secs`.
///
/// # Errors
/// A set that does not start, no estimates, or no heartbeat from the estimator.
pub fn run_case(
    hubwatch: &Path,
    rate_hz: f64,
    mode: WaitMode,
    secs: f64,
) -> anyhow::Result<LiveCase> {
    let prefix = unique_prefix();
    let dir = std::env::temp_dir();
    let cfg_path: PathBuf = dir.join(format!("{prefix}live.toml"));
    let json_path: PathBuf = dir.join(format!("{prefix}live.json"));
    std::fs::write(&cfg_path, case_config(&prefix, rate_hz, mode))?;
    let result = measure(
        hubwatch, &prefix, &cfg_path, &json_path, rate_hz, mode, secs,
    );
    let _ = std::fs::remove_file(&cfg_path);
    let _ = std::fs::remove_file(&json_path);
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    result
}

fn measure(
    hubwatch: &Path,
    prefix: &str,
    cfg_path: &Path,
    json_path: &Path,
    rate_hz: f64,
    mode: WaitMode,
    secs: f64,
) -> anyhow::Result<LiveCase> {
    let mut guard = start_set(hubwatch, cfg_path, json_path, secs + WARMUP_S)?;
    let node = create_node(prefix, "bench_live")?;
    let attach_by = now_ns() + 15_000_000_000;
    let (tip, stats) = loop {
        let t = Subscriber::<TipEstimate>::attach(&node, service::TIP, true);
        let s = Subscriber::<ProcessStats>::attach(&node, service::STATS, true);
        match (t, s) {
            (Ok(t), Ok(s)) => break (t, s),
            _ if now_ns() < attach_by => std::thread::sleep(Duration::from_millis(20)),
            (Err(e), _) | (_, Err(e)) => return Err(e).context("attaching to the set"),
        }
    };
    let mut pids = BTreeMap::from([("up".to_string(), guard.pid())]);
    let mut win = Window {
        hist: LatencyHistogram::new(),
        received: 0,
        gaps: 0,
        last: None,
    };
    let t_open = now_ns() + (WARMUP_S * 1e9) as u64;
    let t_close = t_open + (secs * 1e9) as u64;
    let mut cpu0: Option<(u64, BTreeMap<String, f64>)> = None;
    let inputs = Inputs::new().with(&tip).with(&stats);
    run_loop::<anyhow::Error>(
        &node,
        WaitMode::Block,
        &inputs,
        Duration::from_millis(20),
        |w| {
            let now = now_ns();
            if now >= t_close {
                return Ok(Activity::Stop);
            }
            if cpu0.is_none() && now >= t_open {
                cpu0 = Some((now, cpu_now(&pids)));
            }
            if w == Wake::Tick {
                return Ok(Activity::Idle);
            }
            let mut busy = false;
            while let Some(s) = stats.receive()? {
                busy = true;
                pids.entry(name_text(&s.name).into_owned()).or_insert(s.pid);
            }
            while let Some(e) = tip.receive()? {
                busy = true;
                win.add(&e, cpu0.is_some());
            }
            Ok(if busy { Activity::Busy } else { Activity::Idle })
        },
    )?;
    let t1 = now_ns();
    let cpu1 = cpu_now(&pids);
    drop((tip, stats, node));
    guard.finish_ref(Duration::from_secs(10));
    let Some((t0, cpu0)) = cpu0 else {
        anyhow::bail!("the measurement window never opened");
    };
    anyhow::ensure!(win.received > 0, "no estimates received in the window");
    anyhow::ensure!(
        pids.contains_key("estimator"),
        "no heartbeat from the estimator"
    );
    let wall = (t1 - t0) as f64 * 1e-9;
    let mut cpu: Vec<ProcCpu> = pids
        .iter()
        .filter_map(|(n, &pid)| {
            let (a, b) = (cpu0.get(n)?, cpu1.get(n)?);
            Some(ProcCpu {
                name: n.clone(),
                pid,
                cpu_pct: 100.0 * (b - a).max(0.0) / wall,
            })
        })
        .collect();
    cpu.sort_by_key(|p| (p.name != "up", p.name.clone()));
    Ok(LiveCase {
        rate_hz,
        mode,
        window_s: wall,
        cpu,
        acq_to_est: win.hist.percentiles(),
        estimates: win.received,
        estimator_dropped: estimator_dropped(json_path),
        tip_gaps_seen: win.gaps,
        error: None,
    })
}

/// Every rate × mode, rate-major; `progress(done, total, label)` is called before each case.
/// A failed case is kept with its error (the others still run).
pub fn run_live(
    hubwatch: &Path,
    rates: &[f64],
    modes: &[WaitMode],
    secs: f64,
    command: &str,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> LiveReport {
    let total = rates.len() * modes.len();
    let mut report = LiveReport {
        command: command.to_string(),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        loadavg_1m: loadavg_1m(),
        cases: Vec::with_capacity(total),
    };
    for &rate_hz in rates {
        for &mode in modes {
            progress(report.cases.len(), total, &format!("{rate_hz} Hz, {mode}"));
            let case = run_case(hubwatch, rate_hz, mode, secs).unwrap_or_else(|e| LiveCase {
                rate_hz,
                mode,
                window_s: 0.0,
                cpu: Vec::new(),
                acq_to_est: Percentiles::default(),
                estimates: 0,
                estimator_dropped: None,
                tip_gaps_seen: 0,
                error: Some(format!("{e:#}")),
            });
            report.cases.push(case);
        }
    }
    progress(total, total, "done");
    report
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |v| format!("{v:.1}"))
}

/// The report as a Markdown table (the terminal gets the same text).
pub fn render_table(r: &LiveReport) -> String {
    let mut o = String::new();
    o.push_str(&format!(
        "live set, {} CPU(s), load average {} at start: `{}`\n\n",
        r.cpus,
        r.loadavg_1m.map_or("?".to_string(), |l| format!("{l:.2}")),
        r.command
    ));
    o.push_str(
        "| rate Hz | estimator wait | CPU % estimator | CPU % sensor-sim | CPU % classifier | CPU % up | \
         acq→est p50 µs | p99 µs | p99.9 µs | max µs | estimates | dropped (estimator) | tip gaps seen |\n",
    );
    o.push_str("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for c in &r.cases {
        if let Some(e) = &c.error {
            o.push_str(&format!("| {} | {} | failed: {e} |\n", c.rate_hz, c.mode));
            continue;
        }
        let p = &c.acq_to_est;
        o.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.rate_hz,
            c.mode,
            pct(c.cpu_of("estimator")),
            pct(c.cpu_of("sensor-sim")),
            pct(c.cpu_of("classifier")),
            pct(c.cpu_of("up")),
            us(p.p50_ns),
            us(p.p99_ns),
            us(p.p999_ns),
            us(p.max_ns),
            c.estimates,
            c.estimator_dropped
                .map_or("?".to_string(), |d| d.to_string()),
            c.tip_gaps_seen,
        ));
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_config_sets_rate_prefix_and_the_estimators_mode() {
        let text = case_config("lv_", 10000.0, WaitMode::Hybrid);
        let cfg: toml::Value = toml::from_str(&text).unwrap();
        assert_eq!(cfg["global"]["prefix"].as_str(), Some("lv_"));
        assert_eq!(cfg["stream"]["accel_rate_hz"].as_float(), Some(10000.0));
        assert_eq!(cfg["process"]["estimator"]["wait"].as_str(), Some("hybrid"));
    }

    #[test]
    fn the_table_has_a_row_per_case_and_says_why_one_failed() {
        let ok = LiveCase {
            rate_hz: 1000.0,
            mode: WaitMode::Block,
            window_s: 2.0,
            cpu: vec![ProcCpu {
                name: "estimator".into(),
                pid: 7,
                cpu_pct: 4.31,
            }],
            acq_to_est: Percentiles {
                count: 2000,
                p50_ns: 40_000,
                p99_ns: 90_000,
                p999_ns: 150_000,
                max_ns: 400_000,
                ..Percentiles::default()
            },
            estimates: 2000,
            estimator_dropped: Some(0),
            tip_gaps_seen: 0,
            error: None,
        };
        let bad = LiveCase {
            error: Some("no estimates received in the window".into()),
            ..ok.clone()
        };
        let r = LiveReport {
            command: "hubwatch bench --live".into(),
            cpus: 2,
            loadavg_1m: Some(1.5),
            cases: vec![ok, bad],
        };
        let t = render_table(&r);
        assert!(
            t.contains(
                "| 1000 | block | 4.3 | – | – | – | 40.0 | 90.0 | 150.0 | 400.0 | 2000 | 0 | 0 |"
            ),
            "{t}"
        );
        assert!(t.contains("failed: no estimates"), "{t}");
    }
}
