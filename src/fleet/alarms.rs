//! Deciding alarms from what the gateway sees on the set's services: a bolt's light changes,
//! a process restarts (its heartbeat's restart count grows), a heartbeat stops (hung or gone),
//! a process reports stale input, the estimates stop arriving; and each condition's end.
//! Pure: messages and `now_ns` in, [`Alarm`]s out, numbered by one counter per gateway run.

use std::collections::BTreeMap;

use crate::contract::alarm_kind::{CLEARED, LIGHT, PROCESS_FAILED, PROCESS_HUNG, STALE_INPUT};
use crate::contract::{
    Alarm, BoltStatus, ProcessStats, STATS_FLAG_FINAL, STATS_FLAG_STALE, bolt_status,
};

/// The name alarms about the gateway's own input carry.
pub const TIP_INPUT: &str = "hubwatch/tip";

/// Severity of a light.
pub fn light_severity(status: u32) -> u32 {
    match status {
        bolt_status::GREEN => 0,
        bolt_status::RED => 2,
        _ => 1,
    }
}

#[derive(Debug, Clone, Copy)]
struct Proc {
    last_ns: u64,
    restarts: u64,
    stale: bool,
    hung: bool,
    finished: bool,
}

/// Limits of the monitor.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// A heartbeat older than this is a hang, ns.
    pub hung_after_ns: u64,
    /// No estimate for this long is stale input, ns.
    pub stale_after_ns: u64,
}

/// What the gateway knows of its hub's health.
pub struct HubMonitor {
    run_ns: u64,
    next_seq: u64,
    limits: Limits,
    lights: BTreeMap<u32, u32>,
    procs: BTreeMap<String, Proc>,
    last_tip_ns: u64,
    tip_stale: bool,
}

impl HubMonitor {
    /// A monitor for a gateway run started at `run_ns`.
    pub fn new(run_ns: u64, limits: Limits) -> Self {
        HubMonitor {
            run_ns,
            next_seq: 0,
            limits,
            lights: BTreeMap::new(),
            procs: BTreeMap::new(),
            last_tip_ns: run_ns,
            tip_stale: false,
        }
    }

    /// Alarms raised so far.
    pub fn raised(&self) -> u64 {
        self.next_seq
    }

    fn alarm(&mut self, now: u64, kind: u32, severity: u32, subject: u32, value: u32) -> Alarm {
        let a = Alarm {
            seq: self.next_seq,
            run_ns: self.run_ns,
            t_ns: now,
            kind,
            severity,
            subject,
            value,
            ..Default::default()
        };
        self.next_seq += 1;
        a
    }

    /// A bolt status: an alarm when its light differs from the last one (the first light of a
    /// bolt is an alarm unless green).
    pub fn on_bolt(&mut self, s: &BoltStatus, now: u64) -> Option<Alarm> {
        let prev = self.lights.insert(s.bolt_id, s.status);
        let changed = match prev {
            Some(p) => p != s.status,
            None => s.status != bolt_status::GREEN,
        };
        if !changed {
            return None;
        }
        let mut a = self.alarm(now, LIGHT, light_severity(s.status), s.bolt_id, s.status);
        a.previous = prev.unwrap_or(bolt_status::GREEN);
        Some(a)
    }

    /// A tip estimate arrived: clears a stale-input alarm of the gateway's own input.
    pub fn on_tip(&mut self, now: u64) -> Option<Alarm> {
        self.last_tip_ns = now;
        if !self.tip_stale {
            return None;
        }
        self.tip_stale = false;
        Some(self.named(now, CLEARED, 0, STALE_INPUT, TIP_INPUT))
    }

    fn named(&mut self, now: u64, kind: u32, sev: u32, value: u32, name: &str) -> Alarm {
        let mut a = self.alarm(now, kind, sev, 0, value);
        a.set_name(name);
        a
    }

    /// A heartbeat: alarms for a restart, stale input starting or ending, a hang ending.
    pub fn on_stats(&mut self, s: &ProcessStats, now: u64, out: &mut Vec<Alarm>) {
        let name = s.name_str();
        let stale = s.flags & STATS_FLAG_STALE != 0;
        let finished = s.flags & STATS_FLAG_FINAL != 0;
        let prev = self.procs.get(name.as_ref()).copied();
        let next = Proc {
            last_ns: now,
            restarts: s.restarts,
            stale,
            hung: false,
            finished,
        };
        self.procs.insert(name.to_string(), next);
        let Some(p) = prev else {
            if stale {
                out.push(self.named(now, STALE_INPUT, 1, 0, &name));
            }
            return;
        };
        if p.hung {
            out.push(self.named(now, CLEARED, 0, PROCESS_HUNG, &name));
        }
        if s.restarts > p.restarts {
            let n = u32::try_from(s.restarts).unwrap_or(u32::MAX);
            out.push(self.named(now, PROCESS_FAILED, 2, n, &name));
        }
        match (p.stale, stale) {
            (false, true) => out.push(self.named(now, STALE_INPUT, 1, 0, &name)),
            (true, false) => out.push(self.named(now, CLEARED, 0, STALE_INPUT, &name)),
            _ => {}
        }
    }

    /// The periodic check: heartbeats that stopped, estimates that stopped.
    pub fn tick(&mut self, now: u64, out: &mut Vec<Alarm>) {
        let hung: Vec<String> = self
            .procs
            .iter()
            .filter(|(_, p)| {
                !p.hung && !p.finished && now.saturating_sub(p.last_ns) > self.limits.hung_after_ns
            })
            .map(|(n, _)| n.clone())
            .collect();
        for n in hung {
            if let Some(p) = self.procs.get_mut(&n) {
                p.hung = true;
            }
            out.push(self.named(now, PROCESS_HUNG, 2, 0, &n));
        }
        if !self.tip_stale && now.saturating_sub(self.last_tip_ns) > self.limits.stale_after_ns {
            self.tip_stale = true;
            out.push(self.named(now, STALE_INPUT, 1, 0, TIP_INPUT));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn mon() -> HubMonitor {
        HubMonitor::new(
            5,
            Limits {
                hung_after_ns: 3 * S,
                stale_after_ns: S / 2,
            },
        )
    }

    fn bolt(id: u32, status: u32) -> BoltStatus {
        BoltStatus {
            bolt_id: id,
            status,
            ..Default::default()
        }
    }

    fn hb(name: &str, restarts: u64, flags: u32) -> ProcessStats {
        let mut s = ProcessStats {
            restarts,
            flags,
            ..Default::default()
        };
        s.set_name(name);
        s
    }

    #[test]
    fn light_changes_are_numbered_alarms() {
        let mut m = mon();
        assert!(m.on_bolt(&bolt(4, bolt_status::GREEN), 1).is_none());
        assert!(m.on_bolt(&bolt(4, bolt_status::GREEN), 2).is_none());
        let a = m.on_bolt(&bolt(4, bolt_status::YELLOW), 3).expect("alarm");
        assert_eq!((a.seq, a.run_ns, a.kind, a.subject), (0, 5, LIGHT, 4));
        assert_eq!(
            (a.previous, a.value, a.severity),
            (bolt_status::GREEN, bolt_status::YELLOW, 1)
        );
        let a = m.on_bolt(&bolt(4, bolt_status::RED), 4).expect("alarm");
        assert_eq!((a.seq, a.severity), (1, 2));
        // A first sighting that is not green is an alarm too.
        let a = m.on_bolt(&bolt(9, bolt_status::RED), 5).expect("alarm");
        assert_eq!((a.seq, a.subject), (2, 9));
        assert_eq!(m.raised(), 3);
    }

    #[test]
    fn restarts_hangs_and_stale_input() {
        let mut m = mon();
        let mut out = Vec::new();
        m.on_stats(&hb("estimator", 0, 0), S, &mut out);
        m.on_tip(S);
        assert!(out.is_empty());
        m.on_stats(&hb("estimator", 1, 0), 2 * S, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].kind, out[0].value), (PROCESS_FAILED, 1));
        assert_eq!(out[0].name_str(), "estimator");
        out.clear();
        // 3 s without its heartbeat is not yet a hang; 3.1 s is, once; the tip went stale.
        m.tick(5 * S, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(
            (out[0].kind, out[0].name_str().as_ref()),
            (STALE_INPUT, TIP_INPUT)
        );
        out.clear();
        m.tick(5 * S + S / 10 + 1, &mut out);
        m.tick(6 * S, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].kind, PROCESS_HUNG);
        out.clear();
        m.on_stats(&hb("estimator", 1, STATS_FLAG_STALE), 7 * S, &mut out);
        let kinds: Vec<(u32, u32)> = out.iter().map(|a| (a.kind, a.value)).collect();
        assert_eq!(kinds, [(CLEARED, PROCESS_HUNG), (STALE_INPUT, 0)]);
        let c = m.on_tip(7 * S).expect("cleared");
        assert_eq!((c.kind, c.value), (CLEARED, STALE_INPUT));
        // A final heartbeat (clean exit) is never called a hang.
        out.clear();
        m.on_stats(&hb("classifier", 0, STATS_FLAG_FINAL), 7 * S, &mut out);
        m.on_tip(20 * S);
        m.tick(20 * S, &mut out);
        assert!(out.iter().all(|a| a.name_str() != "classifier"), "{out:?}");
    }
}
