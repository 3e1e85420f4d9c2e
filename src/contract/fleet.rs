//! The fleet's wire types: what a hub's gateway sends over Zenoh besides the set's own types
//! ([`TipSummary`] per window, [`Alarm`] per event). `#[repr(C)]`, `Pod`, no padding, and a
//! versioned type name like every contract type; their byte layouts are in
//! [`super::layout`]. They never travel over iceoryx2, but deriving `ZeroCopySend` keeps the
//! type name in the one place every other type keeps it.

use iceoryx2::prelude::ZeroCopySend;

use super::messages::PROCESS_NAME_LEN;

/// One window of tip estimates, summarised by the gateway (default 10 windows a second) and
/// published on `hubwatch/<site>/<hub>/tip`.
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
#[type_name("hubwatch.TipSummary.v1")]
#[repr(C)]
pub struct TipSummary {
    /// +1 per summary from this gateway.
    pub seq: u64,
    /// `t_acq_ns` of the first estimate in the window, CLOCK_MONOTONIC ns of the hub.
    pub t_start_ns: u64,
    /// `t_acq_ns` of the last estimate in the window.
    pub t_end_ns: u64,
    /// When the gateway handed the summary to Zenoh (hub → fleet latency is measured from here).
    pub t_pub_ns: u64,
    /// Estimates in the window.
    pub samples: u32,
    /// Estimates lost in the window (`seq` gaps of `hubwatch/tip`, seen by the gateway).
    pub gaps: u32,
    /// The last deflection of the window, m.
    pub last_m: f64,
    /// The deflection of largest magnitude in the window (signed), m.
    pub peak_m: f64,
    /// Root mean square of the deflection over the window, m.
    pub rms_m: f64,
    /// The last one-σ uncertainty of the window, m.
    pub sigma_m: f64,
    /// 99th percentile of the estimator latency (`t_est_ns − t_acq_ns`) in the window, ns.
    pub latency_p99_ns: u64,
    /// OR of the estimates' flags (`TIP_FLAG_*`), plus [`SUMMARY_FLAG_EMPTY`].
    pub flags: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
}

/// `TipSummary::flags` bit: no estimate arrived in the window (the other values are zero).
pub const SUMMARY_FLAG_EMPTY: u32 = 1 << 16;

/// One alarm, published by the gateway on `hubwatch/<site>/<hub>/alarms` (lossless: history
/// and retransmission survive a router outage).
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
#[type_name("hubwatch.Alarm.v1")]
#[repr(C)]
pub struct Alarm {
    /// +1 per alarm from this gateway run; (`run_ns`, `seq`) is unique per hub.
    pub seq: u64,
    /// When this gateway run started, CLOCK_MONOTONIC ns: tells runs apart.
    pub run_ns: u64,
    /// When the condition was detected, CLOCK_MONOTONIC ns of the hub.
    pub t_ns: u64,
    /// When the gateway handed the alarm to Zenoh.
    pub t_pub_ns: u64,
    /// What happened: see [`alarm_kind`].
    pub kind: u32,
    /// 0 cleared / information, 1 warning, 2 critical.
    pub severity: u32,
    /// The bolt (light changes) or sensor the alarm is about; 0 otherwise.
    pub subject: u32,
    /// The new state: a bolt status code for a light change, restarts for a failure.
    pub value: u32,
    /// The state before (a bolt status code for a light change).
    pub previous: u32,
    /// Keeps the struct free of padding.
    pub _reserved: u32,
    /// The process concerned (failure, hang, stale input), NUL-padded UTF-8.
    pub name: [u8; PROCESS_NAME_LEN],
}

/// Alarm kinds carried in [`Alarm::kind`].
pub mod alarm_kind {
    /// A bolt's light changed (`subject` = bolt, `previous` → `value`).
    pub const LIGHT: u32 = 1;
    /// A process of the set restarted (its heartbeat's restart count grew).
    pub const PROCESS_FAILED: u32 = 2;
    /// A process's heartbeat stopped (hung or gone).
    pub const PROCESS_HUNG: u32 = 3;
    /// A process reports stale input, or the gateway's own input went quiet.
    pub const STALE_INPUT: u32 = 4;
    /// A condition of one of the kinds above ended (`value` = that kind).
    pub const CLEARED: u32 = 5;

    /// The name of a kind.
    pub fn name(kind: u32) -> &'static str {
        match kind {
            LIGHT => "light",
            PROCESS_FAILED => "process-failed",
            PROCESS_HUNG => "process-hung",
            STALE_INPUT => "stale-input",
            CLEARED => "cleared",
            _ => "unknown",
        }
    }
}

impl Alarm {
    /// The process name as text (up to the first NUL).
    pub fn name_str(&self) -> std::borrow::Cow<'_, str> {
        super::messages::name_text(&self.name)
    }

    /// Stores `name`, cut at a character boundary to fit.
    pub fn set_name(&mut self, name: &str) {
        self.name = super::messages::name_bytes(name);
    }
}

const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<TipSummary>() == 88 && align_of::<TipSummary>() == 8);
    assert!(size_of::<Alarm>() == 88 && align_of::<Alarm>() == 8);
};
