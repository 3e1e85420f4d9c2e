//! The server's side of Zenoh: one thread owns the fleet client ([`Fleet`]), the page model
//! and the acknowledgement publishers. It pumps what arrives in short slices, answers the HTTP
//! handlers' requests between slices (so the model needs no lock), and publishes a
//! [`Snapshot`] of the farm and the alarms once a second, or within 200 ms of a light change,
//! an alarm, an acknowledgement or a hub coming or going.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crossbeam_channel::{Receiver, Sender, unbounded};
use tokio::sync::{oneshot, watch};
use zenoh::Wait;
use zenoh::sample::Sample;
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriber,
    AdvancedSubscriberBuilderExt, CacheConfig, HistoryConfig, MissDetectionConfig, RecoveryConfig,
};

use super::model::WebModel;
use crate::fleet::acks::{ALL_ACKS, Ack, ack_key, clip};
use crate::fleet::client::Fleet;
use crate::fleet::keys::HubId;
use crate::latency::now_ns;

/// Alarms in a snapshot (the alarms view); the API can ask for more.
pub const SNAPSHOT_ALARMS: usize = 500;
/// Acknowledgements each server keeps for servers that join later, per hub.
const ACK_CACHE: usize = 1000;
const SLICE: Duration = Duration::from_millis(50);
const URGENT: Duration = Duration::from_millis(200);
const PERIODIC: Duration = Duration::from_secs(1);

/// What every page is sent: the farm and the alarms, as JSON text (serialised once).
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// +1 per snapshot.
    pub version: u64,
    /// The farm (`/api/farm`).
    pub farm: Arc<str>,
    /// The newest alarms (`/api/alarms`).
    pub alarms: Arc<str>,
    /// Changes when the alarms or their acknowledgements changed.
    pub alarms_version: u64,
}

/// A question from an HTTP handler.
pub enum Request {
    /// One hub in detail (`None`: never seen).
    Hub(String, oneshot::Sender<Option<String>>),
    /// Alarms, optionally of one hub, at most N.
    Alarms(Option<String>, usize, oneshot::Sender<String>),
    /// Acknowledge an alarm: `Ok(true)` new, `Ok(false)` already acknowledged.
    Ack {
        /// The hub.
        hub: HubId,
        /// The alarm's run.
        run_ns: u64,
        /// The alarm's `seq`.
        seq: u64,
        /// Who.
        by: String,
        /// The answer.
        reply: oneshot::Sender<Result<bool, String>>,
    },
}

/// Wall-clock ms (for people: acknowledgement times, alarm times on the page).
pub fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

struct Link {
    fleet: Fleet,
    model: WebModel,
    acks_rx: Receiver<(String, Vec<u8>)>,
    _acks_sub: AdvancedSubscriber<()>,
    publishers: HashMap<String, AdvancedPublisher<'static>>,
    snap: watch::Sender<Snapshot>,
    version: u64,
    alarms_version: u64,
}

/// Subscribes to the acknowledgements and starts the thread.
///
/// # Errors
/// Zenoh refusing the subscriber.
pub fn start(
    fleet: Fleet,
    model: WebModel,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<(
    watch::Receiver<Snapshot>,
    Sender<Request>,
    std::thread::JoinHandle<()>,
)> {
    let (tx, acks_rx) = unbounded();
    let sub = fleet
        .session()
        .declare_subscriber(ALL_ACKS)
        .history(HistoryConfig::default().detect_late_publishers())
        .recovery(RecoveryConfig::default().heartbeat())
        .callback(move |s: Sample| {
            let _ = tx.send((
                s.key_expr().as_str().to_string(),
                s.payload().to_bytes().into_owned(),
            ));
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("{ALL_ACKS}: {e}"))?;
    let (snap, snap_rx) = watch::channel(Snapshot::default());
    let (req_tx, req_rx) = unbounded();
    let mut link = Link {
        fleet,
        model,
        acks_rx,
        _acks_sub: sub,
        publishers: HashMap::new(),
        snap,
        version: 0,
        alarms_version: 0,
    };
    let h = std::thread::Builder::new()
        .name("fleet-link".into())
        .spawn(move || link.run(&req_rx, &stop))?;
    Ok((snap_rx, req_tx, h))
}

impl Link {
    fn run(&mut self, req: &Receiver<Request>, stop: &AtomicBool) {
        let mut last: Option<Instant> = None;
        let mut urgent = true;
        while !stop.load(Ordering::Relaxed) {
            let before = (self.fleet.view.hubs.len(), self.fleet.view.alive());
            let model = &mut self.model;
            self.fleet.pump(Instant::now() + SLICE, |_, ev| {
                if model.on_event(ev, now_ns()) {
                    urgent = true;
                }
            });
            if before != (self.fleet.view.hubs.len(), self.fleet.view.alive()) {
                urgent = true;
            }
            while let Ok((k, p)) = self.acks_rx.try_recv() {
                match Ack::decode(&k, &p) {
                    Ok((id, a)) => {
                        if self.model.on_ack(&id, a) {
                            self.alarms_version += 1;
                            urgent = true;
                        }
                    }
                    Err(e) => eprintln!("fleet serve: {e}"),
                }
            }
            while let Ok(r) = req.try_recv() {
                urgent |= self.answer(r);
            }
            let due =
                last.is_none_or(|l| l.elapsed() >= PERIODIC || (urgent && l.elapsed() >= URGENT));
            if due {
                if urgent {
                    self.alarms_version += 1;
                }
                self.publish();
                last = Some(Instant::now());
                urgent = false;
            }
        }
    }

    fn publish(&mut self) {
        let now = now_ns();
        let v = &self.fleet.view;
        let farm = self.model.farm(v, now).to_string();
        let alarms = self
            .model
            .alarms(v, None, SNAPSHOT_ALARMS, now, unix_ms())
            .to_string();
        self.version += 1;
        self.snap.send_replace(Snapshot {
            version: self.version,
            farm: farm.into(),
            alarms: alarms.into(),
            alarms_version: self.alarms_version,
        });
    }

    /// Answers one request; `true` when it changed what the pages show.
    fn answer(&mut self, r: Request) -> bool {
        let now = now_ns();
        match r {
            Request::Hub(key, reply) => {
                let j = self.model.hub(&self.fleet.view, &key, now, unix_ms());
                let _ = reply.send(j.map(|j| j.to_string()));
                false
            }
            Request::Alarms(hub, limit, reply) => {
                let j = self
                    .model
                    .alarms(&self.fleet.view, hub.as_deref(), limit, now, unix_ms());
                let _ = reply.send(j.to_string());
                false
            }
            Request::Ack {
                hub,
                run_ns,
                seq,
                by,
                reply,
            } => {
                let r = self.ack(&hub, run_ns, seq, &by);
                let new = matches!(r, Ok(true));
                let _ = reply.send(r);
                if new {
                    self.alarms_version += 1;
                }
                new
            }
        }
    }

    fn ack(&mut self, hub: &HubId, run_ns: u64, seq: u64, by: &str) -> Result<bool, String> {
        let key = hub.to_string();
        if !self.model.has_alarm(&key, run_ns, seq) {
            return Err(format!(
                "{key}: no alarm run {run_ns} seq {seq} received here"
            ));
        }
        if self.model.acks.get(&key, run_ns, seq).is_some() {
            return Ok(false);
        }
        let a = Ack {
            run_ns,
            seq,
            by: clip(by),
            unix_ms: unix_ms(),
        };
        let zkey = ack_key(hub);
        if !self.publishers.contains_key(&zkey) {
            let p = self
                .fleet
                .session()
                .declare_publisher(zkey.clone())
                .reliability(zenoh::qos::Reliability::Reliable)
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .cache(CacheConfig::default().max_samples(ACK_CACHE))
                // Sequence numbers (a cache alone would need Zenoh timestamping).
                .sample_miss_detection(MissDetectionConfig::default().heartbeat(PERIODIC))
                .publisher_detection()
                .wait()
                .map_err(|e| format!("{zkey}: {e}"))?;
            self.publishers.insert(zkey.clone(), p);
        }
        if let Some(p) = self.publishers.get(&zkey) {
            p.put(a.to_bytes())
                .wait()
                .map_err(|e| format!("{zkey}: {e}"))?;
        }
        // Our own subscriber receives it too; apply it now so the answer is immediate.
        Ok(self.model.on_ack(hub, a))
    }
}
