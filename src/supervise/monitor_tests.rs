//! Tests of `monitor`.

use super::*;

fn beat(pid: u32, t_ns: u64, received: u64, flags: u32) -> ProcessStats {
    let mut s = ProcessStats {
        pid,
        t_ns,
        received,
        published: received,
        flags,
        ..Default::default()
    };
    s.set_name("estimator");
    s
}

fn feed(m: &mut Monitor, beats: &[ProcessStats]) {
    for s in beats {
        m.on_heartbeat(*s);
    }
}

#[test]
fn totals_add_up_every_run_and_are_exact_only_with_final_heartbeats() {
    let mut m = Monitor::empty();
    // Run 1 ends with its final heartbeat; run 2 is killed after 70 messages (last periodic
    // heartbeat at 50); run 3 ends cleanly at 30.
    feed(
        &mut m,
        &[
            beat(10, 1, 5, 0),
            beat(10, 2, 40, STATS_FLAG_FINAL),
            beat(11, 3, 50, 0),
        ],
    );
    let v = m.procs["estimator"];
    assert_eq!(v.totals().received, 90);
    assert!(!v.exact(), "run 2 has not ended yet");
    feed(&mut m, &[beat(12, 4, 30, STATS_FLAG_FINAL)]);
    let v = m.procs["estimator"];
    assert_eq!(v.totals().received, 40 + 50 + 30);
    assert_eq!(v.totals().published, 120);
    assert!(
        !v.exact(),
        "run 2 was killed: its last 20 messages are unknown"
    );
    let mut m = Monitor::empty();
    feed(
        &mut m,
        &[beat(10, 1, 5, 0), beat(10, 2, 40, STATS_FLAG_FINAL)],
    );
    assert!(m.procs["estimator"].exact());
    assert_eq!(m.silent_for_ns("estimator", 0, 7), 5);
    assert_eq!(
        m.silent_for_ns("estimator", 4, 7),
        3,
        "no heartbeat since the start"
    );
    assert_eq!(m.silent_for_ns("nobody", 4, 7), 3);
}

#[test]
fn tip_accuracy_matches_closed_form() {
    let mut a = TipAccuracy::default();
    // estimate = 1.02 × truth: NRMSE 2 %, peak error +2 %.
    for k in 0..1000 {
        let t = (k as f64 * 0.01).sin();
        a.add(1.02 * t, t);
    }
    assert!((a.nrmse_pct - 2.0).abs() < 1e-9);
    assert!((a.peak_error_pct - 2.0).abs() < 1e-9);
}
