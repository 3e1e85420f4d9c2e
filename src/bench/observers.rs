//! What watching the set costs it: one `hubwatch up` at a given rate, the estimator's own
//! acquisition → estimate latency (`t_est_ns − t_acq_ns` of every `TipEstimate`) measured
//! without observers, then with `hubwatch record` (the inputs, as its default records) and
//! `hubwatch foxglove` with a viewer subscribed to every channel ([`super::viewer`]), then
//! without again, all in one run; the two "without" phases are merged so a drift of the
//! machine's load shows as noise in both columns, not as a cost. `hubwatch bench --observers`.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::Context;
use serde::Serialize;

use super::e2e::start_set;
use super::peer::unique_prefix;
use super::viewer::Viewer;
use crate::contract::{TipEstimate, service};
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::run::Wake;
use crate::transport::{Activity, Inputs, IoxNode, Subscriber, WaitMode, run_loop};

/// What the observer case measured.
#[derive(Debug, Clone, Serialize)]
pub struct ObserversResult {
    /// Stream rate, Hz.
    pub rate_hz: f64,
    /// Seconds of each phase (the "without" column has two).
    pub phase_s: f64,
    /// Acquisition → estimate without observers (before and after), ns.
    pub without: Percentiles,
    /// The same with the recorder and the Foxglove bridge (and its viewer) attached, ns.
    pub with: Percentiles,
    /// `with.p99 / without.p99` (target ≤ 1.2).
    pub p99_ratio: f64,
    /// Estimates missing (`source_seq` gaps) seen by the bench without / with observers.
    pub gaps_without: u64,
    /// See `gaps_without`.
    pub gaps_with: u64,
    /// The recorder's report (`record --json`), as it printed it.
    pub recorder: serde_json::Value,
    /// The bridge's report (`foxglove --json`), as it printed it.
    pub bridge: serde_json::Value,
    /// Messages the viewer received.
    pub viewer_received: u64,
}

/// Estimator latency of one phase.
fn measure(
    node: &IoxNode,
    sub: &Subscriber<TipEstimate>,
    secs: f64,
    h: &mut LatencyHistogram,
) -> anyhow::Result<u64> {
    // Whatever queued before the phase belongs to the one before.
    while sub.receive()?.is_some() {}
    let t_end = now_ns() + (secs * 1e9) as u64;
    let (mut gaps, mut last) = (0u64, None::<u64>);
    let inputs = Inputs::new().with(sub);
    run_loop::<anyhow::Error>(
        node,
        WaitMode::Block,
        &inputs,
        Duration::from_millis(50),
        |w| {
            if now_ns() >= t_end {
                return Ok(Activity::Stop);
            }
            if w == Wake::Tick {
                return Ok(Activity::Idle);
            }
            while let Some(e) = sub.receive()? {
                if let Some(l) = last {
                    gaps += e.source_seq.saturating_sub(l + 1);
                }
                last = Some(e.source_seq);
                h.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
            }
            Ok(Activity::Busy)
        },
    )?;
    Ok(gaps)
}

/// A `hubwatch` tool on the set, its stdout collected on a thread, killed if still running
/// when dropped.
struct Tool {
    child: Child,
    out: Option<std::thread::JoinHandle<String>>,
}

impl Tool {
    fn start(
        hubwatch: &Path,
        prefix: &str,
        args: &[&str],
        stderr: Stdio,
    ) -> anyhow::Result<(Tool, Option<std::process::ChildStderr>)> {
        let mut child = Command::new(hubwatch)
            .args(args)
            .env("HUBWATCH_PREFIX", prefix)
            .env_remove("HUBWATCH_CONFIG")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .with_context(|| format!("starting hubwatch {}", args.join(" ")))?;
        let mut stdout = child.stdout.take();
        let out = std::thread::spawn(move || {
            let mut s = String::new();
            if let Some(o) = stdout.as_mut() {
                let _ = o.read_to_string(&mut s);
            }
            s
        });
        let err = child.stderr.take();
        Ok((
            Tool {
                child,
                out: Some(out),
            },
            err,
        ))
    }

    /// Waits for the exit (the tools run with `--duration`) and parses the JSON report.
    fn report(mut self, limit: Duration) -> serde_json::Value {
        let t_end = now_ns() + limit.as_nanos() as u64;
        while now_ns() < t_end && matches!(self.child.try_wait(), Ok(None)) {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        let text = self
            .out
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_default();
        serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text))
    }
}

impl Drop for Tool {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The port in the bridge's `ws://HOST:PORT` line on stderr (the rest is drained).
fn bridge_port(err: Option<std::process::ChildStderr>) -> anyhow::Result<u16> {
    let err = err.context("the bridge's stderr")?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if let Some(at) = line.find("ws://") {
                let rest = &line[at + 5..];
                let port = rest
                    .split([' ', '('])
                    .next()
                    .and_then(|hp| hp.rsplit(':').next())
                    .and_then(|p| p.parse::<u16>().ok());
                if let Some(p) = port {
                    let _ = tx.send(p);
                }
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(20))
        .context("the bridge did not say where it listens")
}

/// The observer case at `rate_hz`, each phase `secs` long.
///
/// # Errors
/// A set, recorder, bridge or viewer that cannot start.
pub fn run(rate_hz: f64, secs: f64, hubwatch: &Path) -> anyhow::Result<ObserversResult> {
    let prefix = unique_prefix();
    let dir = tempfile::Builder::new()
        .prefix("hubwatch-observers")
        .tempdir()?;
    let cfg_path = dir.path().join("set.toml");
    let json_path = dir.path().join("summary.json");
    std::fs::write(
        &cfg_path,
        format!("[global]\nprefix = \"{prefix}\"\n\n[stream]\naccel_rate_hz = {rate_hz:.1}\n"),
    )?;
    let result = (|| {
        let mut set = start_set(hubwatch, &cfg_path, &json_path, 4.0 * secs + 30.0)?;
        let node = crate::transport::create_node(&prefix, "bench_observers")?;
        let t_attach = now_ns() + 15_000_000_000;
        let sub = loop {
            match Subscriber::<TipEstimate>::attach(&node, service::TIP, true) {
                Ok(s) => break s,
                Err(_) if now_ns() < t_attach => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => return Err(e).context("attaching to hubwatch/tip"),
            }
        };
        // Start-up transients (filter design, first connections) belong to no phase.
        std::thread::sleep(Duration::from_secs(1));
        let mut without = LatencyHistogram::new();
        let mut with = LatencyHistogram::new();
        let mut gaps_without = measure(&node, &sub, secs, &mut without)?;
        let d = format!("{:.1}", secs + 4.0);
        let mcap = dir.path().join("observed.mcap");
        let mcap = mcap.to_string_lossy();
        let rec_args = [
            "record",
            "--force",
            "--json",
            "--duration",
            &d,
            "--out",
            &mcap,
        ];
        // The recorder's stderr goes to a file: a closed pipe would fail its messages.
        let rec_err = std::fs::File::create(dir.path().join("record.err"))?;
        let (rec, _) = Tool::start(hubwatch, &prefix, &rec_args, Stdio::from(rec_err))?;
        let fox_args = [
            "foxglove",
            "--listen",
            "127.0.0.1:0",
            "--json",
            "--duration",
            &d,
        ];
        let (fox, err) = Tool::start(hubwatch, &prefix, &fox_args, Stdio::piped())?;
        let viewer = Viewer::connect(bridge_port(err)?)?;
        std::thread::sleep(Duration::from_secs(1));
        let gaps_with = measure(&node, &sub, secs, &mut with)?;
        let viewer_received = viewer.finish()?;
        let mut recorder = rec.report(Duration::from_secs(30));
        if !recorder.is_array() {
            let why = std::fs::read_to_string(dir.path().join("record.err")).unwrap_or_default();
            recorder = serde_json::json!({ "failed": why.trim() });
        }
        let bridge = fox.report(Duration::from_secs(30));
        std::thread::sleep(Duration::from_secs(1));
        gaps_without += measure(&node, &sub, secs, &mut without)?;
        drop(sub);
        drop(node);
        set.finish_ref(Duration::from_secs(10));
        let (w, o) = (with.percentiles(), without.percentiles());
        Ok(ObserversResult {
            rate_hz,
            phase_s: secs,
            p99_ratio: w.p99_ns as f64 / o.p99_ns.max(1) as f64,
            without: o,
            with: w,
            gaps_without,
            gaps_with,
            recorder,
            bridge,
            viewer_received,
        })
    })();
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    result
}

/// The case as text lines: both columns, the ratio against its target, what the observers did.
pub fn render(r: &ObserversResult) -> String {
    use crate::latency::hist::fmt_ns;
    let row = |name: &str, p: &Percentiles| {
        format!(
            "  {name:<34} p50 {:>9}  p99 {:>9}  p99.9 {:>9}  max {:>9}  ({} estimates)\n",
            fmt_ns(p.p50_ns),
            fmt_ns(p.p99_ns),
            fmt_ns(p.p999_ns),
            fmt_ns(p.max_ns),
            p.count
        )
    };
    let sum = |v: &serde_json::Value, key: &str| -> u64 {
        v.as_array()
            .map(|a| a.iter().filter_map(|x| x[key].as_u64()).sum())
            .unwrap_or(0)
    };
    let rec = &r.recorder;
    let fox = &r.bridge;
    let mut s = format!(
        "observers at {} Hz, {} s per phase: estimator acquisition → estimate\n",
        r.rate_hz, r.phase_s
    );
    s += &row("without (before + after)", &r.without);
    s += &row("with record + foxglove + viewer", &r.with);
    s += &format!(
        "  p99 with / without {:.2} (target ≤ 1.2: {}); estimates missed {} / {}\n",
        r.p99_ratio,
        if r.p99_ratio <= 1.2 { "met" } else { "MISSED" },
        r.gaps_without,
        r.gaps_with
    );
    if let Some(why) = rec["failed"].as_str() {
        s += &format!("  record FAILED: {why}\n");
    }
    s += &format!(
        "  record: {} written, {} lost, {} dropped by the recorder; foxglove: {} sent, {} lost; \
         viewer received {}\n",
        sum(rec, "written"),
        sum(rec, "lost"),
        sum(rec, "dropped_by_recorder"),
        fox["total"]["sent"],
        fox["total"]["lost"],
        r.viewer_received
    );
    s
}
