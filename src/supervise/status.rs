//! `hubwatch status`: a running set seen from outside the launcher. It listens to the
//! heartbeats for a while and lists every process with the age of its latest heartbeat. A
//! process that sends none while it listens (SIGSTOPped, hung, or starved) is not left out:
//! iceoryx2 still lists its node as alive, so it is shown as silent.

use std::io::Write;
use std::time::Duration;

use crate::config::Config;
use crate::latency::now_ns;
use crate::transport::{self, TransportError, cleanup, create_node};

use super::monitor::Monitor;
use super::view::{self, Listened};

/// Listens to the set on the configuration's prefix for `seconds` (clamped to 0.1–60) and
/// prints what it saw to `out`.
///
/// # Errors
/// No set runs with this prefix (`hubwatch/stats` does not exist), or transport failures.
pub fn run(cfg: &Config, seconds: f64, out: &mut dyn Write) -> anyhow::Result<()> {
    let prefix = &cfg.global.prefix;
    let me = format!("status-{}", std::process::id());
    let node = create_node(prefix, &me)?;
    let mut mon = match Monitor::attach(&node, cfg) {
        Ok(m) => m,
        Err(TransportError::NotFound { .. }) => {
            anyhow::bail!("no hubwatch set is running with prefix {prefix}")
        }
        Err(e) => return Err(e.into()),
    };
    let listened_s = if seconds.is_finite() {
        seconds.clamp(0.1, 60.0)
    } else {
        1.0
    };
    let t0 = now_ns();
    let end = t0 + (listened_s * 1e9) as u64;
    while now_ns() < end {
        if transport::stop_requested(&node) {
            break;
        }
        mon.poll()?;
        std::thread::sleep(Duration::from_millis(20));
    }
    mon.poll()?;
    let alive = cleanup::alive_node_names(prefix)?;
    let (silent, other_nodes) = split_silent(cfg, &mon, &alive, &me);
    let l = Listened {
        now_ns: now_ns(),
        listened_s: (now_ns() - t0) as f64 * 1e-9,
        silent,
        other_nodes,
    };
    write!(out, "{}", view::heartbeat_text(&mon, prefix, &l))?;
    Ok(())
}

/// Splits the live nodes that sent no heartbeat into processes of the configuration (silent)
/// and the rest (the launcher, helper nodes, other tools), leaving out this tool's own node.
fn split_silent(
    cfg: &Config,
    mon: &Monitor,
    alive: &[String],
    me: &str,
) -> (Vec<String>, Vec<String>) {
    let mut silent = Vec::new();
    let mut other = Vec::new();
    for n in alive {
        if n == me || mon.procs.contains_key(n) {
            continue;
        }
        let is_process = cfg.process.get(n).is_some_and(|p| p.enabled && p.heartbeat);
        if is_process {
            silent.push(n.clone());
        } else {
            other.push(n.clone());
        }
    }
    silent.dedup();
    other.dedup();
    (silent, other)
}
