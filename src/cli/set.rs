//! The process-set subcommands: `up` (the main job) and `status` (a running set, from another
//! terminal).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use clap::Args;

use super::common::SetArgs;
use crate::supervise::{self, UpOptions};

/// `hubwatch up`
#[derive(Debug, Args)]
pub struct UpArgs {
    /// Stop after this many seconds (default: run until Ctrl-C, SIGTERM, SIGHUP or SIGQUIT).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Do not start this process (an external publisher provides its services); repeatable.
    #[arg(long, value_name = "PROCESS")]
    pub without: Vec<String>,
    /// Also write the final summary as JSON to this file.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Never redraw the status in place, even on a terminal: append plain blocks (for logs
    /// and the system journal).
    #[arg(long)]
    pub plain: bool,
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
        };
        let summary = supervise::up(&cfg, &opts, out)?;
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
    #[arg(long, default_value_t = 1.0)]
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
        supervise::status::run(&cfg, self.seconds, out)
    }
}
