//! [`EstimatorCore`]: everything the estimator does with one acceleration sample, without
//! shared memory or a clock: the `seq` rule ([`crate::stream`]), the sensor-id check, gaps
//! predicted through (or a filter restart when too long), one filter step behind the range
//! check and state guard ([`crate::kalman::guard`]), the outgoing
//! [`TipEstimate`] and the heartbeat counters. The caller passes the receive time and stamps
//! `t_est_ns` itself just before sending, so the latency it records includes the filter step.
//!
//! Per sample: no allocation, no lock, no log, no clock read.

use crate::contract::{
    AccelSample, TIP_FLAG_GAP, TIP_FLAG_GUARD, TIP_FLAG_NEW_SOURCE, TIP_FLAG_RESET, TipEstimate,
};
use crate::kalman::{KalmanError, TipFilter};
use crate::latency::heartbeat::Counters;
use crate::stream::{NewSource, Reject, StreamTracker, TrackerConfig, Verdict};

/// What the estimator is set up with (from the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorSetup {
    /// The sensor whose stream this is: samples with another `sensor_id` are invalid.
    pub sensor_id: u32,
    /// The stream's sample rate, Hz (also the filter's).
    pub rate_hz: f64,
    /// The input is stale after this long without a sample, ns.
    pub stale_after_ns: u64,
}

impl EstimatorSetup {
    /// From the configuration: the `[stream]` sensor, rate and staleness.
    pub fn from_config(cfg: &crate::config::Config) -> Self {
        EstimatorSetup {
            sensor_id: cfg.stream.sensor_id,
            rate_hz: cfg.stream.accel_rate_hz,
            stale_after_ns: (cfg.stream.stale_after_s * 1e9) as u64,
        }
    }

    /// Longest gap predicted through, samples: one second's worth. A longer gap restarts the
    /// filter, since a prediction over seconds of missing data is no estimate.
    pub fn max_predict(&self) -> u64 {
        self.rate_hz.ceil().max(1.0) as u64
    }
}

/// Why a sample produced no estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Invalid {
    /// Another sensor's id on this sensor's service.
    WrongSensor {
        /// The id the sample carried.
        sensor_id: u32,
    },
    /// Rejected by the contract's `seq` rule (stamp in the future or backwards, `seq`
    /// backwards or jumping).
    Stream(Reject),
    /// The filter refused the measurement: non-finite, beyond the accelerometer's full scale
    /// ([`KalmanError::OutOfRange`]) or a failed update, with the state unchanged; or the
    /// state guard reset the filter ([`KalmanError::StateGuard`], the next estimate carries
    /// `TIP_FLAG_RESET | TIP_FLAG_GUARD`).
    Filter(KalmanError),
}

/// What one sample gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Publish this estimate after stamping `t_est_ns` (left 0 here).
    Estimate(TipEstimate),
    /// Nothing to publish; counted as invalid.
    Invalid(Invalid),
}

/// The estimator's per-sample logic. See the [module docs](self).
#[derive(Debug)]
pub struct EstimatorCore {
    filter: Box<dyn TipFilter>,
    tracker: StreamTracker,
    setup: EstimatorSetup,
    seq_out: u64,
    counters: Counters,
    /// Flags for the next estimate (a gap or restart before it, a new source).
    pending_flags: u32,
    last_rx_ns: u64,
}

impl EstimatorCore {
    /// A core around `filter`, as of `start_ns` (for staleness before the first sample).
    pub fn new(setup: EstimatorSetup, filter: Box<dyn TipFilter>, start_ns: u64) -> Self {
        EstimatorCore {
            filter,
            tracker: StreamTracker::new(TrackerConfig::at_rate(setup.rate_hz)),
            setup,
            seq_out: 0,
            counters: Counters::default(),
            pending_flags: 0,
            last_rx_ns: start_ns,
        }
    }

    /// Handles one sample from publisher `origin`, received at `now_ns`.
    pub fn on_sample(&mut self, s: &AccelSample, origin: u128, now_ns: u64) -> Outcome {
        let c = &mut self.counters;
        c.received = c.received.saturating_add(1);
        self.last_rx_ns = now_ns;
        let verdict = self.tracker.observe(origin, s.seq, s.t_acq_ns, now_ns);
        let lost = verdict.lost();
        if lost > 0 {
            self.counters.dropped = self.counters.dropped.saturating_add(lost);
            self.predict_through(lost);
        }
        // A sample that took its slot in the stream but cannot be used is, for the filter, one
        // more missing sample: predict through it so the filter's time stays the stream's.
        let in_stream = match verdict {
            Verdict::Rejected { reason, .. } => {
                if matches!(reason, Reject::Future | Reject::TimeBackwards) {
                    self.predict_through(1);
                }
                return self.invalid(Invalid::Stream(reason));
            }
            Verdict::NewSource(why) => {
                if why != NewSource::First {
                    self.pending_flags |= TIP_FLAG_NEW_SOURCE;
                }
                false
            }
            Verdict::InOrder { .. } => true,
        };
        if s.sensor_id != self.setup.sensor_id {
            if in_stream {
                self.predict_through(1);
            }
            return self.invalid(Invalid::WrongSensor {
                sensor_id: s.sensor_id,
            });
        }
        match self.filter.step(s.accel_mps2) {
            Ok(e) => {
                let msg = TipEstimate {
                    seq: self.seq_out,
                    source_seq: s.seq,
                    t_acq_ns: s.t_acq_ns,
                    t_est_ns: 0,
                    deflection_m: e.deflection_m,
                    velocity_mps: e.velocity_mps,
                    sigma_m: e.sigma_m,
                    innovation_mps2: e.innovation_mps2,
                    flags: self.pending_flags,
                    _reserved: 0,
                };
                self.pending_flags = 0;
                self.seq_out = self.seq_out.saturating_add(1);
                self.counters.published = self.counters.published.saturating_add(1);
                Outcome::Estimate(msg)
            }
            Err(e) => {
                if let KalmanError::StateGuard { .. } = e {
                    // The guard has reset the filter: the next estimate starts afresh.
                    self.pending_flags |= TIP_FLAG_GAP | TIP_FLAG_RESET | TIP_FLAG_GUARD;
                } else if in_stream {
                    self.predict_through(1);
                }
                self.invalid(Invalid::Filter(e))
            }
        }
    }

    fn invalid(&mut self, why: Invalid) -> Outcome {
        self.counters.invalid = self.counters.invalid.saturating_add(1);
        Outcome::Invalid(why)
    }

    /// Predicts through `n` missing samples, or restarts the filter when that is more than
    /// [`EstimatorSetup::max_predict`].
    fn predict_through(&mut self, n: u64) {
        self.pending_flags |= TIP_FLAG_GAP;
        if n > self.setup.max_predict() {
            self.filter.reset();
            self.pending_flags |= TIP_FLAG_RESET;
        } else {
            for _ in 0..n {
                self.filter.skip();
            }
        }
    }

    /// Heartbeat counters: received, published, dropped (`seq` gaps), invalid. Exact: every
    /// sample is counted once, as published or invalid.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The stream tracker (gaps, new sources, rejections, intervals).
    pub fn stream(&self) -> &StreamTracker {
        &self.tracker
    }

    /// Whether the input is stale at `now_ns`: no sample for longer than the setup allows.
    pub fn stale(&self, now_ns: u64) -> bool {
        now_ns.saturating_sub(self.last_rx_ns) > self.setup.stale_after_ns
    }
}
