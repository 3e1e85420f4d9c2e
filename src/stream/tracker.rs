//! [`StreamTracker`]: the `seq` rule of the contract applied to one stream (one service, the
//! publisher currently sending on it). See the [module docs](super) for the rule.

use super::intervals::Intervals;

pub use crate::contract::seq::{FUTURE_SKEW_NS, JUMP_SLACK_NS, RATE_TOLERANCE};

/// The rate bound for a stream whose rate is unknown (a tool watching any service): 1 MHz,
/// 20 times the fastest accelerometer the design names (50 kHz).
pub const ANY_RATE_HZ: f64 = 1e6;

/// How a tracker judges time: the fastest rate the stream can run at and the tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Fastest rate the publisher can send at, Hz: a forward jump of more than
    /// (elapsed + [`jump_slack_ns`](Self::jump_slack_ns)) × this is implausible.
    pub max_rate_hz: f64,
    /// Slack added to the elapsed time, ns ([`JUMP_SLACK_NS`]).
    pub jump_slack_ns: u64,
    /// Allowed stamp lead over the receive time, ns ([`FUTURE_SKEW_NS`]).
    pub future_skew_ns: u64,
}

impl TrackerConfig {
    /// A stream of nominal rate `rate_hz` (per publisher), with [`RATE_TOLERANCE`]. A rate that
    /// is not finite and positive falls back to [`ANY_RATE_HZ`].
    pub fn at_rate(rate_hz: f64) -> Self {
        let max_rate_hz = if rate_hz.is_finite() && rate_hz > 0.0 {
            (rate_hz * RATE_TOLERANCE).min(ANY_RATE_HZ.max(rate_hz))
        } else {
            ANY_RATE_HZ
        };
        TrackerConfig {
            max_rate_hz,
            jump_slack_ns: JUMP_SLACK_NS,
            future_skew_ns: FUTURE_SKEW_NS,
        }
    }

    /// A stream of unknown rate: [`ANY_RATE_HZ`].
    pub fn any_rate() -> Self {
        Self::at_rate(ANY_RATE_HZ)
    }

    /// The most messages that can plausibly be missing over `elapsed_ns`.
    pub fn plausible_gap(&self, elapsed_ns: u64) -> u64 {
        let window_ns = elapsed_ns as f64 + self.jump_slack_ns as f64;
        // `as` saturates at u64::MAX; the product is never NaN (finite, non-negative factors).
        (window_ns * self.max_rate_hz * 1e-9).ceil() as u64
    }
}

/// Why a message starts a new source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NewSource {
    /// The first message the tracker sees.
    First,
    /// Another publisher (a restart, or a replacement): its `seq` starts afresh.
    Origin,
    /// The same publisher moved on: this message continues one rejected just before it
    /// (a `seq` that jumped or went back, a clock that stepped back), not the tracked stream.
    Resync,
}

/// Why a message was rejected. Rejected messages never reach the consumer's computation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// `t_acq_ns` later than the receive time plus [`TrackerConfig::future_skew_ns`].
    Future,
    /// `seq` not above the previous one of the same publisher (a repeat or a reorder).
    SeqBackwards,
    /// `seq` ahead by more than the elapsed time at the stream's rate allows.
    Jump,
    /// `t_acq_ns` below the previous one of the same publisher.
    TimeBackwards,
}

/// What the tracker says about one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Continues the stream; `lost` messages are missing just before it.
    InOrder {
        /// Messages missing between the previous one and this.
        lost: u64,
    },
    /// Tracking starts (again) with this message; nothing is counted lost.
    NewSource(NewSource),
    /// Not accepted. `lost` messages are missing before it when its `seq` still continued
    /// the stream (a bad stamp): that `seq` counts as received, so the next message does not
    /// report it lost again.
    Rejected {
        /// What was wrong.
        reason: Reject,
        /// Messages missing before it (0 unless only its stamp was bad).
        lost: u64,
    },
}

impl Verdict {
    /// Whether the message may be used (in order or a new source).
    pub fn accepted(&self) -> bool {
        !matches!(self, Verdict::Rejected { .. })
    }

    /// Messages missing just before this one.
    pub fn lost(&self) -> u64 {
        match *self {
            Verdict::InOrder { lost } | Verdict::Rejected { lost, .. } => lost,
            Verdict::NewSource(_) => 0,
        }
    }
}

/// Totals of one tracker; all saturate at `u64::MAX`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamCounters {
    /// Messages observed.
    pub received: u64,
    /// Messages in order ([`Verdict::InOrder`]).
    pub in_order: u64,
    /// Sources started ([`Verdict::NewSource`]: the first, each new origin, each resync).
    /// `received = in_order + sources + rejected()`.
    pub sources: u64,
    /// Messages missing (the sum of every gap).
    pub lost: u64,
    /// Gaps (runs of missing `seq`).
    pub gaps: u64,
    /// Publisher changes ([`NewSource::Origin`]).
    pub new_origins: u64,
    /// Resyncs of the same publisher ([`NewSource::Resync`]).
    pub resyncs: u64,
    /// Rejected: stamp in the future.
    pub future: u64,
    /// Rejected: `seq` backwards or repeated.
    pub seq_backwards: u64,
    /// Rejected: implausible forward jump.
    pub jumps: u64,
    /// Rejected: stamp backwards.
    pub time_backwards: u64,
}

impl StreamCounters {
    /// Messages rejected, for any reason.
    pub fn rejected(&self) -> u64 {
        self.future
            .saturating_add(self.seq_backwards)
            .saturating_add(self.jumps)
            .saturating_add(self.time_backwards)
    }

    /// Adds `other` (the total over several trackers), saturating.
    pub fn add(&mut self, other: &StreamCounters) {
        let pairs = [
            (&mut self.received, other.received),
            (&mut self.in_order, other.in_order),
            (&mut self.sources, other.sources),
            (&mut self.lost, other.lost),
            (&mut self.gaps, other.gaps),
            (&mut self.new_origins, other.new_origins),
            (&mut self.resyncs, other.resyncs),
            (&mut self.future, other.future),
            (&mut self.seq_backwards, other.seq_backwards),
            (&mut self.jumps, other.jumps),
            (&mut self.time_backwards, other.time_backwards),
        ];
        for (a, b) in pairs {
            *a = a.saturating_add(b);
        }
    }
}

/// Where a stream stands: the publisher, its last counted `seq` and the last accepted stamp
/// (with the `seq` of the message that carried it, which lags `seq` after a bad stamp).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Mark {
    origin: u128,
    seq: u64,
    t_acq_ns: u64,
    stamp_seq: u64,
}

/// How a message relates to a mark.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Next { lost: u64 },
    Back,
    Jump,
}

/// Tracks one stream (see the [module docs](super) for the rule). Pure and allocation-free:
/// the caller passes the publisher's origin and its own receive time.
#[derive(Debug, Clone)]
pub struct StreamTracker {
    cfg: TrackerConfig,
    last: Option<Mark>,
    /// The last rejected message, in case the publisher continues from it.
    candidate: Option<Mark>,
    /// First message of the current source, for the rate from stamps.
    segment_first: Option<Mark>,
    counters: StreamCounters,
    intervals: Intervals,
}

impl StreamTracker {
    /// A tracker that has seen nothing.
    pub fn new(cfg: TrackerConfig) -> Self {
        StreamTracker {
            cfg,
            last: None,
            candidate: None,
            segment_first: None,
            counters: StreamCounters::default(),
            intervals: Intervals::default(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Totals so far.
    pub fn counters(&self) -> &StreamCounters {
        &self.counters
    }

    /// Spacing of consecutive in-order messages (no gap between them).
    pub fn intervals(&self) -> &Intervals {
        &self.intervals
    }

    /// The `seq` and stamp of the last accepted message, if any.
    pub fn last(&self) -> Option<(u64, u64)> {
        self.last.map(|m| (m.seq, m.t_acq_ns))
    }

    /// The rate of the current source from its stamps: (last seq − first seq) over
    /// (last t − first t), Hz; 0 until two messages span some time.
    pub fn rate_hz(&self) -> f64 {
        match (self.segment_first, self.last) {
            (Some(f), Some(l)) if l.t_acq_ns > f.t_acq_ns && l.stamp_seq > f.seq => {
                (l.stamp_seq - f.seq) as f64 / ((l.t_acq_ns - f.t_acq_ns) as f64 * 1e-9)
            }
            _ => 0.0,
        }
    }

    /// Judges one message from publisher `origin` received at `now_ns` and updates the state.
    pub fn observe(&mut self, origin: u128, seq: u64, t_acq_ns: u64, now_ns: u64) -> Verdict {
        let c = &mut self.counters;
        c.received = c.received.saturating_add(1);
        let msg = Mark {
            origin,
            seq,
            t_acq_ns,
            stamp_seq: seq,
        };
        let limit = now_ns.saturating_add(self.cfg.future_skew_ns);
        let future = t_acq_ns > limit;
        // A source never starts from a stamp in the future (nor does a second publisher's
        // message, which would start one): rejected, the tracked stream untouched.
        if future && self.last.is_none_or(|l| l.origin != origin) {
            c.future = c.future.saturating_add(1);
            return Verdict::Rejected {
                reason: Reject::Future,
                lost: 0,
            };
        }
        let Some(last) = self.last else {
            return self.start(msg, NewSource::First);
        };
        if origin != last.origin {
            return self.start(msg, NewSource::Origin);
        }
        // A stamp from the future must not widen the window a jump is judged against.
        let t_eff = t_acq_ns.min(limit);
        let step = self.step(&last, seq, t_eff);
        let reason = if future {
            Some(Reject::Future)
        } else {
            match step {
                Step::Back => Some(Reject::SeqBackwards),
                Step::Jump => Some(Reject::Jump),
                Step::Next { .. } if t_acq_ns < last.t_acq_ns => Some(Reject::TimeBackwards),
                Step::Next { .. } => None,
            }
        };
        let Some(reason) = reason else {
            let lost = if let Step::Next { lost } = step {
                lost
            } else {
                0
            };
            self.count_loss(lost);
            // Spacing only between neighbours whose stamps are both good.
            if lost == 0 && last.stamp_seq == last.seq {
                self.intervals.record(t_acq_ns - last.t_acq_ns);
            }
            self.last = Some(msg);
            self.candidate = None;
            self.counters.in_order = self.counters.in_order.saturating_add(1);
            return Verdict::InOrder { lost };
        };
        if !future
            && let Some(cand) = self.candidate
            && cand.origin == origin
            && t_acq_ns >= cand.t_acq_ns
            && matches!(self.step(&cand, seq, t_eff), Step::Next { .. })
        {
            return self.start(msg, NewSource::Resync);
        }
        let mut lost = 0;
        if let Step::Next { lost: l } = step {
            // Only the stamp is bad: the seq is received (invalid), not lost.
            lost = l;
            self.count_loss(l);
            if let Some(m) = self.last.as_mut() {
                m.seq = seq;
            }
        }
        if !future {
            self.candidate = Some(msg);
        }
        let c = &mut self.counters;
        let n = match reason {
            Reject::Future => &mut c.future,
            Reject::SeqBackwards => &mut c.seq_backwards,
            Reject::Jump => &mut c.jumps,
            Reject::TimeBackwards => &mut c.time_backwards,
        };
        *n = n.saturating_add(1);
        Verdict::Rejected { reason, lost }
    }

    fn step(&self, from: &Mark, seq: u64, t_eff: u64) -> Step {
        if seq <= from.seq {
            return Step::Back;
        }
        // seq > from.seq, so this cannot underflow (and u64::MAX − 0 − 1 fits).
        let lost = seq - from.seq - 1;
        if lost > self.cfg.plausible_gap(t_eff.saturating_sub(from.t_acq_ns)) {
            Step::Jump
        } else {
            Step::Next { lost }
        }
    }

    fn count_loss(&mut self, lost: u64) {
        if lost > 0 {
            let c = &mut self.counters;
            c.lost = c.lost.saturating_add(lost);
            c.gaps = c.gaps.saturating_add(1);
        }
    }

    fn start(&mut self, msg: Mark, why: NewSource) -> Verdict {
        let c = &mut self.counters;
        c.sources = c.sources.saturating_add(1);
        match why {
            NewSource::First => {}
            NewSource::Origin => c.new_origins = c.new_origins.saturating_add(1),
            NewSource::Resync => c.resyncs = c.resyncs.saturating_add(1),
        }
        self.last = Some(msg);
        self.segment_first = Some(msg);
        self.candidate = None;
        Verdict::NewSource(why)
    }
}
