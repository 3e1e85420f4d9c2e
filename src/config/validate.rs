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

/// Largest torque anywhere in the scenario, ft·lbf (the paper's washers go to 25).
const MAX_TORQUE_FTLB: f64 = 200.0;
/// Longest simulated run, s (a year).
const MAX_SIM_S: f64 = 3.2e7;
/// Longest noise-free pre-run of the truth beam (`sim.tip.rms_window_s`), s.
const MAX_RMS_WINDOW_S: f64 = 60.0;
/// Largest mesh of the truth beam: its matrices are (2·elements)² (the filter's bound too).
const MAX_TRUTH_ELEMENTS: usize = 200;

impl Config {
    /// `[sim]`: sizes that allocate or loop are bounded; times, torques and ramps finite and
    /// non-negative; the sweep within the contract's sizes.
    fn validate_sim(&self) -> Result<(), ConfigError> {
        let t = &self.sim.tip;
        range("sim.tip.seconds", t.seconds, 1e-3, MAX_SIM_S, "s")?;
        if let Some(n) = t.truth_elements {
            let max = MAX_TRUTH_ELEMENTS as f64;
            range("sim.tip.truth_elements", n as f64, 1.0, max, "")?;
        }
        let window = t.rms_window_s.unwrap_or(t.seconds);
        range(
            "sim.tip.rms_window_s",
            window,
            0.0,
            MAX_RMS_WINDOW_S,
            "s (unset: sim.tip.seconds)",
        )?;
        range("sim.tip.noise_pct", t.noise_pct, 0.0, 1000.0, "%")?;
        if let Some(s) = t.noise_sigma_mps2 {
            range("sim.tip.noise_sigma_mps2", s, 0.0, 1e3, "m/s²")?;
        }
        let b = &self.sim.bolts;
        range("sim.bolts.duration_s", b.duration_s, 0.1, MAX_SIM_S, "s")?;
        range(
            "sim.bolts.initial_torque_ftlb",
            b.initial_torque_ftlb,
            0.0,
            MAX_TORQUE_FTLB,
            "ft-lb",
        )?;
        for (i, e) in b.events.iter().enumerate() {
            let k = |f: &str| format!("sim.bolts.events[{i}].{f}");
            range(&k("t_start_s"), e.t_start_s, 0.0, MAX_SIM_S, "s")?;
            range(&k("ramp_s"), e.ramp_s, 0.0, MAX_SIM_S, "s")?;
            range(
                &k("torque_ftlb"),
                e.torque_ftlb,
                0.0,
                MAX_TORQUE_FTLB,
                "ft-lb",
            )?;
        }
        let w = &b.washer.sweep;
        let (lo, hi) = (
            crate::impedance::MIN_SWEEP_POINTS as f64,
            crate::contract::service::MAX_SWEEP_POINTS as f64,
        );
        let k = "sim.bolts.washer.sweep";
        range(&format!("{k}.n_points"), w.n_points as f64, lo, hi, "")?;
        range(&format!("{k}.f_start_hz"), w.f_start_hz, 1.0, 1e8, "Hz")?;
        range(&format!("{k}.f_stop_hz"), w.f_stop_hz, 1.0, 1e8, "Hz")?;
        if w.f_stop_hz <= w.f_start_hz {
            return Err(invalid(
                format!("{k}.f_stop_hz"),
                format!(
                    "{} Hz is not above f_start_hz = {} Hz",
                    w.f_stop_hz, w.f_start_hz
                ),
            ));
        }
        range(&format!("{k}.excitation_v"), w.excitation_v, 1e-3, 1e3, "V")
    }

    /// `[tip]`: the noise model's magnitudes within physical bounds (σ_v = 1e308 designs a
    /// filter that ignores every sample).
    fn validate_tip(&self) -> Result<(), ConfigError> {
        let t = &self.tip;
        if let Some((key, why)) = t.per_sample_key() {
            return Err(ConfigError::Invalid {
                key: format!("tip.{key}"),
                why,
            });
        }
        range(
            "tip.force_psd_n2_per_hz",
            t.force_psd_n2_per_hz,
            1e-12,
            1e6,
            "N²/Hz",
        )?;
        range(
            "tip.accel_noise_mps2_per_rthz",
            t.accel_noise_mps2_per_rthz,
            1e-9,
            1e2,
            "m/s²/√Hz",
        )?;
        range(
            "tip.force_walk_n_per_rts",
            t.force_walk_n_per_rts,
            1e-9,
            1e9,
            "N/√s",
        )?;
        range(
            "tip.dummy_sigma_m_rts",
            t.dummy_sigma_m_rts,
            1e-12,
            1e3,
            "m·√s",
        )?;
        range("tip.force_sigma_n", t.force_sigma_n, 1e-9, 1e6, "N")?;
        range(
            "tip.force_bandwidth_hz",
            t.force_bandwidth_hz,
            1e-3,
            2.5e4,
            "Hz",
        )?;
        range("tip.force_adapt_s", t.force_adapt_s, 1e-4, 1e4, "s")?;
        range("tip.model_error_ratio", t.model_error_ratio, 0.0, 10.0, "")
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
        self.validate_sim()?;
        self.validate_tip()?;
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
            if pc.after.iter().any(|d| d == name) {
                return Err(invalid(
                    format!("process.{name}.after"),
                    "names the process itself",
                ));
            }
            if let Some(super::CpuChoice::Index(cpu)) = pc.cpu {
                let n = super::host_cpu_count();
                if cpu >= n {
                    return Err(invalid(
                        format!("process.{name}.cpu"),
                        format!("CPU {cpu} does not exist: this host has CPUs 0–{}", n - 1),
                    ));
                }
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
        self.foxglove.validate()?;
        self.start_order()?;
        Ok(())
    }
}
