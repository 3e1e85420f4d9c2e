//! `hubwatch record`: every message of the chosen services into one compressed MCAP file.
//!
//! The recorder subscribes with the set's own QoS (so it may start before or after the
//! publishers), polls every millisecond, and writes each message with its receipt time, its
//! `t_acq_ns` and its `seq` (layout in [`super::mcapfmt`]). Loss is never silent: `seq` gaps are
//! counted per service and source, reported exactly, and make the command fail.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Args;
use mcap::records::MessageHeader;

use super::mcapfmt::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::cli::ipc::SetArgs;
use crate::config::Config;
use crate::contract::{
    AccelSample, BoltStatus, BoltTruth, ImpedancePoint, ProcessStats, Qos, ServiceKind, Stamped,
    SweepHeader, TipEstimate, TipTruth, service,
};
use crate::latency::now_ns;
use crate::transport::{IoxNode, SliceSubscriber, Subscriber, create_node, signal};

type McapWriter = mcap::Writer<BufWriter<File>>;

/// `hubwatch record`
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Output MCAP file (zstd-compressed chunks).
    #[arg(long)]
    pub out: PathBuf,
    /// Services to record (default: the set's inputs, hubwatch/accel/<sensor> and every
    /// hubwatch/impedance/<bolt> of the configuration).
    pub services: Vec<String>,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

/// The QoS of a service in this set, as its creator opens it.
pub fn qos_of(kind: ServiceKind, cfg: &Config) -> Qos {
    let (rate, buf) = (cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
    match kind {
        ServiceKind::Accel => Qos::accel(rate, buf),
        ServiceKind::Tip | ServiceKind::TruthTip => Qos::tip(rate, buf),
        ServiceKind::Impedance => Qos::impedance(),
        ServiceKind::Bolts | ServiceKind::TruthBolts => Qos::latest(),
        ServiceKind::Stats => Qos::stats(),
    }
}

/// Per-source `seq` bookkeeping: exact loss from gaps; a `seq` that goes back is a restarted
/// publisher (counted, not loss).
#[derive(Debug, Default)]
struct Gaps {
    last: BTreeMap<u64, u64>,
    lost: u64,
    restarts: u64,
}

impl Gaps {
    fn add(&mut self, source: u64, seq: u64) {
        if let Some(&l) = self.last.get(&source) {
            if seq > l {
                self.lost += seq - l - 1;
            } else {
                self.restarts += 1;
            }
        }
        self.last.insert(source, seq);
    }
}

/// What one service's recording did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct TapReport {
    /// Service name.
    pub service: String,
    /// Messages written.
    pub written: u64,
    /// Messages lost (missing `seq` values while recording).
    pub lost: u64,
    /// Times a publisher restarted (`seq` went back).
    pub restarts: u64,
}

trait Tap {
    fn drain(&mut self, w: &mut McapWriter, buf: &mut Vec<u8>) -> anyhow::Result<u64>;
    fn report(&self) -> TapReport;
}

struct Fixed<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static> {
    name: String,
    channel: u16,
    sub: Subscriber<T>,
    gaps: Gaps,
    written: u64,
}

impl<T> Tap for Fixed<T>
where
    T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + bytemuck::Pod + Stamped,
{
    fn drain(&mut self, w: &mut McapWriter, _buf: &mut Vec<u8>) -> anyhow::Result<u64> {
        let mut n = 0;
        while let Some(m) = self.sub.receive()? {
            let header = MessageHeader {
                channel_id: self.channel,
                sequence: m.seq() as u32,
                log_time: now_ns(),
                publish_time: m.t_acq_ns(),
            };
            w.write_to_known_channel(&header, bytemuck::bytes_of(&m))
                .with_context(|| format!("writing a message of {}", self.name))?;
            self.gaps.add(m.source_key(), m.seq());
            n += 1;
        }
        self.written += n;
        Ok(n)
    }
    fn report(&self) -> TapReport {
        TapReport {
            service: self.name.clone(),
            written: self.written,
            lost: self.gaps.lost,
            restarts: self.gaps.restarts,
        }
    }
}

struct Sweeps {
    name: String,
    channel: u16,
    sub: SliceSubscriber<ImpedancePoint, SweepHeader>,
    gaps: Gaps,
    written: u64,
}

impl Tap for Sweeps {
    fn drain(&mut self, w: &mut McapWriter, buf: &mut Vec<u8>) -> anyhow::Result<u64> {
        let mut n = 0;
        while let Some(h) = self.sub.receive_with(|h, pts| {
            mcapfmt::sweep_bytes(h, pts, buf);
            *h
        })? {
            let header = MessageHeader {
                channel_id: self.channel,
                sequence: h.seq as u32,
                log_time: now_ns(),
                publish_time: h.t_acq_ns,
            };
            w.write_to_known_channel(&header, buf)
                .with_context(|| format!("writing a sweep of {}", self.name))?;
            self.gaps.add(h.source_key(), h.seq);
            n += 1;
        }
        self.written += n;
        Ok(n)
    }
    fn report(&self) -> TapReport {
        TapReport {
            service: self.name.clone(),
            written: self.written,
            lost: self.gaps.lost,
            restarts: self.gaps.restarts,
        }
    }
}

fn open_tap(
    node: &IoxNode,
    cfg: &Config,
    w: &mut McapWriter,
    name: &str,
) -> anyhow::Result<Box<dyn Tap>> {
    let kind = ServiceKind::from_name(name)
        .with_context(|| format!("{name:?} is not a hubwatch service"))?;
    let (type_name, _) = mcapfmt::type_of(kind);
    let schema = w.add_schema(type_name, SCHEMA_ENCODING, &mcapfmt::schema_data(type_name))?;
    let channel = w.add_channel(schema, name, MESSAGE_ENCODING, &BTreeMap::new())?;
    let qos = qos_of(kind, cfg);
    macro_rules! fixed {
        ($t:ty) => {
            Box::new(Fixed::<$t> {
                name: name.to_string(),
                channel,
                sub: Subscriber::<$t>::open(node, name, &qos, false)?,
                gaps: Gaps::default(),
                written: 0,
            })
        };
    }
    Ok(match kind {
        ServiceKind::Accel => fixed!(AccelSample),
        ServiceKind::Tip => fixed!(TipEstimate),
        ServiceKind::Bolts => fixed!(BoltStatus),
        ServiceKind::TruthTip => fixed!(TipTruth),
        ServiceKind::TruthBolts => fixed!(BoltTruth),
        ServiceKind::Stats => fixed!(ProcessStats),
        ServiceKind::Impedance => Box::new(Sweeps {
            name: name.to_string(),
            channel,
            sub: SliceSubscriber::open(node, name, &qos, false)?,
            gaps: Gaps::default(),
            written: 0,
        }),
    })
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
        let file =
            File::create(&self.out).with_context(|| format!("creating {}", self.out.display()))?;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile(mcapfmt::PROFILE)
            .library(concat!("hubwatch ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .with_context(|| format!("starting {}", self.out.display()))?;
        let node = create_node(
            &cfg.global.prefix,
            &format!("record-{}", std::process::id()),
        )?;
        let mut taps = Vec::with_capacity(services.len());
        for s in &services {
            taps.push(open_tap(&node, &cfg, &mut w, s)?);
        }
        eprintln!(
            "record: {} service(s) of prefix {} into {}",
            services.len(),
            cfg.global.prefix,
            self.out.display()
        );
        let end = self.duration.map(|d| now_ns() + (d.max(0.0) * 1e9) as u64);
        let mut buf = Vec::with_capacity(1 << 16);
        loop {
            let mut n = 0;
            for t in &mut taps {
                n += t.drain(&mut w, &mut buf)?;
            }
            if end.is_some_and(|e| now_ns() >= e) {
                break;
            }
            let pause = if n == 0 {
                Duration::from_millis(1)
            } else {
                Duration::ZERO
            };
            if signal::sleep(&node, pause) {
                break;
            }
        }
        for t in &mut taps {
            t.drain(&mut w, &mut buf)?;
        }
        w.finish()
            .with_context(|| format!("finishing {}", self.out.display()))?;
        drop(w);
        let reports: Vec<TapReport> = taps.iter().map(|t| t.report()).collect();
        let mut lost = 0;
        for r in &reports {
            writeln!(
                out,
                "{}: {} recorded, {} lost, {} publisher restart(s)",
                r.service, r.written, r.lost, r.restarts
            )?;
            lost += r.lost;
        }
        let total: u64 = reports.iter().map(|r| r.written).sum();
        writeln!(out, "wrote {total} message(s) to {}", self.out.display())?;
        if lost > 0 {
            bail!("recording is not lossless: {lost} message(s) lost (seq gaps), see above");
        }
        Ok(())
    }
}
