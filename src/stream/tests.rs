//! Tests of the stream tracker: the cases of issue 11 item 5 by hand, then properties over
//! generated streams (clean with gaps, one bad stamp, one bad `seq`, a restart, a rebase,
//! arbitrary input).

use proptest::prelude::*;

use super::*;

/// 10 kHz: the default accelerometer rate.
const RATE_HZ: f64 = 10_000.0;
const PERIOD_NS: u64 = 100_000;
/// Receive latency added to each stamp in the generated streams.
const LATENCY_NS: u64 = 20_000;
const T0_NS: u64 = 1_000_000_000;

fn tracker() -> StreamTracker {
    StreamTracker::new(TrackerConfig::at_rate(RATE_HZ))
}

/// A clean stream from origin 1: message i has seq s_i and stamp at slot s_i.
#[derive(Debug, Clone)]
struct Msg {
    seq: u64,
    t_acq_ns: u64,
}

fn stream(gaps: &[u8]) -> Vec<Msg> {
    let mut seq = 0u64;
    gaps.iter()
        .enumerate()
        .map(|(i, &g)| {
            if i > 0 {
                seq += 1 + u64::from(g);
            }
            Msg {
                seq,
                t_acq_ns: T0_NS + seq * PERIOD_NS,
            }
        })
        .collect()
}

fn now_of(m: &Msg) -> u64 {
    m.t_acq_ns + LATENCY_NS
}

/// The gaps a clean stream really has (the first entry is the start, not a gap).
fn true_lost(gaps: &[u8]) -> u64 {
    gaps.iter().skip(1).map(|&g| u64::from(g)).sum()
}

#[test]
fn the_issue_case_one_huge_seq_among_two_thousand() {
    // Issue 11 item 5: one message with seq 1e12 added 999 999 999 000 to `dropped` and then
    // 1999 of the next 2000 were rejected as seq-backwards.
    let mut t = tracker();
    let mut verdicts = Vec::new();
    for k in 0..2000u64 {
        let seq = if k == 1000 { 1_000_000_000_000 } else { k };
        let ts = T0_NS + k * PERIOD_NS;
        verdicts.push(t.observe(1, seq, ts, ts + LATENCY_NS));
    }
    assert_eq!(
        verdicts[1000],
        Verdict::Rejected {
            reason: Reject::Jump,
            lost: 0
        }
    );
    // The real message 1000 never arrived: exactly one lost, reported by message 1001.
    assert_eq!(verdicts[1001], Verdict::InOrder { lost: 1 });
    let c = t.counters();
    assert_eq!(
        (c.received, c.in_order, c.sources, c.jumps, c.lost),
        (2000, 1998, 1, 1, 1)
    );
    assert_eq!(c.rejected(), 1);
}

#[test]
fn seq_u64_max_does_not_wrap() {
    let mut t = tracker();
    let ts = T0_NS;
    assert_eq!(
        t.observe(1, u64::MAX - 1, ts, ts),
        Verdict::NewSource(NewSource::First)
    );
    assert_eq!(
        t.observe(1, u64::MAX, ts + PERIOD_NS, ts + PERIOD_NS),
        Verdict::InOrder { lost: 0 }
    );
    // Nothing follows u64::MAX: a repeat is backwards, and a publisher starting again at 0
    // with the same origin resyncs on its second message.
    let r = t.observe(1, u64::MAX, ts + 2 * PERIOD_NS, ts + 2 * PERIOD_NS);
    assert_eq!(
        r,
        Verdict::Rejected {
            reason: Reject::SeqBackwards,
            lost: 0
        }
    );
    assert!(
        !t.observe(1, 0, ts + 3 * PERIOD_NS, ts + 3 * PERIOD_NS)
            .accepted()
    );
    assert_eq!(
        t.observe(1, 1, ts + 4 * PERIOD_NS, ts + 4 * PERIOD_NS),
        Verdict::NewSource(NewSource::Resync)
    );
    // From 0 straight to u64::MAX is a jump, never 1.8e19 lost.
    let mut t = tracker();
    t.observe(1, 0, ts, ts);
    let r = t.observe(1, u64::MAX, ts + PERIOD_NS, ts + PERIOD_NS);
    assert_eq!(
        r,
        Verdict::Rejected {
            reason: Reject::Jump,
            lost: 0
        }
    );
    assert_eq!(t.counters().lost, 0);
}

#[test]
fn a_plausible_gap_is_loss_and_the_bound_follows_the_elapsed_time() {
    let cfg = TrackerConfig::at_rate(RATE_HZ);
    // (elapsed + 1 s) × 12.5 kHz: 1 s of nothing allows 25 000 missing.
    assert_eq!(cfg.plausible_gap(0), 12_500);
    assert_eq!(cfg.plausible_gap(1_000_000_000), 25_000);
    let mut t = StreamTracker::new(cfg);
    t.observe(1, 0, T0_NS, T0_NS);
    // 3 s of loss at 10 kHz (a stalled consumer) is a gap, not a jump.
    let ts = T0_NS + 3_000_000_000;
    assert_eq!(
        t.observe(1, 30_000, ts, ts),
        Verdict::InOrder { lost: 29_999 }
    );
    // The same seq distance within one period is a jump.
    let ts2 = ts + PERIOD_NS;
    let r = t.observe(1, 30_000 + 60_000, ts2, ts2);
    assert_eq!(
        r,
        Verdict::Rejected {
            reason: Reject::Jump,
            lost: 0
        }
    );
}

#[test]
fn a_future_stamp_cannot_widen_the_jump_window() {
    let mut t = tracker();
    t.observe(1, 0, T0_NS, T0_NS);
    // Stamped an hour ahead with seq an hour's worth ahead: rejected as future, and its
    // seq is judged against the receive time, so it is not 36 million lost either.
    let hour = 3_600_000_000_000;
    let r = t.observe(1, 36_000_000, T0_NS + hour, T0_NS + PERIOD_NS);
    assert_eq!(
        r,
        Verdict::Rejected {
            reason: Reject::Future,
            lost: 0
        }
    );
    assert_eq!(t.counters().lost, 0);
    assert_eq!(
        t.observe(1, 1, T0_NS + PERIOD_NS, T0_NS + PERIOD_NS),
        Verdict::InOrder { lost: 0 }
    );
}

#[test]
fn no_source_starts_from_a_future_stamp() {
    let future = Verdict::Rejected {
        reason: Reject::Future,
        lost: 0,
    };
    let ahead = 10_000_000_000; // `hubwatch pub --fault future-stamp`: 10 s ahead
    let mut t = tracker();
    // Neither the first message ever nor a second publisher's (found by the chaos run: a
    // bad publisher interleaved with the simulator made each of its messages a new source,
    // and its future stamp reached the filter).
    assert_eq!(t.observe(1, 0, T0_NS + ahead, T0_NS), future);
    assert_eq!(t.last(), None);
    assert_eq!(
        t.observe(1, 1, T0_NS, T0_NS),
        Verdict::NewSource(NewSource::First)
    );
    assert_eq!(t.observe(2, 9, T0_NS + ahead, T0_NS + 1), future);
    assert_eq!(
        t.last(),
        Some((1, T0_NS)),
        "the tracked stream is untouched"
    );
    assert_eq!(
        t.observe(1, 2, T0_NS + PERIOD_NS, T0_NS + PERIOD_NS),
        Verdict::InOrder { lost: 0 }
    );
    let c = *t.counters();
    assert_eq!(
        (c.received, c.future, c.sources, c.new_origins),
        (4, 2, 1, 0)
    );
    check_invariants(&c);
}

#[test]
fn rate_and_intervals_come_from_in_order_neighbours() {
    let mut t = tracker();
    for m in stream(&[0, 0, 0, 4, 0, 0]) {
        t.observe(1, m.seq, m.t_acq_ns, now_of(&m));
    }
    // seq 0,1,2,7,8,9: spacings of neighbours only (the gap 2→7 is not one).
    assert_eq!(t.intervals().count(), 4);
    assert_eq!(t.intervals().mean_ns(), PERIOD_NS as f64);
    // 9 periods over 9 × 100 µs: 10 kHz up to f64 division round-off.
    assert!(
        (t.rate_hz() - RATE_HZ).abs() < 1e-9 * RATE_HZ,
        "{}",
        t.rate_hz()
    );
}

#[test]
fn a_set_tracks_each_publisher_on_its_own() {
    let mut s = StreamSet::new(TrackerConfig::any_rate());
    // Two publishers interleaved on one service (heartbeats of two processes): each is in
    // order on its own, no loss, no restarts.
    for k in 0..100u64 {
        let ts = T0_NS + k * PERIOD_NS;
        assert!(s.observe(7, k, ts, ts).accepted());
        assert!(s.observe(9, 1_000 + k, ts + 1, ts + 1).accepted());
    }
    let tot = s.totals();
    assert_eq!(
        (s.len(), tot.received, tot.lost, tot.new_origins),
        (2, 200, 0, 0)
    );
    assert_eq!(tot.in_order, 198);
    // A flood of fake origins is bounded; the totals keep what the evicted ones counted.
    for o in 0..(MAX_SOURCES as u128 * 2) {
        s.observe(100 + o, 0, T0_NS, T0_NS + o as u64);
    }
    assert_eq!(s.len(), MAX_SOURCES);
    assert_eq!(s.totals().received, 200 + 2 * MAX_SOURCES as u64);
}

fn check_invariants(c: &StreamCounters) {
    assert_eq!(
        c.received,
        c.in_order + c.sources + c.rejected(),
        "every message is in order, a new source or rejected: {c:?}"
    );
}

proptest! {
    #[test]
    fn clean_stream_with_gaps_counts_loss_exactly(gaps in prop::collection::vec(0u8..50, 1..300)) {
        let mut t = tracker();
        let msgs = stream(&gaps);
        for (i, m) in msgs.iter().enumerate() {
            let v = t.observe(1, m.seq, m.t_acq_ns, now_of(m));
            if i == 0 {
                prop_assert_eq!(v, Verdict::NewSource(NewSource::First));
            } else {
                prop_assert_eq!(v, Verdict::InOrder { lost: u64::from(gaps[i]) });
            }
        }
        let c = *t.counters();
        check_invariants(&c);
        prop_assert_eq!(c.lost, true_lost(&gaps));
        prop_assert_eq!(c.gaps, gaps.iter().skip(1).filter(|&&g| g > 0).count() as u64);
        prop_assert_eq!(c.rejected(), 0);
    }

    #[test]
    fn one_bad_stamp_is_invalid_once_and_never_lost(
        gaps in prop::collection::vec(0u8..20, 3..200),
        pick in any::<prop::sample::Index>(),
        future in any::<bool>(),
        by in 1u64..10_000_000_000,
    ) {
        let mut msgs = stream(&gaps);
        let i = 1 + pick.index(msgs.len() - 1);
        let now_i = now_of(&msgs[i]);
        msgs[i].t_acq_ns = if future {
            now_i + FUTURE_SKEW_NS + by
        } else {
            msgs[i - 1].t_acq_ns.saturating_sub(by)
        };
        let mut t = tracker();
        for (k, m) in msgs.iter().enumerate() {
            let now = if k == i { now_i } else { now_of(m) };
            let v = t.observe(1, m.seq, m.t_acq_ns, now);
            if k == i {
                let reason = if future { Reject::Future } else { Reject::TimeBackwards };
                prop_assert_eq!(v, Verdict::Rejected { reason, lost: u64::from(gaps[k]) });
            } else if k > 0 {
                prop_assert_eq!(v, Verdict::InOrder { lost: u64::from(gaps[k]) });
            }
        }
        let c = *t.counters();
        check_invariants(&c);
        prop_assert_eq!(c.lost, true_lost(&gaps));
        prop_assert_eq!(c.rejected(), 1);
        prop_assert_eq!(c.resyncs, 0);
    }

    #[test]
    fn one_bad_seq_costs_exactly_that_message(
        gaps in prop::collection::vec(0u8..20, 3..200),
        pick in any::<prop::sample::Index>(),
        back in any::<bool>(),
        raw in any::<u64>(),
    ) {
        let mut msgs = stream(&gaps);
        let i = 1 + pick.index(msgs.len() - 2);
        let prev = msgs[i - 1].seq;
        let cfg = TrackerConfig::at_rate(RATE_HZ);
        let elapsed = msgs[i].t_acq_ns - msgs[i - 1].t_acq_ns;
        msgs[i].seq = if back {
            raw % (prev + 1)
        } else {
            // Beyond the plausible window, up to u64::MAX.
            let first_bad = prev + cfg.plausible_gap(elapsed) + 2;
            first_bad + raw % (u64::MAX - first_bad + 1).max(1)
        };
        let mut t = StreamTracker::new(cfg);
        for (k, m) in msgs.iter().enumerate() {
            let v = t.observe(1, m.seq, m.t_acq_ns, now_of(m));
            if k == i {
                let reason = if back { Reject::SeqBackwards } else { Reject::Jump };
                prop_assert_eq!(v, Verdict::Rejected { reason, lost: 0 });
            } else if k == i + 1 {
                // The real message i never arrived.
                let lost = u64::from(gaps[i]) + 1 + u64::from(gaps[k]);
                prop_assert_eq!(v, Verdict::InOrder { lost });
            } else if k > 0 {
                prop_assert_eq!(v, Verdict::InOrder { lost: u64::from(gaps[k]) });
            }
        }
        let c = *t.counters();
        check_invariants(&c);
        prop_assert_eq!(c.lost, true_lost(&gaps) + 1);
        prop_assert_eq!((c.rejected(), c.resyncs), (1, 0));
    }

    #[test]
    fn a_restarted_publisher_is_a_new_source_not_loss(
        a in prop::collection::vec(0u8..5, 1..100),
        b in prop::collection::vec(0u8..5, 1..100),
    ) {
        let mut t = tracker();
        for m in stream(&a) {
            t.observe(1, m.seq, m.t_acq_ns, now_of(&m));
        }
        let shift = T0_NS + 10_000 * PERIOD_NS;
        for (k, m) in stream(&b).iter().enumerate() {
            let ts = m.t_acq_ns + shift;
            let v = t.observe(2, m.seq, ts, ts + LATENCY_NS);
            if k == 0 {
                prop_assert_eq!(v, Verdict::NewSource(NewSource::Origin));
            } else {
                prop_assert_eq!(v, Verdict::InOrder { lost: u64::from(b[k]) });
            }
        }
        let c = *t.counters();
        check_invariants(&c);
        prop_assert_eq!(c.lost, true_lost(&a) + true_lost(&b));
        prop_assert_eq!((c.new_origins, c.rejected()), (1, 0));
    }

    #[test]
    fn a_publisher_that_moves_on_resyncs_after_one_rejected_message(
        gaps in prop::collection::vec(0u8..10, 3..150),
        pick in any::<prop::sample::Index>(),
        how in 0u8..3,
        raw in any::<u64>(),
    ) {
        // From message i on, every seq is shifted far ahead (or back to 0-based), or every
        // stamp steps back: the publisher really moved on.
        let mut msgs = stream(&gaps);
        let n = msgs.len();
        let i = 1 + pick.index(n - 2);
        let shift_fwd = 1_000_000 + raw % (u64::MAX / 2);
        if how == 1 {
            // The old stream is far along, so the rebased one restarts below it.
            for m in &mut msgs {
                m.seq += 1_000_000;
            }
        }
        let base = msgs[i].seq;
        for m in &mut msgs[i..] {
            match how {
                0 => m.seq += shift_fwd,
                1 => m.seq -= base,
                _ => m.t_acq_ns -= T0_NS / 2,
            }
        }
        let mut t = tracker();
        for (k, m) in msgs.iter().enumerate() {
            let now = if how == 2 { m.t_acq_ns + T0_NS } else { now_of(m) };
            let v = t.observe(1, m.seq, m.t_acq_ns, now);
            if k == i {
                prop_assert!(!v.accepted(), "{:?}", v);
            } else if k == i + 1 {
                prop_assert_eq!(v, Verdict::NewSource(NewSource::Resync));
            } else if k > 0 {
                prop_assert_eq!(v, Verdict::InOrder { lost: u64::from(gaps[k]) });
            }
        }
        let c = *t.counters();
        check_invariants(&c);
        prop_assert_eq!((c.rejected(), c.resyncs), (1, 1));
        // The gaps at i and i+1 are not counted (a bad stamp at i still counts its gap).
        let stamp_gap = if how == 2 { u64::from(gaps[i]) } else { 0 };
        let expect = true_lost(&gaps) - u64::from(gaps[i]) - u64::from(gaps[i + 1]) + stamp_gap;
        prop_assert_eq!(c.lost, expect);
    }

    #[test]
    fn arbitrary_input_never_panics_and_the_counts_add_up(
        msgs in prop::collection::vec(
            (0u128..3, prop_oneof![any::<u64>(), 0u64..1000, Just(u64::MAX)], any::<u64>(), any::<u64>()),
            0..300,
        ),
    ) {
        let mut t = tracker();
        let mut lost = 0u64;
        for (origin, seq, ts, now) in msgs {
            let before = *t.counters();
            let v = t.observe(origin, seq, ts, now);
            let c = *t.counters();
            lost = lost.saturating_add(v.lost());
            prop_assert_eq!(c.lost, lost);
            prop_assert!(c.received == before.received + 1);
            // A gap never exceeds what the elapsed time at the rate allows (no 1e12 losses).
            prop_assert!(v.lost() <= t.config().plausible_gap(u64::MAX / 2));
            check_invariants(&c);
        }
    }
}
