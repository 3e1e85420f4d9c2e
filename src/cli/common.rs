//! What several commands share: which process set they talk to ([`SetArgs`]), a tool's own
//! node, and attaching to a service that may not exist yet.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use crate::config::Config;
use crate::contract::ServiceKind;
use crate::tools::any::AnySubscriber;
use crate::transport::{self, TransportError, WaitMode, create_node};

/// Which process set to talk to: `--config` and `--prefix` (the prefix also from
/// `HUBWATCH_PREFIX`; otherwise the configuration's `global.prefix`).
#[derive(Debug, Clone, Args)]
pub struct SetArgs {
    /// Configuration file (overlaid on the embedded default).
    #[arg(long, env = "HUBWATCH_CONFIG")]
    pub config: Option<PathBuf>,
    /// iceoryx2 prefix of the set (overrides the configuration).
    #[arg(long, env = "HUBWATCH_PREFIX")]
    pub prefix: Option<String>,
}

impl SetArgs {
    /// The effective configuration, with the prefix override applied.
    ///
    /// # Errors
    /// An unreadable or invalid configuration file, or a bad prefix.
    pub fn load(&self) -> anyhow::Result<Config> {
        self.load_with(Config::load)
    }

    /// As [`SetArgs::load`], after building every part the services build
    /// ([`Config::check_runnable`]): what `up` runs.
    ///
    /// # Errors
    /// As [`SetArgs::load`], and a part that cannot be built.
    pub fn load_runnable(&self) -> anyhow::Result<Config> {
        self.load_with(Config::load_runnable)
    }

    fn load_with(
        &self,
        load: fn(Option<&std::path::Path>) -> Result<Config, crate::config::ConfigError>,
    ) -> anyhow::Result<Config> {
        let mut cfg = load(self.config.as_deref())?;
        if let Some(p) = &self.prefix {
            if let Err(why) = transport::cleanup::check_prefix(p) {
                // Name where the prefix came from: the flag or the variable.
                let from_env = std::env::var("HUBWATCH_PREFIX").is_ok_and(|v| &v == p)
                    && !std::env::args().any(|a| a == "--prefix" || a.starts_with("--prefix="));
                if from_env {
                    anyhow::bail!("environment variable HUBWATCH_PREFIX=`{p}`: {why}");
                }
                anyhow::bail!("--prefix `{p}`: {why}");
            }
            cfg.global.prefix = p.clone();
            cfg.validate()?;
        }
        Ok(cfg)
    }
}

/// Attaches a tool subscriber to service `name`, retrying while it does not exist yet (up to
/// `wait_for`), as a tool that may start before the set does.
pub(crate) fn attach_retry(
    node: &transport::IoxNode,
    name: &str,
    wait_for: Duration,
) -> anyhow::Result<AnySubscriber> {
    let kind = ServiceKind::from_name(name).ok_or_else(|| {
        anyhow::anyhow!(
            "`{name}` is not a hubwatch service (hubwatch/accel/<id>, hubwatch/impedance/<id>, \
             hubwatch/tip, hubwatch/bolts, hubwatch/truth/tip, hubwatch/truth/bolts, hubwatch/stats)"
        )
    })?;
    let t0 = std::time::Instant::now();
    loop {
        match AnySubscriber::attach(node, name, kind, true) {
            Ok(s) => return Ok(s),
            Err(TransportError::NotFound { .. }) if t0.elapsed() < wait_for => {
                if transport::signal::sleep(node, Duration::from_millis(20)) {
                    anyhow::bail!("interrupted while waiting for {name}");
                }
            }
            Err(e) => return Err(e.into()),
        }
    }
}

/// A tool node named after the tool and this pid, on the set's unpinned CPUs.
pub(crate) fn tool_node(cfg: &Config, tool: &str) -> anyhow::Result<transport::IoxNode> {
    observer_node(cfg, &format!("{tool}-{}", std::process::id()))
}

/// The node of a tool that watches the set (`record`, `foxglove`, `echo`, …): it first moves
/// the process off the CPUs the set pins processes to (`supervise::placement`), so attaching
/// it never takes a pinned process's core.
pub(crate) fn observer_node(cfg: &Config, name: &str) -> anyhow::Result<transport::IoxNode> {
    crate::supervise::placement::stay_off_pinned(cfg)?;
    Ok(create_node(&cfg.global.prefix, name)?)
}

/// Tools block on their input: they must not take a core from the set.
pub(crate) const TOOL_WAIT: WaitMode = WaitMode::Block;

/// A duration on the command line, in seconds: a plain number (`2.5`) or a human duration
/// (`10s`, `5m`, `1h30m`, `250ms`). Every flag that asks for seconds parses with this (or
/// with [`parse_duration0_s`] where 0 means "off").
///
/// # Errors
/// Neither form, or not positive and finite; the message quotes the text.
pub fn parse_duration_s(s: &str) -> Result<f64, String> {
    let secs = duration_secs(s)?;
    if secs <= 0.0 {
        return Err(format!("`{s}`: give a positive duration"));
    }
    Ok(secs)
}

/// [`parse_duration_s`] for flags where `0` is meaningful (do not wait, do not linger).
///
/// # Errors
/// Neither form, or negative or not finite; the message quotes the text.
pub fn parse_duration0_s(s: &str) -> Result<f64, String> {
    duration_secs(s)
}

fn duration_secs(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let secs = match t.parse::<f64>() {
        Ok(v) => v,
        Err(_) => humantime::parse_duration(t)
            .map_err(|e| format!("`{s}`: not a duration ({e}); give seconds or e.g. 10s, 5m, 1h"))?
            .as_secs_f64(),
    };
    if !(secs >= 0.0 && secs.is_finite()) {
        return Err(format!("`{s}`: give a duration of zero or more, finite"));
    }
    Ok(secs)
}

#[cfg(test)]
mod duration_tests {
    use super::{parse_duration_s, parse_duration0_s};
    use proptest::prelude::*;

    #[test]
    fn durations_read_as_seconds_or_with_units() {
        assert_eq!(parse_duration_s("2.5"), Ok(2.5));
        assert_eq!(parse_duration_s("10s"), Ok(10.0));
        assert_eq!(parse_duration_s("5m"), Ok(300.0));
        assert_eq!(parse_duration_s("1h30m"), Ok(5400.0));
        assert_eq!(parse_duration_s("250ms"), Ok(0.25));
        assert!(parse_duration_s("0").is_err());
        assert!(parse_duration_s("-3").is_err());
        let e = parse_duration_s("ten").unwrap_err();
        assert!(e.contains("`ten`: not a duration"), "{e}");
    }

    #[test]
    fn the_table_of_forms() {
        // (text, seconds) read by hand from humantime's units.
        let table = [
            ("1", 1.0),
            (" 7 ", 7.0),
            ("0.5", 0.5),
            ("1e-3", 1e-3),
            ("250ms", 0.25),
            ("10s", 10.0),
            ("90s", 90.0),
            ("5m", 300.0),
            ("5min", 300.0),
            ("1h", 3600.0),
            ("2h 30m", 9000.0),
            ("1d", 86400.0),
            ("1500us", 0.0015),
        ];
        for (t, want) in table {
            assert_eq!(parse_duration_s(t), Ok(want), "{t}");
            assert_eq!(parse_duration0_s(t), Ok(want), "{t}");
        }
        assert_eq!(parse_duration0_s("0"), Ok(0.0));
        assert_eq!(parse_duration0_s("0s"), Ok(0.0));
        for bad in ["", "s", "-1", "-1s", "inf", "NaN", "5 parsecs", "1x"] {
            assert!(parse_duration0_s(bad).is_err(), "{bad}");
            assert!(parse_duration_s(bad).is_err(), "{bad}");
        }
        assert!(parse_duration_s("0s").unwrap_err().contains("positive"));
    }

    proptest! {
        #[test]
        fn units_scale_exactly(n in 1u64..1_000_000) {
            let ms = parse_duration_s(&format!("{n}ms")).unwrap();
            prop_assert!((ms - n as f64 / 1e3).abs() <= 1e-12 * n as f64);
            prop_assert_eq!(parse_duration_s(&format!("{n}s")), Ok(n as f64));
            prop_assert_eq!(parse_duration_s(&format!("{n}m")), Ok(n as f64 * 60.0));
            prop_assert_eq!(parse_duration_s(&format!("{n}h")), Ok(n as f64 * 3600.0));
        }

        #[test]
        fn plain_numbers_are_seconds(x in 1e-6f64..1e7) {
            prop_assert_eq!(parse_duration_s(&x.to_string()), Ok(x));
        }
    }
}
