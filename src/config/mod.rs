//! `hubwatch.toml`: the configuration of one process set.
//!
//! The `hubwatch.toml` at the repository root is both the documented example and the embedded
//! default (`include_str!`). A user file overlays it: every key it leaves out keeps its embedded
//! value (tables merge key by key), and each `[process.NAME]` it names replaces that process whole (so
//! swapping the simulator for a hardware publisher is one `command` line). Unknown keys are errors
//! that name the key and its line; [`Config::validate`] names the key and the allowed range.
//!
//! - [`schema`]: the typed sections, their defaults and units;
//! - [`overlay`]: reading a file and laying it over the embedded default;
//! - [`validate`]: the range and process-table checks every user of a config runs (`up`,
//!   `config check`, the services), naming the key and the allowed range;
//! - [`build`]: the one construction path of the live set's parts (the services build with
//!   it; `config check` and `up` build every part once before anything starts).

pub mod build;
pub mod cpus;
pub mod fleet;
pub mod foxglove;
pub mod locate;
pub mod overlay;
pub mod schema;
pub mod validate;

pub use cpus::{CpuChoice, host_cpu_count};
pub use fleet::FleetConfig;
pub use foxglove::FoxgloveConfig;
pub use schema::{
    BoltsConfig, Config, GlobalConfig, HubConfig, ProcessConfig, RestartPolicy, SimConfig,
    StreamConfig, SupervisorConfig,
};

/// The embedded default configuration, also the documented example.
pub const DEFAULT_TOML: &str = include_str!("../../hubwatch.toml");

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read (the OS error is the source, printed once by `{:#}`).
    #[error("reading {path}")]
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
    #[error("{key} = {} is out of range: allowed {} ..= {} {unit}", Num(*value), Num(*min), Num(*max))]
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
    /// A problem found while validating a file: says which file, and the line of the key
    /// when the file sets it (`file:line: key ...`).
    #[error("{origin}{}: {inner}", line.map_or(String::new(), |l| format!(":{l}")))]
    In {
        /// The file.
        origin: String,
        /// Line of the offending key in the file, if the file sets it.
        line: Option<usize>,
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

/// A number as a person reads it in an error: `60000`, `-1`, `NaN`, but `1e308` and `1e-6`
/// rather than hundreds of digits.
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e9).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

impl ConfigError {
    /// The dotted key a range or validity error names.
    #[must_use]
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigError::OutOfRange { key, .. } | ConfigError::Invalid { key, .. } => Some(key),
            ConfigError::In { inner, .. } => inner.key(),
            _ => None,
        }
    }

    /// This error placed in `origin`, with the line of its key in `text`.
    #[must_use]
    pub fn located(self, origin: &str, text: &str) -> ConfigError {
        let line = self.key().and_then(|k| locate::key_line(text, k));
        ConfigError::In {
            origin: origin.to_string(),
            line,
            inner: Box::new(self),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::schema::*;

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
        assert_eq!(
            c.tip.accel_noise_mps2_per_rthz,
            embedded.tip.accel_noise_mps2_per_rthz
        );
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
            "test.toml:2: stream.accel_rate_hz = 60000 is out of range: allowed 1 ..= 50000 Hz"
        );
        let e = err("[stream]\nbuffer_s = nan\n");
        assert!(e.starts_with("test.toml:2: stream.buffer_s = NaN"), "{e}");
        let e = err("[global]\nprefix = \"a/b\"\n");
        assert!(e.starts_with("test.toml:2: global.prefix"), "{e}");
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
