//! Tests of the dashboard's view model.

use super::*;
use crate::config::ProcessConfig;
use crate::contract::BoltStatus;
use std::os::unix::process::ExitStatusExt;

const S: u64 = 1_000_000_000;

fn status(id: u32, code: u32, t_est_ns: u64) -> BoltStatus {
    BoltStatus {
        bolt_id: id,
        status: code,
        t_est_ns,
        torque_ftlb: 3.0,
        torque_lo_ftlb: 1.0,
        torque_hi_ftlb: 5.0,
        ..Default::default()
    }
}

#[test]
fn a_light_is_green_only_with_a_fresh_valid_green_status() {
    let judge = |seen, code, now| light_of_shown(Shown::judge(seen, code, now, S));
    assert_eq!(judge(None, bolt_status::GREEN, 0), Light::NoData);
    assert_eq!(judge(Some(0), bolt_status::GREEN, S / 2), Light::Green);
    assert_eq!(judge(Some(0), bolt_status::GREEN, S + 1), Light::Stale);
    assert_eq!(judge(Some(0), bolt_status::INVALID, 0), Light::Invalid);
    assert_eq!(judge(Some(0), bolt_status::UNKNOWN, 0), Light::NoData);
    assert_eq!(Light::of_status(77), Light::NoData);
    for l in [Light::NoData, Light::Stale, Light::Invalid, Light::Red] {
        assert!(!l.cue().contains("GREEN"), "{l:?}");
    }
}

/// Bolt 4 went green → red 3 s ago; bolt 9 is configured and never reported; bolt 6's last
/// status is 10 s old.
#[test]
fn bolt_rows_show_every_configured_bolt_with_its_history() {
    let mut m = Monitor::empty();
    m.fresh.bolt_stale_ns = 5 * S;
    let now = 100 * S;
    let mut v4 = BoltView {
        last: status(4, bolt_status::RED, now - 3 * S),
        readings: 12,
        seen_ns: Some(now - 3 * S),
        ..Default::default()
    };
    v4.changes.extend([
        (now - 20 * S, bolt_status::GREEN),
        (now - 3 * S, bolt_status::RED),
    ]);
    m.bolts_view.insert(4, v4);
    let v6 = BoltView {
        last: status(6, bolt_status::GREEN, now - 10 * S),
        readings: 3,
        seen_ns: Some(now - 10 * S),
        ..Default::default()
    };
    m.bolts_view.insert(6, v6);
    let rows = bolt_rows(&m, &[4, 6, 9], now);
    assert_eq!(rows.iter().map(|r| r.id).collect::<Vec<_>>(), [4, 6, 9]);
    assert_eq!(rows[0].light, Light::Red);
    assert_eq!(rows[0].history, [(20.0, Light::Green), (3.0, Light::Red)]);
    assert_eq!(rows[0].torque, (3.0, 1.0, 5.0));
    assert_eq!(rows[0].age_s, Some(3.0));
    assert_eq!(rows[1].light, Light::Stale);
    assert_eq!(rows[2].light, Light::NoData);
    assert!(rows[2].torque.0.is_nan() && rows[2].age_s.is_none());
}

fn supervised(state: State) -> Supervised {
    let cfg: ProcessConfig = toml::from_str("command = \"x\"").unwrap();
    let mut p = Supervised::new("classifier", cfg);
    p.state = state;
    p
}

#[test]
fn process_states_name_failures_hangs_and_restarts() {
    let mut p = supervised(State::Exited);
    p.last_exit = Some(std::process::ExitStatus::from_raw(1 << 8));
    assert_eq!(proc_state(&p, None, 0), "failed");
    p.last_exit = Some(std::process::ExitStatus::from_raw(0));
    assert_eq!(proc_state(&p, None, 0), "exited");
    assert_eq!(proc_state(&supervised(State::Ready), None, 2 * S), "hung");
    assert_eq!(proc_state(&supervised(State::Ready), None, 0), "running");
    let mut v = ProcView::default();
    v.last.flags = STATS_FLAG_STALE;
    assert_eq!(
        proc_state(&supervised(State::Ready), Some(&v), 0),
        "stale input"
    );
    assert_eq!(
        proc_state(&supervised(State::Backoff(5)), None, 0),
        "restarting"
    );
}

#[test]
fn latency_columns_say_what_they_measure() {
    assert_eq!(latency_kind(Role::SensorSim), "pace late");
    assert_eq!(latency_kind(Role::Estimator), "acq→est");
    let mut m = Monitor::empty();
    let mut v = ProcView::default();
    v.last.role = Role::SensorSim as u32;
    v.last.latency_count = 5;
    v.last.latency_p99_ns = 7000;
    v.last.dropped = 3;
    m.procs.insert("sensor-sim".into(), v);
    let rows = rows_from_heartbeats(&m, &CpuMeter::default(), v.last.t_ns);
    assert_eq!(rows.len(), 1);
    assert_eq!(
        (rows[0].lat_kind, rows[0].p99_ns, rows[0].drops),
        ("pace late", Some(7000), 3)
    );
    // No since-start figure for pacing: the launcher measures only estimates and statuses.
    assert_eq!(rows[0].p99_total_ns, None);
}

/// 2 s of a 5 Hz sine at 1 kHz: over a 1 s window the peak is A and the RMS A/√2.
#[test]
fn the_tip_pane_reports_the_window_s_peak_and_rms() {
    let mut m = Monitor::empty();
    let a = 0.002;
    for k in 0..2000u64 {
        let x = a * (2.0 * std::f64::consts::PI * 5.0 * k as f64 * 1e-3).sin();
        m.tip_trace.push(k * 1_000_000, x, x * 0.9, 1e-5);
    }
    let now = 2 * S;
    let p = tip_pane(&m, 1.0, now);
    assert!((p.peak_mm - 2.0).abs() < 2e-3, "{}", p.peak_mm);
    assert!((p.rms_mm - 2.0 / 2f64.sqrt()).abs() < 1e-6, "{}", p.rms_mm);
    assert_eq!(p.est.len(), 100);
    assert_eq!(p.truth.len(), 100);
    assert!(p.est.iter().all(|&(t, _)| (-1.0..0.0).contains(&t)));
    assert_eq!(p.sigma_mm, Some(1e-2));
}

#[test]
fn the_log_pane_keeps_the_newest_lines_and_a_scrolled_view_stays_put() {
    let mut l = LogPane::default();
    for k in 0..(LOG_KEPT + 5) {
        l.push(format!("line {k}"), false);
    }
    assert_eq!(l.lines.len(), LOG_KEPT);
    let last: Vec<_> = l.visible(2).map(|(t, _)| t.clone()).collect();
    assert_eq!(
        last,
        [
            format!("line {}", LOG_KEPT + 3),
            format!("line {}", LOG_KEPT + 4)
        ]
    );
    let mut m = Model::new("t");
    m.log = l;
    m.focus = Pane::Log;
    assert!(!m.on_key(Key::PageUp, 10));
    let before: Vec<_> = m.log.visible(3).cloned().collect();
    m.log.push("new".into(), true);
    let after: Vec<_> = m.log.visible(3).cloned().collect();
    assert_eq!(
        before, after,
        "scrolled back: new lines do not move the view"
    );
    m.on_key(Key::End, 10);
    assert_eq!(m.log.visible(1).next().unwrap().0, "new");
    assert!(m.on_key(Key::Quit, 10));
}

#[test]
fn tab_and_arrows_move_the_focus_and_p_pauses() {
    let mut m = Model::new("t");
    m.on_key(Key::Next, 1);
    assert_eq!(m.focus, Pane::Tip);
    m.on_key(Key::Prev, 1);
    m.on_key(Key::Prev, 1);
    assert_eq!(m.focus, Pane::Log);
    m.on_key(Key::Pause, 1);
    assert!(m.paused);
}
