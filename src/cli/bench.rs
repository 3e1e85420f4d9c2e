//! `hubwatch bench`: the latency benchmarks of [`crate::bench`] with their baselines in the
//! same run, and the ratio guard CI runs (`--quick --guard`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::bench::live::{self, LiveReport};
use crate::bench::{self, Launcher, PeerCommand, Plan, Transport};
use crate::cli::progress::Bar;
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
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub paced_s: Option<f64>,
    /// Write the report as JSON to this file; with `--live`, a bare `--json` prints it to
    /// stdout instead of the table.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "-")]
    pub json: Option<PathBuf>,
    /// Measure the real live set instead (`hubwatch up` under its own prefix) at each of
    /// `--rates` × estimator wait `--modes`: CPU % per process, acquisition → estimate
    /// p50/p99/p99.9/max, drops.
    #[arg(long)]
    pub live: bool,
    /// With `--live`: stream rates, Hz, comma-separated (default 1000,10000,50000).
    #[arg(long, value_name = "HZ,…", value_delimiter = ',', requires = "live")]
    pub rates: Vec<f64>,
    /// With `--live`: the estimator's wait modes, comma-separated (default spin,hybrid,block).
    #[arg(long, value_name = "MODE,…", value_delimiter = ',', requires = "live")]
    pub modes: Vec<WaitMode>,
    /// With `--live`: measurement window of each case (after a 1.5 s warm-up), e.g. `10s`
    /// (default 10 s).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, requires = "live")]
    pub seconds: Option<f64>,
    /// Write the report as Markdown tables here.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Write PNG plots (latency CDFs, latency vs payload, paced hops) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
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
        let command = std::env::args()
            .map(|a| a.rsplit('/').next().unwrap_or_default().to_string())
            .take(1)
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" ");
        if self.live {
            return self.run_live(&command, out);
        }
        let json = match self.json.as_deref() {
            Some(p) if p == std::path::Path::new("-") => {
                anyhow::bail!(
                    "--json: give a file (`--json report.json`); only `--live` prints JSON to stdout"
                )
            }
            other => other,
        };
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
        let bar = Bar::new(1000, "bench", true);
        let report = {
            let mut w = bar.writer(out);
            let mut progress = |done: f64, total: f64, what: &str| {
                bar.set((1000.0 * done / total.max(1e-9)) as u64, what);
            };
            bench::run::run_with_progress(
                &plan,
                &launcher,
                Some(&hubwatch),
                &command,
                &mut w,
                &mut progress,
            )?
        };
        bar.finish();
        bench::render::finish(
            &report,
            json,
            self.markdown.as_deref(),
            self.plot.as_deref(),
            self.guard,
            out,
        )
    }
}

impl BenchArgs {
    /// `bench --live`: every rate × mode, a table (or JSON) at the end.
    fn run_live(&self, command: &str, out: &mut dyn Write) -> anyhow::Result<()> {
        let rates = if self.rates.is_empty() {
            vec![1_000.0, 10_000.0, 50_000.0]
        } else {
            self.rates.clone()
        };
        if let Some(r) = rates
            .iter()
            .find(|r| !(r.is_finite() && (1.0..=100_000.0).contains(*r)))
        {
            anyhow::bail!("--rates: {r} Hz is outside 1–100000 Hz");
        }
        let modes = if self.modes.is_empty() {
            vec![WaitMode::Spin, WaitMode::Hybrid, WaitMode::Block]
        } else {
            self.modes.clone()
        };
        let secs = self.seconds.unwrap_or(10.0);
        let to_stdout = self.json.as_deref() == Some(std::path::Path::new("-"));
        let launcher = Launcher::current(&["bench"])?;
        let total = rates.len() * modes.len();
        let bar = Bar::new(total as u64, "bench --live", !to_stdout);
        let report: LiveReport = live::run_live(
            &launcher.exe,
            &rates,
            &modes,
            secs,
            command,
            &mut |done, _, what| {
                bar.set(done as u64, what);
            },
        );
        bar.finish();
        let json = serde_json::to_string_pretty(&report)?;
        if to_stdout {
            writeln!(out, "{json}")?;
        } else {
            let table = live::render_table(&report);
            out.write_all(table.as_bytes())?;
            if let Some(p) = &self.json {
                std::fs::write(p, &json)
                    .map_err(|e| anyhow::anyhow!("--json {}: {e}", p.display()))?;
            }
            if let Some(p) = &self.markdown {
                std::fs::write(p, &table)
                    .map_err(|e| anyhow::anyhow!("--markdown {}: {e}", p.display()))?;
            }
        }
        let failed: Vec<String> = report
            .cases
            .iter()
            .filter_map(|c| {
                c.error
                    .as_ref()
                    .map(|e| format!("{} Hz {}: {e}", c.rate_hz, c.mode))
            })
            .collect();
        if !failed.is_empty() {
            anyhow::bail!(
                "bench --live: {} of {total} case(s) failed: {}",
                failed.len(),
                failed.join("; ")
            );
        }
        Ok(())
    }
}
