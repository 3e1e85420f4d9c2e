//! The process-set subcommands: `up` (the main job), and from another terminal `status` (a
//! running set, once), `top` (the dashboard attached to a running set) and `logs` (the log
//! files of a run).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use clap::Args;

use super::common::SetArgs;
use crate::dashboard::{self, top};
use crate::metrics;
use crate::supervise::{self, UpOptions, logdir};

/// `hubwatch up`
#[derive(Debug, Args)]
pub struct UpArgs {
    /// Stop after this long: seconds, or `90s`, `5m`, `1h` (default: run until Ctrl-C,
    /// SIGTERM, SIGHUP or SIGQUIT).
    #[arg(long, value_parser = super::common::parse_duration_s)]
    pub duration: Option<f64>,
    /// Do not start this process (an external publisher provides its services); repeatable.
    #[arg(long, value_name = "PROCESS")]
    pub without: Vec<String>,
    /// Also write the final summary as JSON to this file.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// No dashboard, even on a terminal: append plain status blocks and the children's lines
    /// (for logs and the system journal; also what any non-terminal output gets).
    #[arg(long)]
    pub plain: bool,
    /// Write the run's logs under this directory, in `<prefix>/<run>/` (default:
    /// `$XDG_STATE_HOME/hubwatch`, or `~/.local/state/hubwatch`).
    #[arg(long, env = "HUBWATCH_LOG_DIR", value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Serve Prometheus/OpenMetrics text at http://ADDR/metrics (e.g. 127.0.0.1:9464).
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<std::net::SocketAddr>,
    /// After the set stops, keep serving the final numbers (the summary's) this long, so a
    /// last scrape gets them (e.g. `10s`).
    #[arg(long, value_name = "DURATION", value_parser = super::common::parse_duration_s)]
    pub metrics_linger: Option<f64>,
    #[command(flatten)]
    set: SetArgs,
}

impl UpArgs {
    /// Runs the set.
    ///
    /// # Errors
    /// A bad configuration, a busy prefix, a process that cannot start or become ready.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        // Every part the services will build is built once here: a configuration that can
        // never start is refused before anything starts.
        let cfg = self.set.load_runnable()?;
        if let Some(d) = self.duration
            && !(d > 0.0 && d.is_finite())
        {
            anyhow::bail!("--duration {d}: give a positive number of seconds");
        }
        let opts = UpOptions {
            duration_s: self.duration,
            without: self.without.clone(),
            summary_json: self.summary_json.clone(),
            tty: !self.plain && std::io::stdout().is_terminal(),
            log_dir: self.log_dir.clone(),
        };
        let setup = dashboard::Setup::from_config(&cfg);
        let shared = metrics::Shared::default();
        if let Some(addr) = self.metrics {
            let bound = metrics::server::serve(addr, shared.clone())?;
            writeln!(out, "hubwatch up: metrics at http://{bound}/metrics")?;
        }
        let mut plain = supervise::live::Plain::new(cfg.supervisor.status_period_s, false);
        let mut dash = None;
        if opts.tty {
            match dashboard::Dashboard::open(&cfg.global.prefix, setup.clone()) {
                Ok(d) => dash = Some(d),
                Err(e) => writeln!(out, "hubwatch up: no dashboard ({e}); plain text follows")?,
            }
        }
        let view: &mut dyn supervise::live::Live = match dash.as_mut() {
            Some(d) => d,
            None => &mut plain,
        };
        let summary = if self.metrics.is_some() {
            let mut metered = metrics::Metered::new(view, shared.clone(), setup);
            supervise::up_with(&cfg, &opts, &mut metered, out)?
        } else {
            supervise::up_with(&cfg, &opts, view, out)?
        };
        drop(dash);
        if self.metrics.is_some() {
            shared.update(|s| s.apply_summary(&summary));
            if let Some(l) = self.metrics_linger {
                out.flush()?;
                metrics::server::linger(l)?;
            }
        }
        if summary.failed {
            anyhow::bail!("the set stopped: {}", summary.stopped_because);
        }
        Ok(())
    }
}

/// `hubwatch status`
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// Listen this long before printing, s (heartbeats come at ~10 Hz).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 1.0)]
    pub seconds: f64,
    #[command(flatten)]
    set: SetArgs,
}

impl StatusArgs {
    /// Prints the state of a running set from its heartbeats.
    ///
    /// # Errors
    /// No set runs with this prefix, or transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        supervise::placement::stay_off_pinned(&cfg)?;
        supervise::status::run(&cfg, self.seconds, out)
    }
}

/// `hubwatch top`
#[derive(Debug, Args)]
pub struct TopArgs {
    /// Print one frame as text, COLSxROWS (e.g. `100x30`), after listening `--seconds`, instead
    /// of taking the terminal.
    #[arg(long, value_name = "COLSxROWS", value_parser = parse_size)]
    pub once: Option<(u16, u16)>,
    /// With `--once`: how long to listen first, s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 1.5)]
    pub seconds: f64,
    /// Where the set's logs are (as `up --log-dir`).
    #[arg(long, env = "HUBWATCH_LOG_DIR", value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Serve Prometheus/OpenMetrics text at http://ADDR/metrics while it runs.
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<std::net::SocketAddr>,
    #[command(flatten)]
    set: SetArgs,
}

/// `100x30` → (100, 30), at least 40×12.
fn parse_size(s: &str) -> Result<(u16, u16), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: give COLSxROWS, e.g. 100x30"))?;
    let w: u16 = w
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: columns `{w}` is not a number"))?;
    let h: u16 = h
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: rows `{h}` is not a number"))?;
    if w < 40 || h < 12 || w > 1000 || h > 1000 {
        return Err(format!("`{s}`: give 40x12 to 1000x1000"));
    }
    Ok((w, h))
}

impl TopArgs {
    /// Shows the dashboard of a running set.
    ///
    /// # Errors
    /// No set runs with this prefix; no usable terminal; transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        supervise::placement::stay_off_pinned(&cfg)?;
        if self.once.is_none() && !std::io::stdout().is_terminal() {
            anyhow::bail!("hubwatch top needs a terminal; use --once COLSxROWS for one text frame");
        }
        let mut opts = top::TopOptions {
            once: self.once,
            listen_s: self.seconds,
            log_dir: self.log_dir.clone(),
            on_refresh: None,
        };
        if let Some(addr) = self.metrics {
            let shared = metrics::Shared::default();
            metrics::server::serve(addr, shared.clone())?;
            opts.on_refresh = Some(Box::new(move |m: &dashboard::model::Model| {
                shared.set(metrics::Snapshot::from_panes(&m.procs, &m.bolts, &m.tip));
            }));
        }
        top::run(&cfg, &mut opts, out)
    }
}

/// `hubwatch logs`
#[derive(Debug, Args)]
pub struct LogsArgs {
    /// Only this process's log (e.g. `classifier`, or `launcher` for the launcher's own);
    /// all of them, merged in time order, when left out.
    pub process: Option<String>,
    /// Keep printing what is appended (until Ctrl-C).
    #[arg(long, short = 'f')]
    pub follow: bool,
    /// Only the last N lines.
    #[arg(long, short = 'n', value_name = "N")]
    pub tail: Option<usize>,
    /// The run to read (its id, as `--list` shows; default: the newest).
    #[arg(long, value_name = "ID")]
    pub run: Option<String>,
    /// List the runs of the prefix instead.
    #[arg(long)]
    pub list: bool,
    /// Where the logs are (as `up --log-dir`).
    #[arg(long, env = "HUBWATCH_LOG_DIR", value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    #[command(flatten)]
    set: SetArgs,
}

impl LogsArgs {
    /// Prints the logs of a run.
    ///
    /// # Errors
    /// No such run or process; unreadable files.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let base = logdir::base(self.log_dir.as_deref())?;
        let prefix = &cfg.global.prefix;
        if self.list {
            for r in logdir::runs(&base, prefix) {
                writeln!(out, "{r}  {}", base.join(prefix).join(&r).display())?;
            }
            return Ok(());
        }
        let dir = logdir::run_dir(&base, prefix, self.run.as_deref())?;
        let files = logdir::files(&dir, self.process.as_deref())?;
        for l in logdir::read(&files, self.tail)? {
            writeln!(out, "{l}")?;
        }
        if self.follow {
            out.flush()?;
            let node =
                crate::transport::create_node(prefix, &format!("logs-{}", std::process::id()))?;
            logdir::follow(&files, out, || crate::transport::stop_requested(&node))?;
        }
        Ok(())
    }
}
