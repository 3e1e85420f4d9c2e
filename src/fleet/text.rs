//! The fleet view in words, shared by `fleet status`, the plain `fleet watch` and its terminal
//! screen: a hub's state (alive, stale, gone), its worst light, the hubs table and one line
//! per event. Pure: a [`FleetView`], an event and the receiver's `now_ns` in, text out.

use std::fmt::Write as _;

use super::view::{AlarmView, Event, FleetView, HubView};
use crate::contract::bolt_status;

/// A hub whose token is present but from which nothing arrived for this long is stale, ns.
pub const STALE_AFTER_NS: u64 = 3_000_000_000;

/// A hub's state: `gone` (no liveliness token), `stale` (token, but nothing for
/// [`STALE_AFTER_NS`] or a process reports stale input) or `alive`.
pub fn state(h: &HubView, now_ns: u64) -> &'static str {
    if !h.alive {
        "gone"
    } else if now_ns.saturating_sub(h.last_seen_ns) > STALE_AFTER_NS
        || h.processes.values().any(|p| p.stale)
    {
        "stale"
    } else {
        "alive"
    }
}

fn rank(status: u32) -> u8 {
    match status {
        bolt_status::RED => 4,
        bolt_status::INVALID => 3,
        bolt_status::YELLOW => 2,
        bolt_status::GREEN => 1,
        _ => 0,
    }
}

/// The worst light of a hub (`red` over `invalid` over `yellow` over `green`), `-` with none.
pub fn worst_light(h: &HubView) -> &'static str {
    h.lights
        .values()
        .max_by_key(|l| rank(l.status))
        .map_or("-", |l| l.light)
}

/// What an alarm is about: the process it names, else its bolt.
pub fn alarm_subject(a: &AlarmView) -> String {
    if a.name.is_empty() {
        format!("bolt {}", a.alarm.subject)
    } else {
        a.name.clone()
    }
}

/// The hubs table of `fleet status` (and the plain `fleet watch`), one line per hub and one
/// per open alarm.
pub fn hubs_table(v: &FleetView, now_ns: u64) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<24} {:<6} {:<7} {:<28} {:>9} {:>6} {:>6}",
        "hub", "state", "worst", "lights", "peak m", "procs", "alarms"
    );
    for (name, h) in &v.hubs {
        let lights: Vec<String> = h
            .lights
            .iter()
            .map(|(b, l)| format!("{b}:{}", l.light.get(..1).unwrap_or("?")))
            .collect();
        let peak = h
            .tip
            .map_or("-".to_string(), |t| format!("{:.3}", t.peak_m));
        let stale = h.processes.values().filter(|p| p.stale).count();
        let procs = format!("{}{}", h.processes.len(), if stale > 0 { "!" } else { "" });
        let _ = writeln!(
            o,
            "{:<24} {:<6} {:<7} {:<28} {:>9} {:>6} {:>6}",
            name,
            state(h, now_ns),
            worst_light(h),
            lights.join(" "),
            peak,
            procs,
            h.open_alarms.len()
        );
        for a in &h.open_alarms {
            let _ = writeln!(
                o,
                "    alarm #{} {} {} (severity {})",
                a.alarm.seq,
                a.kind,
                alarm_subject(a),
                a.alarm.severity
            );
        }
    }
    o
}

/// The line of one event for `fleet watch` (alarms only; `None` for the rest).
pub fn event_line(v: &FleetView, ev: &Event, json: bool) -> Option<String> {
    let Event::Alarm(id, a, dup) = ev else {
        return None;
    };
    let kind = crate::contract::alarm_kind::name(a.kind);
    if json {
        let j = serde_json::json!({
            "event": "alarm", "hub": id.to_string(), "seq": a.seq, "run_ns": a.run_ns,
            "kind": kind, "subject": a.subject, "value": a.value, "name": a.name_str(),
            "t_ns": a.t_ns, "t_pub_ns": a.t_pub_ns,
            "duplicate": dup, "alive": v.hubs.get(&id.to_string()).is_some_and(|h| h.alive),
        });
        return Some(j.to_string());
    }
    let d = if *dup { " (again)" } else { "" };
    let name = a.name_str();
    let what = if name.is_empty() {
        format!("subject {}", a.subject)
    } else {
        name.into_owned()
    };
    Some(format!(
        "alarm {id} #{} {kind} {what} value {}{d}",
        a.seq, a.value
    ))
}

/// The line of a liveliness change.
pub fn alive_line(hub: &str, alive: bool, json: bool) -> String {
    if json {
        serde_json::json!({"event": "alive", "hub": hub, "alive": alive}).to_string()
    } else {
        format!("hub {hub} {}", if alive { "up" } else { "gone" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{BoltStatus, ProcessStats, STATS_FLAG_STALE};
    use crate::fleet::wire::to_vec;

    fn bolt(id: u32, status: u32) -> Vec<u8> {
        to_vec(&BoltStatus {
            bolt_id: id,
            status,
            ..Default::default()
        })
    }

    #[test]
    fn states_and_the_worst_light() {
        let mut v = FleetView::new();
        v.on_alive("hubwatch/s/a", true, 1_000);
        v.on_sample("hubwatch/s/a/bolts/1", &bolt(1, bolt_status::GREEN), 1_000)
            .expect("bolt");
        v.on_sample("hubwatch/s/a/bolts/2", &bolt(2, bolt_status::RED), 1_000)
            .expect("bolt");
        v.on_sample("hubwatch/s/a/bolts/3", &bolt(3, bolt_status::YELLOW), 1_000)
            .expect("bolt");
        let h = &v.hubs["s/a"];
        assert_eq!(worst_light(h), "red");
        assert_eq!(state(h, 1_000 + STALE_AFTER_NS), "alive");
        assert_eq!(state(h, 1_001 + STALE_AFTER_NS), "stale");
        let mut s = ProcessStats {
            flags: STATS_FLAG_STALE,
            ..Default::default()
        };
        s.set_name("estimator");
        v.on_sample("hubwatch/s/a/stats/estimator", &to_vec(&s), 2_000)
            .expect("stats");
        assert_eq!(state(&v.hubs["s/a"], 2_000), "stale");
        v.on_alive("hubwatch/s/a", false, 3_000);
        assert_eq!(state(&v.hubs["s/a"], 3_000), "gone");
        let t = hubs_table(&v, 3_000);
        let row = t.lines().nth(1).expect("a row");
        assert!(row.starts_with("s/a"), "{t}");
        assert!(row.contains(" gone ") && row.contains(" red "), "{row}");
        assert!(row.contains("1:g 2:r 3:y"), "{row}");
    }
}
