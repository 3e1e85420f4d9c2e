//! `hubwatch top`: the dashboard attached to a running set from another terminal. It reads
//! the set's heartbeats, tip estimates and bolt statuses as a tool (its own node), the CPU
//! time of the processes the heartbeats name, and the log files of the set's newest run.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use super::model::{self, Model};
use super::{Screen, Setup, TIP_WINDOW_S, render_text};
use crate::config::Config;
use crate::latency::now_ns;
use crate::supervise::cpu::CpuMeter;
use crate::supervise::logdir::{self, Tail};
use crate::supervise::monitor::Monitor;
use crate::transport::{self, IoxNode, TransportError, create_node, service_exists};

/// Called with the model at each refresh (the metrics snapshot).
pub type OnRefresh = Box<dyn FnMut(&Model)>;

/// Options of `hubwatch top`.
#[derive(Default)]
pub struct TopOptions {
    /// Print one frame of this many columns × rows as text after listening `listen_s`, then
    /// stop (no terminal needed).
    pub once: Option<(u16, u16)>,
    /// How long `once` listens, s.
    pub listen_s: f64,
    /// The base of the log directories (as `up --log-dir`).
    pub log_dir: Option<PathBuf>,
    /// Called after each refresh of the panes.
    pub on_refresh: Option<OnRefresh>,
}

const LOG_BACKLOG: usize = 200;

/// The pane text of a log-file line `<stamp> <tag> <text>` of `process`.
fn file_line_text(process: &str, line: &str) -> (String, bool) {
    let mut it = line.splitn(3, ' ');
    let (stamp, tag, text) = (it.next().unwrap_or(""), it.next().unwrap_or(""), it.next());
    let clock = stamp.get(11..23).unwrap_or(stamp);
    match text {
        Some(t) => (format!("{clock} {process:<11} {t}"), tag == "up"),
        None => (line.to_string(), false),
    }
}

/// The newest run's log files of the prefix, their last lines into `m`, and a tail on them.
fn open_logs(cfg: &Config, opts: &TopOptions, m: &mut Model) -> Option<Tail> {
    let base = logdir::base(opts.log_dir.as_deref()).ok()?;
    let dir = logdir::run_dir(&base, &cfg.global.prefix, None).ok()?;
    let files = logdir::files(&dir, None).ok()?;
    let tail = Tail::open(&files).ok()?;
    for l in logdir::read(&files, Some(LOG_BACKLOG)).unwrap_or_default() {
        // Merged lines read `<stamp> <process> <tag> <text>`.
        let mut it = l.splitn(3, ' ');
        let (stamp, proc_, rest) = (it.next(), it.next(), it.next());
        let (text, loud) = match (stamp, proc_, rest) {
            (Some(s), Some(p), Some(r)) if files.len() > 1 => {
                file_line_text(p, &format!("{s} {r}"))
            }
            _ => file_line_text("", &l),
        };
        m.log.push(text, loud);
    }
    m.log
        .push(format!("(following the logs in {})", dir.display()), true);
    Some(tail)
}

/// Attaches once `hubwatch/stats`, `/tip` and `/bolts` exist (or whatever exists after a few
/// tries).
fn attach(node: &IoxNode, cfg: &Config) -> anyhow::Result<Monitor> {
    let prefix = &cfg.global.prefix;
    for _ in 0..50 {
        let all = ["hubwatch/stats", "hubwatch/tip", "hubwatch/bolts"]
            .iter()
            .all(|n| service_exists(node, n));
        if all {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    match Monitor::attach(node, cfg) {
        Ok(m) => Ok(m),
        Err(TransportError::NotFound { .. }) => {
            anyhow::bail!("no hubwatch set is running with prefix {prefix}")
        }
        Err(e) => Err(e.into()),
    }
}

fn refresh(m: &mut Model, mon: &Monitor, cpu: &CpuMeter, setup: &Setup, t0: u64, now: u64) {
    m.uptime_s = (now - t0) as f64 * 1e-9;
    m.procs = model::rows_from_heartbeats(mon, cpu, now);
    m.tip = model::tip_pane(mon, TIP_WINDOW_S, now);
    m.bolts = model::bolt_rows(mon, &setup.bolt_ids, now);
}

/// Runs `hubwatch top` until q (or a signal); with `once`, prints one frame instead.
///
/// # Errors
/// No set runs with the prefix; the terminal cannot be used; transport failures.
pub fn run(cfg: &Config, opts: &mut TopOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let prefix = &cfg.global.prefix;
    let node = create_node(prefix, &format!("top-{}", std::process::id()))?;
    let mut mon = attach(&node, cfg)?;
    let setup = Setup::from_config(cfg);
    let mut m = Model::new(&format!("hubwatch top · prefix {prefix} · watching"));
    let mut tail = open_logs(cfg, opts, &mut m);
    let mut cpu = CpuMeter::default();
    let t0 = now_ns();
    let mut next_cpu = t0;
    let mut screen = match opts.once {
        Some(_) => None,
        None => Some(Screen::open()?),
    };
    let end = t0 + (opts.listen_s.clamp(0.2, 60.0) * 1e9) as u64;
    loop {
        if transport::stop_requested(&node) {
            break;
        }
        mon.poll()?;
        let now = now_ns();
        if now >= next_cpu {
            next_cpu = now + 1_000_000_000;
            let pids: Vec<u32> = mon.procs.values().map(|v| v.last.pid).collect();
            cpu.sample(&pids, now);
        }
        if let Some(t) = tail.as_mut() {
            for (p, l) in t.poll().unwrap_or_default() {
                let (text, loud) = file_line_text(&p, &l);
                m.log.push(text, loud);
            }
        }
        match (&mut screen, opts.once) {
            (Some(s), _) => {
                if s.keys(&mut m) {
                    break;
                }
                if s.due() {
                    if !m.paused {
                        refresh(&mut m, &mon, &cpu, &setup, t0, now);
                        if let Some(f) = opts.on_refresh.as_mut() {
                            f(&m);
                        }
                    }
                    s.draw(&m)?;
                }
            }
            (None, Some((w, h))) if now >= end => {
                refresh(&mut m, &mon, &cpu, &setup, t0, now);
                write!(out, "{}", render_text(&m, w, h))?;
                return Ok(());
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(screen);
    Ok(())
}
