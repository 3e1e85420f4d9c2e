//! `hubwatch-gateway`: one hub of the set in the wind farm. Its iceoryx2 side subscribes like
//! any tool, polling every 10 ms (raw acceleration into the ring, estimates into the window, bolt statuses and
//! heartbeats into the alarm monitor) and never waits on the network: everything for Zenoh
//! goes through bounded channels with `try_send`, and a full channel is a counted drop. Its
//! Zenoh side is a thread of its own that opens the session (retrying while the router is
//! down), declares the hub ([`super::hub::HubLink`]) and puts what arrives. Raw queries travel
//! the other way: the Zenoh callback queues the request, the iceoryx2 side copies the ring.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context;
use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use zenoh::Wait;

use super::alarms::{HubMonitor, Limits};
use super::hub::{HubLink, RawRequest, reply_samples};
use super::keys::HubId;
use super::ring::RawRing;
use super::session::{Endpoints, open_client_retrying};
use super::summary::TipWindow;
use crate::config::{Config, FleetConfig};
use crate::contract::{
    AccelSample, Alarm, BoltStatus, PROCESS_NAME_LEN, ProcessStats, Qos, Role, TipEstimate, service,
};
use crate::latency::heartbeat::HEARTBEAT_PERIOD;
use crate::latency::{Heartbeat, now_ns};
use crate::transport::run::Activity;
use crate::transport::{
    Inputs, IoxNode, Subscriber, TransportError, WaitMode, create_node, run_loop,
};

/// Data for Zenoh (summaries, lights, health): dropped when the network side lags this far.
const DATA_QUEUE: usize = 512;
/// Alarms waiting for Zenoh: far more than a hub raises while its router is away.
const ALARM_QUEUE: usize = 4096;
/// Raw requests waiting for the ring.
const RAW_QUEUE: usize = 8;
/// How often the gateway drains its subscriptions: the set's buffers hold `stream.buffer_s`
/// (≥ 0.01 s, default 1 s) of samples, so a 10 ms poll loses nothing and costs 100 wake-ups a
/// second instead of one per sample (20 000 at the default rate).
const POLL: Duration = Duration::from_millis(10);

/// What the iceoryx2 side hands the Zenoh side.
enum Out {
    Tip(crate::contract::TipSummary),
    Bolt(BoltStatus),
    Stats(ProcessStats),
    Raw(RawRequest, Vec<AccelSample>),
    RawErr(RawRequest, String),
}

/// The iceoryx2 side's state.
struct Side {
    fleet: FleetConfig,
    sensor_id: u32,
    ring: RawRing,
    window: TipWindow,
    monitor: HubMonitor,
    data: Sender<Out>,
    alarms: Sender<Alarm>,
    raw: Receiver<RawRequest>,
    lights: BTreeMap<u32, (u32, u64)>,
    procs: BTreeMap<[u8; PROCESS_NAME_LEN], ProcessStats>,
    last_accel_seq: Option<u64>,
    next_summary_ns: u64,
    next_stats_ns: u64,
    last_tip_ns: u64,
    received: u64,
    handed: u64,
    dropped: u64,
    scratch: Vec<Alarm>,
}

fn period_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}

impl Side {
    fn send(&mut self, o: Out) {
        match self.data.try_send(o) {
            Ok(()) => self.handed += 1,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }

    fn alarm(&mut self, a: Alarm) {
        match self.alarms.try_send(a) {
            Ok(()) => self.handed += 1,
            Err(_) => self.dropped += 1,
        }
    }

    fn on_accel(&mut self, s: AccelSample) {
        self.received += 1;
        if let Some(p) = self.last_accel_seq
            && s.seq > p + 1
        {
            self.dropped += s.seq - p - 1;
        }
        self.last_accel_seq = Some(s.seq);
        self.ring.push(s);
    }

    fn on_tip(&mut self, e: &TipEstimate, now: u64) {
        self.received += 1;
        self.window.add(e);
        self.last_tip_ns = now;
        if let Some(a) = self.monitor.on_tip(now) {
            self.alarm(a);
        }
    }

    fn on_bolt(&mut self, s: BoltStatus, now: u64) {
        self.received += 1;
        if let Some(a) = self.monitor.on_bolt(&s, now) {
            self.alarm(a);
        }
        let every = period_ns(self.fleet.bolts_every_s);
        let due = match self.lights.get(&s.bolt_id) {
            Some(&(st, at)) => st != s.status || now.saturating_sub(at) >= every,
            None => true,
        };
        if due {
            self.lights.insert(s.bolt_id, (s.status, now));
            self.send(Out::Bolt(s));
        }
    }

    fn on_stats(&mut self, s: ProcessStats, now: u64) {
        self.received += 1;
        let mut out = std::mem::take(&mut self.scratch);
        self.monitor.on_stats(&s, now, &mut out);
        for a in out.drain(..) {
            self.alarm(a);
        }
        self.scratch = out;
        self.procs.insert(s.name, s);
    }

    fn serve_raw(&mut self) {
        while let Ok(r) = self.raw.try_recv() {
            let o = if r.sensor == self.sensor_id {
                let v = self.ring.last_seconds(r.seconds);
                Out::Raw(r, v)
            } else {
                let why = format!("this hub has sensor {}, not {}", self.sensor_id, r.sensor);
                Out::RawErr(r, why)
            };
            self.send(o);
        }
    }

    fn tick(&mut self, now: u64) {
        if now >= self.next_summary_ns {
            self.next_summary_ns = now + period_ns(self.fleet.summary_period_s);
            let s = self.window.close(now_ns());
            self.send(Out::Tip(s));
        }
        if now >= self.next_stats_ns {
            self.next_stats_ns = now + period_ns(self.fleet.stats_period_s);
            let all: Vec<ProcessStats> = self.procs.values().copied().collect();
            for s in all {
                self.send(Out::Stats(s));
            }
        }
        let mut out = std::mem::take(&mut self.scratch);
        self.monitor.tick(now, &mut out);
        for a in out.drain(..) {
            self.alarm(a);
        }
        self.scratch = out;
    }
}

/// The Zenoh side: opens the session, declares the hub, puts what arrives until both
/// channels close.
fn zenoh_side(
    id: HubId,
    ends: Endpoints,
    ring_s: f64,
    data: Receiver<Out>,
    alarms: Receiver<Alarm>,
    raw: Sender<RawRequest>,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<()> {
    let give_up = || stop.load(Ordering::Relaxed);
    let Some(session) = open_client_retrying(&ends, Duration::from_millis(500), give_up)? else {
        return Ok(());
    };
    let mut link = HubLink::declare(&session, id.clone(), ring_s, move |r| {
        if let Err(TrySendError::Full(r) | TrySendError::Disconnected(r)) = raw.try_send(r) {
            let _ = r.query.reply_err("the gateway is busy; ask again").wait();
        }
    })
    .map_err(|e| anyhow::anyhow!("declaring hub {id} on zenoh: {e}"))?;
    tracing::info!("gateway: hub {id} on zenoh ({})", ends.connect.join(","));
    loop {
        crossbeam_channel::select! {
            recv(alarms) -> a => match a {
                Ok(a) => link.put_alarm(&stamp(a)),
                Err(_) => break,
            },
            recv(data) -> o => match o {
                Ok(o) => put(&mut link, o),
                Err(_) => break,
            },
        }
    }
    while let Ok(a) = alarms.try_recv() {
        link.put_alarm(&stamp(a));
    }
    let s = link.sent;
    tracing::info!(
        "gateway: {} messages ({} bytes) to zenoh, {} refused",
        s.messages,
        s.bytes,
        s.errors
    );
    drop(link);
    let _ = session.close().wait();
    Ok(())
}

fn stamp(mut a: Alarm) -> Alarm {
    a.t_pub_ns = now_ns();
    a
}

fn put(link: &mut HubLink, o: Out) {
    match o {
        Out::Tip(mut s) => {
            s.t_pub_ns = now_ns();
            link.put_tip(&s);
        }
        Out::Bolt(s) => link.put_bolt(&s),
        Out::Stats(s) => link.put_stats(&s.name_str(), &s),
        Out::Raw(r, v) => {
            if let Err(e) = reply_samples(&r, &v) {
                tracing::warn!("gateway: raw reply to {}: {e}", r.query.key_expr());
            }
        }
        Out::RawErr(r, why) => {
            let _ = r.query.reply_err(why).wait();
        }
    }
}

/// The gateway's subscriptions on the set.
struct Ports {
    accel: Subscriber<AccelSample>,
    tip: Subscriber<TipEstimate>,
    bolts: Subscriber<BoltStatus>,
    stats: Subscriber<ProcessStats>,
}

impl Ports {
    fn open(node: &IoxNode, cfg: &Config, blocking: bool) -> Result<Self, TransportError> {
        let (rate, buf) = (cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
        let accel = service::accel(cfg.stream.sensor_id);
        Ok(Ports {
            accel: Subscriber::open(node, &accel, &Qos::accel(rate, buf), blocking)?,
            tip: Subscriber::open(node, service::TIP, &Qos::tip(rate, buf), blocking)?,
            bolts: Subscriber::open(node, service::BOLTS, &Qos::latest(), blocking)?,
            stats: Subscriber::open(node, service::STATS, &Qos::stats(), blocking)?,
        })
    }

    /// Drains every subscription into `side`; true when samples or estimates came.
    fn drain(&self, side: &mut Side, now: u64) -> Result<bool, TransportError> {
        let mut busy = false;
        while let Some(s) = self.accel.receive()? {
            side.on_accel(s);
            busy = true;
        }
        while let Some(e) = self.tip.receive()? {
            side.on_tip(&e, now);
            busy = true;
        }
        while let Some(b) = self.bolts.receive()? {
            side.on_bolt(b, now);
        }
        while let Some(s) = self.stats.receive()? {
            side.on_stats(s, now);
        }
        side.serve_raw();
        Ok(busy)
    }
}

impl Side {
    fn new(
        cfg: &Config,
        fleet: FleetConfig,
        t0: u64,
        data: Sender<Out>,
        alarms: Sender<Alarm>,
        raw: Receiver<RawRequest>,
    ) -> Self {
        let limits = Limits {
            hung_after_ns: period_ns(cfg.supervisor.hung_after_s),
            stale_after_ns: period_ns(cfg.stream.stale_after_s),
        };
        Side {
            ring: RawRing::new(fleet.raw_ring_s, cfg.stream.accel_rate_hz),
            fleet,
            sensor_id: cfg.stream.sensor_id,
            window: TipWindow::new(),
            monitor: HubMonitor::new(t0, limits),
            data,
            alarms,
            raw,
            lights: BTreeMap::new(),
            procs: BTreeMap::new(),
            last_accel_seq: None,
            next_summary_ns: t0,
            next_stats_ns: t0,
            last_tip_ns: t0,
            received: 0,
            handed: 0,
            dropped: 0,
            scratch: Vec::with_capacity(16),
        }
    }

    fn count_into(&self, hb: &mut Heartbeat, now: u64, stale_ns: u64) {
        hb.stale = now.saturating_sub(self.last_tip_ns) > stale_ns;
        hb.counters.received = self.received;
        hb.counters.published = self.handed;
        hb.counters.dropped = self.dropped;
    }
}

/// Runs the gateway of the set `cfg` until SIGINT/SIGTERM.
///
/// # Errors
/// No `[fleet]` section, transport failures, or a Zenoh configuration Zenoh refuses.
pub fn run(cfg: &Config, name: &str, wait: WaitMode, restarts: u64) -> anyhow::Result<()> {
    let fleet = cfg
        .fleet
        .clone()
        .context("no [fleet] section: the gateway has no site to join")?;
    let id = HubId::new(&fleet.site, &fleet.hub);
    let node = create_node(&cfg.global.prefix, name)?;
    // No listeners: the gateway polls (see POLL) instead of waking per sample.
    let ports = Ports::open(&node, cfg, false)?;
    let mut hb = Heartbeat::open(&node, name, Role::Other, restarts)?;
    hb.publish()?;
    let (data_tx, data_rx) = bounded(DATA_QUEUE);
    let (alarm_tx, alarm_rx) = bounded(ALARM_QUEUE);
    let (raw_tx, raw_rx) = bounded(RAW_QUEUE);
    let stop = Arc::new(AtomicBool::new(false));
    let ends = Endpoints::from_fleet(&fleet);
    let (zid, zstop, ring_s) = (id.clone(), stop.clone(), fleet.raw_ring_s);
    let net = std::thread::Builder::new()
        .name("gateway-zenoh".into())
        .spawn(move || zenoh_side(zid, ends, ring_s, data_rx, alarm_rx, raw_tx, zstop))?;
    let t0 = now_ns();
    let _ = wait; // the gateway always sleeps between polls, whatever the process table says
    let mut side = Side::new(cfg, fleet, t0, data_tx, alarm_tx, raw_rx);
    let cap = side.ring.capacity();
    tracing::info!("{name}: hub {id}, ring of {cap} samples, polling every {POLL:?}");
    let (mut next_hb, stale_ns) = (t0, period_ns(cfg.stream.stale_after_s));
    let hb_ns = period_ns(HEARTBEAT_PERIOD.as_secs_f64());
    run_loop(&node, WaitMode::Block, &Inputs::new(), POLL, |_| {
        let now = now_ns();
        ports.drain(&mut side, now)?;
        side.tick(now);
        side.serve_raw();
        if now >= next_hb {
            next_hb = now + hb_ns;
            side.count_into(&mut hb, now, stale_ns);
            hb.publish()?;
        }
        Ok::<_, anyhow::Error>(Activity::Idle)
    })?;
    side.count_into(&mut hb, now_ns(), stale_ns);
    hb.publish_final()?;
    let (r, h, d, n) = (
        side.received,
        side.handed,
        side.dropped,
        side.monitor.raised(),
    );
    stop.store(true, Ordering::Relaxed);
    drop(side); // closes the channels: the zenoh side flushes the alarms and ends
    match net.join() {
        Ok(res) => res?,
        Err(_) => anyhow::bail!("the zenoh thread panicked"),
    }
    tracing::info!("{name}: stopping; {r} received, {h} handed to zenoh, {d} lost, {n} alarms");
    Ok(())
}
