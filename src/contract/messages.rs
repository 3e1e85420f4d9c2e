//! The payload types every hubwatch process shares. All are `#[repr(C)]`, `Copy`,
//! `bytemuck::Pod` (so no padding holes: explicit `_reserved` fields) and `ZeroCopySend` with an
//! explicit, versioned type name. Bump the `.vN` in the type name on any layout change: peers
//! match on the name and the size only, never on the fields.
//!
//! Times are `u64` nanoseconds of `CLOCK_MONOTONIC`, shared by every process on a host.

use iceoryx2::prelude::ZeroCopySend;

/// One tip-accelerometer reading. Sent by `sensor-sim` (or a hardware publisher) on
/// `hubwatch/accel/<sensor>`, one sample per message.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.AccelSample.v1")]
#[repr(C)]
pub struct AccelSample {
    /// +1 per sample from the same publisher; a gap means lost samples.
    pub seq: u64,
    /// Acquisition time, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// Flapwise acceleration at the sensor, m/s².
    pub accel_mps2: f64,
    /// Which accelerometer (the `<sensor>` of the service name).
    pub sensor_id: u32,
    /// Reserved for sensor status bits; 0 today.
    pub flags: u32,
}

/// The user header of one impedance sweep on `hubwatch/impedance/<bolt>`; the payload is a
/// slice of [`ImpedancePoint`] with strictly increasing frequency.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.SweepHeader.v1")]
#[repr(C)]
pub struct SweepHeader {
    /// +1 per sweep of this bolt.
    pub seq: u64,
    /// When the sweep finished, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// The bolt this washer sits under.
    pub bolt_id: u32,
    /// Number of points in the payload slice.
    pub n_points: u32,
    /// First swept frequency, Hz.
    pub f_start_hz: f64,
    /// Last swept frequency, Hz.
    pub f_stop_hz: f64,
    /// Analyser excitation amplitude, V.
    pub excitation_v: f64,
    /// Reserved for analyser status bits; 0 today.
    pub flags: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
}

/// One point of an impedance sweep: complex electrical impedance of the PZT washer.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.ImpedancePoint.v1")]
#[repr(C)]
pub struct ImpedancePoint {
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Real part of the impedance, Ω.
    pub z_re_ohm: f64,
    /// Imaginary part of the impedance, Ω.
    pub z_im_ohm: f64,
}

/// One tip-deflection estimate, published by the estimator on `hubwatch/tip` for every sample.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.TipEstimate.v1")]
#[repr(C)]
pub struct TipEstimate {
    /// +1 per estimate.
    pub seq: u64,
    /// The `seq` of the [`AccelSample`] this estimate answers.
    pub source_seq: u64,
    /// Acquisition time of that sample, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// When the estimate was ready, CLOCK_MONOTONIC ns; `t_est_ns − t_acq_ns` is the
    /// real-time latency of the filter path.
    pub t_est_ns: u64,
    /// Estimated tip deflection, m.
    pub deflection_m: f64,
    /// Estimated tip velocity, m/s.
    pub velocity_mps: f64,
    /// One standard deviation of the deflection estimate, m.
    pub sigma_m: f64,
    /// Measurement innovation (measured minus predicted acceleration), m/s².
    pub innovation_mps2: f64,
    /// [`TIP_FLAG_GAP`], [`TIP_FLAG_RESET`], [`TIP_FLAG_NEW_SOURCE`], [`TIP_FLAG_GUARD`]; 0
    /// for an estimate that follows its predecessor without a gap.
    pub flags: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
}

/// `TipEstimate::flags` bit: samples were lost (or unusable) just before this one; the filter
/// predicted through them.
pub const TIP_FLAG_GAP: u32 = 1;
/// `TipEstimate::flags` bit: the filter started again from its initial state before this
/// sample (a gap too long to predict through); the uncertainty is back at its prior.
pub const TIP_FLAG_RESET: u32 = 2;
/// `TipEstimate::flags` bit: the first estimate from a new source (a restarted publisher, or
/// one whose `seq` moved on); see the `seq` rule in `docs/contract.md`.
pub const TIP_FLAG_NEW_SOURCE: u32 = 4;
/// `TipEstimate::flags` bit: the state guard reset the filter before this sample (an estimate
/// was non-finite or beyond `[tip] guard_deflection_m`); set with [`TIP_FLAG_RESET`].
pub const TIP_FLAG_GUARD: u32 = 8;

/// One classified sweep, published by the classifier on `hubwatch/bolts`.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.BoltStatus.v2")]
#[repr(C)]
pub struct BoltStatus {
    /// +1 per status message.
    pub seq: u64,
    /// The `seq` of the sweep this status answers.
    pub source_seq: u64,
    /// Acquisition time of that sweep, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// When the status was ready, CLOCK_MONOTONIC ns.
    pub t_est_ns: u64,
    /// The bolt.
    pub bolt_id: u32,
    /// 0 unknown (no reading: never green), 1 green, 2 yellow, 3 red, 4 invalid (then `reason`
    /// says why); see [`bolt_status`]. v1 had 0 green, so a zeroed message read as green.
    pub status: u32,
    /// Torque point estimate, ft·lbf.
    pub torque_ftlb: f64,
    /// Lower end of the torque interval, ft·lbf.
    pub torque_lo_ftlb: f64,
    /// Upper end of the torque interval, ft·lbf.
    pub torque_hi_ftlb: f64,
    /// Estimated damping ratio of the washer mode (a fraction: 0.02 is 2 %).
    pub damping_ratio: f64,
    /// Amplitude damage index: 1 loose, → 0 tight.
    pub damage_index: f64,
    /// Why a sweep is invalid (0 when valid); the code table is in the `bolts` module.
    pub reason: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
}

/// Ground truth of the tip, published by the simulator only, on `hubwatch/truth/tip`.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.TipTruth.v1")]
#[repr(C)]
pub struct TipTruth {
    /// The `seq` of the [`AccelSample`] this truth belongs to.
    pub seq: u64,
    /// Acquisition time of that sample, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// True tip deflection, m.
    pub deflection_m: f64,
    /// True input force, N.
    pub force_n: f64,
}

/// Ground truth of one bolt, published by the simulator only, on `hubwatch/truth/bolts`.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.BoltTruth.v2")]
#[repr(C)]
pub struct BoltTruth {
    /// +1 per truth message (one counter for all bolts: the contract's `seq` rule; v1 reused
    /// the sweep's per-bolt `seq` here, which made every tool see the stream go backwards).
    pub seq: u64,
    /// The `seq` of the sweep this truth belongs to (on `hubwatch/impedance/<bolt_id>`).
    pub source_seq: u64,
    /// Acquisition time of that sweep, CLOCK_MONOTONIC ns.
    pub t_acq_ns: u64,
    /// The bolt.
    pub bolt_id: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
    /// True torque, ft·lbf.
    pub torque_ftlb: f64,
}

/// Length of [`ProcessStats::name`].
pub const PROCESS_NAME_LEN: usize = 32;

/// Heartbeat of one process (~10 Hz) on `hubwatch/stats`: counters and latency percentiles.
#[derive(
    Debug,
    Default,
    Clone,
    Copy,
    PartialEq,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
    serde::Serialize,
)]
#[type_name("hubwatch.ProcessStats.v1")]
#[repr(C)]
pub struct ProcessStats {
    /// +1 per heartbeat of this process.
    pub seq: u64,
    /// When the heartbeat was sent, CLOCK_MONOTONIC ns.
    pub t_ns: u64,
    /// OS process id.
    pub pid: u32,
    /// What the process is: see [`Role`].
    pub role: u32,
    /// Messages received since start.
    pub received: u64,
    /// Messages published since start.
    pub published: u64,
    /// Messages lost, counted from `seq` gaps.
    pub dropped: u64,
    /// Messages rejected as invalid.
    pub invalid: u64,
    /// How often the launcher restarted this process (passed in at start).
    pub restarts: u64,
    /// Latency median over the last window, ns.
    pub latency_p50_ns: u64,
    /// Latency 99th percentile over the last window, ns.
    pub latency_p99_ns: u64,
    /// Latency 99.9th percentile over the last window, ns.
    pub latency_p999_ns: u64,
    /// Latency maximum over the last window, ns.
    pub latency_max_ns: u64,
    /// Number of latency records in the window.
    pub latency_count: u64,
    /// The process's name in the configuration, NUL-padded UTF-8.
    pub name: [u8; PROCESS_NAME_LEN],
    /// Bit 0: the process's input is stale (no data for longer than its limit). Bit 1: the last
    /// heartbeat of the process, sent as it exits: its counters are final.
    pub flags: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
}

/// `ProcessStats::flags` bit: no input for longer than the stale limit.
pub const STATS_FLAG_STALE: u32 = 1;

/// `ProcessStats::flags` bit: the process's final heartbeat, sent as it exits; its counters
/// are the exact totals of that run.
pub const STATS_FLAG_FINAL: u32 = 2;

impl ProcessStats {
    /// The process name as text (up to the first NUL; invalid UTF-8 is shown lossily).
    pub fn name_str(&self) -> std::borrow::Cow<'_, str> {
        name_text(&self.name)
    }

    /// Stores `name`, cut at a character boundary to fit [`PROCESS_NAME_LEN`] bytes.
    pub fn set_name(&mut self, name: &str) {
        self.name = name_bytes(name);
    }
}

/// A NUL-padded name field as text (up to the first NUL; invalid UTF-8 is shown lossily).
pub fn name_text(name: &[u8; PROCESS_NAME_LEN]) -> std::borrow::Cow<'_, str> {
    let end = name
        .iter()
        .position(|&b| b == 0)
        .unwrap_or(PROCESS_NAME_LEN);
    String::from_utf8_lossy(&name[..end])
}

/// `name` as a NUL-padded field, cut at a character boundary to fit [`PROCESS_NAME_LEN`] bytes.
pub fn name_bytes(name: &str) -> [u8; PROCESS_NAME_LEN] {
    let mut out = [0; PROCESS_NAME_LEN];
    let mut end = name.len().min(PROCESS_NAME_LEN);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&name.as_bytes()[..end]);
    out
}

/// What a process does, as carried in [`ProcessStats::role`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Role {
    /// Anything else (a tool, a hardware publisher).
    Other = 0,
    /// The sensor simulator.
    SensorSim = 1,
    /// The tip-deflection estimator.
    Estimator = 2,
    /// The bolt classifier.
    Classifier = 3,
    /// The launcher.
    Launcher = 4,
    /// The recorder.
    Recorder = 5,
    /// A replay source.
    Replay = 6,
}

impl Role {
    /// The role for a wire value; unknown values read as [`Role::Other`].
    pub fn from_u32(v: u32) -> Self {
        match v {
            1 => Role::SensorSim,
            2 => Role::Estimator,
            3 => Role::Classifier,
            4 => Role::Launcher,
            5 => Role::Recorder,
            6 => Role::Replay,
            _ => Role::Other,
        }
    }

    /// A short lowercase name.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Other => "other",
            Role::SensorSim => "sensor-sim",
            Role::Estimator => "estimator",
            Role::Classifier => "classifier",
            Role::Launcher => "launcher",
            Role::Recorder => "recorder",
            Role::Replay => "replay",
        }
    }
}

/// Bolt status codes carried in [`BoltStatus::status`]. Zero is "unknown": a zeroed or
/// default message, or a view that has had no reading, can never read as green.
pub mod bolt_status {
    /// No reading: nothing is known about the bolt (never sent by the classifier).
    pub const UNKNOWN: u32 = 0;
    /// Torque above the green threshold.
    pub const GREEN: u32 = 1;
    /// Torque between the red and green thresholds.
    pub const YELLOW: u32 = 2;
    /// Torque below the red threshold: loose.
    pub const RED: u32 = 3;
    /// The sweep could not be used; `reason` says why.
    pub const INVALID: u32 = 4;

    /// The name of a status code (`unknown` for 0 and for any code not in the table).
    pub fn name(status: u32) -> &'static str {
        match status {
            GREEN => "green",
            YELLOW => "yellow",
            RED => "red",
            INVALID => "invalid",
            _ => "unknown",
        }
    }

    /// Every code with its name and meaning (for the generated `docs/contract.md`).
    pub const TABLE: [(u32, &str, &str); 5] = [
        (
            UNKNOWN,
            "unknown",
            "no reading; never sent by the classifier, so a zeroed message is never green",
        ),
        (GREEN, "green", "torque above the green threshold"),
        (
            YELLOW,
            "yellow",
            "torque between the red and green thresholds",
        ),
        (RED, "red", "torque below the red threshold: loose"),
        (
            INVALID,
            "invalid",
            "the sweep could not be used; `reason` says why",
        ),
    ];

    /// Whether `status` is a torque class (green, yellow or red) rather than unknown or invalid.
    pub fn is_class(status: u32) -> bool {
        matches!(status, GREEN | YELLOW | RED)
    }
}

// Sizes and alignments are part of the contract: a change here breaks every peer.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<AccelSample>() == 32 && align_of::<AccelSample>() == 8);
    assert!(size_of::<SweepHeader>() == 56 && align_of::<SweepHeader>() == 8);
    assert!(size_of::<ImpedancePoint>() == 24 && align_of::<ImpedancePoint>() == 8);
    assert!(size_of::<TipEstimate>() == 72 && align_of::<TipEstimate>() == 8);
    assert!(size_of::<BoltStatus>() == 88 && align_of::<BoltStatus>() == 8);
    assert!(size_of::<TipTruth>() == 32 && align_of::<TipTruth>() == 8);
    assert!(size_of::<BoltTruth>() == 40 && align_of::<BoltTruth>() == 8);
    assert!(size_of::<ProcessStats>() == 144 && align_of::<ProcessStats>() == 8);
};
