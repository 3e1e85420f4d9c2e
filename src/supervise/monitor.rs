//! What the launcher watches: every heartbeat on `hubwatch/stats` (with each process's totals
//! over all its runs, and whether they are exact: a run that ended with its final heartbeat),
//! every tip estimate (its acquisition→estimate latency from the message's own stamps, and its
//! error against the simulator's truth), and every bolt status (with the true torque when the
//! simulator runs).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::config::Config;
use crate::contract::*;
use crate::latency::heartbeat::Counters;
use crate::latency::{LatencyHistogram, Percentiles};
use crate::transport::{IoxNode, Subscriber, TransportError};

use super::fresh::{Freshness, Shown, seen_at};
use super::trace::TipTrace;

/// The latest heartbeat of one process, with rates from the two latest heartbeats.
#[derive(Debug, Clone, Copy, Default)]
pub struct ProcView {
    /// Latest heartbeat.
    pub last: ProcessStats,
    /// Messages received per second, from the last two heartbeats.
    pub rx_hz: f64,
    /// Messages published per second, from the last two heartbeats.
    pub tx_hz: f64,
    /// The first heartbeat seen (for run-average rates).
    pub first: ProcessStats,
    /// Heartbeats seen.
    pub beats: u64,
    /// Totals of the earlier runs of this process (before its restarts), each from its last
    /// heartbeat.
    pub prior: Counters,
    /// Whether some earlier run ended without its final heartbeat (killed, crashed), so its
    /// counts stop at its last periodic heartbeat.
    pub prior_inexact: bool,
}

fn counters(s: &ProcessStats) -> Counters {
    Counters {
        received: s.received,
        published: s.published,
        dropped: s.dropped,
        invalid: s.invalid,
    }
}

fn add(a: Counters, b: Counters) -> Counters {
    Counters {
        received: a.received.saturating_add(b.received),
        published: a.published.saturating_add(b.published),
        dropped: a.dropped.saturating_add(b.dropped),
        invalid: a.invalid.saturating_add(b.invalid),
    }
}

impl ProcView {
    /// Totals over every run of the process seen so far.
    pub fn totals(&self) -> Counters {
        add(self.prior, counters(&self.last))
    }

    /// Whether [`ProcView::totals`] are exact: every run, the current one included, ended with
    /// its final heartbeat.
    pub fn exact(&self) -> bool {
        self.beats > 0 && !self.prior_inexact && self.last.flags & STATS_FLAG_FINAL != 0
    }

    /// Age of the latest heartbeat at `now_ns`, ns (0 when it is stamped later than `now_ns`).
    pub fn age_ns(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.last.t_ns)
    }
}

/// The live view of one bolt.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BoltView {
    /// Latest status message.
    #[serde(skip)]
    pub last: BoltStatus,
    /// Statuses in order of change, e.g. `["green", "yellow", "red", "green"]`.
    pub transitions: Vec<&'static str>,
    /// Latest true torque from the simulator, ft·lbf.
    pub true_torque_ftlb: Option<f64>,
    /// Status messages received.
    pub readings: u64,
    /// The latest light changes: (status time `t_est_ns`, status), oldest first, at most
    /// [`CHANGES_KEPT`].
    #[serde(skip)]
    pub changes: std::collections::VecDeque<(u64, u32)>,
    /// When the latest status's sweep was taken (`fresh::seen_at`), CLOCK_MONOTONIC ns;
    /// `None` before the first status.
    #[serde(skip)]
    pub seen_ns: Option<u64>,
}

impl BoltView {
    /// What a view shows for this bolt at `now_ns`: no data, stale, or the latest status.
    pub fn shown(&self, now_ns: u64, f: &Freshness) -> Shown {
        Shown::judge(self.seen_ns, self.last.status, now_ns, f.bolt_stale_ns)
    }
}

/// Light changes kept per bolt for the live views.
pub const CHANGES_KEPT: usize = 16;

/// Running error of the tip estimate against truth (raw deflection, matched by `seq`).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct TipAccuracy {
    /// Estimates matched with a truth sample.
    pub matched: u64,
    /// rms(estimate − truth) / rms(truth), % (raw deflection, no band filter).
    pub nrmse_pct: f64,
    /// (max|estimate| − max|truth|) / max|truth|, %.
    pub peak_error_pct: f64,
    #[serde(skip)]
    sum_e2: f64,
    #[serde(skip)]
    sum_t2: f64,
    #[serde(skip)]
    peak_est: f64,
    #[serde(skip)]
    peak_true: f64,
}

impl TipAccuracy {
    /// Adds one estimate matched with its truth, m.
    pub fn add(&mut self, est: f64, truth: f64) {
        self.matched += 1;
        self.sum_e2 += (est - truth).powi(2);
        self.sum_t2 += truth * truth;
        self.peak_est = self.peak_est.max(est.abs());
        self.peak_true = self.peak_true.max(truth.abs());
        if self.sum_t2 > 0.0 {
            self.nrmse_pct = 100.0 * (self.sum_e2 / self.sum_t2).sqrt();
        }
        if self.peak_true > 0.0 {
            self.peak_error_pct = 100.0 * (self.peak_est - self.peak_true) / self.peak_true;
        }
    }
}

/// Truth samples kept for matching, a power of two (≥ 1 s at 50 kHz would be 65 536; estimates
/// arrive within milliseconds of their truth, so 16 384 is ample).
const TRUTH_RING: usize = 16_384;

fn recv<T: crate::transport::Payload>(
    s: &Option<Subscriber<T>>,
) -> Result<Option<T>, TransportError> {
    match s {
        Some(s) => s.receive(),
        None => Ok(None),
    }
}

/// Subscribers and the live state built from them.
pub struct Monitor {
    stats: Option<Subscriber<ProcessStats>>,
    tip: Option<Subscriber<TipEstimate>>,
    truth_tip: Option<Subscriber<TipTruth>>,
    bolts: Option<Subscriber<BoltStatus>>,
    truth_bolts: Option<Subscriber<BoltTruth>>,
    truth_ring: Vec<TipTruth>,
    /// Latest heartbeat per process name.
    pub procs: BTreeMap<String, ProcView>,
    /// Acquisition → estimate latency of every estimate seen (`t_est_ns − t_acq_ns`).
    pub tip_latency: LatencyHistogram,
    /// Sweep acquisition → status latency.
    pub bolt_latency: LatencyHistogram,
    /// Tip accuracy since start (raw).
    pub tip_accuracy: TipAccuracy,
    /// Band scores against the truth (causal while running, zero-phase at the end); `None`
    /// when the set's filter model could not be built, or for a hand-filled monitor.
    pub live_score: Option<super::accuracy::LiveTipScore>,
    /// Estimates received.
    pub tip_estimates: u64,
    /// Last estimate received.
    pub last_tip: Option<TipEstimate>,
    /// When that estimate's sample was taken (`fresh::seen_at`), CLOCK_MONOTONIC ns.
    pub tip_seen_ns: Option<u64>,
    /// The staleness windows of the views.
    pub fresh: Freshness,
    /// Per bolt.
    pub bolts_view: BTreeMap<u32, BoltView>,
    /// The recent tip signal for the live views.
    pub tip_trace: TipTrace,
}

impl Monitor {
    /// Opens the subscriptions with the set's QoS.
    ///
    /// # Errors
    /// Transport failures, e.g. a running service of another type.
    pub fn open(node: &IoxNode, cfg: &Config) -> Result<Monitor, TransportError> {
        let fresh = Freshness::from_config(cfg);
        let (rate, buf) = (cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
        Ok(Monitor {
            stats: Some(Subscriber::open(
                node,
                service::STATS,
                &Qos::stats(),
                false,
            )?),
            tip: Some(Subscriber::open(
                node,
                service::TIP,
                &Qos::tip(rate, buf),
                false,
            )?),
            truth_tip: Some(Subscriber::open(
                node,
                service::TRUTH_TIP,
                &Qos::tip(rate, buf),
                false,
            )?),
            bolts: Some(Subscriber::open(
                node,
                service::BOLTS,
                &Qos::latest(),
                false,
            )?),
            truth_bolts: Some(Subscriber::open(
                node,
                service::TRUTH_BOLTS,
                &Qos::latest(),
                false,
            )?),
            fresh,
            live_score: super::accuracy::LiveTipScore::from_config(cfg),
            ..Self::empty()
        })
    }

    /// A monitor with no subscriptions (its state is filled by hand: tests, replays).
    pub fn empty() -> Monitor {
        Monitor {
            stats: None,
            tip: None,
            truth_tip: None,
            bolts: None,
            truth_bolts: None,
            truth_ring: vec![
                TipTruth {
                    seq: u64::MAX,
                    ..Default::default()
                };
                TRUTH_RING
            ],
            procs: BTreeMap::new(),
            tip_latency: LatencyHistogram::new(),
            bolt_latency: LatencyHistogram::new(),
            tip_accuracy: TipAccuracy::default(),
            live_score: None,
            tip_estimates: 0,
            last_tip: None,
            tip_seen_ns: None,
            fresh: Freshness {
                bolt_stale_ns: 0,
                tip_stale_ns: 0,
            },
            bolts_view: BTreeMap::new(),
            tip_trace: TipTrace::new(),
        }
    }

    /// Attaches to a running set as a tool (`hubwatch status`): asks for no QoS and skips
    /// services that do not exist; `cfg` gives the staleness windows.
    ///
    /// # Errors
    /// [`TransportError::NotFound`] when not even `hubwatch/stats` exists; type mismatches.
    pub fn attach(node: &IoxNode, cfg: &Config) -> Result<Monitor, TransportError> {
        fn opt<T: crate::transport::Payload>(
            node: &IoxNode,
            name: &str,
        ) -> Result<Option<Subscriber<T>>, TransportError> {
            match Subscriber::attach(node, name, false) {
                Ok(s) => Ok(Some(s)),
                Err(TransportError::NotFound { .. }) => Ok(None),
                Err(e) => Err(e),
            }
        }
        Ok(Monitor {
            stats: Some(Subscriber::attach(node, service::STATS, false)?),
            tip: opt(node, service::TIP)?,
            truth_tip: opt(node, service::TRUTH_TIP)?,
            bolts: opt(node, service::BOLTS)?,
            truth_bolts: opt(node, service::TRUTH_BOLTS)?,
            fresh: Freshness::from_config(cfg),
            ..Self::empty()
        })
    }

    /// Drains every subscription.
    ///
    /// # Errors
    /// Transport receive failures.
    pub fn poll(&mut self) -> Result<(), TransportError> {
        let now = clock::now_ns();
        while let Some(s) = recv(&self.stats)? {
            self.on_heartbeat(s);
        }
        while let Some(t) = recv(&self.truth_tip)? {
            self.truth_ring[(t.seq as usize) & (TRUTH_RING - 1)] = t;
        }
        while let Some(e) = recv(&self.tip)? {
            self.tip_estimates += 1;
            self.tip_latency
                .record(e.t_est_ns.saturating_sub(e.t_acq_ns));
            let t = self.truth_ring[(e.source_seq as usize) & (TRUTH_RING - 1)];
            let truth = if t.seq == e.source_seq {
                t.deflection_m
            } else {
                f64::NAN
            };
            if truth.is_finite() && e.deflection_m.is_finite() {
                self.tip_accuracy.add(e.deflection_m, truth);
                if let Some(live) = &mut self.live_score {
                    live.add(e.deflection_m, e.sigma_m, truth, t.force_n);
                }
            }
            self.tip_trace
                .push(e.t_acq_ns, e.deflection_m, truth, e.sigma_m);
            self.last_tip = Some(e);
            self.tip_seen_ns = Some(seen_at(e.t_acq_ns, now));
        }
        while let Some(t) = recv(&self.truth_bolts)? {
            self.bolts_view
                .entry(t.bolt_id)
                .or_default()
                .true_torque_ftlb = Some(t.torque_ftlb);
        }
        while let Some(b) = recv(&self.bolts)? {
            self.bolt_latency
                .record(b.t_est_ns.saturating_sub(b.t_acq_ns));
            let v = self.bolts_view.entry(b.bolt_id).or_default();
            let name = bolt_status::name(b.status);
            if v.transitions.last() != Some(&name) {
                v.transitions.push(name);
                if v.changes.len() == CHANGES_KEPT {
                    v.changes.pop_front();
                }
                v.changes.push_back((b.t_est_ns, b.status));
            }
            v.last = b;
            v.readings += 1;
            v.seen_ns = Some(seen_at(b.t_acq_ns, now));
        }
        Ok(())
    }

    /// Takes one heartbeat into the view of its process.
    fn on_heartbeat(&mut self, s: ProcessStats) {
        let name = s.name_str().into_owned();
        let v = self.procs.entry(name).or_default();
        if v.beats > 0 && s.pid != v.last.pid {
            // A new run (a restart): bank the counts of the one before.
            v.prior = add(v.prior, counters(&v.last));
            v.prior_inexact |= v.last.flags & STATS_FLAG_FINAL == 0;
        }
        if v.beats > 0 && s.pid == v.last.pid && s.t_ns > v.last.t_ns {
            let dt = (s.t_ns - v.last.t_ns) as f64 * 1e-9;
            v.rx_hz = s.received.saturating_sub(v.last.received) as f64 / dt;
            v.tx_hz = s.published.saturating_sub(v.last.published) as f64 / dt;
        }
        if v.beats == 0 || s.pid != v.first.pid {
            v.first = s;
        }
        v.last = s;
        v.beats += 1;
    }

    /// Whether a heartbeat from process `name` arrived since `since_ns`.
    pub fn heartbeat_since(&self, name: &str, since_ns: u64) -> bool {
        self.procs
            .get(name)
            .is_some_and(|v| v.last.t_ns >= since_ns)
    }

    /// How long process `name`, started at `started_ns`, has been silent at `now_ns`: the age
    /// of its latest heartbeat, or the time since its start if it sent none since, ns.
    pub fn silent_for_ns(&self, name: &str, started_ns: u64, now_ns: u64) -> u64 {
        let last = self.procs.get(name).map_or(0, |v| v.last.t_ns);
        now_ns.saturating_sub(last.max(started_ns))
    }

    /// Whether the tip service is subscribed (a tool attached before the estimator may not be).
    pub fn has_tip(&self) -> bool {
        self.tip.is_some()
    }

    /// What a view shows for the tip estimate at `now_ns`: no data, stale, or current.
    pub fn tip_shown(&self, now_ns: u64) -> Shown {
        Shown::judge(self.tip_seen_ns, 0, now_ns, self.fresh.tip_stale_ns)
    }

    /// Percentiles of the tip latency since start.
    pub fn tip_latency(&self) -> Percentiles {
        self.tip_latency.percentiles()
    }
}

#[cfg(test)]
#[path = "monitor_tests.rs"]
mod tests;
