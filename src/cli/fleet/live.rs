//! `hubwatch fleet status`, `watch` and `query`: the control room's view of the hubs and raw
//! data on demand. Parses and prints; the work is in [`crate::fleet::client`] and
//! [`crate::fleet::watch`].

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;

use super::{ConnectArgs, check_secs};
use crate::fleet::client::{Fleet, query_to_mcap};
use crate::fleet::keys::HubId;
use crate::fleet::simulate::stop_flag;
use crate::fleet::text::hubs_table;
use crate::fleet::watch::{WatchOptions, watch};
use crate::latency::now_ns;

/// `hubwatch fleet status`
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    conn: ConnectArgs,
    /// Listen this long before printing, s (health comes once a second).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration0_s, default_value_t = 1.5)]
    pub wait: f64,
    /// Print the view as JSON.
    #[arg(long)]
    pub json: bool,
}

impl StatusArgs {
    /// Listens for `--wait` seconds and prints every hub.
    ///
    /// # Errors
    /// No router reachable.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--wait", self.wait)?;
        let mut f = Fleet::connect(&self.conn.endpoints()?)?;
        f.pump(
            Instant::now() + Duration::from_secs_f64(self.wait),
            |_, _| {},
        );
        if self.json {
            writeln!(out, "{}", f.view.to_json())?;
        } else {
            write!(out, "{}", hubs_table(&f.view, now_ns()))?;
        }
        Ok(())
    }
}

/// `hubwatch fleet watch`
#[derive(Debug, Args)]
pub struct WatchArgs {
    #[command(flatten)]
    conn: ConnectArgs,
    /// One JSON object per line (alarms, liveliness, and the view every `--every` s).
    #[arg(long)]
    pub json: bool,
    /// Plain lines even on a terminal.
    #[arg(long)]
    pub plain: bool,
    /// Print the hubs this often (plain lines), s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 2.0)]
    pub every: f64,
    /// Stop after this long, s (default: until q or Ctrl-C).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub duration: Option<f64>,
}

impl WatchArgs {
    /// Watches: the screen on a terminal, lines otherwise.
    ///
    /// # Errors
    /// No router reachable, or output failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        check_secs("--every", self.every)?;
        if let Some(d) = self.duration {
            check_secs("--duration", d)?;
        }
        let stop = stop_flag()?;
        let mut f = Fleet::connect(&self.conn.endpoints()?)?;
        let o = WatchOptions {
            json: self.json,
            every_s: self.every,
            duration_s: self.duration,
            screen: !self.json && !self.plain && std::io::stdout().is_terminal(),
            title: self.conn.connect.clone(),
        };
        watch(&mut f, &o, &stop, out)
    }
}

/// `hubwatch fleet query`
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The hub, SITE/HUB.
    pub hub: String,
    /// Seconds of raw data (the gateway keeps `fleet.raw_ring_s`).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub seconds: f64,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The sensor.
    #[arg(long, default_value_t = 0)]
    pub sensor: u32,
    /// How long to wait for the answer, s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 10.0)]
    pub timeout: f64,
    #[command(flatten)]
    conn: ConnectArgs,
}

impl QueryArgs {
    /// Asks the hub and writes the file.
    ///
    /// # Errors
    /// A bad hub name, no answer, an error answer, an unwritable file.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let id = HubId::parse_cli(&self.hub)
            .ok_or_else(|| anyhow::anyhow!("{}: write SITE/HUB (A–Z, a–z, 0–9, _, -)", self.hub))?;
        check_secs("--seconds", self.seconds)?;
        check_secs("--timeout", self.timeout)?;
        let t = Duration::from_secs_f64(self.timeout);
        let ends = self.conn.endpoints()?;
        let r = query_to_mcap(&ends, &id, self.sensor, self.seconds, t, &self.out)?;
        writeln!(
            out,
            "{}: {} samples of {id} sensor {} ({:.3} s) → {}",
            self.hub,
            r.samples,
            self.sensor,
            r.span_s,
            self.out.display()
        )?;
        Ok(())
    }
}
