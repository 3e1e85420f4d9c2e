//! The Zenoh side of one hub, shared by the real gateway and the synthetic hubs: its
//! publishers (tip summaries and health with drop congestion control; alarms on an advanced
//! publisher whose cache and heartbeat let a subscriber recover every alarm after a router
//! outage), its liveliness token, and its queryables (raw acceleration, schemas). Payloads are
//! CDR ([`super::wire`]) and the Zenoh encoding names the type.

use std::collections::BTreeMap;
use std::time::Duration;

use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority, Reliability};
use zenoh::query::{Query, Queryable};
use zenoh::session::Session;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

use super::keys::HubId;
use super::wire::{encode_samples, to_vec};
use crate::contract::{AccelSample, Alarm, BoltStatus, ProcessStats, TipSummary, type_name_of};

/// Alarms a hub keeps for late or recovering subscribers.
pub const ALARM_CACHE: usize = 4096;

/// The period of the alarm publisher's heartbeat (its last `seq`, so a subscriber notices a
/// missed alarm and fetches it from the cache).
pub const ALARM_HEARTBEAT: Duration = Duration::from_millis(500);

/// The encoding of a contract type `T` on Zenoh: CDR with the versioned type name as schema.
pub fn encoding_of<T: iceoryx2::prelude::ZeroCopySend>() -> Encoding {
    Encoding::APPLICATION_CDR.with_schema(type_name_of::<T>())
}

/// A raw-data request that passed the checks: reply with [`reply_samples`].
pub struct RawRequest {
    /// The query to answer.
    pub query: Query,
    /// The sensor asked for.
    pub sensor: u32,
    /// Seconds asked for.
    pub seconds: f64,
}

/// Answers a raw request with `samples` as one `sequence<AccelSample>`.
pub fn reply_samples(r: &RawRequest, samples: &[AccelSample]) -> Result<(), zenoh::Error> {
    let enc = Encoding::APPLICATION_CDR.with_schema("sequence<hubwatch.AccelSample.v1>");
    r.query
        .reply(r.query.key_expr().clone(), encode_samples(samples))
        .encoding(enc)
        .wait()
}

/// Checks a raw query's key and `seconds` against the ring length.
fn parse_raw(q: &Query, max_seconds: f64) -> Result<(u32, f64), String> {
    let key = q.key_expr().as_str();
    let sensor = key
        .rsplit('/')
        .next()
        .and_then(|s| s.parse::<u32>().ok())
        .ok_or_else(|| format!("{key}: the last chunk must be a sensor id"))?;
    let seconds = match q.parameters().get("seconds") {
        None => return Err(format!("{key}: missing ?seconds=N (0 < N ≤ {max_seconds})")),
        Some(v) => v
            .parse::<f64>()
            .map_err(|_| format!("{key}: seconds={v} is not a number"))?,
    };
    if !(seconds > 0.0 && seconds <= max_seconds) {
        return Err(format!(
            "{key}: seconds={seconds} is outside 0 < N ≤ {max_seconds} (the ring)"
        ));
    }
    Ok((sensor, seconds))
}

/// The layout JSON of the contract type whose Rust or wire name is `name`.
fn schema_text(name: &str) -> Option<String> {
    let bare = name.trim_start_matches("hubwatch.");
    let bare = bare.split(".v").next().unwrap_or(bare);
    let l = crate::contract::layout::layouts()
        .into_iter()
        .find(|l| l.rust_name == bare)?;
    serde_json::to_string_pretty(&l).ok()
}

/// Counters of what a hub sent.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sent {
    /// Messages put.
    pub messages: u64,
    /// Payload bytes put.
    pub bytes: u64,
    /// Puts Zenoh refused.
    pub errors: u64,
}

/// One hub on Zenoh.
pub struct HubLink {
    id: HubId,
    session: Session,
    tip: Publisher<'static>,
    bolts: BTreeMap<u32, AdvancedPublisher<'static>>,
    stats: BTreeMap<String, Publisher<'static>>,
    alarms: AdvancedPublisher<'static>,
    _token: LivelinessToken,
    _raw: Queryable<()>,
    _schema: Queryable<()>,
    /// What was sent.
    pub sent: Sent,
}

impl HubLink {
    /// Declares hub `id` on `session`: publishers, token, queryables. `raw` receives every raw
    /// request whose key and `seconds` (≤ `ring_s`) are valid; bad requests get an error reply.
    ///
    /// # Errors
    /// Zenoh refusing a declaration.
    pub fn declare(
        session: &Session,
        id: HubId,
        ring_s: f64,
        raw: impl Fn(RawRequest) + Send + Sync + 'static,
    ) -> Result<Self, zenoh::Error> {
        let tip = session
            .declare_publisher(id.tip())
            .encoding(encoding_of::<TipSummary>())
            .congestion_control(CongestionControl::Drop)
            .wait()?;
        let alarms = session
            .declare_publisher(id.alarms())
            .encoding(encoding_of::<Alarm>())
            .congestion_control(CongestionControl::Block)
            .reliability(Reliability::Reliable)
            .priority(Priority::InteractiveHigh)
            .cache(CacheConfig::default().max_samples(ALARM_CACHE))
            .sample_miss_detection(MissDetectionConfig::default().heartbeat(ALARM_HEARTBEAT))
            .publisher_detection()
            .wait()?;
        let token = session.liveliness().declare_token(id.base()).wait()?;
        let raw_q = session
            .declare_queryable(id.raw_accel_all())
            .callback(move |q: Query| match parse_raw(&q, ring_s) {
                Ok((sensor, seconds)) => raw(RawRequest {
                    query: q,
                    sensor,
                    seconds,
                }),
                Err(why) => {
                    let _ = q.reply_err(why).wait();
                }
            })
            .wait()?;
        let schema_q = session
            .declare_queryable(id.schema_all())
            .callback(|q: Query| {
                let key = q.key_expr().as_str().to_string();
                let name = key.rsplit('/').next().unwrap_or_default();
                let _ = match schema_text(name) {
                    Some(t) => q.reply(q.key_expr().clone(), t).wait(),
                    None => q
                        .reply_err(format!("{key}: no contract type {name}"))
                        .wait(),
                };
            })
            .wait()?;
        Ok(HubLink {
            id,
            session: session.clone(),
            tip,
            bolts: BTreeMap::new(),
            stats: BTreeMap::new(),
            alarms,
            _token: token,
            _raw: raw_q,
            _schema: schema_q,
            sent: Sent::default(),
        })
    }

    /// The hub's id.
    pub fn id(&self) -> &HubId {
        &self.id
    }

    fn count(&mut self, bytes: usize, r: Result<(), zenoh::Error>) {
        match r {
            Ok(()) => {
                self.sent.messages += 1;
                self.sent.bytes += bytes as u64;
            }
            Err(_) => self.sent.errors += 1,
        }
    }

    /// Puts a tip summary (dropped under congestion).
    pub fn put_tip(&mut self, s: &TipSummary) {
        let v = to_vec(s);
        let n = v.len();
        let r = self.tip.put(v).wait();
        self.count(n, r);
    }

    fn plain(&self, key: String, enc: Encoding) -> Result<Publisher<'static>, zenoh::Error> {
        self.session
            .declare_publisher(key)
            .encoding(enc)
            .congestion_control(CongestionControl::Drop)
            .wait()
    }

    /// Puts a bolt's status on `…/bolts/<bolt>` (the publisher is declared on first use and
    /// keeps the last status for a subscriber that arrives later: `fleet status` sees every
    /// light at once instead of waiting for the next periodic send).
    pub fn put_bolt(&mut self, s: &BoltStatus) {
        if !self.bolts.contains_key(&s.bolt_id) {
            let p = self
                .session
                .declare_publisher(self.id.bolt(s.bolt_id))
                .encoding(encoding_of::<BoltStatus>())
                .congestion_control(CongestionControl::Drop)
                .cache(CacheConfig::default().max_samples(1))
                // Sequence numbers (a cache alone would need Zenoh timestamping).
                .sample_miss_detection(MissDetectionConfig::default())
                .publisher_detection()
                .wait();
            match p {
                Ok(p) => {
                    self.bolts.insert(s.bolt_id, p);
                }
                Err(e) => {
                    if self.sent.errors == 0 {
                        tracing::warn!("hub {}: declaring bolt {}: {e}", self.id, s.bolt_id);
                    }
                    self.sent.errors += 1;
                    return;
                }
            }
        }
        let v = to_vec(s);
        let n = v.len();
        let r = match self.bolts.get(&s.bolt_id) {
            Some(p) => p.put(v).wait(),
            None => return,
        };
        self.count(n, r);
    }

    /// Puts a process's health on `…/stats/<process>`.
    pub fn put_stats(&mut self, name: &str, s: &ProcessStats) {
        if !self.stats.contains_key(name) {
            match self.plain(self.id.stats(name), encoding_of::<ProcessStats>()) {
                Ok(p) => {
                    self.stats.insert(name.to_string(), p);
                }
                Err(_) => {
                    self.sent.errors += 1;
                    return;
                }
            }
        }
        let v = to_vec(s);
        let n = v.len();
        let r = match self.stats.get(name) {
            Some(p) => p.put(v).wait(),
            None => return,
        };
        self.count(n, r);
    }

    /// Puts an alarm (reliable, cached for recovery).
    pub fn put_alarm(&mut self, a: &Alarm) {
        let v = to_vec(a);
        let n = v.len();
        let r = self.alarms.put(v).wait();
        self.count(n, r);
    }
}
