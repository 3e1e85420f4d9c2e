//! The launcher behind `hubwatch up`: starts the processes of the configuration in dependency
//! order, each once the ones it names in `after` are ready (heartbeat seen and its services
//! exist, never a sleep); shows a live status; restarts a crashed process with exponential
//! backoff inside a budget per time window, and a hung one (no heartbeat for
//! `supervisor.hung_after_s`) the same way after killing it; tells systemd when the set is
//! ready; and stops the set with a ladder ([`ladder`]) on SIGINT, SIGTERM, SIGHUP or SIGQUIT,
//! after the duration, or when a process fails beyond its budget.
//!
//! Before anything starts it takes the prefix's lock in its private runtime directory
//! ([`runtime`]), so two launchers on one prefix never both run, removes what earlier runs of
//! the prefix left (run directories, dead nodes, shared memory), and writes the configuration
//! the children read into a fresh private directory. After the stop it removes all of that.

pub mod accuracy;
pub mod child;
pub mod cpu;
pub mod fresh;
pub mod ladder;
pub mod live;
pub mod logdir;
pub mod logs;
pub mod monitor;
pub mod placement;
pub mod runtime;
pub mod signals;
pub mod status;
pub mod systemd;
pub mod trace;
pub mod view;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;

use crate::config::Config;
use crate::latency::now_ns;
use crate::transport::{self, cleanup, create_node, service_exists};
use child::{State, Supervised, describe_exit};
use cpu::CpuMeter;
use live::{Control, Live, Plain, Tick};
use logs::LogSink;
use monitor::Monitor;
use systemd::Systemd;
use view::Summary;

/// Options of one `hubwatch up` run.
#[derive(Debug, Clone, Default)]
pub struct UpOptions {
    /// Stop after this many seconds (default: run until a signal).
    pub duration_s: Option<f64>,
    /// Processes not to start (an external publisher provides their services).
    pub without: Vec<String>,
    /// Also write the summary as JSON here.
    pub summary_json: Option<PathBuf>,
    /// Redraw the plain status in place (a terminal); otherwise append plain blocks.
    pub tty: bool,
    /// The base of the log directories (default: [`logdir::base`]'s state directory).
    pub log_dir: Option<PathBuf>,
}

const LOOP_PERIOD: Duration = Duration::from_millis(10);

/// How often the launcher reads its children's CPU time.
const CPU_PERIOD_NS: u64 = 1_000_000_000;

/// The launcher's node name; a live node of this name means a set runs on the prefix.
pub const LAUNCHER_NODE: &str = "launcher";

/// Why the set stopped when a signal stopped it (any of SIGINT, SIGTERM, SIGHUP, SIGQUIT).
pub const STOPPED_BY_SIGNAL: &str = "signal";

/// Why the set stopped when the person at the dashboard pressed `q`.
pub const STOPPED_BY_QUIT: &str = "quit";

fn ns(s: f64) -> u64 {
    (s.max(0.0) * 1e9) as u64
}

/// Runs the set with the plain text view; see [`up_with`].
///
/// # Errors
/// As [`up_with`].
pub fn up(cfg: &Config, opts: &UpOptions, out: &mut dyn Write) -> anyhow::Result<Summary> {
    let mut plain = Plain::new(cfg.supervisor.status_period_s, opts.tty);
    up_with(cfg, opts, &mut plain, out)
}

/// Runs the set until the duration passes, a signal arrives, the view asks to quit, or a
/// process fails beyond its budget; shows it through `live`; returns the summary (also printed
/// to `out` after the view has finished).
///
/// # Errors
/// The prefix is in use (its lock is held, or a launcher node of it is alive), the runtime
/// directory is not private, the log directory cannot be created, a process cannot be started
/// or does not become ready, or transport failures. Whatever was started is stopped and
/// cleaned up in every case.
pub fn up_with(
    cfg: &Config,
    opts: &UpOptions,
    live: &mut dyn Live,
    out: &mut dyn Write,
) -> anyhow::Result<Summary> {
    let prefix = cfg.global.prefix.clone();
    for w in &opts.without {
        if !cfg.process.contains_key(w) {
            anyhow::bail!(
                "--without {w}: no such process (have: {:?})",
                cfg.process.keys().collect::<Vec<_>>()
            );
        }
    }
    let base = runtime::base_dir_from_env();
    runtime::ensure_private_dir(&base)?;
    // Held until this function returns: nothing below runs twice on one prefix.
    let _lock = runtime::PrefixLock::acquire(&base, &prefix)?;
    let stale_dirs = runtime::remove_stale_run_dirs(&base, &prefix);
    let stale = cleanup::clean_prefix(&prefix).context("cleaning stale shared memory")?;
    // Another launcher means another set on this prefix (one that took its lock elsewhere,
    // e.g. under another runtime directory). Other live nodes (a hardware publisher started
    // first, an `echo`) are welcome; their files are left alone.
    if stale.alive_names.iter().any(|n| n == LAUNCHER_NODE) {
        anyhow::bail!(
            "prefix {prefix} is in use by a running hubwatch set (a live launcher node); stop it or use another prefix"
        );
    }
    let (log_dir, _) = logdir::create_run(&logdir::base(opts.log_dir.as_deref())?, &prefix)?;
    let logs = LogSink::new(Some(&log_dir));
    logs.say(LAUNCHER_NODE, &format!("logs: {}", log_dir.display()));
    if stale.dead_nodes_removed > 0 || !stale.files_removed.is_empty() || !stale_dirs.is_empty() {
        logs.say(
            LAUNCHER_NODE,
            &format!(
                "cleaned prefix {prefix}: {} dead node(s), {} stale file(s), {} stale run directory(ies)",
                stale.dead_nodes_removed,
                stale.files_removed.len(),
                stale_dirs.len()
            ),
        );
    }
    let run_dir = runtime::RunDir::create(&base, &prefix, &cfg.to_toml()?)?;
    let order = cfg.start_order()?;
    let mut procs: Vec<Supervised> = order
        .iter()
        .filter(|n| !opts.without.iter().any(|w| w == *n))
        .map(|n| {
            let pc = &cfg.process[*n];
            let mut p = Supervised::new(n, pc.clone());
            p.cpus = placement::cpus_for(cfg, pc, crate::config::host_cpu_count());
            p
        })
        .collect();
    // The launcher itself (its view, monitor and accuracy scorer) keeps off pinned CPUs too.
    placement::stay_off_pinned(cfg)?;
    let mut sd = Systemd::from_env();
    let mut io = Io {
        live,
        logs: &logs,
        out,
    };
    let result = supervise(
        cfg,
        opts,
        &mut procs,
        run_dir.config_path(),
        &mut sd,
        &mut io,
    );
    // Every process has exited and our node is gone: nothing of the prefix may remain.
    let _ = cleanup::clean_prefix(&prefix);
    drop(run_dir);
    if let Some(e) = sd.error.take() {
        logs.say(LAUNCHER_NODE, &format!("hubwatch up: {e}"));
    }
    let _ = io.pump();
    io.live.finish();
    let mut summary = result?;
    summary.log_dir = Some(log_dir.display().to_string());
    for p in &mut summary.processes {
        if p.last_exit.as_deref().is_some_and(|e| e != "exit 0") {
            p.last_stderr = logs.last_stderr(&p.name);
        }
    }
    // Written first: after a hang-up the terminal may be gone, the file is not.
    if let Some(p) = &opts.summary_json {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let text = view::summary_text(&summary);
    if let Ok(mut f) = std::fs::File::create(log_dir.join("summary.txt")) {
        let _ = f.write_all(text.as_bytes());
    }
    let printed = write!(io.out, "{text}").and_then(|()| io.out.flush());
    // A reader that went away with a signal (a closed terminal) is no failure of the set.
    if summary.stopped_because != STOPPED_BY_SIGNAL {
        printed?;
    }
    Ok(summary)
}

/// Where the launcher's words go: the log files and the live view (which writes to `out`).
struct Io<'a> {
    live: &'a mut dyn Live,
    logs: &'a LogSink,
    out: &'a mut dyn Write,
}

impl Io<'_> {
    /// A launcher line about `process` (or the set, as [`LAUNCHER_NODE`]).
    fn say(&mut self, process: &str, text: &str) -> anyhow::Result<()> {
        self.logs.say(process, text);
        self.pump()
    }

    /// Hands the lines that arrived to the view.
    fn pump(&mut self) -> anyhow::Result<()> {
        for l in self.logs.drain() {
            self.live.line(&l, &mut *self.out)?;
        }
        Ok(())
    }
}

/// Creates the launcher's node, runs the set and always stops it; returns the summary.
fn supervise(
    cfg: &Config,
    opts: &UpOptions,
    procs: &mut [Supervised],
    config_path: &Path,
    sd: &mut Systemd,
    io: &mut Io<'_>,
) -> anyhow::Result<Summary> {
    let node = create_node(&cfg.global.prefix, LAUNCHER_NODE)?;
    // After the node: iceoryx2 installs its own handlers (SIGQUIT among them) on its first
    // wait, inside create_node, and would replace ours if it came second.
    signals::install()?;
    let mut mon = Monitor::open(&node, cfg)?;
    let r = run(cfg, opts, &node, &mut mon, procs, config_path, sd, io);
    // Bolts and tip are judged as of now, before the shutdown ladder stops their sources.
    let judged_at = now_ns();
    sd.stopping(r.as_ref().map_or("error", |(why, _)| why.as_str()));
    if let Ok((why, _)) = &r
        && why != STOPPED_BY_SIGNAL
    {
        let _ = io.say(LAUNCHER_NODE, &format!("stopping the set ({why})"));
    }
    ladder::stop_all(&cfg.supervisor, procs);
    // The children are reaped: their final heartbeats are all in our buffer now.
    let _ = mon.poll();
    let (why, t0) = r?;
    Ok(view::summary(
        procs,
        &mon,
        (now_ns() - t0) as f64 * 1e-9,
        &why,
        judged_at,
    ))
}

/// Whether a stop was requested by any signal (iceoryx2's SIGINT/SIGTERM, our SIGHUP/SIGQUIT),
/// waiting up to `d` for one.
fn stop_signal(node: &transport::IoxNode, d: Duration) -> bool {
    signals::requested().is_some() || transport::signal::sleep(node, d)
}

/// The supervision loop; returns why it ended and when it started.
#[allow(clippy::too_many_arguments)]
fn run(
    cfg: &Config,
    opts: &UpOptions,
    node: &transport::IoxNode,
    mon: &mut Monitor,
    procs: &mut [Supervised],
    config_path: &Path,
    sd: &mut Systemd,
    io: &mut Io<'_>,
) -> anyhow::Result<(String, u64)> {
    let prefix = &cfg.global.prefix;
    let t0 = now_ns();
    let end = opts.duration_s.map(|d| t0 + ns(d));
    let mut cpu = CpuMeter::default();
    let mut next_cpu = t0;
    let signalled = |io: &mut Io<'_>| {
        if let Some(sig) = signals::requested() {
            // Best effort: after a hang-up nobody may be reading.
            let text = format!("hubwatch up: {}: stopping the set", signals::name(sig));
            let _ = io.say(LAUNCHER_NODE, &text);
        }
        Ok((STOPPED_BY_SIGNAL.to_string(), t0))
    };
    loop {
        if stop_signal(node, LOOP_PERIOD) {
            return signalled(io);
        }
        mon.poll()?;
        let now = now_ns();
        sd.tick(now);
        if end.is_some_and(|e| now >= e) {
            return Ok(("duration".into(), t0));
        }
        // A signal that arrived during this pass: children may already be exiting because of
        // it (a service manager signals them too); that is a stop, not a crash.
        if stop_signal(node, Duration::ZERO) {
            return signalled(io);
        }
        if let Some(why) = supervise_pass(cfg, mon, procs, config_path, sd, io, now)? {
            return Ok((why, t0));
        }
        start_ready(cfg, opts, node, mon, procs, config_path, now, io.logs)?;
        if !sd.ready_sent() && procs.iter().all(|p| p.state == State::Ready) {
            let text = format!("ready: {} processes on prefix {prefix}", procs.len());
            io.say(LAUNCHER_NODE, &format!("hubwatch up: {text}"))?;
            sd.ready(&text);
        }
        if now >= next_cpu {
            next_cpu = now + CPU_PERIOD_NS;
            let pids: Vec<u32> = procs.iter().filter_map(Supervised::pid).collect();
            cpu.sample(&pids, now);
        }
        io.pump()?;
        let tick = Tick {
            procs: &*procs,
            mon: &*mon,
            cpu: &cpu,
            uptime_s: (now - t0) as f64 * 1e-9,
            prefix,
            now_ns: now,
        };
        if io.live.tick(&tick, &mut *io.out)? == Control::Quit {
            return Ok((STOPPED_BY_QUIT.into(), t0));
        }
    }
}

/// One pass over the processes: kills the hung ones, reaps exits, restarts what is due.
/// Returns why the set must stop, if it must.
fn supervise_pass(
    cfg: &Config,
    mon: &Monitor,
    procs: &mut [Supervised],
    config_path: &Path,
    sd: &mut Systemd,
    io: &mut Io<'_>,
    now: u64,
) -> anyhow::Result<Option<String>> {
    let sup = &cfg.supervisor;
    // Hung processes: silent past the limit. Killed here, restarted below like a crash.
    for p in procs.iter_mut() {
        if p.state == State::Ready && p.cfg.heartbeat {
            let silent = mon.silent_for_ns(&p.name, p.started_ns, now);
            if silent > ns(sup.hung_after_s) {
                p.hangs += 1;
                p.state = State::Hung;
                p.signal(libc::SIGKILL);
                let text = format!(
                    "process {} hung (no heartbeat for {:.1} s); killing it (SIGKILL)",
                    p.name,
                    silent as f64 * 1e-9
                );
                io.say(&p.name, &text)?;
                sd.status(&format!("{} hung; restarting it", p.name));
            }
        }
    }
    // Exits and restarts.
    for p in procs.iter_mut() {
        if let Some(status) = p.poll_exit() {
            match p.after_exit(&status, sup, now) {
                Ok(Some(delay)) => {
                    let text = format!(
                        "process {} ended ({}); restart {} in {:.2} s",
                        p.name,
                        describe_exit(&status),
                        p.restarts + 1,
                        delay as f64 * 1e-9
                    );
                    io.say(&p.name, &text)?;
                }
                Ok(None) => {
                    let why = format!("process {} ended ({})", p.name, describe_exit(&status));
                    io.say(&p.name, &why)?;
                    return Ok(Some(why));
                }
                Err(n) => {
                    let why = format!(
                        "process {} crashed {n} times within {} s ({}); giving up",
                        p.name,
                        sup.restart_window_s,
                        describe_exit(&status)
                    );
                    io.say(&p.name, &why)?;
                    return Ok(Some(why));
                }
            }
        }
        if let State::Backoff(due) = p.state
            && now >= due
        {
            p.restarts += 1;
            p.spawn(config_path, &cfg.global.prefix, now, io.logs)?;
        }
    }
    Ok(None)
}

/// Starts the pending processes whose dependencies are ready, and marks started ones ready
/// once their heartbeat and services are there.
#[allow(clippy::too_many_arguments)]
fn start_ready(
    cfg: &Config,
    opts: &UpOptions,
    node: &transport::IoxNode,
    mon: &Monitor,
    procs: &mut [Supervised],
    config_path: &Path,
    now: u64,
    logs: &LogSink,
) -> anyhow::Result<()> {
    let sup = &cfg.supervisor;
    for i in 0..procs.len() {
        match procs[i].state {
            State::Pending => {
                let deps_ready = procs[i].cfg.after.iter().all(|d| {
                    opts.without.contains(d)
                        || procs
                            .iter()
                            .any(|q| &q.name == d && q.state == State::Ready)
                });
                if deps_ready {
                    procs[i].spawn(config_path, &cfg.global.prefix, now, logs)?;
                }
            }
            State::Starting => {
                let p = &procs[i];
                let beat = !p.cfg.heartbeat || mon.heartbeat_since(&p.name, p.started_ns);
                if beat && p.cfg.provides.iter().all(|s| service_exists(node, s)) {
                    procs[i].state = State::Ready;
                } else if now - p.started_ns > ns(sup.ready_timeout_s) {
                    anyhow::bail!(
                        "process {} did not become ready within {} s (heartbeat {}, services {:?})",
                        p.name,
                        sup.ready_timeout_s,
                        if beat { "seen" } else { "missing" },
                        p.cfg.provides
                    );
                }
            }
            _ => {}
        }
    }
    Ok(())
}
