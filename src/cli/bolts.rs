//! Bolt subcommands: `simulate bolts`, `classify`, `calibrate` (in [`calibrate`]), `eval bolts`
//! (in [`eval`]).
//!
//! Arguments, library calls and output only: sweeps are read and written by
//! [`crate::formats::sweep_csv`], the science is in `impedance`, `bolts` and `sim::bolts`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use crate::bolts::{BoltClassifier, ClassifierConfig};
use crate::formats::sweep_csv::{read_sweep_csv, write_sweep_csv};
use crate::impedance::{EstimatorConfig, MAX_SWEEP_POINTS, Method};
use crate::sim::bolts::campaign::CalibrationCampaign;
use crate::sim::bolts::{SweepSettings, WasherConfig};

mod calibrate;
mod eval;

pub use crate::sim::bolts::eval::markdown::describe_calibration;
pub use calibrate::{CalibrateArgs, load_calibration};
pub use eval::EvalBoltsArgs;

/// Estimator choice on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Rational-fraction polynomial on complex admittance (primary).
    Rfp,
    /// Exact half-power on the baseline-removed conductance.
    HalfPower,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Rfp => Method::Rfp,
            MethodArg::HalfPower => Method::HalfPower,
        }
    }
}

/// `hubwatch simulate bolts`
#[derive(Debug, Args)]
pub struct SimulateBoltsArgs {
    /// Torques to simulate, ft-lb, comma separated (the paper: 0,1,5,10,15,20).
    #[arg(long, value_delimiter = ',', default_value = "0,1,5,10,15,20")]
    pub torques: Vec<f64>,
    /// Number of washers (each with its own drawn scatter; the paper used 7).
    #[arg(long, default_value_t = 7)]
    pub washers: u32,
    /// Sweeps per washer and torque.
    #[arg(long, default_value_t = 1)]
    pub repeats: u32,
    /// Population and noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sweep points (401–1601).
    #[arg(long, default_value_t = 801)]
    pub points: usize,
    /// Sweep start, Hz.
    #[arg(long, default_value_t = 40e3)]
    pub f_start_hz: f64,
    /// Sweep stop, Hz.
    #[arg(long, default_value_t = 60e3)]
    pub f_stop_hz: f64,
    /// Measurement noise, std of Re and Im relative to |Z| (0.002 = 0.2 %).
    #[arg(long, default_value_t = 0.002)]
    pub noise_rel: f64,
    /// Washer-to-washer damping scatter, 1σ fraction (0.04 = 4 %).
    #[arg(long, default_value_t = 0.04)]
    pub scatter: f64,
    /// Patch temperatures, °C, comma separated: every torque at each (default: 20 °C only,
    /// and no `temperature_c` metadata).
    #[arg(long = "temperatures", value_delimiter = ',')]
    pub temperatures_c: Vec<f64>,
    /// Output directory (created).
    #[arg(long)]
    pub out: PathBuf,
}

impl SimulateBoltsArgs {
    fn washer(&self) -> WasherConfig {
        WasherConfig {
            damping_scatter: self.scatter,
            noise_rel: self.noise_rel,
            sweep: SweepSettings {
                f_start_hz: self.f_start_hz,
                f_stop_hz: self.f_stop_hz,
                n_points: self.points,
                ..SweepSettings::default()
            },
            ..WasherConfig::default()
        }
    }

    /// Runs the command.
    ///
    /// # Errors
    /// Bad settings, or when a file cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if !(2..=MAX_SWEEP_POINTS).contains(&self.points) {
            bail!("--points {} outside 2-{MAX_SWEEP_POINTS}", self.points);
        }
        if self.torques.iter().any(|t| !t.is_finite() || *t < 0.0) {
            bail!("--torques must be finite and non-negative");
        }
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("creating {}", self.out.display()))?;
        let camp = CalibrationCampaign {
            washer: self.washer(),
            seed: self.seed,
            torques_ftlb: self.torques.clone(),
            washers: self.washers,
            repeats: self.repeats,
            temperatures_c: self.temperatures_c.clone(),
        };
        let mut n = 0u64;
        let mut err: Option<anyhow::Error> = None;
        let mut text = String::new();
        camp.run(|s| {
            if err.is_some() {
                return;
            }
            text.clear();
            let mut meta = vec![
                ("bolt_id", s.washer_index.to_string()),
                ("seq", n.to_string()),
                ("washer", s.washer_index.to_string()),
                ("repeat", s.repeat.to_string()),
                ("seed", self.seed.to_string()),
                ("torque_ftlb", s.torque_ftlb.to_string()),
                ("true_damping_ratio", s.true_damping_ratio.to_string()),
                ("excitation_v", camp.washer.sweep.excitation_v.to_string()),
                ("damping_scatter", self.scatter.to_string()),
                ("noise_rel", self.noise_rel.to_string()),
            ];
            let mut name = format!("w{:02}_t{}", s.washer_index, s.torque_ftlb);
            if !camp.temperatures_c.is_empty() {
                meta.push(("temperature_c", s.temperature_c.to_string()));
                name.push_str(&format!("_c{}", s.temperature_c));
            }
            write_sweep_csv(&mut text, &meta, s.sweep);
            let name = format!("{name}_r{}.csv", s.repeat);
            let path = self.out.join(name);
            if let Err(e) = std::fs::write(&path, &text) {
                err = Some(anyhow::Error::new(e).context(format!("writing {}", path.display())));
            }
            n += 1;
        })?;
        if let Some(e) = err {
            return Err(e);
        }
        writeln!(
            out,
            "wrote {n} sweeps ({} washers x {} torques x {} repeats, seed {}, scatter {} %, noise {} %) to {}",
            self.washers,
            self.torques.len(),
            self.repeats,
            self.seed,
            100.0 * self.scatter,
            100.0 * self.noise_rel,
            self.out.display()
        )?;
        Ok(())
    }
}

/// `hubwatch classify`
#[derive(Debug, Args)]
pub struct ClassifyArgs {
    /// Calibration file (default: the shipped calibration/default.toml).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Damping estimator.
    #[arg(long, value_enum, default_value_t = MethodArg::Rfp)]
    pub method: MethodArg,
    /// Red below this torque, ft-lb.
    #[arg(long, default_value_t = 6.0)]
    pub red_below_ftlb: f64,
    /// Green above this torque, ft-lb.
    #[arg(long, default_value_t = 14.0)]
    pub green_above_ftlb: f64,
    /// Sweep CSV files.
    #[arg(required = true)]
    pub sweeps: Vec<PathBuf>,
}

impl ClassifyArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Unreadable calibration or sweep files, bad CSV (file and line named), bad thresholds.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        for p in &self.sweeps {
            crate::formats::sniff::expect_csv(p, crate::formats::sniff::FileKind::SweepCsv)
                .map_err(|e| anyhow::anyhow!("classify: {e}"))?;
        }
        let cal = load_calibration(self.calibration.as_deref())?;
        let cfg = ClassifierConfig {
            thresholds: crate::bolts::Thresholds {
                red_below_ftlb: self.red_below_ftlb,
                green_above_ftlb: self.green_above_ftlb,
            },
            estimator: EstimatorConfig {
                method: self.method.into(),
                ..EstimatorConfig::default()
            },
            max_bolts: 4096,
            ..ClassifierConfig::default()
        };
        let mut clf = BoltClassifier::new(cfg, cal)?;
        writeln!(
            out,
            "{:<28} {:>5} {:>8} {:>8} {:>7} {:>15} {:>9} {:>6}  reason",
            "file", "bolt", "status", "nominal", "T ft-lb", "interval", "zeta %", "DI"
        )?;
        for p in &self.sweeps {
            let f = read_sweep_csv(p)?;
            let bolt_id = f.meta("bolt_id").and_then(|v| v.parse().ok()).unwrap_or(0);
            let r = clf.classify(bolt_id, f.sweep.freq_hz(), f.sweep.z_ohm());
            let name = p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            let reason = r
                .invalid
                .map_or_else(|| "ok".to_string(), |e| e.to_string());
            writeln!(
                out,
                "{:<28} {:>5} {:>8} {:>8} {:>7.2} {:>7.2}-{:<7.2} {:>9.4} {:>6.3}  {}{}",
                name,
                bolt_id,
                r.status.to_string(),
                r.nominal.to_string(),
                r.torque_ftlb,
                r.torque_lo_ftlb,
                r.torque_hi_ftlb,
                100.0 * r.damping_ratio,
                r.damage_index,
                reason,
                if r.extrapolated {
                    " (extrapolated)"
                } else {
                    ""
                }
            )?;
        }
        Ok(())
    }
}
