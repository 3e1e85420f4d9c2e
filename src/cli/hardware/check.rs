//! `hubwatch check-source`: conformance of whatever publishes on a service; the checks are
//! [`crate::tools::conformance`]. Prints one PASS/FAIL line per check (or `--json`), fails if
//! any check fails.

use std::io::Write;

use anyhow::bail;
use clap::Args;

use crate::cli::common::SetArgs;
use crate::contract::ServiceKind;
use crate::tools::conformance::{Expect, check_source};

/// `hubwatch check-source`
#[derive(Debug, Args)]
pub struct CheckSourceArgs {
    /// The service, e.g. hubwatch/accel/0 or hubwatch/impedance/4.
    pub service: String,
    /// How long to listen, s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 5.0)]
    pub seconds: f64,
    /// Expected accel rate, Hz (default: stream.accel_rate_hz of the configuration).
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Allowed rate error, fraction.
    #[arg(long, default_value_t = 0.02)]
    pub rate_tol: f64,
    /// Largest allowed σ of the accel sample spacing, µs (default: one sample period).
    #[arg(long)]
    pub max_jitter_us: Option<f64>,
    /// Largest plausible |acceleration|, m/s².
    #[arg(long, default_value_t = 2000.0)]
    pub max_accel_mps2: f64,
    /// Print the report as JSON (every check with its numbers).
    #[arg(long)]
    pub json: bool,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

impl CheckSourceArgs {
    /// Listens for `--seconds`, prints the report, fails if any check fails.
    ///
    /// # Errors
    /// A failed check (after the report), a bad configuration, or an unknown service.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let Some(kind) = ServiceKind::from_name(&self.service) else {
            bail!(
                "{:?} is not a hubwatch service (see `hubwatch contract`)",
                self.service
            );
        };
        let rate_hz = self.rate_hz.unwrap_or(cfg.stream.accel_rate_hz);
        let expect = Expect {
            rate_hz,
            rate_tol: self.rate_tol,
            max_jitter_us: self.max_jitter_us.unwrap_or(1e6 / rate_hz.max(1e-9)),
            max_accel_mps2: self.max_accel_mps2,
        };
        let node = crate::cli::common::tool_node(&cfg, "check")?;
        let qos = kind.qos(cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
        if !self.json {
            writeln!(
                out,
                "check-source {} (prefix {}, {} s)",
                self.service, cfg.global.prefix, self.seconds
            )?;
        }
        let r = check_source(&node, &self.service, kind, &qos, self.seconds, &expect)?;
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&r)?)?;
        } else {
            for c in &r.checks {
                let verdict = match c.pass {
                    Some(true) => "PASS",
                    Some(false) => "FAIL",
                    None => "info",
                };
                writeln!(out, "{:<10} {verdict:<4}  {}", c.name, c.detail)?;
            }
        }
        match r.failures() {
            0 => {
                if !self.json {
                    writeln!(out, "all checks passed")?;
                }
                Ok(())
            }
            n => bail!("check-source: {n} check(s) failed"),
        }
    }
}
