//! `hubwatch fleet simulate`, `bench` and `plot`: N hubs against a router, the scale table
//! measured here, and its figure. Parses and prints; the work is in
//! [`crate::fleet::simulate`], [`crate::fleet::bench`] and [`crate::plot::fleet`].

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::{ConnectArgs, check_secs};
use crate::fleet::simulate::{self, SimulateOptions, stop_flag};
use crate::fleet::synth::{Loosen, SynthPlan};
use crate::plot::fleet::ScalePoint;

/// `hubwatch fleet simulate`
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Hubs in all.
    #[arg(long)]
    pub hubs: usize,
    /// Of which real process sets (`hubwatch up`, own prefixes, with gateways).
    #[arg(long, default_value_t = 0)]
    pub real: usize,
    /// The site name.
    #[arg(long, default_value = "sim")]
    pub site: String,
    /// Stop after this long, s (default: until Ctrl-C).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub duration: Option<f64>,
    /// Loosen a synthetic hub's bolt: HUB:BOLT:SECONDS (index, bolt id, when); yellow, red 2 s
    /// later. Repeatable.
    #[arg(long)]
    pub loosen: Vec<Loosen>,
    /// Every synthetic hub's bolt 1 toggles yellow/green this often, s (alarm load).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration0_s, default_value_t = 0.0)]
    pub flap: f64,
    /// Seed of the synthetic tip signals.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    conn: ConnectArgs,
}

impl SimulateArgs {
    /// Runs the simulation.
    ///
    /// # Errors
    /// Bad arguments, no router, a real set that cannot start.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if let Some(why) = crate::config::fleet::chunk_error(&self.site) {
            anyhow::bail!("--site {}: {why}", self.site);
        }
        if let Some(d) = self.duration {
            check_secs("--duration", d)?;
        }
        let o = SimulateOptions {
            hubs: self.hubs,
            real: self.real,
            site: self.site.clone(),
            ends: self.conn.endpoints()?,
            duration_s: self.duration,
            plan: SynthPlan::with_defaults(self.loosen.clone(), self.flap, self.seed),
            exe: std::env::current_exe()?,
            dir: simulate::default_dir(),
        };
        let stop = stop_flag()?;
        let bar = self
            .duration
            .map(|d| crate::cli::progress::TimedBar::new(d, "fleet simulate", d >= 10.0));
        let r = simulate::simulate(&o, &stop);
        drop(bar);
        simulate::remove_dir(&o.dir);
        writeln!(out, "{}", serde_json::to_string(&r?)?)?;
        Ok(())
    }
}

/// `hubwatch fleet bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Hub counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,10,100")]
    pub hubs: Vec<usize>,
    /// Measurement window per count, s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 10.0)]
    pub seconds: f64,
    /// Print JSON rows instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
}

impl BenchArgs {
    /// Measures every count and prints the table.
    ///
    /// # Errors
    /// A count that could not be measured.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--seconds", self.seconds)?;
        let exe = std::env::current_exe()?;
        let rows = crate::fleet::bench::measure_all(&exe, &self.hubs, self.seconds, |r| {
            eprintln!("fleet bench: {} hubs measured", r.hubs);
        })?;
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&rows)?)?;
        } else {
            write!(out, "{}", crate::fleet::bench::markdown(&rows))?;
        }
        Ok(())
    }
}

/// `hubwatch fleet plot`
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The rows of `hubwatch fleet bench --json`.
    pub bench_json: PathBuf,
    /// The directory the figure goes to.
    #[arg(long, default_value = "docs/figures")]
    pub out: PathBuf,
}

impl PlotArgs {
    /// Draws the figure.
    ///
    /// # Errors
    /// An unreadable or malformed file, a figure that cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let p = &self.bench_json;
        let text = std::fs::read_to_string(p)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", p.display()))?;
        let rows: Vec<crate::fleet::bench::BenchRow> =
            serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!("{}: not the rows of `fleet bench --json`: {e}", p.display())
            })?;
        let pts: Vec<ScalePoint> = rows
            .iter()
            .map(|r| ScalePoint {
                hubs: r.hubs,
                tip_p50_ms: r.tip_p50_ms,
                tip_p99_ms: r.tip_p99_ms,
                alarm_p50_ms: r.alarm_p50_ms,
                alarm_p99_ms: r.alarm_p99_ms,
                bytes_per_s_per_hub: r.bytes_per_s_per_hub,
            })
            .collect();
        let f = crate::plot::fleet::scale(&self.out, &pts)?;
        // The table of the same rows, so the figure and the table in the docs agree.
        write!(out, "{}", crate::fleet::bench::markdown(&rows))?;
        writeln!(out, "\n![scale]({})", f.display())?;
        Ok(())
    }
}
