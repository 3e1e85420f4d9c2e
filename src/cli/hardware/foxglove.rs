//! `hubwatch foxglove`: the live Foxglove WebSocket bridge of a running set
//! ([`crate::tools::foxglove`]), alone or as the set's process `foxglove`; prints where it
//! listens, then per service what it received, sent, decimated and lost.

use std::io::Write;

use clap::Args;

use crate::cli::common::{SetArgs, parse_duration_s};
use crate::config::foxglove::{FOXGLOVE_PROCESS, split_listen};
use crate::formats::launch::env;
use crate::latency::now_ns;
use crate::tools::foxglove::{Bridge, BridgeOptions};

/// `hubwatch foxglove`
#[derive(Debug, Args)]
pub struct FoxgloveArgs {
    /// WebSocket address, HOST:PORT (default `foxglove.listen`, 127.0.0.1:8765; port 0 picks
    /// a free port, printed at start). The protocol has no authentication: keep it local.
    #[arg(long)]
    pub listen: Option<String>,
    /// Forward one acceleration sample in N (default `foxglove.accel_decimate`, 10).
    #[arg(long, value_name = "N")]
    pub accel_decimate: Option<u32>,
    /// Stop after this long (seconds or 10s, 5m; default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = parse_duration_s)]
    pub duration: Option<f64>,
    /// Print the final report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Process name in heartbeats (set by `up`).
    #[arg(long, env = env::NAME, default_value = FOXGLOVE_PROCESS, hide = true)]
    pub name: String,
    /// Restarts so far (set by `up`).
    #[arg(long, env = env::RESTARTS, default_value_t = 0, hide = true)]
    pub restarts: u64,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

impl FoxgloveArgs {
    /// Serves the set until `--duration` passes or SIGINT/SIGTERM, then reports.
    ///
    /// # Errors
    /// A bad address or configuration, an address in use, transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let listen = self.listen.as_deref().unwrap_or(&cfg.foxglove.listen);
        let (host, port) = split_listen(listen).map_err(|e| anyhow::anyhow!("--listen: {e}"))?;
        let accel_decimate = self.accel_decimate.unwrap_or(cfg.foxglove.accel_decimate);
        if accel_decimate == 0 {
            anyhow::bail!("--accel-decimate 0: give 1 (every sample) or more");
        }
        let opts = BridgeOptions {
            name: self.name.clone(),
            host,
            port,
            accel_decimate,
            client_backlog: cfg.foxglove.client_backlog as usize,
            duration_s: self.duration,
            restarts: self.restarts,
            // Inside the set (the launcher names the process) a port in use must not stop it.
            wait_for_address: std::env::var_os(env::NAME).is_some(),
        };
        let node = crate::cli::common::observer_node(&cfg, &self.name)?;
        let bridge = Bridge::start(&node, &cfg, &opts)?;
        eprintln!("{}", bridge.serving_line());
        let end = self.duration.map(|d| now_ns() + (d * 1e9) as u64);
        let r = bridge.run_until(&node, end)?;
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&r)?)?;
            return Ok(());
        }
        for t in &r.topics {
            let c = &t.counts;
            writeln!(
                out,
                "{}: {} received, {} sent, {} decimated, {} lost, {} subscription(s)",
                t.topic, c.received, c.sent, c.decimated, c.lost, c.subscriptions
            )?;
        }
        writeln!(
            out,
            "{} client(s), {} message(s) sent, {} lost by the bridge (its buffer overflowed)",
            r.clients, r.total.sent, r.total.lost
        )?;
        Ok(())
    }
}
