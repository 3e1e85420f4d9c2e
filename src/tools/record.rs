//! `record` as library code: every message of the chosen services into one MCAP file
//! ([`crate::formats::mcap`]), subscribed with the set's own QoS (so it may start before or
//! after the publishers), with the loss of each service judged by the one [`StreamSet`] under
//! the contract's `seq` rule. Messages go to the file through a writer thread
//! ([`super::record_sink`]). Loss is never silent: the report gives it exactly, before the
//! recorder (`lost`) and in it (`dropped_by_recorder`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;

use crate::config::Config;
use crate::contract::ServiceKind;
use crate::contract::print::{self, Sizing};
use crate::formats::mcap::{Channel, Encoding, McapWriter, Stamps, output};
use crate::latency::now_ns;
use crate::stream::{StreamSet, TrackerConfig};
use crate::transport::{IoxNode, signal};

use super::any::{AnySubscriber, Message};
use super::error::ToolError;
use super::record_sink::{Item, Pushed, Sink};

/// What one service's recording did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TapReport {
    /// Service name.
    pub service: String,
    /// Messages written.
    pub written: u64,
    /// Messages lost before the recorder (missing `seq` values while recording).
    pub lost: u64,
    /// Messages the recorder received but could not keep: its queue to the writer thread was
    /// full (the disk or the compressor fell behind). Never silent: a non-zero value fails
    /// `record`.
    pub dropped_by_recorder: u64,
    /// Messages recorded that did not continue their publisher's `seq` (backwards, a jump)
    /// or carried a bad stamp: written all the same.
    pub out_of_order: u64,
    /// Publishers heard.
    pub publishers: u64,
    /// Times a publisher started over: a new publisher replacing the old one, or a `seq` reset
    /// of the same one (on `hubwatch/stats` every process publishes, so only resets count).
    pub restarts: u64,
}

struct Tap {
    name: String,
    channel: Channel,
    sub: AnySubscriber,
    streams: StreamSet,
    written: u64,
    dropped: u64,
}

impl Tap {
    fn report(&self) -> TapReport {
        let c = self.streams.totals();
        let publishers = self.streams.len() as u64;
        let replaced = if self.channel.kind() == ServiceKind::Stats {
            0
        } else {
            publishers.saturating_sub(1)
        };
        TapReport {
            service: self.name.clone(),
            written: self.written,
            lost: c.lost,
            dropped_by_recorder: self.dropped,
            out_of_order: c.rejected(),
            publishers,
            restarts: c.resyncs.saturating_add(replaced),
        }
    }
}

fn item(ch: Channel, st: Stamps, m: &Message<'_>) -> Option<Item> {
    let b: &[u8] = match m {
        Message::Accel(x) => bytemuck::bytes_of(*x),
        Message::Sweep(h, p) => {
            return Some(Item::Sweep {
                ch,
                st,
                header: **h,
                points: p.to_vec(),
            });
        }
        Message::Tip(x) => bytemuck::bytes_of(*x),
        Message::Bolts(x) => bytemuck::bytes_of(*x),
        Message::TruthTip(x) => bytemuck::bytes_of(*x),
        Message::TruthBolts(x) => bytemuck::bytes_of(*x),
        Message::Stats(x) => bytemuck::bytes_of(*x),
    };
    Item::fixed(ch, st, b)
}

/// How to record.
#[derive(Debug, Clone, Copy)]
pub struct RecordOptions {
    /// Replace an existing output file.
    pub force: bool,
    /// The file's encoding (CDR unless asked for the round-1 layout).
    pub encoding: Encoding,
}

/// A recording in progress.
pub struct Recorder {
    sink: Sink,
    output: output::Output,
    taps: Vec<Tap>,
    /// CLOCK_REALTIME − CLOCK_MONOTONIC at the start, ns: log times are realtime.
    realtime_offset_ns: i128,
}

fn realtime_offset_ns(encoding: Encoding) -> i128 {
    if encoding == Encoding::RawLe {
        return 0;
    }
    let real = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    real - i128::from(now_ns())
}

fn command_out(cmd: &str, args: &[&str]) -> String {
    std::process::Command::new(cmd)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// The metadata records and the calibration attachment every recording starts with.
fn describe(w: &mut McapWriter, cfg: &Config, services: &[String]) -> Result<(), ToolError> {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let dir = env!("CARGO_MANIFEST_DIR");
    let info = BTreeMap::from([
        ("version".into(), env!("CARGO_PKG_VERSION").to_string()),
        (
            "commit".into(),
            command_out("git", &["-C", dir, "rev-parse", "HEAD"]),
        ),
        ("host".into(), host.trim().to_string()),
        ("prefix".into(), cfg.global.prefix.clone()),
        ("services".into(), services.join(",")),
        ("iceoryx2".into(), crate::contract::ICEORYX2_VERSION.into()),
    ]);
    w.write_metadata("hubwatch", info)?;
    let toml = cfg
        .to_toml()
        .map_err(|e| ToolError::Input(format!("the effective configuration: {e}")))?;
    w.write_metadata("config", BTreeMap::from([("toml".into(), toml)]))?;
    let sizing = Sizing {
        rate_hz: cfg.stream.accel_rate_hz,
        buffer_s: cfg.stream.buffer_s,
    };
    let json = print::json(sizing).map_err(|e| ToolError::Input(format!("contract: {e}")))?;
    w.write_metadata("contract", BTreeMap::from([("json".into(), json)]))?;
    let (name, data) = match &cfg.bolts.calibration_file {
        Some(f) => (
            f.clone(),
            std::fs::read(f).map_err(|e| ToolError::Input(format!("calibration {f}: {e}")))?,
        ),
        None => (
            "calibration/default.toml".into(),
            crate::bolts::calibration::DEFAULT_CALIBRATION_TOML
                .as_bytes()
                .to_vec(),
        ),
    };
    let t = (realtime_offset_ns(Encoding::Cdr) + i128::from(now_ns())).max(0) as u64;
    w.attach(&name, "application/toml", &data, t)?;
    Ok(())
}

impl Recorder {
    /// Checks every name and the output path first, then creates the partial output file
    /// beside `out`, subscribes to `services` with the set's QoS and starts the writer thread.
    ///
    /// # Errors
    /// A name outside the contract, a refused or unwritable output, or transport failures.
    pub fn open(
        node: &IoxNode,
        cfg: &Config,
        services: &[String],
        out: &Path,
        opts: RecordOptions,
    ) -> Result<Self, ToolError> {
        let kinds = services
            .iter()
            .map(|s| {
                ServiceKind::from_name(s)
                    .ok_or_else(|| ToolError::Input(format!("{s:?} is not a hubwatch service")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let names: Vec<String> = services
            .iter()
            .map(|s| crate::contract::service::normalize(s).to_string())
            .collect();
        let (output, file) = output::create(out, opts.force)?;
        let partial = output.partial_path().display().to_string();
        let mut writer = McapWriter::new(file, &partial, opts.encoding)?;
        describe(&mut writer, cfg, &names)?;
        let mut taps = Vec::with_capacity(services.len());
        for (name, kind) in names.iter().zip(kinds) {
            let qos = kind.qos(cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
            taps.push(Tap {
                name: name.clone(),
                channel: writer.add_service(name, kind)?,
                sub: AnySubscriber::open(node, name, kind, &qos, false)?,
                streams: StreamSet::new(TrackerConfig::any_rate()),
                written: 0,
                dropped: 0,
            });
        }
        let sink = Sink::start(writer).map_err(|source| crate::formats::mcap::McapError::Io {
            path: partial,
            source,
        })?;
        Ok(Recorder {
            sink,
            output,
            taps,
            realtime_offset_ns: realtime_offset_ns(opts.encoding),
        })
    }

    /// The partial file being written (renamed onto the target by [`Self::finish`]).
    pub fn partial_path(&self) -> &Path {
        self.output.partial_path()
    }

    /// Queues every message waiting on every service for the writer; returns how many were
    /// received.
    ///
    /// # Errors
    /// Transport failures, or the writer thread stopped (its error comes from `finish`).
    pub fn drain(&mut self) -> Result<u64, ToolError> {
        let mut total = 0;
        let (sink, offset) = (&self.sink, self.realtime_offset_ns);
        for tap in &mut self.taps {
            let (ch, streams) = (tap.channel, &mut tap.streams);
            let (mut written, mut dropped, mut failed) = (0, 0, false);
            let n = tap.sub.drain(|m, origin| {
                let now = now_ns();
                let st = Stamps {
                    seq: m.seq(),
                    log_time_ns: (i128::from(now) + offset).max(0) as u64,
                    publish_time_ns: m.t_acq_ns(),
                };
                match item(ch, st, &m).map_or(Pushed::Dropped, |i| sink.push(i)) {
                    Pushed::Queued => written += 1,
                    Pushed::Dropped => dropped += 1,
                    Pushed::Failed => failed = true,
                }
                streams.observe(origin, m.seq(), m.stamp_ns(), now);
                Ok::<_, ToolError>(())
            })?;
            tap.written += written;
            tap.dropped += dropped;
            total += n;
            if failed {
                return Err(ToolError::Input(
                    "the recorder's writer thread stopped".into(),
                ));
            }
        }
        Ok(total)
    }

    /// Records until `end_ns` (CLOCK_MONOTONIC) or SIGINT/SIGTERM, polling every millisecond
    /// while idle, then drains once more.
    ///
    /// # Errors
    /// Transport or file failures.
    pub fn run_until(&mut self, node: &IoxNode, end_ns: Option<u64>) -> Result<(), ToolError> {
        loop {
            let n = self.drain()?;
            if end_ns.is_some_and(|e| now_ns() >= e) {
                break;
            }
            let pause = if n == 0 {
                Duration::from_millis(1)
            } else {
                Duration::ZERO
            };
            if signal::sleep(node, pause) {
                break;
            }
        }
        self.drain()?;
        Ok(())
    }

    /// Completes the file, renames it onto the target and reports each service. When writing
    /// failed (a full disk), the partial file is kept and the error names it.
    ///
    /// # Errors
    /// The file cannot be completed or renamed.
    pub fn finish(self) -> Result<(Vec<TapReport>, PathBuf), ToolError> {
        let reports = self.taps.iter().map(Tap::report).collect();
        let done = self.sink.finish().and_then(McapWriter::finish);
        match done {
            Ok(file) => Ok((reports, self.output.commit(file)?)),
            Err(e) => {
                let kept = self.output.keep();
                Err(ToolError::Input(format!(
                    "{e}; what was written is kept in {} (`hubwatch replay --partial` reads it \
                     up to its last complete chunk)",
                    kept.display()
                )))
            }
        }
    }
}
