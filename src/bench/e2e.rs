//! The real path under load: `hubwatch up` as a child with the stream rate set, its estimates
//! received here. Acquisition → filter done comes from the estimator's own stamps, filter done →
//! received is measured here; [`filter_step`] times the configured filter alone for the
//! baseline sum (raw one-way + one step).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::Context;

use super::peer::{PeerGuard, unique_prefix};
use super::results::EndToEnd;
use crate::contract::{TipEstimate, service};
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::run::Wake;
use crate::transport::{Activity, Inputs, IoxNode, Subscriber, WaitMode, create_node, run_loop};

/// The filter's step cost, each step timed alone (≈ 20 ns of clock overhead included).
///
/// # Errors
/// The embedded configuration or the filter design failing.
pub fn filter_step(rate_hz: f64) -> anyhow::Result<Percentiles> {
    let cfg = crate::config::Config::load(None)?;
    let fcfg = crate::kalman::TipFilterConfig {
        rate_hz,
        ..cfg.tip.clone()
    };
    let mut f = crate::kalman::build(&fcfg).context("designing the tip filter")?;
    let mut h = LatencyHistogram::new();
    let mut acc = 0.0;
    for i in 0..200_000u32 {
        let y = (f64::from(i) * 0.01).sin();
        let t = now_ns();
        if let Ok(e) = f.step(y) {
            acc += e.deflection_m;
        }
        h.record(now_ns() - t);
    }
    std::hint::black_box(acc);
    Ok(h.percentiles())
}

/// The three hops of each estimate received, recorded as it arrives (no allocation).
struct Hops {
    acq_to_est: LatencyHistogram,
    est_to_rx: LatencyHistogram,
    acq_to_rx: LatencyHistogram,
    gaps: u64,
    received: u64,
    last: Option<u64>,
}

impl Hops {
    fn new() -> Self {
        Hops {
            acq_to_est: LatencyHistogram::new(),
            est_to_rx: LatencyHistogram::new(),
            acq_to_rx: LatencyHistogram::new(),
            gaps: 0,
            received: 0,
            last: None,
        }
    }

    /// Counts estimate `e` received at `t`; records its latencies when `measure`.
    fn add(&mut self, e: &TipEstimate, t: u64, measure: bool) {
        if let Some(l) = self.last {
            self.gaps += e.source_seq.saturating_sub(l + 1);
        }
        self.last = Some(e.source_seq);
        if !measure {
            return;
        }
        self.received += 1;
        self.acq_to_est
            .record(e.t_est_ns.saturating_sub(e.t_acq_ns));
        self.est_to_rx.record(t.saturating_sub(e.t_est_ns));
        self.acq_to_rx.record(t.saturating_sub(e.t_acq_ns));
    }

    fn result(&self, interval_ns: u64, estimator_dropped: Option<u64>) -> EndToEnd {
        EndToEnd {
            acq_to_est: self.acq_to_est.percentiles(),
            acq_to_est_co: self.acq_to_est.corrected(interval_ns).percentiles(),
            est_to_rx: self.est_to_rx.percentiles(),
            acq_to_rx_co: self.acq_to_rx.corrected(interval_ns).percentiles(),
            gaps_seen: self.gaps,
            estimator_dropped,
            received: self.received,
        }
    }
}

/// The estimator's `dropped` from `hubwatch up --summary-json`.
pub(super) fn estimator_dropped(json_path: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(json_path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["processes"].as_array()?.iter().find_map(|p| {
        (p["name"] == "estimator")
            .then(|| p["dropped"].as_u64())
            .flatten()
    })
}

/// Starts `hubwatch up` with `cfg_path` for `secs` (plus start-up), its summary to `json_path`.
pub(crate) fn start_set(
    hubwatch: &Path,
    cfg_path: &Path,
    json_path: &Path,
    secs: f64,
) -> anyhow::Result<PeerGuard> {
    // The configuration file names the prefix: a HUBWATCH_PREFIX of the caller would win.
    let child = Command::new(hubwatch)
        .env_remove("HUBWATCH_PREFIX")
        .env_remove("HUBWATCH_CONFIG")
        .arg("up")
        .arg("--config")
        .arg(cfg_path)
        .arg("--duration")
        .arg(format!("{}", secs + 3.0))
        .arg("--summary-json")
        .arg(json_path)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {} up", hubwatch.display()))?;
    Ok(PeerGuard::from_child(child))
}

/// Attaches to `hubwatch/tip` of a set that is starting (trying for up to 15 s).
///
/// # Errors
/// The service did not appear, or the transport refused the subscriber.
pub(crate) fn attach_tip(node: &IoxNode) -> anyhow::Result<Subscriber<TipEstimate>> {
    let t_attach = now_ns() + 15_000_000_000;
    loop {
        match Subscriber::<TipEstimate>::attach(node, service::TIP, true) {
            Ok(s) => return Ok(s),
            Err(_) if now_ns() < t_attach => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(e).context("attaching to hubwatch/tip"),
        }
    }
}

/// Hands every estimate `sub` receives to `f`, blocking between them, until `t_end_ns`.
///
/// # Errors
/// A receive failure.
pub(crate) fn each_estimate(
    node: &IoxNode,
    sub: &Subscriber<TipEstimate>,
    t_end_ns: u64,
    mut f: impl FnMut(&TipEstimate),
) -> anyhow::Result<()> {
    let inputs = Inputs::new().with(sub);
    run_loop::<anyhow::Error>(
        node,
        WaitMode::Block,
        &inputs,
        Duration::from_millis(50),
        |w| {
            if now_ns() >= t_end_ns {
                return Ok(Activity::Stop);
            }
            if w == Wake::Tick {
                return Ok(Activity::Idle);
            }
            let mut any = false;
            while let Some(e) = sub.receive()? {
                any = true;
                f(&e);
            }
            Ok(if any { Activity::Busy } else { Activity::Idle })
        },
    )?;
    Ok(())
}

/// The real path at `rate_hz` for `secs`: `hubwatch up` as a child, estimates received here.
///
/// # Errors
/// A set that cannot start, or no estimates.
pub fn run_e2e(rate_hz: f64, secs: f64, hubwatch: &Path) -> anyhow::Result<EndToEnd> {
    let prefix = unique_prefix();
    let dir = std::env::temp_dir();
    let cfg_path: PathBuf = dir.join(format!("{prefix}bench.toml"));
    let json_path: PathBuf = dir.join(format!("{prefix}summary.json"));
    std::fs::write(
        &cfg_path,
        format!("[global]\nprefix = \"{prefix}\"\n\n[stream]\naccel_rate_hz = {rate_hz:.1}\n"),
    )?;
    let result = (|| {
        let mut guard = start_set(hubwatch, &cfg_path, &json_path, secs)?;
        let node = create_node(&prefix, "bench_e2e")?;
        let sub = attach_tip(&node)?;
        let mut hops = Hops::new();
        // Skip the first second: start-up transients (filter design, first connections).
        let t_measure = now_ns() + 1_000_000_000;
        let t_end = t_measure + (secs * 1e9) as u64;
        each_estimate(&node, &sub, t_end, |e| {
            let t = now_ns();
            hops.add(e, t, t >= t_measure);
        })?;
        drop(sub);
        drop(node);
        guard.finish_ref(Duration::from_secs(8));
        if hops.received == 0 {
            anyhow::bail!("end to end: no estimates received");
        }
        Ok(hops.result((1e9 / rate_hz) as u64, estimator_dropped(&json_path)))
    })();
    let _ = std::fs::remove_file(&cfg_path);
    let _ = std::fs::remove_file(&json_path);
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    result
}
