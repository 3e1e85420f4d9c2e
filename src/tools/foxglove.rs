//! The Foxglove bridge's loop (`hubwatch foxglove`, and the set's process `foxglove`): a
//! subscriber like `record` that forwards the set's services to [`crate::foxglove::LiveServer`]
//! as CDR. It subscribes to a service only while a Foxglove client subscribes to its channel
//! (so an idle bridge costs the set nothing), attaches as a tool with the service's largest
//! buffer (1 s of samples by default), polls every 10 ms, never blocks a publisher (the set's
//! services drop the oldest for a full subscriber), and counts per service what it received,
//! sent, decimated and lost (missing `seq` values: its own buffer overflowed). It publishes a
//! heartbeat on `hubwatch/stats` like every process of the set.

use std::time::Duration;

use serde::Serialize;

use crate::config::Config;
use crate::contract::{Role, ServiceKind};
use crate::formats::cdr;
use crate::foxglove::{BridgeTopic, Decimator, LiveServer, ServerError, TopicCounts, topics};
use crate::latency::heartbeat::HEARTBEAT_PERIOD;
use crate::latency::{Heartbeat, now_ns};
use crate::stream::{StreamSet, TrackerConfig};
use crate::transport::{IoxNode, TransportError, signal};

use super::any::{AnySubscriber, Message};
use super::error::ToolError;

/// How often the bridge drains its subscriptions: far inside the set's buffers.
pub const POLL: Duration = Duration::from_millis(10);

/// How often the bridge looks again for a wanted service that does not exist yet, ns.
pub const RETRY_NS: u64 = 500_000_000;

/// How to run the bridge.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// The process name (heartbeats, log lines).
    pub name: String,
    /// Host to listen on.
    pub host: String,
    /// Port (0: any free port).
    pub port: u16,
    /// Forward one acceleration sample in this many.
    pub accel_decimate: u32,
    /// Messages the SDK queues per client.
    pub client_backlog: usize,
    /// Stop after this long, s (else at SIGINT/SIGTERM).
    pub duration_s: Option<f64>,
    /// Restarts so far (from the launcher).
    pub restarts: u64,
    /// When the address cannot be bound (a port in use), keep running, say so, and try again
    /// every [`BIND_RETRY_NS`] instead of failing: how the set's process `foxglove` runs, so an
    /// optional live view never uses up its restart budget and stops the set.
    pub wait_for_address: bool,
}

/// How often a bridge that could not bind its address tries again, ns.
pub const BIND_RETRY_NS: u64 = 5_000_000_000;

/// One service's line in the report.
#[derive(Debug, Clone, Serialize)]
pub struct TopicReport {
    /// The Foxglove topic.
    pub topic: String,
    /// Its counts.
    #[serde(flatten)]
    pub counts: TopicCounts,
}

/// What a bridge run did.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeReport {
    /// The port it listened on.
    pub port: u16,
    /// Clients that connected.
    pub clients: u64,
    /// Channel subscriptions they made.
    pub subscriptions: u64,
    /// The SDK's reports that a client's outbox overflowed and it dropped messages for that
    /// client (at least one message each; at most one report per 30 s: `foxglove::overflow`).
    pub client_overflows: u64,
    /// Times the address could not be bound (with `wait_for_address`; 0 when it bound at once).
    pub failed_binds: u64,
    /// Per service.
    pub topics: Vec<TopicReport>,
    /// All services together.
    pub total: TopicCounts,
}

/// Where the server listens, and binding it (again, while the address is taken).
struct Listen {
    name: String,
    prefix: String,
    host: String,
    port: u16,
    backlog: usize,
    topics: Vec<BridgeTopic>,
    wait: bool,
    retry_at_ns: u64,
    failed_binds: u64,
}

impl Listen {
    /// Binds the server; a bind failure is an error, or with `wait` a warning and `None`.
    fn try_bind(&mut self, now: u64) -> Result<Option<LiveServer>, ToolError> {
        match LiveServer::start(
            &self.name,
            &self.host,
            self.port,
            &self.topics,
            self.backlog,
        ) {
            Ok(s) => Ok(Some(s)),
            Err(e @ ServerError::Bind { .. }) if self.wait => {
                if self.failed_binds == 0 {
                    eprintln!(
                        "{}: {e}; trying again every {} s (the set runs on without the live view)",
                        self.name,
                        BIND_RETRY_NS / 1_000_000_000
                    );
                }
                self.failed_binds += 1;
                self.retry_at_ns = now + BIND_RETRY_NS;
                Ok(None)
            }
            Err(e) => Err(ToolError::Input(e.to_string())),
        }
    }
}

struct Tap {
    topic: BridgeTopic,
    sub: Option<AnySubscriber>,
    streams: StreamSet,
    decimator: Decimator,
    counts: TopicCounts,
    lost_before: u64,
    retry_at_ns: u64,
}

impl Tap {
    fn counts(&self) -> TopicCounts {
        TopicCounts {
            lost: self.lost_before + self.streams.totals().lost,
            ..self.counts
        }
    }

    /// Subscribes while a client wants the channel, and lets go when none does. Attaches as
    /// a tool (no QoS asked, the service's largest buffer: whatever rate the set was sized
    /// for); a service nobody has created yet (no simulator: no truth) is tried again every
    /// [`RETRY_NS`].
    fn follow(&mut self, node: &IoxNode, wanted: bool, now: u64) -> Result<(), ToolError> {
        match (wanted, self.sub.is_some()) {
            (true, false) if now >= self.retry_at_ns => {
                let (name, kind) = (&self.topic.service, self.topic.kind);
                match AnySubscriber::attach(node, name, kind, false) {
                    Ok(s) => {
                        self.sub = Some(s);
                        self.decimator.reset();
                        self.counts.subscriptions += 1;
                    }
                    Err(TransportError::NotFound { .. }) => self.retry_at_ns = now + RETRY_NS,
                    Err(e) => return Err(e.into()),
                }
            }
            (false, true) => {
                self.sub = None;
                self.lost_before += self.streams.totals().lost;
                self.streams = StreamSet::new(TrackerConfig::any_rate());
            }
            _ => {}
        }
        Ok(())
    }
}

/// Encodes a fixed-size message as CDR into `out`; `false` for a sweep (not served).
fn encode(m: &Message<'_>, out: &mut Vec<u8>) -> bool {
    match m {
        Message::Accel(x) => cdr::encode_fixed(*x, out),
        Message::Tip(x) => cdr::encode_fixed(*x, out),
        Message::Bolts(x) => cdr::encode_fixed(*x, out),
        Message::TruthTip(x) => cdr::encode_fixed(*x, out),
        Message::TruthBolts(x) => cdr::encode_fixed(*x, out),
        Message::Stats(x) => cdr::encode_fixed(*x, out),
        Message::Sweep(..) => return false,
    }
    true
}

/// CLOCK_REALTIME − CLOCK_MONOTONIC now, ns: a message's acquisition stamp plus this is its
/// place on the viewer's (wall-clock) timeline.
fn realtime_offset_ns() -> i128 {
    let real = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    real - i128::from(now_ns())
}

/// The bridge between a running set and its Foxglove clients.
pub struct Bridge {
    server: Option<LiveServer>,
    listen: Listen,
    overflows_said: u64,
    taps: Vec<Tap>,
    hb: Heartbeat,
    offset_ns: i128,
    buf: Vec<u8>,
}

impl Bridge {
    /// Starts the server and the heartbeat; subscribes to nothing until a client asks.
    ///
    /// # Errors
    /// The address cannot be bound, or the heartbeat cannot be published.
    pub fn start(node: &IoxNode, cfg: &Config, o: &BridgeOptions) -> Result<Self, ToolError> {
        let list = topics(cfg.stream.sensor_id, o.accel_decimate);
        let mut listen = Listen {
            name: o.name.clone(),
            prefix: cfg.global.prefix.clone(),
            host: o.host.clone(),
            port: o.port,
            backlog: o.client_backlog,
            topics: list.clone(),
            wait: o.wait_for_address,
            retry_at_ns: 0,
            failed_binds: 0,
        };
        let server = listen.try_bind(now_ns())?;
        let taps = list
            .into_iter()
            .map(|topic| Tap {
                decimator: Decimator::new(topic.decimate),
                topic,
                sub: None,
                streams: StreamSet::new(TrackerConfig::any_rate()),
                counts: TopicCounts::default(),
                lost_before: 0,
                retry_at_ns: 0,
            })
            .collect();
        let mut hb = Heartbeat::open(node, &o.name, Role::Other, o.restarts)?;
        hb.publish()?;
        Ok(Bridge {
            server,
            listen,
            overflows_said: crate::foxglove::client_overflow_reports(),
            taps,
            hb,
            offset_ns: realtime_offset_ns(),
            // The largest CDR message (ProcessStats) fits without growing.
            buf: Vec::with_capacity(256),
        })
    }

    /// The port the server listens on (`None` while its address cannot be bound).
    pub fn port(&self) -> Option<u16> {
        self.server.as_ref().map(LiveServer::port)
    }

    /// The line that says where the bridge listens (or why it does not yet).
    pub fn serving_line(&self) -> String {
        let l = &self.listen;
        let host = if l.host.contains(':') {
            format!("[{}]", l.host)
        } else {
            l.host.clone()
        };
        match self.port() {
            Some(port) => format!(
                "{}: serving prefix {} on ws://{host}:{port} (Foxglove: Open connection → \
                 Foxglove WebSocket; layout docs/foxglove-layout.json); acceleration 1 in {}",
                l.name,
                l.prefix,
                l.topics
                    .iter()
                    .find(|t| t.kind == ServiceKind::Accel)
                    .map_or(1, |t| t.decimate)
            ),
            None => format!(
                "{}: not serving yet: {host}:{} cannot be bound; trying again every {} s \
                 (the set runs on without the live view)",
                l.name,
                l.port,
                BIND_RETRY_NS / 1_000_000_000
            ),
        }
    }

    /// Follows the clients' subscriptions and forwards every waiting message once; returns how
    /// many were received.
    ///
    /// # Errors
    /// A subscription the set refuses (a type mismatch), or a receive failure.
    pub fn poll(&mut self, node: &IoxNode) -> Result<u64, ToolError> {
        let mut total = 0;
        if self.server.is_none() && now_ns() >= self.listen.retry_at_ns {
            self.server = self.listen.try_bind(now_ns())?;
            if self.server.is_some() {
                eprintln!("{}", self.serving_line());
            }
        }
        for (i, tap) in self.taps.iter_mut().enumerate() {
            let wanted = self.server.as_ref().is_some_and(|s| s.wanted(i));
            tap.follow(node, wanted, now_ns())?;
            let (Some(sub), Some(server)) = (tap.sub.as_ref(), self.server.as_ref()) else {
                continue;
            };
            let (buf, offset) = (&mut self.buf, self.offset_ns);
            let (counts, streams, decimator) =
                (&mut tap.counts, &mut tap.streams, &mut tap.decimator);
            let hb = &mut self.hb;
            let tip = tap.topic.kind == ServiceKind::Tip;
            total += sub.drain(|m, origin| {
                let now = now_ns();
                counts.received += 1;
                streams.observe(origin, m.seq(), m.stamp_ns(), now);
                if !decimator.keep() {
                    counts.decimated += 1;
                } else if encode(&m, buf) {
                    let t = (i128::from(m.t_acq_ns()) + offset).max(0) as u64;
                    server.send(i, buf, t);
                    counts.sent += 1;
                    if tip {
                        hb.record_latency(now.saturating_sub(m.t_acq_ns()));
                    }
                } else {
                    counts.unencodable += 1;
                }
                Ok::<_, ToolError>(())
            })?;
        }
        Ok(total)
    }

    fn totals(&self) -> TopicCounts {
        let mut t = TopicCounts::default();
        for tap in &self.taps {
            t.add(&tap.counts());
        }
        t
    }

    fn beat(&mut self, last: bool) -> Result<(), ToolError> {
        let overflows = crate::foxglove::client_overflow_reports();
        if overflows > self.overflows_said {
            self.overflows_said = overflows;
            eprintln!(
                "{}: a Foxglove client falls behind: the SDK dropped its oldest messages for it \
                 (overflow report {overflows}; the SDK reports at most once per 30 s; a larger \
                 foxglove.client_backlog or a lower rate helps)",
                self.listen.name
            );
        }
        let t = self.totals();
        let c = &mut self.hb.counters;
        // `dropped`: what the bridge lost, plus one for each overflow the SDK reported (each is
        // at least one message lost for a client), so status and the dashboard never show a
        // bridge that drops for a viewer as drop-free.
        (c.received, c.published, c.dropped, c.invalid) =
            (t.received, t.sent, t.lost + overflows, t.unencodable);
        if last {
            self.hb.publish_final()?;
        } else {
            self.hb.publish()?;
        }
        Ok(())
    }

    /// Runs until `end_ns` (CLOCK_MONOTONIC) or SIGINT/SIGTERM, heartbeat every 100 ms; then
    /// stops the server and reports.
    ///
    /// # Errors
    /// As [`Bridge::poll`], or the heartbeat cannot be sent.
    pub fn run_until(
        mut self,
        node: &IoxNode,
        end_ns: Option<u64>,
    ) -> Result<BridgeReport, ToolError> {
        let hb_ns = HEARTBEAT_PERIOD.as_nanos() as u64;
        let mut next_hb = now_ns() + hb_ns;
        loop {
            self.poll(node)?;
            let now = now_ns();
            if now >= next_hb {
                next_hb = now + hb_ns;
                self.beat(false)?;
            }
            if end_ns.is_some_and(|e| now >= e) || signal::sleep(node, POLL) {
                break;
            }
        }
        self.poll(node)?;
        self.beat(true)?;
        let report = BridgeReport {
            port: self.port().unwrap_or(0),
            clients: self.server.as_ref().map_or(0, LiveServer::clients_seen),
            subscriptions: self
                .server
                .as_ref()
                .map_or(0, LiveServer::subscriptions_seen),
            failed_binds: self.listen.failed_binds,
            client_overflows: crate::foxglove::client_overflow_reports(),
            topics: self
                .taps
                .iter()
                .map(|t| TopicReport {
                    topic: t.topic.topic.clone(),
                    counts: t.counts(),
                })
                .collect(),
            total: self.totals(),
        };
        if let Some(server) = self.server.take() {
            server.stop();
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::TipEstimate;

    #[test]
    fn a_served_message_is_the_cdr_of_its_wire_bytes() {
        let t = TipEstimate {
            seq: 7,
            deflection_m: 0.0125,
            ..Default::default()
        };
        let mut out = Vec::new();
        assert!(encode(&Message::Tip(&t), &mut out));
        assert_eq!(&out[..4], &cdr::ENCAPSULATION);
        assert_eq!(cdr::decode_fixed::<TipEstimate>("tip", &out), Ok(t));
        let h = crate::contract::SweepHeader::default();
        assert!(!encode(&Message::Sweep(&h, &[]), &mut out));
    }
}
