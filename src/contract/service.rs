//! Service names and the QoS of every service, in one place. The creator of a service fixes its
//! QoS and every opener asks for exactly the same, so both go through [`Qos`] values made here.

/// Prefix of every hubwatch service name.
pub const ROOT: &str = "hubwatch";
/// Tip acceleration of sensor `<id>`: `hubwatch/accel/<id>` ([`AccelSample`](super::AccelSample)).
pub const ACCEL_PREFIX: &str = "hubwatch/accel/";
/// Sweeps of bolt `<id>`: `hubwatch/impedance/<id>` (slice of
/// [`ImpedancePoint`](super::ImpedancePoint) with a [`SweepHeader`](super::SweepHeader)).
pub const IMPEDANCE_PREFIX: &str = "hubwatch/impedance/";
/// Tip-deflection estimates ([`TipEstimate`](super::TipEstimate)).
pub const TIP: &str = "hubwatch/tip";
/// Bolt states ([`BoltStatus`](super::BoltStatus)).
pub const BOLTS: &str = "hubwatch/bolts";
/// True tip deflection, simulator only ([`TipTruth`](super::TipTruth)).
pub const TRUTH_TIP: &str = "hubwatch/truth/tip";
/// True bolt torques, simulator only ([`BoltTruth`](super::BoltTruth)).
pub const TRUTH_BOLTS: &str = "hubwatch/truth/bolts";
/// Heartbeats of every process ([`ProcessStats`](super::ProcessStats)).
pub const STATS: &str = "hubwatch/stats";

/// The name of the acceleration service of one sensor.
pub fn accel(sensor_id: u32) -> String {
    format!("{ACCEL_PREFIX}{sensor_id}")
}

/// A service name as iceoryx2 knows it: one leading `/` (the ROS 2 and Foxglove spelling,
/// `/hubwatch/tip`) is dropped, so both spellings name the same service everywhere.
pub fn normalize(name: &str) -> &str {
    name.strip_prefix('/').unwrap_or(name)
}

/// The name of the sweep service of one bolt.
pub fn impedance(bolt_id: u32) -> String {
    format!("{IMPEDANCE_PREFIX}{bolt_id}")
}

/// The largest sweep any publisher may send, points. Publishers size their first shared-memory
/// segment for it; consumers reject longer slices as invalid.
pub const MAX_SWEEP_POINTS: usize = 1601;

/// What happens when a subscriber's buffer is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Overflow {
    /// The oldest undelivered sample is dropped; the publisher never blocks (iceoryx2 "safe overflow").
    DropOldest,
    /// The publisher retries until delivered (lossless recording only).
    RetryUntilDelivered,
}

/// The QoS of one publish–subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Qos {
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
    /// Samples each subscriber can hold before overflow applies.
    pub subscriber_buffer: usize,
    /// What a full buffer does.
    pub overflow: Overflow,
    /// Publishers the service admits (a spare one lets a CLI tool or a restarted process in).
    pub max_publishers: usize,
    /// Subscribers the service admits (spares for `echo`, `hz`, the recorder).
    pub max_subscribers: usize,
    /// Nodes the service admits.
    pub max_nodes: usize,
}

/// Spare subscriber slots on every service for tools (`echo`, `hz`, `status`, a recorder).
const TOOL_SLOTS: usize = 4;

impl Qos {
    /// Acceleration: no history, a buffer of `buffer_s` seconds at `rate_hz`, drop oldest.
    /// The sensor never blocks; a slow consumer loses old data, visibly through `seq` gaps.
    pub fn accel(rate_hz: f64, buffer_s: f64) -> Qos {
        // At least 64 samples so a very low rate still rides over a scheduler hiccup.
        let buffer = ((rate_hz * buffer_s).ceil() as usize).max(64);
        Qos {
            history: 0,
            subscriber_buffer: buffer,
            overflow: Overflow::DropOldest,
            max_publishers: 2,
            max_subscribers: 2 + TOOL_SLOTS,
            max_nodes: 16,
        }
    }

    /// Tip estimates and tip truth: a stream at the sensor rate, sized like [`Qos::accel`] so a
    /// monitor that drains a few times a second loses nothing, and the latest estimate is kept
    /// for a late subscriber.
    pub fn tip(rate_hz: f64, buffer_s: f64) -> Qos {
        Qos {
            history: 1,
            ..Qos::accel(rate_hz, buffer_s)
        }
    }

    /// Impedance sweeps: a late subscriber gets the latest sweep; 8 sweeps buffered.
    pub fn impedance() -> Qos {
        Qos {
            history: 1,
            subscriber_buffer: 8,
            overflow: Overflow::DropOldest,
            max_publishers: 2,
            max_subscribers: 2 + TOOL_SLOTS,
            max_nodes: 16,
        }
    }

    /// Low-rate answers (`bolts`, bolt truth): the latest answer wins.
    pub fn latest() -> Qos {
        Qos {
            history: 1,
            subscriber_buffer: 64,
            overflow: Overflow::DropOldest,
            max_publishers: 2,
            max_subscribers: 2 + TOOL_SLOTS,
            max_nodes: 16,
        }
    }

    /// Heartbeats: every process publishes, so many publishers.
    pub fn stats() -> Qos {
        Qos {
            history: 1,
            subscriber_buffer: 64,
            overflow: Overflow::DropOldest,
            max_publishers: 16,
            max_subscribers: 2 + TOOL_SLOTS,
            max_nodes: 24,
        }
    }
}
