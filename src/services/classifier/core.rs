//! [`ClassifierCore`]: everything the classifier does with one impedance sweep, without shared
//! memory or a clock: the contract checks (bolt id, point count, the `seq` rule per bolt
//! service), one copy of the points into buffers sized at start, the classification, the
//! outgoing [`BoltStatus`] (one `seq` counter for all bolts: the contract's rule for
//! `hubwatch/bolts`), light changes and the heartbeat counters. The caller stamps `t_est_ns`
//! just before sending.
//!
//! Per sweep: no allocation, no lock, no log, no clock read.

use std::fmt;

use nalgebra::Complex;

use crate::bolts::BoltClassifier;
use crate::contract::{BoltStatus, ImpedancePoint, SweepHeader, bolt_status, service};
use crate::impedance::InvalidReason;
use crate::latency::heartbeat::Counters;
use crate::stream::{Reject, StreamTracker, TrackerConfig, Verdict};

/// Reason codes for sweeps rejected before classification (the classifier's own codes,
/// 1–99, are in [`InvalidReason::code`]).
pub mod reason {
    /// The header's `bolt_id` is not the bolt of the service it came on.
    pub const WRONG_BOLT: u32 = 101;
    /// `n_points` in the header differs from the slice length.
    pub const POINT_COUNT: u32 = 102;
    /// `seq` did not increase.
    pub const SEQ_BACKWARDS: u32 = 103;
    /// `t_acq_ns` went backwards.
    pub const TIME_BACKWARDS: u32 = 104;
    /// `t_acq_ns` is in the future.
    pub const FUTURE_STAMP: u32 = 105;
    /// `seq` jumped further ahead than the sweep period allows.
    pub const SEQ_JUMP: u32 = 106;
    /// The header's `f_start_hz` / `f_stop_hz` are not the first and last points' frequencies.
    pub const HEADER_SPAN: u32 = 107;
    /// The header's `excitation_v` is not a positive finite voltage.
    pub const EXCITATION: u32 = 108;

    /// Text for any reason code.
    pub fn text(code: u32) -> &'static str {
        match code {
            WRONG_BOLT => "bolt id does not match the service",
            POINT_COUNT => "n_points does not match the slice",
            SEQ_BACKWARDS => "seq went backwards",
            TIME_BACKWARDS => "timestamp went backwards",
            FUTURE_STAMP => "timestamp in the future",
            SEQ_JUMP => "seq jumped implausibly far ahead",
            HEADER_SPAN => "header f_start/f_stop contradict the points",
            EXCITATION => "header excitation_v is not a positive finite voltage",
            c => crate::impedance::InvalidReason::code_text(c),
        }
    }

    /// The code of a `seq`-rule rejection.
    pub fn of(r: super::Reject) -> u32 {
        match r {
            super::Reject::Future => FUTURE_STAMP,
            super::Reject::SeqBackwards => SEQ_BACKWARDS,
            super::Reject::Jump => SEQ_JUMP,
            super::Reject::TimeBackwards => TIME_BACKWARDS,
        }
    }
}

/// What the classifier is set up with (from the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassifierSetup {
    /// Each bolt is swept once per this period, s (`[stream] sweep_period_s`).
    pub sweep_period_s: f64,
    /// The input is stale after this long without any sweep, ns.
    pub stale_after_ns: u64,
}

impl ClassifierSetup {
    /// From the configuration: `[stream] sweep_period_s`; stale after 4 sweep periods
    /// without any sweep, at least `[stream] stale_after_s`.
    pub fn from_config(cfg: &crate::config::Config) -> Self {
        let period_s = cfg.stream.sweep_period_s;
        let stale_s = cfg.stream.bolt_stale_after_s();
        ClassifierSetup {
            sweep_period_s: period_s,
            stale_after_ns: (stale_s * 1e9) as u64,
        }
    }
}

/// A bolt's light changed (an invalid sweep never changes it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightChange {
    /// The previous light, `None` before the first valid sweep.
    pub from: Option<u32>,
    /// The status that changed it.
    pub status: BoltStatus,
}

impl fmt::Display for LightChange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.status;
        write!(
            f,
            "bolt {} {} → {} (torque {:.1} ft-lb, interval {:.1}–{:.1}, damping {:.3} %)",
            s.bolt_id,
            self.from.map_or("none", bolt_status::name),
            bolt_status::name(s.status),
            s.torque_ftlb,
            s.torque_lo_ftlb,
            s.torque_hi_ftlb,
            s.damping_ratio * 100.0
        )
    }
}

#[derive(Debug, Clone)]
struct Bolt {
    id: u32,
    tracker: StreamTracker,
    shown: Option<u32>,
}

/// The classifier's per-sweep logic for every bolt of the hub. See the [module docs](self).
#[derive(Debug)]
pub struct ClassifierCore {
    clf: BoltClassifier,
    bolts: Vec<Bolt>,
    freq: Vec<f64>,
    z: Vec<Complex<f64>>,
    seq_out: u64,
    counters: Counters,
    change: Option<LightChange>,
    setup: ClassifierSetup,
    last_rx_ns: u64,
}

/// Whether the header's frequency span is that of its points (first and last), to a part in a
/// million of the span; an empty sweep has no span to contradict.
fn span_agrees(h: &SweepHeader, points: &[ImpedancePoint]) -> bool {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return true;
    };
    let tol = 1e-6 * (h.f_stop_hz - h.f_start_hz).abs() + 1e-9;
    (h.f_start_hz - first.freq_hz).abs() <= tol && (h.f_stop_hz - last.freq_hz).abs() <= tol
}

impl ClassifierCore {
    /// A core for the bolts `bolt_ids` (sweep service `i` is bolt `bolt_ids[i]`), as of
    /// `start_ns`. Allocates its buffers for the largest sweep here, once.
    pub fn new(
        setup: ClassifierSetup,
        clf: BoltClassifier,
        bolt_ids: &[u32],
        start_ns: u64,
    ) -> Self {
        let tracker = StreamTracker::new(TrackerConfig::at_rate(1.0 / setup.sweep_period_s));
        ClassifierCore {
            clf,
            bolts: bolt_ids
                .iter()
                .map(|&id| Bolt {
                    id,
                    tracker: tracker.clone(),
                    shown: None,
                })
                .collect(),
            freq: Vec::with_capacity(service::MAX_SWEEP_POINTS),
            z: Vec::with_capacity(service::MAX_SWEEP_POINTS),
            seq_out: 0,
            counters: Counters::default(),
            change: None,
            setup,
            last_rx_ns: start_ns,
        }
    }

    /// Handles one sweep that came on the service of bolt number `bolt` (an index into the
    /// ids given to [`ClassifierCore::new`]) from publisher `origin`, received at `now_ns`.
    /// Every sweep gets a status: its light, or `invalid` with a reason.
    pub fn on_sweep(
        &mut self,
        bolt: usize,
        header: &SweepHeader,
        points: &[ImpedancePoint],
        origin: u128,
        now_ns: u64,
    ) -> BoltStatus {
        let c = &mut self.counters;
        c.received = c.received.saturating_add(1);
        self.last_rx_ns = now_ns;
        self.change = None;
        let mut msg = BoltStatus {
            seq: self.seq_out,
            source_seq: header.seq,
            t_acq_ns: header.t_acq_ns,
            bolt_id: header.bolt_id,
            ..Default::default()
        };
        self.seq_out = self.seq_out.saturating_add(1);
        self.counters.published = self.counters.published.saturating_add(1);
        let Some(b) = self.bolts.get_mut(bolt) else {
            return self.invalid(msg, reason::WRONG_BOLT);
        };
        msg.bolt_id = b.id;
        // The seq rule first: a sweep that is wrong in any other way still took its slot in
        // the bolt's stream, so it is invalid once and never also lost.
        let verdict = b
            .tracker
            .observe(origin, header.seq, header.t_acq_ns, now_ns);
        self.counters.dropped = self.counters.dropped.saturating_add(verdict.lost());
        let pre = if header.bolt_id != b.id {
            Some(reason::WRONG_BOLT)
        } else if header.n_points as usize != points.len() {
            Some(reason::POINT_COUNT)
        } else if let Verdict::Rejected { reason: r, .. } = verdict {
            Some(reason::of(r))
        } else if points.len() > self.freq.capacity() {
            Some(
                InvalidReason::OversizedSweep {
                    n: points.len(),
                    capacity: self.freq.capacity(),
                }
                .code(),
            )
        } else if !(header.excitation_v.is_finite() && header.excitation_v > 0.0) {
            Some(reason::EXCITATION)
        } else if !span_agrees(header, points) {
            Some(reason::HEADER_SPAN)
        } else {
            None
        };
        if let Some(code) = pre {
            return self.invalid(msg, code);
        }
        self.freq.clear();
        self.z.clear();
        for p in points {
            self.freq.push(p.freq_hz);
            self.z.push(Complex::new(p.z_re_ohm, p.z_im_ohm));
        }
        let r = self.clf.classify(b.id, &self.freq, &self.z);
        msg.status = r.status.code();
        msg.torque_ftlb = r.torque_ftlb;
        msg.torque_lo_ftlb = r.torque_lo_ftlb;
        msg.torque_hi_ftlb = r.torque_hi_ftlb;
        msg.damping_ratio = r.damping_ratio;
        msg.damage_index = r.damage_index;
        msg.reason = r.reason;
        if msg.status == bolt_status::INVALID {
            return self.invalid(msg, r.reason);
        }
        if b.shown != Some(msg.status) {
            self.change = Some(LightChange {
                from: b.shown,
                status: msg,
            });
            b.shown = Some(msg.status);
        }
        msg
    }

    fn invalid(&mut self, mut msg: BoltStatus, code: u32) -> BoltStatus {
        msg.status = bolt_status::INVALID;
        msg.reason = code;
        self.counters.invalid = self.counters.invalid.saturating_add(1);
        msg
    }

    /// The light change the last sweep caused, if any (for the log).
    pub fn light_change(&self) -> Option<&LightChange> {
        self.change.as_ref()
    }

    /// Heartbeat counters: received, published (one status per sweep), dropped (`seq` gaps
    /// over all bolt services), invalid.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The stream tracker of bolt number `bolt`.
    pub fn stream(&self, bolt: usize) -> Option<&StreamTracker> {
        self.bolts.get(bolt).map(|b| &b.tracker)
    }

    /// Whether the input is stale at `now_ns`: no sweep from any bolt for longer than the
    /// setup allows.
    pub fn stale(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_rx_ns) > self.setup.stale_after_ns
    }
}
