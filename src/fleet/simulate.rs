//! `fleet simulate`: N hubs against one router. K of them are real process sets (`hubwatch up`
//! under their own prefixes, each with its gateway), always stopped on the way out; the rest
//! are [`SynthFleet`] hubs in this process, paced by absolute deadlines at the summary period.
//! Also the stop flag every long-running `fleet` command shares (SIGINT, SIGTERM).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::keys::HubId;
use super::session::{Endpoints, open};
use super::synth::{SynthFleet, SynthPlan};
use crate::latency::now_ns;

/// A flag raised by SIGINT or SIGTERM.
///
/// # Errors
/// The handlers cannot be installed.
pub fn stop_flag() -> std::io::Result<Arc<AtomicBool>> {
    let f = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, f.clone())?;
    }
    Ok(f)
}

/// What to simulate.
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    /// Hubs in all.
    pub hubs: usize,
    /// Of which real process sets.
    pub real: usize,
    /// The site.
    pub site: String,
    /// Where the router is.
    pub ends: Endpoints,
    /// Stop after this long (default: until a signal).
    pub duration_s: Option<f64>,
    /// The synthetic hubs' rates and script.
    pub plan: SynthPlan,
    /// The `hubwatch` executable that runs the real sets.
    pub exe: PathBuf,
    /// Where the real sets' configurations and logs go.
    pub dir: PathBuf,
}

/// A real set, stopped (SIGINT, then SIGKILL after 10 s) when dropped.
struct RealSet {
    child: Child,
}

impl Drop for RealSet {
    fn drop(&mut self) {
        let pid = self.child.id() as i32;
        // SAFETY: kill(2) on our own child; the worst case is ESRCH.
        unsafe {
            libc::kill(pid, libc::SIGINT);
        }
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The configuration of real set `k`: its own prefix, its hub name, a blocking estimator (so
/// several sets fit on a small machine).
pub fn real_set_toml(k: usize, site: &str, ends: &Endpoints) -> String {
    let connect = serde_json::to_string(&ends.connect).unwrap_or_default();
    let prefix = format!("fs{}_{k}_", std::process::id() % 100_000);
    // The real sets reach the router with the simulator's TLS files (quoted as TOML strings).
    let mut tls = String::new();
    for (key, v) in [
        ("tls_root_ca", &ends.tls_root_ca),
        ("tls_cert", &ends.tls_cert),
        ("tls_key", &ends.tls_key),
    ] {
        if let Some(v) = v {
            tls.push_str(&format!(
                "{key} = {}\n",
                serde_json::to_string(v).unwrap_or_default()
            ));
        }
    }
    format!(
        "[global]\nprefix = \"{prefix}\"\n\n[fleet]\nsite = \"{site}\"\nhub = \"real-{k}\"\nconnect = {connect}\n{tls}\n\
         [process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\n\
         provides = [\"hubwatch/tip\"]\nwait = \"block\"\n"
    )
}

fn start_real(o: &SimulateOptions, k: usize) -> anyhow::Result<RealSet> {
    let cfg = o.dir.join(format!("real-{k}.toml"));
    std::fs::write(&cfg, real_set_toml(k, &o.site, &o.ends))?;
    let log = std::fs::File::create(o.dir.join(format!("real-{k}.log")))?;
    let child = Command::new(&o.exe)
        .args(["up", "--plain", "--config"])
        .arg(&cfg)
        .env_remove("HUBWATCH_PREFIX")
        .env_remove("HUBWATCH_CONFIG")
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()?;
    Ok(RealSet { child })
}

/// What a simulation sent.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct SimulateReport {
    /// Synthetic hubs.
    pub synthetic: usize,
    /// Real sets started.
    pub real: usize,
    /// Seconds run.
    pub seconds: f64,
    /// Messages the synthetic hubs put.
    pub messages: u64,
    /// Their payload bytes.
    pub bytes: u64,
    /// Puts Zenoh refused.
    pub errors: u64,
    /// Summary periods that started late by more than one period (the machine was busy).
    pub late_steps: u64,
}

/// The synthetic hubs' names: `syn-000`, `syn-001`, …
pub fn synthetic_ids(site: &str, n: usize) -> Vec<HubId> {
    (0..n)
        .map(|i| HubId::new(site, &format!("syn-{i:03}")))
        .collect()
}

/// Runs the simulation until its duration or `stop`.
///
/// # Errors
/// A real set that cannot start, no router reachable, a declaration Zenoh refuses.
pub fn simulate(o: &SimulateOptions, stop: &AtomicBool) -> anyhow::Result<SimulateReport> {
    anyhow::ensure!(
        o.real <= o.hubs,
        "--real {} is more than --hubs {}",
        o.real,
        o.hubs
    );
    std::fs::create_dir_all(&o.dir)?;
    let mut sets = Vec::with_capacity(o.real);
    for k in 0..o.real {
        sets.push(start_real(o, k)?);
    }
    let session = open("client", &o.ends)?;
    let ids = synthetic_ids(&o.site, o.hubs - o.real);
    let t0 = now_ns();
    let mut fleet = SynthFleet::declare(&session, &ids, o.plan.clone(), t0)
        .map_err(|e| anyhow::anyhow!("declaring synthetic hubs: {e}"))?;
    eprintln!(
        "fleet simulate: {} synthetic and {} real hubs on {}",
        fleet.len(),
        o.real,
        o.ends.connect.join(",")
    );
    let period = Duration::from_secs_f64(o.plan.summary_period_s);
    let start = Instant::now();
    let end = o.duration_s.map(|d| start + Duration::from_secs_f64(d));
    let (mut next, mut late) = (start, 0u64);
    while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e) {
        fleet.step(now_ns());
        next += period;
        let now = Instant::now();
        if now > next + period {
            late += 1;
            next = now;
        }
        std::thread::sleep(next.saturating_duration_since(now));
    }
    let (messages, bytes, errors) = fleet.sent();
    drop(fleet);
    drop(sets);
    let _ = zenoh::Wait::wait(session.close());
    Ok(SimulateReport {
        synthetic: ids.len(),
        real: o.real,
        seconds: start.elapsed().as_secs_f64(),
        messages,
        bytes,
        errors,
        late_steps: late,
    })
}

/// The scratch directory of a simulation run.
pub fn default_dir() -> PathBuf {
    std::env::temp_dir().join(format!("hubwatch-fleet-sim-{}", std::process::id()))
}

/// Removes a simulation's scratch directory (best effort).
pub fn remove_dir(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
}
