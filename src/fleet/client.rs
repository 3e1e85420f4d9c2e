//! The fleet side of Zenoh: a client session that feeds every hub's summaries, lights,
//! health, alarms and liveliness into a [`FleetView`], and asks one hub for raw data. Zenoh's
//! callbacks only stamp and queue what arrives; the caller's thread applies it
//! ([`Fleet::pump`]), so the view needs no lock. Alarms come through an advanced subscriber
//! (history of late publishers, recovery from the publisher's cache on a missed `seq`): an
//! alarm raised while the router was away arrives once it is back.

use std::path::Path;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};
use zenoh::Wait;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};
use zenoh::session::Session;
use zenoh_ext::{AdvancedSubscriber, AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};

use super::keys::{ALL_ALARMS, ALL_HUBS, HubId};
use super::session::{Endpoints, open};
use super::view::{Event, FleetView};
use super::wire::decode_samples;
use crate::contract::{AccelSample, ServiceKind, service};
use crate::formats::mcap::{Encoding, McapWriter, Stamps};
use crate::latency::{LatencyHistogram, now_ns};

/// Samples queued between Zenoh's callbacks and [`Fleet::pump`]; a full queue drops (counted).
const QUEUE: usize = 1 << 16;

enum Incoming {
    Data(String, Vec<u8>, u64),
    Alive(String, bool, u64),
}

/// Hub → fleet latency of what the fleet received, from the gateway's `t_pub_ns` to the
/// callback (meaningful when both run on one host: the stamps are CLOCK_MONOTONIC).
#[derive(Debug, Clone, Default)]
pub struct Latencies {
    /// Tip summaries.
    pub tip: LatencyHistogram,
    /// Alarms (first arrival only).
    pub alarms: LatencyHistogram,
}

/// A connected fleet client.
pub struct Fleet {
    session: Session,
    _subs: Vec<Subscriber<()>>,
    _alarms: AdvancedSubscriber<()>,
    _bolts: AdvancedSubscriber<()>,
    rx: Receiver<Incoming>,
    /// The view.
    pub view: FleetView,
    /// Latencies of what arrived.
    pub latency: Latencies,
    /// Samples the queue dropped.
    pub queue_drops: std::sync::Arc<std::sync::atomic::AtomicU64>,
    /// Payload bytes received.
    pub bytes: u64,
}

fn data_cb(
    tx: Sender<Incoming>,
    drops: std::sync::Arc<std::sync::atomic::AtomicU64>,
) -> impl Fn(Sample) + Send + Sync + 'static {
    move |s: Sample| {
        let now = now_ns();
        let m = Incoming::Data(
            s.key_expr().as_str().to_string(),
            s.payload().to_bytes().into_owned(),
            now,
        );
        if tx.try_send(m).is_err() {
            drops.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    }
}

fn zerr(what: &str) -> impl FnOnce(zenoh::Error) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{what}: {e}")
}

impl Fleet {
    /// Connects as a client and subscribes to every hub.
    ///
    /// # Errors
    /// No router reachable, or Zenoh refusing a declaration.
    pub fn connect(ends: &Endpoints) -> anyhow::Result<Self> {
        let session = open("client", ends)?;
        let (tx, rx) = bounded(QUEUE);
        let drops = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
        let mut subs = Vec::new();
        for key in ["hubwatch/*/*/tip", "hubwatch/*/*/stats/*"] {
            let s = session
                .declare_subscriber(key)
                .callback(data_cb(tx.clone(), drops.clone()))
                .wait()
                .map_err(zerr(key))?;
            subs.push(s);
        }
        let alive_tx = tx.clone();
        let alive = session
            .liveliness()
            .declare_subscriber(ALL_HUBS)
            .history(true)
            .callback(move |s: Sample| {
                let up = s.kind() == SampleKind::Put;
                let _ = alive_tx.send(Incoming::Alive(
                    s.key_expr().as_str().to_string(),
                    up,
                    now_ns(),
                ));
            })
            .wait()
            .map_err(zerr("liveliness"))?;
        subs.push(alive);
        let bolts = session
            .declare_subscriber("hubwatch/*/*/bolts/*")
            .history(HistoryConfig::default().detect_late_publishers())
            .callback(data_cb(tx.clone(), drops.clone()))
            .wait()
            .map_err(zerr("bolts"))?;
        let alarm_tx = tx;
        let alarms = session
            .declare_subscriber(ALL_ALARMS)
            .history(HistoryConfig::default().detect_late_publishers())
            .recovery(RecoveryConfig::default().heartbeat())
            .subscriber_detection()
            .callback(move |s: Sample| {
                // Alarms are never dropped here: a blocking send waits for the pump.
                let m = Incoming::Data(
                    s.key_expr().as_str().to_string(),
                    s.payload().to_bytes().into_owned(),
                    now_ns(),
                );
                let _ = alarm_tx.send(m);
            })
            .wait()
            .map_err(zerr("alarms"))?;
        Ok(Fleet {
            session,
            _subs: subs,
            _alarms: alarms,
            _bolts: bolts,
            rx,
            view: FleetView::new(),
            latency: Latencies::default(),
            queue_drops: drops,
            bytes: 0,
        })
    }

    /// The session (for queries).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// Applies what arrives until `until`; calls `on` with each event. Returns events applied.
    pub fn pump(&mut self, until: Instant, mut on: impl FnMut(&FleetView, &Event)) -> u64 {
        let mut n = 0;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let m = match self.rx.recv_timeout(left) {
                Ok(m) => m,
                Err(_) => return n,
            };
            n += 1;
            match m {
                Incoming::Alive(k, up, t) => {
                    self.view.on_alive(&k, up, t);
                    on(&self.view, &Event::Ignored);
                }
                Incoming::Data(k, p, t) => {
                    self.bytes += p.len() as u64;
                    match self.view.on_sample(&k, &p, t) {
                        Ok(ev) => {
                            self.measure(&ev, t);
                            on(&self.view, &ev);
                        }
                        Err(e) => eprintln!("fleet: {e}"),
                    }
                }
            }
        }
    }

    fn measure(&mut self, ev: &Event, t: u64) {
        match ev {
            Event::Tip(_, s) if s.t_pub_ns > 0 => {
                self.latency.tip.record(t.saturating_sub(s.t_pub_ns))
            }
            Event::Alarm(_, a, false) if a.t_pub_ns > 0 => {
                self.latency.alarms.record(t.saturating_sub(a.t_pub_ns));
            }
            _ => {}
        }
    }
}

/// Asks hub `id` for the last `seconds` of sensor `sensor`.
///
/// # Errors
/// No reply in `timeout`, an error reply (its text), or a reply that does not decode.
pub fn query_raw(
    session: &Session,
    id: &HubId,
    sensor: u32,
    seconds: f64,
    timeout: Duration,
) -> anyhow::Result<Vec<AccelSample>> {
    let sel = format!("{}?seconds={seconds}", id.raw_accel(sensor));
    let replies = session
        .get(sel.as_str())
        .timeout(timeout)
        .wait()
        .map_err(|e| anyhow::anyhow!("query {sel}: {e}"))?;
    match replies.recv() {
        Ok(r) => match r.into_result() {
            Ok(s) => decode_samples(&s.payload().to_bytes())
                .map_err(|e| anyhow::anyhow!("reply to {sel}: {e}")),
            Err(e) => {
                let why = e
                    .payload()
                    .try_to_string()
                    .map(|c| c.into_owned())
                    .unwrap_or_default();
                anyhow::bail!("{sel}: the hub answered: {why}")
            }
        },
        Err(_) => anyhow::bail!("{sel}: no answer within {timeout:?} (is the hub alive?)"),
    }
}

/// What [`query_to_mcap`] wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryResult {
    /// Samples written.
    pub samples: usize,
    /// From the first to the last sample's stamp, s.
    pub span_s: f64,
}

/// Connects, asks hub `id` for `seconds` of sensor `sensor` and writes them to `out`.
///
/// # Errors
/// As [`open`], [`query_raw`] and [`write_mcap`].
pub fn query_to_mcap(
    ends: &Endpoints,
    id: &HubId,
    sensor: u32,
    seconds: f64,
    timeout: Duration,
    out: &Path,
) -> anyhow::Result<QueryResult> {
    let session = open("client", ends)?;
    let samples = query_raw(&session, id, sensor, seconds, timeout);
    let _ = session.close().wait();
    let samples = samples?;
    write_mcap(out, sensor, &samples)?;
    let span_s = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => b.t_acq_ns.saturating_sub(a.t_acq_ns) as f64 * 1e-9,
        _ => 0.0,
    };
    Ok(QueryResult {
        samples: samples.len(),
        span_s,
    })
}

/// Writes raw samples as an MCAP recording of `hubwatch/accel/<sensor>` (what `replay` reads).
///
/// # Errors
/// The file cannot be written.
pub fn write_mcap(out: &Path, sensor: u32, samples: &[AccelSample]) -> anyhow::Result<()> {
    let mut w = McapWriter::create(out, Encoding::RawLe)?;
    let ch = w.add_service(&service::accel(sensor), ServiceKind::Accel)?;
    for s in samples {
        let st = Stamps {
            seq: s.seq,
            log_time_ns: s.t_acq_ns,
            publish_time_ns: s.t_acq_ns,
        };
        w.write_fixed(ch, st, s)?;
    }
    w.finish()?;
    Ok(())
}
