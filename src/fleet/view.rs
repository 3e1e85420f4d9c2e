//! The fleet as the control room sees it: every hub, alive or not, its lights, its last tip
//! window, its processes' health and its open alarms. Pure (keys, payload bytes and the
//! receiver's `now_ns` in; no Zenoh, no clock), serialisable to JSON, so `fleet status`,
//! `fleet watch` and a web server share it. Alarms are deduplicated by (gateway run, `seq`):
//! a retransmitted alarm changes nothing and is counted as a duplicate.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::keys::{HubId, Topic, parse};
use super::wire::{WireError, decode};
use crate::contract::alarm_kind::{CLEARED, LIGHT};
use crate::contract::{Alarm, BoltStatus, ProcessStats, TipSummary, alarm_kind, bolt_status};

/// One bolt's light as last reported.
#[derive(Debug, Clone, Serialize)]
pub struct LightView {
    /// Status code.
    pub status: u32,
    /// Its name (`green`, `yellow`, …).
    pub light: &'static str,
    /// Torque estimate, ft·lbf.
    pub torque_ftlb: f64,
}

/// One process's health as last reported.
#[derive(Debug, Clone, Serialize)]
pub struct ProcView {
    /// Heartbeat counters and latency.
    pub stats: ProcessStats,
    /// Whether it reports stale input.
    pub stale: bool,
}

/// One alarm as the view keeps it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlarmView {
    /// The alarm as sent.
    pub alarm: Alarm,
    /// Its kind's name.
    pub kind: &'static str,
    /// The process it names, if any.
    pub name: String,
}

/// One hub.
#[derive(Debug, Clone, Default, Serialize)]
pub struct HubView {
    /// Site and hub.
    pub id: Option<HubId>,
    /// Its liveliness token is present.
    pub alive: bool,
    /// When anything from it last arrived, receiver's clock, ns.
    pub last_seen_ns: u64,
    /// Lights by bolt id.
    pub lights: BTreeMap<u32, LightView>,
    /// The last tip window.
    pub tip: Option<TipSummary>,
    /// Processes by name.
    pub processes: BTreeMap<String, ProcView>,
    /// Alarms not yet cleared, oldest first.
    pub open_alarms: Vec<AlarmView>,
    /// Distinct alarms received.
    pub alarms_received: u64,
    /// Alarms received again (retransmissions), ignored.
    pub alarm_duplicates: u64,
    /// The highest alarm `seq` seen (of the latest gateway run): with `alarms_received`, what
    /// never arrived.
    pub alarm_max_seq: Option<u64>,
    #[serde(skip)]
    seen: BTreeSet<(u64, u64)>,
}

/// What one sample changed, for callers that print or measure.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A tip window.
    Tip(HubId, TipSummary),
    /// A bolt status.
    Bolt(HubId, BoltStatus),
    /// A heartbeat.
    Stats(HubId, ProcessStats),
    /// A new alarm (`duplicate` when it had been received before).
    Alarm(HubId, Alarm, bool),
    /// A key the view does not use.
    Ignored,
}

/// Why a sample was not used.
#[derive(Debug, thiserror::Error)]
#[error("{key}: {why}")]
pub struct ViewError {
    /// The key.
    pub key: String,
    /// What was wrong with the payload.
    pub why: WireError,
}

/// Every hub seen.
#[derive(Debug, Clone, Default, Serialize)]
pub struct FleetView {
    /// Hubs by id (`site/hub`).
    pub hubs: BTreeMap<String, HubView>,
    /// Samples that could not be decoded.
    pub rejected: u64,
}

fn open(kind: u32) -> bool {
    kind != CLEARED
}

impl HubView {
    fn on_alarm(&mut self, a: Alarm) -> bool {
        if !self.seen.insert((a.run_ns, a.seq)) {
            self.alarm_duplicates += 1;
            return true;
        }
        self.alarms_received += 1;
        self.alarm_max_seq = Some(self.alarm_max_seq.map_or(a.seq, |m| m.max(a.seq)));
        let name = a.name_str().into_owned();
        // An alarm replaces an open one about the same thing; a clear or a green light closes it.
        let (kind, subject) = if a.kind == CLEARED {
            (a.value, a.subject)
        } else {
            (a.kind, a.subject)
        };
        self.open_alarms
            .retain(|o| !(o.alarm.kind == kind && o.alarm.subject == subject && o.name == name));
        let closes = a.kind == LIGHT && a.value == bolt_status::GREEN;
        if open(a.kind) && !closes {
            self.open_alarms.push(AlarmView {
                alarm: a,
                kind: alarm_kind::name(a.kind),
                name,
            });
        }
        false
    }
}

impl FleetView {
    /// An empty view.
    pub fn new() -> Self {
        Self::default()
    }

    fn hub(&mut self, id: &HubId) -> &mut HubView {
        self.hubs.entry(id.to_string()).or_insert_with(|| HubView {
            id: Some(id.clone()),
            ..Default::default()
        })
    }

    /// A liveliness change of `key` (`hubwatch/<site>/<hub>`).
    pub fn on_alive(&mut self, key: &str, alive: bool, now_ns: u64) {
        if let Some((id, Topic::Hub)) = parse(key) {
            let h = self.hub(&id);
            h.alive = alive;
            if alive {
                h.last_seen_ns = now_ns;
            }
        }
    }

    /// One data sample.
    ///
    /// # Errors
    /// A payload that does not decode as its key's type (counted in `rejected`).
    pub fn on_sample(
        &mut self,
        key: &str,
        payload: &[u8],
        now_ns: u64,
    ) -> Result<Event, ViewError> {
        let Some((id, topic)) = parse(key) else {
            return Ok(Event::Ignored);
        };
        let r = self.apply(&id, topic, payload, now_ns);
        if r.is_err() {
            self.rejected += 1;
        }
        r.map_err(|why| ViewError {
            key: key.to_string(),
            why,
        })
    }

    fn apply(&mut self, id: &HubId, t: Topic, p: &[u8], now: u64) -> Result<Event, WireError> {
        let ev = match t {
            Topic::Tip => {
                let s: TipSummary = decode(p, "TipSummary")?;
                self.hub(id).tip = Some(s);
                Event::Tip(id.clone(), s)
            }
            Topic::Bolt(b) => {
                let s: BoltStatus = decode(p, "BoltStatus")?;
                let light = LightView {
                    status: s.status,
                    light: bolt_status::name(s.status),
                    torque_ftlb: s.torque_ftlb,
                };
                self.hub(id).lights.insert(b, light);
                Event::Bolt(id.clone(), s)
            }
            Topic::Stats(name) => {
                let s: ProcessStats = decode(p, "ProcessStats")?;
                let stale = s.flags & crate::contract::STATS_FLAG_STALE != 0;
                self.hub(id)
                    .processes
                    .insert(name, ProcView { stats: s, stale });
                Event::Stats(id.clone(), s)
            }
            Topic::Alarms => {
                let a: Alarm = decode(p, "Alarm")?;
                let dup = self.hub(id).on_alarm(a);
                Event::Alarm(id.clone(), a, dup)
            }
            Topic::Hub | Topic::Other => return Ok(Event::Ignored),
        };
        self.hub(id).last_seen_ns = now;
        Ok(ev)
    }

    /// Hubs whose token is present.
    pub fn alive(&self) -> usize {
        self.hubs.values().filter(|h| h.alive).count()
    }

    /// The view as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::alarm_kind::STALE_INPUT;
    use crate::fleet::wire::to_vec;

    fn alarm(seq: u64, kind: u32, subject: u32, value: u32) -> Alarm {
        Alarm {
            seq,
            run_ns: 77,
            kind,
            subject,
            value,
            ..Default::default()
        }
    }

    #[test]
    fn alarms_open_close_and_are_deduplicated() {
        let mut v = FleetView::new();
        let k = "hubwatch/s/h1/alarms";
        v.on_alive("hubwatch/s/h1", true, 1);
        let y = alarm(0, LIGHT, 4, bolt_status::YELLOW);
        assert_eq!(
            v.on_sample(k, &to_vec(&y), 2).expect("ok"),
            Event::Alarm(HubId::new("s", "h1"), y, false)
        );
        v.on_sample(k, &to_vec(&alarm(1, LIGHT, 4, bolt_status::RED)), 3)
            .expect("ok");
        // The red alarm replaced the yellow one.
        let h = &v.hubs["s/h1"];
        assert_eq!(h.open_alarms.len(), 1);
        assert_eq!(h.open_alarms[0].alarm.value, bolt_status::RED);
        // Retransmitted: counted, not applied.
        let again = v.on_sample(k, &to_vec(&y), 4).expect("ok");
        assert!(matches!(again, Event::Alarm(_, _, true)));
        let mut st = alarm(2, STALE_INPUT, 0, 0);
        st.set_name("estimator");
        v.on_sample(k, &to_vec(&st), 5).expect("ok");
        let mut cl = alarm(3, CLEARED, 0, STALE_INPUT);
        cl.set_name("estimator");
        v.on_sample(k, &to_vec(&cl), 6).expect("ok");
        v.on_sample(k, &to_vec(&alarm(4, LIGHT, 4, bolt_status::GREEN)), 7)
            .expect("ok");
        let h = &v.hubs["s/h1"];
        assert!(h.open_alarms.is_empty(), "{:?}", h.open_alarms);
        assert_eq!((h.alarms_received, h.alarm_duplicates), (5, 1));
        assert_eq!(h.last_seen_ns, 7);
    }

    #[test]
    fn lights_tip_liveliness_and_json() {
        let mut v = FleetView::new();
        v.on_alive("hubwatch/s/h2", true, 1);
        let b = BoltStatus {
            bolt_id: 4,
            status: bolt_status::RED,
            torque_ftlb: 80.0,
            ..Default::default()
        };
        v.on_sample("hubwatch/s/h2/bolts/4", &to_vec(&b), 2)
            .expect("ok");
        let t = TipSummary {
            peak_m: 0.25,
            samples: 1000,
            ..Default::default()
        };
        v.on_sample("hubwatch/s/h2/tip", &to_vec(&t), 3)
            .expect("ok");
        assert_eq!(v.alive(), 1);
        let json: serde_json::Value = serde_json::from_str(&v.to_json()).expect("json");
        let h = &json["hubs"]["s/h2"];
        assert_eq!(h["alive"], true);
        assert_eq!(h["lights"]["4"]["light"], "red");
        assert_eq!(h["tip"]["peak_m"], 0.25);
        v.on_alive("hubwatch/s/h2", false, 4);
        assert_eq!(v.alive(), 0);
        // A payload of the wrong size is rejected and counted, naming the key.
        let e = v
            .on_sample("hubwatch/s/h2/tip", &to_vec(&ProcessStats::default()), 5)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "hubwatch/s/h2/tip: TipSummary: 148 bytes of CDR, expected 92 (4 + 88)"
        );
        assert_eq!(v.rejected, 1);
    }
}
