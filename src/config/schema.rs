//! The typed sections of `hubwatch.toml`: one struct per table, each field documented with its
//! unit and allowed range (repeated as a comment in `hubwatch.toml`), and the Rust defaults.
//! Reading and merging files is [`super::overlay`]; range checks are [`super::validate`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::transport::WaitMode;

/// The whole configuration of one process set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Isolation of this set from others on the host.
    #[serde(default)]
    pub global: GlobalConfig,
    /// Sensor streams.
    #[serde(default)]
    pub stream: StreamConfig,
    /// The bolts and their sweeps.
    #[serde(default)]
    pub hub: HubConfig,
    /// The tip-deflection filter of the estimator.
    #[serde(default)]
    pub tip: crate::kalman::TipFilterConfig,
    /// The bolt classifier.
    #[serde(default)]
    pub bolts: BoltsConfig,
    /// The sensor simulator.
    #[serde(default)]
    pub sim: SimConfig,
    /// The launcher's policies.
    #[serde(default)]
    pub supervisor: SupervisorConfig,
    /// The processes of the set, by name.
    #[serde(default)]
    pub process: BTreeMap<String, ProcessConfig>,
    /// This hub in a wind farm (Zenoh); without it `process.gateway` does not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<super::fleet::FleetConfig>,
    /// The live Foxglove bridge; `enabled = true` adds `process.foxglove` to the set.
    #[serde(default)]
    pub foxglove: super::foxglove::FoxgloveConfig,
}

/// `[global]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GlobalConfig {
    /// iceoryx2 `global.prefix` of this set: starts every shared-memory file, socket and node
    /// file, so two sets with different prefixes never see each other. 1–32 characters of
    /// `[A-Za-z0-9_]`; keep it short (socket paths have a length limit).
    pub prefix: String,
}

impl Default for GlobalConfig {
    fn default() -> Self {
        GlobalConfig {
            prefix: "hubwatch_".into(),
        }
    }
}

/// `[stream]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreamConfig {
    /// Tip-accelerometer sample rate, Hz (1–50 000).
    pub accel_rate_hz: f64,
    /// Subscriber buffer of the sample streams, seconds of samples (0.01–10). Sized in seconds so
    /// a scheduler stall shorter than this loses nothing.
    pub buffer_s: f64,
    /// The accelerometer's id: the service is `hubwatch/accel/<sensor_id>`.
    pub sensor_id: u32,
    /// A consumer calls its input stale after this many seconds without a message (0.01–60).
    pub stale_after_s: f64,
    /// Each bolt is swept once per this period, s (0.05–60): the live set's cadence. The
    /// simulator sweeps at it (its `[sim.bolts] sweep_period_s` is for offline commands, as
    /// `[tip] rate_hz` is), and the classifier expects it: stale after 4 periods (at least
    /// `stale_after_s`), `seq` jumps judged against it.
    pub sweep_period_s: f64,
}

/// A bolt's reading is stale after this many sweep periods without a new one (at least
/// `[stream] stale_after_s`): the classifier's input staleness and every view's "stale" light.
pub const BOLT_STALE_PERIODS: f64 = 4.0;

impl StreamConfig {
    /// How long a bolt's latest reading stays current, s: [`BOLT_STALE_PERIODS`] ×
    /// `sweep_period_s`, at least `stale_after_s`. Past it a view shows the bolt as stale, never
    /// its last light.
    #[must_use]
    pub fn bolt_stale_after_s(&self) -> f64 {
        (self.sweep_period_s * BOLT_STALE_PERIODS).max(self.stale_after_s)
    }
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            accel_rate_hz: 10_000.0,
            buffer_s: 1.0,
            sensor_id: 0,
            stale_after_s: 0.5,
            sweep_period_s: 0.5,
        }
    }
}

/// `[hub]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HubConfig {
    /// Ids of the instrumented bolts: each has `hubwatch/impedance/<id>` (1–64 bolts). The
    /// classifier subscribes to these, and the simulator sweeps these (its scenario's own
    /// `bolt_ids` is replaced by this list in the live set).
    pub bolt_ids: Vec<u32>,
}

impl Default for HubConfig {
    fn default() -> Self {
        HubConfig {
            bolt_ids: vec![1, 4, 6, 9, 12, 14],
        }
    }
}

/// `[bolts]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct BoltsConfig {
    /// Damping–torque calibration file (TOML, from `hubwatch calibrate`); the calibration
    /// shipped with hubwatch when unset.
    pub calibration_file: Option<String>,
    /// Thresholds, hysteresis and the damping estimator.
    pub classifier: crate::bolts::ClassifierConfig,
}

/// `[sim]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// The truth beam and its excitation (its `rate_hz` is replaced by `stream.accel_rate_hz`
    /// in the live set).
    pub tip: crate::sim::tip::TipSimConfig,
    /// The hub scenario: torque events, sweep cadence, washer population.
    pub bolts: crate::sim::bolts::hub::HubScenarioConfig,
}

/// `[supervisor]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorConfig {
    /// How long a process may take to become ready (its services exist and it sends a
    /// heartbeat), s (0.5–120).
    pub ready_timeout_s: f64,
    /// First restart delay after a crash, s (0–10); doubles per crash up to `backoff_max_s`.
    pub backoff_initial_s: f64,
    /// Longest restart delay, s (0–60).
    pub backoff_max_s: f64,
    /// Crashes allowed within `restart_window_s` before the set is stopped (1–100).
    pub max_restarts: u32,
    /// The window for `max_restarts`, s (1–3600).
    pub restart_window_s: f64,
    /// Shutdown ladder: after SIGINT, wait this long before SIGTERM, s (0.05–30).
    pub stop_grace_s: f64,
    /// Shutdown ladder: after SIGTERM, wait this long before SIGKILL, s (0.05–30).
    pub kill_after_s: f64,
    /// Live status refresh period, s (0.1–10).
    pub status_period_s: f64,
    /// A running process whose last heartbeat is older than this is hung (stopped, deadlocked,
    /// starved): it is killed and restarted as after a crash, s (0.5–600). Heartbeats come at
    /// ~10 Hz; keep this well above the longest scheduler stall of the machine.
    pub hung_after_s: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            ready_timeout_s: 10.0,
            backoff_initial_s: 0.1,
            backoff_max_s: 5.0,
            max_restarts: 5,
            restart_window_s: 60.0,
            stop_grace_s: 1.0,
            kill_after_s: 1.0,
            status_period_s: 1.0,
            hung_after_s: 3.0,
        }
    }
}

/// When the launcher restarts a process that exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Only after a non-zero exit or a signal.
    OnFailure,
    /// After any exit.
    Always,
    /// Never: an exit stops the set.
    Never,
}

/// `[process.NAME]`: one process of the set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessConfig {
    /// Program to run. A bare name (`hubwatch-estimator`) is looked up beside the `hubwatch`
    /// executable first, then on `PATH`. This is the line to change to swap in a hardware
    /// publisher (`python3`, with the script in `args`).
    pub command: String,
    /// Arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Set false to leave the process out of the set.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Processes that must be ready before this one starts.
    #[serde(default)]
    pub after: Vec<String>,
    /// Services whose existence (with a heartbeat on `hubwatch/stats`) marks this process ready.
    #[serde(default)]
    pub provides: Vec<String>,
    /// Whether the process publishes `hubwatch/stats` heartbeats (hubwatch's own services do;
    /// a hardware publisher usually does not, and is then ready once its services exist).
    #[serde(default = "yes")]
    pub heartbeat: bool,
    /// How the process waits for input (passed as `HUBWATCH_WAIT`).
    #[serde(default = "block")]
    pub wait: WaitMode,
    /// Pin the process to this CPU (optional): a number or `"last"`. A CPU a process is pinned
    /// to is kept free of the set's other processes and of the tools attached to it
    /// ([`super::cpus`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu: Option<super::CpuChoice>,
    /// When to restart it.
    #[serde(default = "on_failure")]
    pub restart: RestartPolicy,
}

fn yes() -> bool {
    true
}
fn block() -> WaitMode {
    WaitMode::Block
}
fn on_failure() -> RestartPolicy {
    RestartPolicy::OnFailure
}

impl Config {
    /// The effective configuration as TOML.
    ///
    /// # Errors
    /// Only if serialisation fails, which it does not for these types.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string_pretty(self)
    }
}
