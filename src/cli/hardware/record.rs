//! `hubwatch record`: every message of the chosen services into one compressed MCAP file
//! ([`crate::tools::record`]); the loss of each service is printed and fails the command.

use std::io::Write;
use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use crate::cli::common::SetArgs;
use crate::contract::service;
use crate::formats::mcap::Encoding;
use crate::latency::now_ns;
use crate::tools::record::{RecordOptions, Recorder};

/// `hubwatch record`
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Output MCAP file (zstd-compressed chunks, CDR with ros2msg schemas). Written beside
    /// it as `.<name>.<random>.partial` and renamed at the end; never through a symlink.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out if it exists (without it an existing file is refused, untouched).
    #[arg(long)]
    pub force: bool,
    /// Write the round-1 layout (raw little-endian bytes, JSON layout schemas) instead of CDR.
    #[arg(long)]
    pub raw_le: bool,
    /// Services to record (default: the set's inputs, hubwatch/accel/<sensor> and every
    /// hubwatch/impedance/<bolt> of the configuration).
    pub services: Vec<String>,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s)]
    pub duration: Option<f64>,
    /// Print the per-service report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

impl RecordArgs {
    /// Records until `--duration` passes or SIGINT/SIGTERM, then finishes the file and reports.
    ///
    /// # Errors
    /// An unknown service, an unwritable file, transport failures, or any message lost.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let services: Vec<String> = if self.services.is_empty() {
            std::iter::once(service::accel(cfg.stream.sensor_id))
                .chain(cfg.hub.bolt_ids.iter().map(|&b| service::impedance(b)))
                .collect()
        } else {
            self.services.clone()
        };
        let node =
            crate::cli::common::observer_node(&cfg, &format!("record-{}", std::process::id()))?;
        let opts = RecordOptions {
            force: self.force,
            encoding: if self.raw_le {
                Encoding::RawLe
            } else {
                Encoding::Cdr
            },
        };
        let mut rec = Recorder::open(&node, &cfg, &services, &self.out, opts)?;
        eprintln!(
            "record: {} service(s) of prefix {} into {} (renamed to {} when complete)",
            services.len(),
            cfg.global.prefix,
            rec.partial_path().display(),
            self.out.display()
        );
        let end = self.duration.map(|d| now_ns() + (d.max(0.0) * 1e9) as u64);
        rec.run_until(&node, end)?;
        let (reports, path) = rec.finish()?;
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&reports)?)?;
        }
        for r in reports.iter().filter(|_| !self.json) {
            writeln!(
                out,
                "{}: {} recorded, {} lost, {} dropped by the recorder, {} publisher restart(s)",
                r.service, r.written, r.lost, r.dropped_by_recorder, r.restarts
            )?;
        }
        let total: u64 = reports.iter().map(|r| r.written).sum();
        let lost: u64 = reports.iter().map(|r| r.lost).sum();
        let dropped: u64 = reports.iter().map(|r| r.dropped_by_recorder).sum();
        if !self.json {
            writeln!(out, "wrote {total} message(s) to {}", path.display())?;
        }
        if lost > 0 || dropped > 0 {
            bail!(
                "recording is not lossless: {lost} message(s) lost before the recorder (seq \
                 gaps), {dropped} dropped by the recorder (its writer fell behind), see above"
            );
        }
        Ok(())
    }
}
