//! Validation: every value against its allowed range and the processes against each other.
//! The one path that decides whether a configuration can run; errors name the dotted key.

use super::{Config, ConfigError};
use crate::transport::WaitMode;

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
        if let Err(why) = crate::transport::cleanup::check_prefix(p) {
            return Err(invalid("global.prefix", format!("`{p}`: {why}")));
        }
        let s = &self.stream;
        range("stream.accel_rate_hz", s.accel_rate_hz, 1.0, 50_000.0, "Hz")?;
        range("stream.buffer_s", s.buffer_s, 0.01, 10.0, "s")?;
        range("stream.stale_after_s", s.stale_after_s, 0.01, 60.0, "s")?;
        range("stream.sweep_period_s", s.sweep_period_s, 0.05, 60.0, "s")?;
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
        range("supervisor.hung_after_s", v.hung_after_s, 0.5, 600.0, "s")?;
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
        if let Some(f) = &self.fleet {
            f.validate()?;
        }
        self.start_order()?;
        Ok(())
    }
}
