//! What the control-room page shows, computed from the pure [`FleetView`] plus the little
//! history the view does not keep: each hub's tip window peaks per second (sparkline, chart),
//! each bolt's light changes and when its status last arrived, every alarm received (newest
//! first) and the acknowledgements. Pure: events and the receiver's `now_ns` in, JSON out.
//! Never green without evidence: a bolt whose status is older than its limit, or a hub with no
//! bolt status at all, is `nodata`.

use std::collections::{BTreeMap, VecDeque};

use serde::Serialize;
use serde_json::{Value, json};

use crate::contract::alarm_kind::{CLEARED, LIGHT, PROCESS_FAILED, PROCESS_HUNG, STALE_INPUT};
use crate::contract::{Alarm, BoltStatus, alarm_kind, bolt_status};
use crate::fleet::acks::{Ack, AckBook};
use crate::fleet::keys::HubId;
use crate::fleet::view::{Event, FleetView, HubView};

/// Seconds of tip history kept per hub (the hub view's chart).
pub const TIP_HISTORY_S: usize = 300;
/// Seconds of tip history on a farm tile.
pub const SPARK_S: usize = 60;
/// Light changes kept per bolt.
pub const BOLT_HISTORY: usize = 32;
/// Alarms kept for the alarms view.
pub const ALARM_LOG: usize = 2000;

/// When things count as stale.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// A hub with its token present but nothing received for this long is `stale`, ns.
    pub hub_stale_ns: u64,
    /// A bolt status older than this is `nodata`, ns.
    pub bolt_stale_ns: u64,
}

impl Limits {
    /// From the fleet's periods: a hub is stale after 3 heartbeat periods (at least 3 s), a bolt
    /// after 3 re-send periods.
    pub fn from_fleet(f: &crate::config::FleetConfig) -> Self {
        let s = |x: f64| (x * 1e9) as u64;
        Limits {
            hub_stale_ns: s((3.0 * f.stats_period_s).max(3.0)),
            bolt_stale_ns: s(3.0 * f.bolts_every_s),
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
struct TipSecond {
    sec: u64,
    peak_m: f64,
    rms_sq_sum: f64,
    windows: u32,
}

#[derive(Debug, Clone, Default)]
struct BoltExtra {
    last_ns: u64,
    status: Option<BoltStatus>,
    /// (receipt ns, status, torque) of each change.
    changes: VecDeque<(u64, u32, f64)>,
}

#[derive(Debug, Clone, Default)]
struct HubExtra {
    tip: VecDeque<TipSecond>,
    bolts: BTreeMap<u32, BoltExtra>,
}

#[derive(Debug, Clone)]
struct LoggedAlarm {
    hub: String,
    alarm: Alarm,
    recv_ns: u64,
}

/// The page's model.
#[derive(Debug, Clone)]
pub struct WebModel {
    limits: Limits,
    hubs: BTreeMap<String, HubExtra>,
    log: VecDeque<LoggedAlarm>,
    /// Acknowledgements received (ours and other servers').
    pub acks: AckBook,
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

fn round(x: f64, digits: i32) -> f64 {
    let p = 10f64.powi(digits);
    (x * p).round() / p
}

/// Severity order of the worst light: red, yellow, invalid, nodata, green.
fn rank(light: &str) -> u8 {
    match light {
        "red" => 4,
        "yellow" => 3,
        "invalid" => 2,
        "nodata" => 1,
        _ => 0,
    }
}

/// What an alarm says, in words.
pub fn alarm_text(a: &Alarm) -> String {
    let name = a.name_str();
    match a.kind {
        LIGHT => format!(
            "bolt {} {} → {}",
            a.subject,
            bolt_status::name(a.previous),
            bolt_status::name(a.value)
        ),
        PROCESS_FAILED => format!("{name} restarted (restart {})", a.value),
        PROCESS_HUNG => format!("{name} stopped its heartbeat (hung or gone)"),
        STALE_INPUT => format!("{name}: stale input"),
        CLEARED => format!("{name}: {} cleared", alarm_kind::name(a.value)),
        _ => format!(
            "{} subject {} value {}",
            alarm_kind::name(a.kind),
            a.subject,
            a.value
        ),
    }
}

impl WebModel {
    /// An empty model.
    pub fn new(limits: Limits) -> Self {
        WebModel {
            limits,
            hubs: BTreeMap::new(),
            log: VecDeque::new(),
            acks: AckBook::default(),
        }
    }

    /// Applies one event of the view (received at `now`). Returns whether the page should be
    /// told at once (a light changed, an alarm arrived).
    pub fn on_event(&mut self, ev: &Event, now: u64) -> bool {
        match ev {
            Event::Tip(id, s) => {
                let h = self.hubs.entry(id.to_string()).or_default();
                let sec = now / 1_000_000_000;
                match h.tip.back_mut() {
                    Some(t) if t.sec == sec => {
                        t.peak_m = t.peak_m.max(s.peak_m.abs());
                        t.rms_sq_sum += s.rms_m * s.rms_m;
                        t.windows += 1;
                    }
                    _ => {
                        h.tip.push_back(TipSecond {
                            sec,
                            peak_m: s.peak_m.abs(),
                            rms_sq_sum: s.rms_m * s.rms_m,
                            windows: 1,
                        });
                        while h.tip.len() > TIP_HISTORY_S {
                            h.tip.pop_front();
                        }
                    }
                }
                false
            }
            Event::Bolt(id, s) => {
                let h = self.hubs.entry(id.to_string()).or_default();
                let b = h.bolts.entry(s.bolt_id).or_default();
                let changed = b.status.is_none_or(|p| p.status != s.status);
                b.last_ns = now;
                b.status = Some(*s);
                if changed {
                    b.changes.push_back((now, s.status, s.torque_ftlb));
                    while b.changes.len() > BOLT_HISTORY {
                        b.changes.pop_front();
                    }
                }
                changed
            }
            Event::Alarm(id, a, false) => {
                self.log.push_back(LoggedAlarm {
                    hub: id.to_string(),
                    alarm: *a,
                    recv_ns: now,
                });
                while self.log.len() > ALARM_LOG {
                    self.log.pop_front();
                }
                true
            }
            _ => false,
        }
    }

    /// Records an acknowledgement; `true` if it was new.
    pub fn on_ack(&mut self, id: &HubId, a: Ack) -> bool {
        self.acks.insert(id, a)
    }

    fn hub_state(&self, h: &HubView, now: u64) -> &'static str {
        if !h.alive {
            "gone"
        } else if now.saturating_sub(h.last_seen_ns) > self.limits.hub_stale_ns {
            "stale"
        } else {
            "alive"
        }
    }

    /// The light of one bolt now: its status name, or `nodata` when the status is too old.
    fn bolt_light(&self, b: &BoltExtra, now: u64) -> &'static str {
        match b.status {
            Some(s) if now.saturating_sub(b.last_ns) <= self.limits.bolt_stale_ns => {
                match s.status {
                    bolt_status::GREEN | bolt_status::YELLOW | bolt_status::RED => {
                        bolt_status::name(s.status)
                    }
                    bolt_status::INVALID => "invalid",
                    _ => "nodata",
                }
            }
            _ => "nodata",
        }
    }

    /// The worst light of a hub: red, yellow or invalid if any current bolt is; `nodata` if a
    /// bolt's status is missing or old (or the hub has none); green only if every bolt is.
    fn worst(&self, key: &str, now: u64) -> &'static str {
        let Some(x) = self.hubs.get(key) else {
            return "nodata";
        };
        if x.bolts.is_empty() {
            return "nodata";
        }
        x.bolts
            .values()
            .map(|b| self.bolt_light(b, now))
            .max_by_key(|l| rank(l))
            .unwrap_or("nodata")
    }

    fn unacked(&self, key: &str, h: &HubView) -> usize {
        h.open_alarms
            .iter()
            .filter(|a| self.acks.get(key, a.alarm.run_ns, a.alarm.seq).is_none())
            .count()
    }

    /// The farm: one entry per hub, the fleet's counts.
    pub fn farm(&self, v: &FleetView, now: u64) -> Value {
        let mut hubs = Vec::with_capacity(v.hubs.len());
        let (mut open, mut unacked) = (0, 0);
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for (key, h) in &v.hubs {
            let state = self.hub_state(h, now);
            *counts.entry(state).or_default() += 1;
            let u = self.unacked(key, h);
            open += h.open_alarms.len();
            unacked += u;
            let spark: Vec<f64> = self
                .hubs
                .get(key)
                .map(|x| {
                    let n = x.tip.len().saturating_sub(SPARK_S);
                    x.tip.iter().skip(n).map(|t| round(t.peak_m, 5)).collect()
                })
                .unwrap_or_default();
            let (site, hub) =
                h.id.as_ref()
                    .map_or(("", ""), |i| (i.site.as_str(), i.hub.as_str()));
            hubs.push(json!({
                "id": key, "site": site, "hub": hub, "state": state,
                "age_s": round(secs(now.saturating_sub(h.last_seen_ns)), 1),
                "worst": self.worst(key, now),
                "open_alarms": h.open_alarms.len(), "unacked": u,
                "peak_m": h.tip.map(|t| round(t.peak_m.abs(), 5)),
                "spark": spark,
            }));
        }
        json!({
            "hubs": hubs,
            "open_alarms": open, "unacked": unacked,
            "alive": counts.get("alive").copied().unwrap_or(0),
            "stale": counts.get("stale").copied().unwrap_or(0),
            "gone": counts.get("gone").copied().unwrap_or(0),
            "rejected": v.rejected,
        })
    }

    fn alarm_json(&self, v: &FleetView, l: &LoggedAlarm, now: u64, wall_ms: u64) -> Value {
        let a = &l.alarm;
        let open = v.hubs.get(&l.hub).is_some_and(|h| {
            h.open_alarms
                .iter()
                .any(|o| o.alarm.run_ns == a.run_ns && o.alarm.seq == a.seq)
        });
        let ack = self.acks.get(&l.hub, a.run_ns, a.seq);
        json!({
            "hub": l.hub, "run_ns": a.run_ns.to_string(), "seq": a.seq,
            "kind": alarm_kind::name(a.kind), "severity": a.severity,
            "subject": a.subject, "value": a.value, "name": a.name_str(),
            "text": alarm_text(a), "age_s": round(secs(now.saturating_sub(l.recv_ns)), 1),
            "t_unix_ms": wall_ms.saturating_sub(now.saturating_sub(l.recv_ns) / 1_000_000),
            "open": open, "acked": ack.is_some(),
            "acked_by": ack.map(|k| k.by.clone()), "acked_unix_ms": ack.map(|k| k.unix_ms),
        })
    }

    /// Every alarm received, newest first (at most `limit`), optionally of one hub.
    pub fn alarms(
        &self,
        v: &FleetView,
        hub: Option<&str>,
        limit: usize,
        now: u64,
        wall_ms: u64,
    ) -> Value {
        let list: Vec<Value> = self
            .log
            .iter()
            .rev()
            .filter(|l| hub.is_none_or(|h| l.hub == h))
            .take(limit)
            .map(|l| self.alarm_json(v, l, now, wall_ms))
            .collect();
        Value::Array(list)
    }

    /// Whether an alarm was received (so it can be acknowledged).
    pub fn has_alarm(&self, hub: &str, run_ns: u64, seq: u64) -> bool {
        self.log
            .iter()
            .any(|l| l.hub == hub && l.alarm.run_ns == run_ns && l.alarm.seq == seq)
    }

    /// One hub in detail, or `None` if it was never seen.
    pub fn hub(&self, v: &FleetView, key: &str, now: u64, wall_ms: u64) -> Option<Value> {
        let h = v.hubs.get(key)?;
        let empty = HubExtra::default();
        let x = self.hubs.get(key).unwrap_or(&empty);
        let bolts: Vec<Value> = x
            .bolts
            .iter()
            .map(|(id, b)| {
                let s = b.status.unwrap_or_default();
                let history: Vec<Value> = b
                    .changes
                    .iter()
                    .rev()
                    .map(|(t, st, tq)| {
                        json!({"ago_s": round(secs(now.saturating_sub(*t)), 1),
                               "light": bolt_status::name(*st), "torque_ftlb": round(*tq, 2)})
                    })
                    .collect();
                json!({
                    "bolt": id, "light": self.bolt_light(b, now),
                    "reported": bolt_status::name(s.status),
                    "torque_ftlb": round(s.torque_ftlb, 2),
                    "torque_lo_ftlb": round(s.torque_lo_ftlb, 2),
                    "torque_hi_ftlb": round(s.torque_hi_ftlb, 2),
                    "age_s": round(secs(now.saturating_sub(b.last_ns)), 1),
                    "history": history,
                })
            })
            .collect();
        let last_sec = now / 1_000_000_000;
        let tip_history: Vec<Value> = x
            .tip
            .iter()
            .map(|t| {
                let rms = (t.rms_sq_sum / f64::from(t.windows.max(1))).sqrt();
                json!({"ago_s": last_sec.saturating_sub(t.sec), "peak_m": round(t.peak_m, 6),
                       "rms_m": round(rms, 6)})
            })
            .collect();
        let processes: Vec<Value> = h
            .processes
            .iter()
            .map(|(name, p)| {
                let s = &p.stats;
                json!({
                    "name": name, "stale": p.stale, "pid": s.pid, "restarts": s.restarts,
                    "received": s.received, "published": s.published, "dropped": s.dropped,
                    "invalid": s.invalid, "p50_us": round(s.latency_p50_ns as f64 / 1e3, 1),
                    "p99_us": round(s.latency_p99_ns as f64 / 1e3, 1),
                })
            })
            .collect();
        let tip = h.tip.map(|t| {
            json!({"last_m": round(t.last_m, 6), "peak_m": round(t.peak_m, 6),
                   "rms_m": round(t.rms_m, 6), "sigma_m": round(t.sigma_m, 6),
                   "samples": t.samples, "gaps": t.gaps,
                   "latency_p99_us": round(t.latency_p99_ns as f64 / 1e3, 1)})
        });
        Some(json!({
            "id": key, "state": self.hub_state(h, now), "worst": self.worst(key, now),
            "age_s": round(secs(now.saturating_sub(h.last_seen_ns)), 1),
            "bolts": bolts, "tip": tip, "tip_history": tip_history, "processes": processes,
            "open_alarms": h.open_alarms.len(), "unacked": self.unacked(key, h),
            "alarms": self.alarms(v, Some(key), 200, now, wall_ms),
            "alarms_received": h.alarms_received, "alarm_duplicates": h.alarm_duplicates,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::TipSummary;
    use crate::fleet::wire::to_vec;

    const S: u64 = 1_000_000_000;

    fn limits() -> Limits {
        Limits {
            hub_stale_ns: 3 * S,
            bolt_stale_ns: 15 * S,
        }
    }

    /// Feeds a sample to the view and the model, as the link thread does.
    fn feed(v: &mut FleetView, m: &mut WebModel, key: &str, payload: &[u8], now: u64) -> bool {
        let ev = v.on_sample(key, payload, now).expect("decodes");
        m.on_event(&ev, now)
    }

    fn bolt(id: u32, status: u32) -> Vec<u8> {
        to_vec(&BoltStatus {
            bolt_id: id,
            status,
            torque_ftlb: 20.0,
            torque_lo_ftlb: 18.0,
            torque_hi_ftlb: 22.0,
            ..Default::default()
        })
    }

    #[test]
    fn never_green_without_evidence() {
        let (mut v, mut m) = (FleetView::new(), WebModel::new(limits()));
        v.on_alive("hubwatch/s/h", true, S);
        let f = m.farm(&v, S);
        assert_eq!(f["hubs"][0]["worst"], "nodata", "a hub without bolts");
        assert_eq!(f["hubs"][0]["state"], "alive");
        assert!(feed(
            &mut v,
            &mut m,
            "hubwatch/s/h/bolts/1",
            &bolt(1, bolt_status::GREEN),
            S
        ));
        // A repeated light is not urgent.
        assert!(!feed(
            &mut v,
            &mut m,
            "hubwatch/s/h/bolts/1",
            &bolt(1, bolt_status::GREEN),
            2 * S
        ));
        assert_eq!(m.farm(&v, 2 * S)["hubs"][0]["worst"], "green");
        // An unknown status is no data, and no data beats green.
        feed(
            &mut v,
            &mut m,
            "hubwatch/s/h/bolts/4",
            &bolt(4, bolt_status::UNKNOWN),
            2 * S,
        );
        assert_eq!(m.farm(&v, 2 * S)["hubs"][0]["worst"], "nodata");
        feed(
            &mut v,
            &mut m,
            "hubwatch/s/h/bolts/4",
            &bolt(4, bolt_status::YELLOW),
            3 * S,
        );
        assert_eq!(m.farm(&v, 3 * S)["hubs"][0]["worst"], "yellow");
        // 15 s after bolt 1's last status (and > 3 s after anything): bolt 1 is no data, the
        // hub is stale; yellow still wins over no data.
        let late = 2 * S + 15 * S + 1;
        let f = m.farm(&v, late);
        assert_eq!(
            (
                f["hubs"][0]["worst"].as_str(),
                f["hubs"][0]["state"].as_str()
            ),
            (Some("yellow"), Some("stale"))
        );
        let h = m.hub(&v, "s/h", late, 0).expect("seen");
        assert_eq!(h["bolts"][0]["light"], "nodata");
        assert_eq!(h["bolts"][0]["reported"], "green");
        assert_eq!(h["bolts"][1]["history"][0]["light"], "yellow");
        assert_eq!(h["bolts"][1]["history"][1]["light"], "unknown");
        v.on_alive("hubwatch/s/h", false, late);
        assert_eq!(m.farm(&v, late)["hubs"][0]["state"], "gone");
        assert_eq!(m.farm(&v, late)["gone"], 1);
    }

    #[test]
    fn tip_seconds_aggregate_peak_and_rms() {
        let (mut v, mut m) = (FleetView::new(), WebModel::new(limits()));
        v.on_alive("hubwatch/s/h", true, 0);
        // Ten windows in second 7 (peaks 1..10 mm, RMS 1..10 mm), one in second 8.
        for i in 1..=10u64 {
            let t = TipSummary {
                peak_m: i as f64 * 1e-3,
                rms_m: i as f64 * 1e-3,
                ..Default::default()
            };
            feed(
                &mut v,
                &mut m,
                "hubwatch/s/h/tip",
                &to_vec(&t),
                7 * S + i * S / 20,
            );
        }
        let t = TipSummary {
            peak_m: 0.5e-3,
            rms_m: 0.5e-3,
            ..Default::default()
        };
        feed(&mut v, &mut m, "hubwatch/s/h/tip", &to_vec(&t), 8 * S);
        let h = m.hub(&v, "s/h", 8 * S, 0).expect("seen");
        let hist = h["tip_history"].as_array().expect("list");
        assert_eq!(hist.len(), 2);
        assert_eq!(hist[0]["ago_s"], 1);
        assert_eq!(hist[0]["peak_m"], 0.01);
        // RMS of a second = sqrt(mean of the windows' squares): sqrt(385/10) mm.
        let want = (385.0f64 / 10.0).sqrt() * 1e-3;
        assert!(
            (hist[0]["rms_m"].as_f64().unwrap() - want).abs() < 1e-6,
            "{}",
            hist[0]
        );
        assert_eq!(
            m.farm(&v, 8 * S)["hubs"][0]["spark"],
            serde_json::json!([0.01, 0.0005])
        );
    }

    #[test]
    fn alarms_newest_first_with_acknowledgements() {
        let (mut v, mut m) = (FleetView::new(), WebModel::new(limits()));
        v.on_alive("hubwatch/s/h", true, 0);
        for (seq, value) in [(0, bolt_status::YELLOW), (1, bolt_status::RED)] {
            let a = Alarm {
                seq,
                run_ns: 9,
                kind: LIGHT,
                subject: 4,
                value,
                previous: value - 1,
                severity: value - 1,
                ..Default::default()
            };
            assert!(feed(
                &mut v,
                &mut m,
                "hubwatch/s/h/alarms",
                &to_vec(&a),
                (seq + 1) * S
            ));
        }
        let l = m.alarms(&v, None, 10, 3 * S, 10_000);
        assert_eq!(l[0]["text"], "bolt 4 yellow → red");
        assert_eq!(
            (l[0]["open"].as_bool(), l[1]["open"].as_bool()),
            (Some(true), Some(false))
        );
        assert_eq!(l[1]["t_unix_ms"], 8_000);
        assert_eq!(m.farm(&v, 3 * S)["unacked"], 1);
        assert!(m.has_alarm("s/h", 9, 1) && !m.has_alarm("s/h", 9, 2));
        let id = HubId::new("s", "h");
        let ack = Ack {
            run_ns: 9,
            seq: 1,
            by: "ana".into(),
            unix_ms: 5,
        };
        assert!(m.on_ack(&id, ack.clone()));
        assert!(!m.on_ack(&id, ack));
        let l = m.alarms(&v, Some("s/h"), 1, 3 * S, 0);
        assert_eq!(
            (l[0]["acked"].as_bool(), l[0]["acked_by"].as_str()),
            (Some(true), Some("ana"))
        );
        assert_eq!(l.as_array().map(Vec::len), Some(1));
        let f = m.farm(&v, 3 * S);
        assert_eq!(
            (f["open_alarms"].as_u64(), f["unacked"].as_u64()),
            (Some(1), Some(0))
        );
    }
}
