//! What watching the set costs it: one `hubwatch up` at a given rate, the estimator's own
//! acquisition → estimate latency (`t_est_ns − t_acq_ns` of every `TipEstimate`) measured
//! without observers, then with `hubwatch record` (the inputs, as its default records) and
//! `hubwatch foxglove` with a viewer subscribed to every channel ([`super::viewer`]), then
//! without again, all in one run; the two "without" phases are merged so a drift of the
//! machine's load shows as noise in both columns, not as a cost. Two layouts, each measured
//! this way: the default one (nothing pinned) and the hot path pinned (`sensor-sim` and
//! `estimator` with `cpu = "last"`, so the launcher, the classifier, the tools and this bench's
//! own threads keep off that CPU: `supervise::placement`). `hubwatch bench --observers`.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::Context;
use serde::Serialize;

use super::e2e::{attach_tip, each_estimate, start_set};
use super::peer::unique_prefix;
use super::viewer::Viewer;
use crate::contract::TipEstimate;
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::{IoxNode, Subscriber};

/// Where the set's processes run during a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// The embedded configuration: nothing pinned.
    Default,
    /// `sensor-sim` and `estimator` pinned to the last CPU; everything else off it.
    PinnedHotPath,
}

impl Layout {
    /// Both, in the order they run.
    pub const ALL: [Layout; 2] = [Layout::Default, Layout::PinnedHotPath];

    fn describe(self) -> &'static str {
        match self {
            Layout::Default => "default layout (nothing pinned)",
            Layout::PinnedHotPath => {
                "hot path pinned (sensor-sim + estimator cpu = \"last\", the rest off it)"
            }
        }
    }

    /// The set's configuration file for this layout.
    fn config(self, prefix: &str, rate_hz: f64) -> anyhow::Result<String> {
        let mut cfg: crate::config::Config = toml::from_str(crate::config::DEFAULT_TOML)?;
        cfg.global.prefix = prefix.to_string();
        cfg.stream.accel_rate_hz = rate_hz;
        for p in cfg.process.values_mut() {
            p.cpu = None;
        }
        if self == Layout::PinnedHotPath {
            for name in ["sensor-sim", "estimator"] {
                let p = cfg
                    .process
                    .get_mut(name)
                    .with_context(|| format!("the default configuration has no process {name}"))?;
                p.cpu = Some(crate::config::CpuChoice::Last);
            }
        }
        Ok(cfg.to_toml()?)
    }
}

/// What the observer case measured.
#[derive(Debug, Clone, Serialize)]
pub struct ObserversResult {
    /// Where the processes ran.
    pub layout: Layout,
    /// CPUs this bench's threads, the tools and the unpinned processes ran on (empty: any).
    pub observer_cpus: Vec<usize>,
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
    each_estimate(node, sub, t_end, |e| {
        if let Some(l) = last {
            gaps += e.source_seq.saturating_sub(l + 1);
        }
        last = Some(e.source_seq);
        h.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
    })?;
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

/// The observer case at `rate_hz` in every [`Layout`], each phase `secs` long.
///
/// # Errors
/// A set, recorder, bridge or viewer that cannot start.
pub fn run(rate_hz: f64, secs: f64, hubwatch: &Path) -> anyhow::Result<Vec<ObserversResult>> {
    Layout::ALL
        .iter()
        .map(|&l| {
            let hubwatch = hubwatch.to_path_buf();
            // On a thread of its own: its affinity (and its children's) is the layout's.
            std::thread::spawn(move || run_layout(l, rate_hz, secs, &hubwatch))
                .join()
                .map_err(|_| anyhow::anyhow!("the observer case panicked"))?
        })
        .collect()
}

/// One layout: the set, three phases, the tools.
fn run_layout(
    layout: Layout,
    rate_hz: f64,
    secs: f64,
    hubwatch: &Path,
) -> anyhow::Result<ObserversResult> {
    let prefix = unique_prefix();
    let dir = tempfile::Builder::new()
        .prefix("hubwatch-observers")
        .tempdir()?;
    let cfg_path = dir.path().join("set.toml");
    let json_path = dir.path().join("summary.json");
    let text = layout.config(&prefix, rate_hz)?;
    std::fs::write(&cfg_path, &text)?;
    // This thread (the measuring subscriber, the viewer, the tools it starts) is an observer.
    let n = crate::config::host_cpu_count();
    let cfg: crate::config::Config = toml::from_str(&text)?;
    let observer_cpus = cfg.unpinned_cpus(n).unwrap_or_default();
    if let Some(set) = crate::supervise::placement::mask(&observer_cpus) {
        crate::supervise::placement::apply(0, &set)?;
    }
    let result = (|| {
        let mut set = start_set(hubwatch, &cfg_path, &json_path, 4.0 * secs + 30.0)?;
        let node = crate::transport::create_node(&prefix, "bench_observers")?;
        let sub = attach_tip(&node)?;
        // Start-up transients (filter design, first connections) belong to no phase.
        std::thread::sleep(Duration::from_secs(1));
        let mut without = LatencyHistogram::new();
        let mut with = LatencyHistogram::new();
        let mut gaps_without = measure(&node, &sub, secs, &mut without)?;
        let d = format!("{:.1}", secs + 4.0);
        let mcap = dir.path().join("observed.mcap");
        let mcap = mcap.to_string_lossy();
        let cfg_arg = cfg_path.to_string_lossy();
        let rec_args = [
            "record",
            "--config",
            &cfg_arg,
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
            "--config",
            &cfg_arg,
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
            layout,
            observer_cpus: observer_cpus.clone(),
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

/// Every layout's case as text lines.
pub fn render(rs: &[ObserversResult]) -> String {
    rs.iter().map(render_one).collect()
}

/// One case as text lines: both columns, the ratio against its target, what the observers did.
fn render_one(r: &ObserversResult) -> String {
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
        "observers at {} Hz, {} s per phase, {}: estimator acquisition → estimate\n",
        r.rate_hz,
        r.phase_s,
        r.layout.describe()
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
