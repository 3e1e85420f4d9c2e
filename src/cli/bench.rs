//! `hubwatch bench`: the latency benchmarks of [`crate::bench`] with their baselines in the
//! same run, and the ratio guard CI runs (`--quick --guard`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::bench::{self, Launcher, PeerCommand, Plan, Transport};
use crate::transport::WaitMode;

/// `hubwatch bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// About a minute: fewer sizes and samples (the CI guard's mode).
    #[arg(long)]
    pub quick: bool,
    /// Fail (exit 1) on gross regressions against the in-run baseline: hubwatch / raw iceoryx2
    /// p50 over 3× or p99 over 5×. Never on absolute times.
    #[arg(long)]
    pub guard: bool,
    /// Only these transports; repeatable.
    #[arg(long, value_name = "T", value_enum)]
    pub transport: Vec<Transport>,
    /// Only these wait modes (spin, block, hybrid); repeatable.
    #[arg(long, value_name = "MODE")]
    pub mode: Vec<WaitMode>,
    /// Payload sizes, bytes, for every mode (default: the plan's sweep); repeatable.
    #[arg(long, value_name = "BYTES")]
    pub payload: Vec<usize>,
    /// Paced rates, Hz (default: the plan's); `0` skips the paced runs; repeatable.
    #[arg(long, value_name = "HZ")]
    pub rate: Vec<f64>,
    /// Seconds per paced run (default: the plan's).
    #[arg(long)]
    pub paced_s: Option<f64>,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the report as Markdown tables here.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Write PNG plots (latency CDFs, latency vs payload, paced hops) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Only the observer case: the estimator's acquisition → estimate latency with and without
    /// `record` and the Foxglove bridge (with a viewer) attached, in one run, at the first
    /// `--rate` (default 10 000 Hz), each phase `--paced-s` long (default 20 s).
    #[arg(long)]
    pub observers: bool,
    /// Internal: run as the peer process of a measurement (hidden subcommands).
    #[command(subcommand)]
    pub peer: Option<PeerCommand>,
}

impl BenchArgs {
    /// Runs the benchmarks (or the peer role).
    ///
    /// # Errors
    /// Bad arguments, unwritable outputs, or a failed guard.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if let Some(peer) = &self.peer {
            return bench::run_peer(peer);
        }
        if self.observers {
            let rate = self.rate.first().copied().unwrap_or(10_000.0);
            let secs = self.paced_s.unwrap_or(20.0);
            let hubwatch = Launcher::current(&["bench"])?.exe;
            let r = bench::observers::run(rate, secs, &hubwatch)?;
            write!(out, "{}", bench::observers::render(&r))?;
            if let Some(p) = &self.json {
                std::fs::write(p, serde_json::to_string_pretty(&r)?)?;
            }
            return Ok(());
        }
        let mut plan = if self.quick {
            Plan::quick()
        } else {
            Plan::full()
        };
        plan.narrow(
            &self.transport,
            &self.mode,
            &self.payload,
            &self.rate,
            self.paced_s,
        );
        let launcher = Launcher::current(&["bench"])?;
        let hubwatch = launcher.exe.clone();
        let command = std::env::args()
            .map(|a| a.rsplit('/').next().unwrap_or_default().to_string())
            .take(1)
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" ");
        let report = bench::run(&plan, &launcher, Some(&hubwatch), &command, out)?;
        bench::render::finish(
            &report,
            self.json.as_deref(),
            self.markdown.as_deref(),
            self.plot.as_deref(),
            self.guard,
            out,
        )
    }
}
