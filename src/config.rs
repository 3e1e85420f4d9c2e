//! `hubwatch.toml`: the configuration schema, the embedded default and validation.
//!
//! The `hubwatch.toml` at the repository root is both the documented example and the embedded
//! default (`include_str!`). A user file overlays it: every key it leaves out keeps its embedded
//! value (tables merge key by key), and each `[process.NAME]` it names replaces that process whole (so
//! swapping the simulator for a hardware publisher is one `command` line). Unknown keys are errors
//! that name the key and its line; [`Config::validate`] names the key and the allowed range.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::transport::WaitMode;

/// The embedded default configuration, also the documented example.
pub const DEFAULT_TOML: &str = include_str!("../hubwatch.toml");

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, a wrong type, or an unknown key (the message names key, line and column).
    #[error("{origin}: {message}")]
    Parse {
        /// Where the text came from (a path, or "embedded default").
        origin: String,
        /// toml's description, with line and key.
        message: String,
    },
    /// A number outside its allowed range.
    #[error("{key} = {value} is out of range: allowed {min} ..= {max} {unit}")]
    OutOfRange {
        /// Dotted key, e.g. `stream.accel_rate_hz`.
        key: String,
        /// The value given.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
        /// Unit of the range.
        unit: &'static str,
    },
    /// A problem found while validating a file: says which file.
    #[error("{origin}: {inner}")]
    In {
        /// The file.
        origin: String,
        /// The problem.
        inner: Box<ConfigError>,
    },
    /// A value that is wrong for another reason.
    #[error("{key}: {why}")]
    Invalid {
        /// Dotted key.
        key: String,
        /// What is wrong.
        why: String,
    },
}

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
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            accel_rate_hz: 10_000.0,
            buffer_s: 1.0,
            sensor_id: 0,
            stale_after_s: 0.5,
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
    /// Pin the process to this CPU (optional).
    #[serde(default)]
    pub cpu: Option<usize>,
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

/// Lays `user` over `base`: tables merge key by key, everything else (values, arrays) is
/// replaced, and each `process.NAME` table is replaced whole, so a swapped-in publisher does not
/// inherit the simulator's arguments.
fn overlay(base: &mut toml::Table, user: toml::Table, path: &str) {
    for (k, v) in user {
        let key_path = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) if path != "process" => {
                overlay(b, u, &key_path);
            }
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn range(key: &str, value: f64, min: f64, max: f64, unit: &'static str) -> Result<(), ConfigError> {
    // `!(a <= v)` also rejects NaN.
    if !(min <= value && value <= max) {
        return Err(ConfigError::OutOfRange {
            key: key.into(),
            value,
            min,
            max,
            unit,
        });
    }
    Ok(())
}

fn invalid(key: impl Into<String>, why: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        why: why.into(),
    }
}

impl Config {
    /// The embedded default (the root `hubwatch.toml`).
    ///
    /// # Errors
    /// Only if the embedded file is broken, which a unit test rules out.
    pub fn embedded() -> Result<Config, ConfigError> {
        Self::parse_only(DEFAULT_TOML, "embedded default")
    }

    fn parse_only(text: &str, origin: &str) -> Result<Config, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// Parses `text` as a user file over the embedded default, then validates the result.
    ///
    /// # Errors
    /// Syntax, type and unknown-key errors with their line; range errors naming the key.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        // Parse the user file alone first: its syntax, type and unknown-key errors then carry
        // the user's own line numbers.
        Self::parse_only(text, origin)?;
        let parse_err = |origin: &str, e: toml::de::Error| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        let mut merged: toml::Table =
            toml::from_str(DEFAULT_TOML).map_err(|e| parse_err("embedded default", e))?;
        let user: toml::Table = toml::from_str(text).map_err(|e| parse_err(origin, e))?;
        overlay(&mut merged, user, "");
        let cfg: Config = toml::Value::Table(merged)
            .try_into()
            .map_err(|e| parse_err(origin, e))?;
        cfg.validate().map_err(|e| ConfigError::In {
            origin: origin.to_string(),
            inner: Box::new(e),
        })?;
        Ok(cfg)
    }

    /// Loads `path` over the embedded default, or the embedded default alone when `None`.
    ///
    /// # Errors
    /// As [`Config::from_toml_str`], plus a read error naming the file.
    pub fn load(path: Option<&Path>) -> Result<Config, ConfigError> {
        match path {
            None => {
                let cfg = Self::embedded()?;
                cfg.validate()?;
                Ok(cfg)
            }
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
                    path: p.display().to_string(),
                    source,
                })?;
                Self::from_toml_str(&text, &p.display().to_string())
            }
        }
    }

    /// The effective configuration as TOML.
    ///
    /// # Errors
    /// Only if serialisation fails, which it does not for these types.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string_pretty(self)
    }

    /// The processes that run, in start order (each after those it names in `after`).
    ///
    /// # Errors
    /// A dependency cycle, or a dependency on an unknown or disabled process.
    pub fn start_order(&self) -> Result<Vec<&str>, ConfigError> {
        let enabled: Vec<&str> = self
            .process
            .iter()
            .filter(|(_, p)| p.enabled)
            .map(|(n, _)| n.as_str())
            .collect();
        let mut order: Vec<&str> = Vec::new();
        while order.len() < enabled.len() {
            let next = enabled.iter().find(|n| {
                !order.contains(n)
                    && self.process[**n]
                        .after
                        .iter()
                        .all(|d| order.contains(&d.as_str()))
            });
            match next {
                Some(n) => order.push(n),
                None => {
                    let stuck: Vec<&str> = enabled
                        .iter()
                        .filter(|n| !order.contains(n))
                        .copied()
                        .collect();
                    return Err(invalid(
                        format!("process.{}.after", stuck.first().copied().unwrap_or("?")),
                        format!("dependency cycle among {stuck:?}"),
                    ));
                }
            }
        }
        Ok(order)
    }

    /// Checks every value against its allowed range and the processes against each other.
    ///
    /// # Errors
    /// The first problem found, naming the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let p = &self.global.prefix;
        if p.is_empty() || p.len() > 32 || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(invalid(
                "global.prefix",
                format!("`{p}` must be 1–32 characters of A–Z, a–z, 0–9 and _"),
            ));
        }
        let s = &self.stream;
        range("stream.accel_rate_hz", s.accel_rate_hz, 1.0, 50_000.0, "Hz")?;
        range("stream.buffer_s", s.buffer_s, 0.01, 10.0, "s")?;
        range("stream.stale_after_s", s.stale_after_s, 0.01, 60.0, "s")?;
        let h = &self.hub;
        if h.bolt_ids.is_empty() || h.bolt_ids.len() > 64 {
            return Err(invalid("hub.bolt_ids", "list 1 to 64 bolt ids"));
        }
        let mut ids = h.bolt_ids.clone();
        ids.sort_unstable();
        ids.dedup();
        if ids.len() != h.bolt_ids.len() {
            return Err(invalid("hub.bolt_ids", "an id is listed twice"));
        }
        let sc = &self.sim.bolts;
        range(
            "sim.bolts.sweep_period_s",
            sc.sweep_period_s,
            0.05,
            60.0,
            "s",
        )?;
        if let Some(e) = sc.events.iter().find(|e| !h.bolt_ids.contains(&e.bolt_id)) {
            return Err(invalid(
                "sim.bolts.events",
                format!(
                    "an event names bolt {}, which is not in hub.bolt_ids",
                    e.bolt_id
                ),
            ));
        }
        let v = &self.supervisor;
        range(
            "supervisor.ready_timeout_s",
            v.ready_timeout_s,
            0.5,
            120.0,
            "s",
        )?;
        range(
            "supervisor.backoff_initial_s",
            v.backoff_initial_s,
            0.0,
            10.0,
            "s",
        )?;
        range("supervisor.backoff_max_s", v.backoff_max_s, 0.0, 60.0, "s")?;
        range(
            "supervisor.max_restarts",
            f64::from(v.max_restarts),
            1.0,
            100.0,
            "",
        )?;
        range(
            "supervisor.restart_window_s",
            v.restart_window_s,
            1.0,
            3600.0,
            "s",
        )?;
        range("supervisor.stop_grace_s", v.stop_grace_s, 0.05, 30.0, "s")?;
        range("supervisor.kill_after_s", v.kill_after_s, 0.05, 30.0, "s")?;
        range(
            "supervisor.status_period_s",
            v.status_period_s,
            0.1,
            10.0,
            "s",
        )?;
        let mut spinners = 0;
        for (name, pc) in &self.process {
            if name.is_empty() || name.len() > crate::contract::PROCESS_NAME_LEN {
                return Err(invalid(
                    format!("process.{name}"),
                    "name must be 1–32 bytes",
                ));
            }
            if pc.command.trim().is_empty() {
                return Err(invalid(format!("process.{name}.command"), "is empty"));
            }
            for d in &pc.after {
                match self.process.get(d) {
                    None => {
                        return Err(invalid(
                            format!("process.{name}.after"),
                            format!("names `{d}`, which is not a process"),
                        ));
                    }
                    Some(dp) if pc.enabled && !dp.enabled => {
                        return Err(invalid(
                            format!("process.{name}.after"),
                            format!("names `{d}`, which is disabled"),
                        ));
                    }
                    _ => {}
                }
            }
            if pc.enabled && pc.wait == WaitMode::Spin {
                spinners += 1;
            }
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if spinners > 0 && spinners >= cores {
            return Err(invalid(
                "process.*.wait",
                format!("{spinners} spinning processes on {cores} cores; leave one core free"),
            ));
        }
        self.start_order()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        match Config::from_toml_str(text, "test.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn embedded_default_is_valid_and_its_sections_equal_the_rust_defaults() {
        let c = Config::load(None).expect("embedded default");
        assert_eq!(c.global, GlobalConfig::default());
        assert_eq!(c.stream, StreamConfig::default());
        assert_eq!(c.hub, HubConfig::default());
        assert_eq!(c.supervisor, SupervisorConfig::default());
        assert_eq!(
            c.start_order().expect("order"),
            ["sensor-sim", "classifier", "estimator"]
        );
    }

    #[test]
    fn user_file_overlays_sections_and_replaces_named_processes() {
        let c = Config::from_toml_str(
            "[stream]\naccel_rate_hz = 1000.0\n[process.sensor-sim]\ncommand = \"python3\"\nargs = [\"pub.py\"]\n",
            "t",
        )
        .expect("valid");
        assert_eq!(c.stream.accel_rate_hz, 1000.0);
        assert_eq!(c.stream.buffer_s, StreamConfig::default().buffer_s);
        assert_eq!(c.process["sensor-sim"].command, "python3");
        assert!(c.process["sensor-sim"].provides.is_empty());
        assert_eq!(c.process["estimator"].command, "hubwatch-estimator");
        // Sections the user file leaves out keep the embedded file's values, not the Rust
        // defaults (they differ for the live tip filter).
        let embedded = Config::embedded().expect("embedded");
        assert_eq!(c.tip, embedded.tip);
        assert_ne!(embedded.tip, crate::kalman::TipFilterConfig::default());
        assert_eq!(c.sim, embedded.sim);
        // A table inside a section merges key by key.
        let c = Config::from_toml_str("[tip]\nfilter = \"tvkf\"\n", "t").expect("valid");
        assert_eq!(c.tip.filter, crate::kalman::FilterKind::Tvkf);
        assert_eq!(c.tip.sigma_v_mps2, embedded.tip.sigma_v_mps2);
    }

    #[test]
    fn effective_config_round_trips_through_toml() {
        let c = Config::load(None).expect("default");
        let text = c.to_toml().expect("serialise");
        assert_eq!(Config::from_toml_str(&text, "rt").expect("parse"), c);
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let e = err("[stream]\naccel_rate_hz = 1000.0\naccel_rate = 5\n");
        assert!(e.contains("accel_rate") && e.contains("line 3"), "{e}");
        let e = err("[streams]\n");
        assert!(e.contains("streams"), "{e}");
    }

    #[test]
    fn wrong_type_is_named() {
        let e = err("[stream]\naccel_rate_hz = \"fast\"\n");
        assert!(e.contains("accel_rate_hz") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn out_of_range_values_name_key_and_range() {
        let e = err("[stream]\naccel_rate_hz = 60000.0\n");
        assert_eq!(
            e,
            "test.toml: stream.accel_rate_hz = 60000 is out of range: allowed 1 ..= 50000 Hz"
        );
        let e = err("[stream]\nbuffer_s = nan\n");
        assert!(e.starts_with("test.toml: stream.buffer_s = NaN"), "{e}");
        let e = err("[global]\nprefix = \"a/b\"\n");
        assert!(e.starts_with("test.toml: global.prefix"), "{e}");
    }

    #[test]
    fn process_graph_errors_are_named() {
        let e = err("[process.a]\ncommand = \"x\"\nafter = [\"nobody\"]\n");
        assert!(e.contains("process.a.after") && e.contains("nobody"), "{e}");
        let e = err(
            "[process.a]\ncommand = \"x\"\nafter = [\"b\"]\n[process.b]\ncommand = \"y\"\nafter = [\"a\"]\n",
        );
        assert!(e.contains("cycle"), "{e}");
        let e = err("[process.sensor-sim]\ncommand = \"  \"\n");
        assert!(e.contains("process.sensor-sim.command"), "{e}");
    }
}
