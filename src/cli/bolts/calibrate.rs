//! `hubwatch calibrate`: fit a calibration from a directory of sweep CSVs (or a simulated
//! campaign), optionally with an install-time reference per washer, and load calibrations.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use crate::bolts::{Calibration, CalibrationSample, FitOptions, InstallSweep};
use crate::formats::sweep_csv::read_sweep_csv;
use crate::impedance::{DampingEstimate, DampingEstimator, EstimatorConfig, InvalidReason};

use super::{MethodArg, describe_calibration};
fn csv_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    v.sort();
    Ok(v)
}

/// `hubwatch calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Directory of sweep CSVs with `# torque_ftlb = …` metadata.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Calibration file to write (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Damping estimator.
    #[arg(long, value_enum, default_value_t = MethodArg::Rfp)]
    pub method: MethodArg,
    /// Bolts at or below this torque are loose: excluded from the line (the paper), ft-lb.
    #[arg(long, default_value_t = 1.0)]
    pub loose_max_ftlb: f64,
    /// Band half-width in residual standard deviations.
    #[arg(long, default_value_t = 2.5)]
    pub band_sigmas: f64,
    /// Widen inverse intervals by √(1 + 1/n + (T̂ − T̄)²/S_TT).
    #[arg(long)]
    pub widen: bool,
    /// Lab campaign: also measure the residual a per-washer install reference at this
    /// torque leaves (one of the calibration torques; the band of referenced bolts).
    #[arg(long)]
    pub reference_torque: Option<f64>,
    /// Lab campaign at several temperatures: fit the capacitance terms c1·x + c2·x·T.
    #[arg(long)]
    pub compensate_temperature: bool,
    /// Install: `--in` holds one (or more) sweeps per bolt at a known torque (`bolt_id`,
    /// `torque_ftlb` metadata); writes `--calibration` plus a per-bolt correction.
    #[arg(long)]
    pub reference: bool,
    /// The lab calibration the install references extend (default: the shipped one).
    #[arg(long, requires = "reference")]
    pub calibration: Option<PathBuf>,
}

/// One estimated sweep file: (path, torque, bolt or washer id, estimate or why not).
type Estimated = (PathBuf, f64, u32, Result<DampingEstimate, InvalidReason>);

/// Reads and estimates every sweep in `files`; the first file's simulator metadata is
/// described in the returned text.
fn estimate_files(
    files: &[PathBuf],
    est: &mut DampingEstimator,
) -> anyhow::Result<(Vec<Estimated>, String)> {
    let mut origin = String::from("no simulator metadata");
    let mut v = Vec::with_capacity(files.len());
    for (i, p) in files.iter().enumerate() {
        let f = read_sweep_csv(p)?;
        if i == 0 && f.meta("seed").is_some() {
            let m = |k| f.meta(k).unwrap_or("?");
            origin = format!(
                "simulated, seed {}, damping scatter {}, noise {}",
                m("seed"),
                m("damping_scatter"),
                m("noise_rel")
            );
        }
        let t: f64 = f
            .meta("torque_ftlb")
            .with_context(|| format!("{}: no `# torque_ftlb = …` line", p.display()))?
            .parse()
            .with_context(|| format!("{}: bad torque_ftlb", p.display()))?;
        let id = ["washer", "bolt_id"]
            .iter()
            .find_map(|k| f.meta(k).and_then(|v| v.parse().ok()))
            .unwrap_or(0);
        v.push((
            p.clone(),
            t,
            id,
            est.estimate(f.sweep.freq_hz(), f.sweep.z_ohm()),
        ));
    }
    Ok((v, origin))
}

impl CalibrateArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Unreadable or bad CSV (file and line named), a missing `torque_ftlb`, or a failed fit.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let files = csv_files(&self.input)?;
        if files.is_empty() {
            bail!("no .csv files in {}", self.input.display());
        }
        let mut est = DampingEstimator::new(EstimatorConfig {
            method: self.method.into(),
            ..EstimatorConfig::default()
        });
        let (estimates, sweep_origin) = estimate_files(&files, &mut est)?;
        let mut samples = Vec::new();
        let mut invalid = 0usize;
        for (p, t, id, e) in &estimates {
            match e {
                Ok(e) => samples.push(CalibrationSample::from_estimate(*t, *id, e)),
                Err(e) => {
                    invalid += 1;
                    writeln!(out, "skipped {}: {e}", p.display())?;
                }
            }
        }
        if self.reference {
            return self.write_references(&samples, out);
        }
        let opt = FitOptions {
            loose_max_ftlb: self.loose_max_ftlb,
            band_sigmas: self.band_sigmas,
            widen_prediction: self.widen,
            reference_torque_ftlb: self.reference_torque,
            compensate_temperature: self.compensate_temperature,
            ..FitOptions::default()
        };
        let cal = Calibration::fit(&samples, opt).context("fitting the calibration")?;
        let method = match self.method {
            MethodArg::Rfp => "rfp",
            MethodArg::HalfPower => "half-power",
        };
        let mut extra = String::new();
        if let Some(t) = self.reference_torque {
            extra.push_str(&format!(" --reference-torque {t}"));
        }
        if self.compensate_temperature {
            extra.push_str(" --compensate-temperature");
        }
        let mut text = format!(
            "# hubwatch bolt calibration: damping ratio = a + b * torque (ft-lb), fitted by\n\
             # `hubwatch calibrate --in {}{extra} --method {method}` on {} sweeps ({} invalid skipped);\n\
             # sweeps: {}.\n",
            self.input.display(),
            files.len(),
            invalid,
            sweep_origin
        );
        text.push_str(&cal.to_toml().context("serialising the calibration")?);
        std::fs::write(&self.out, text)
            .with_context(|| format!("writing {}", self.out.display()))?;
        writeln!(out, "{}", describe_calibration(&cal))?;
        writeln!(out, "wrote {}", self.out.display())?;
        Ok(())
    }

    /// `--reference`: the lab calibration plus one factor per bolt of `samples`.
    fn write_references(
        &self,
        samples: &[CalibrationSample],
        out: &mut dyn Write,
    ) -> anyhow::Result<()> {
        let base = load_calibration(self.calibration.as_deref())?;
        let install: Vec<InstallSweep> = samples
            .iter()
            .map(|s| InstallSweep {
                bolt_id: s.washer,
                torque_ftlb: s.torque_ftlb,
                damping_ratio: s.damping_ratio,
                c0_f: s.c0_f,
            })
            .collect();
        let cal = base
            .with_references(&install)
            .context("install references")?;
        let lab = self.calibration.as_ref().map_or_else(
            || "calibration/default.toml".to_string(),
            |p| p.display().to_string(),
        );
        let mut text = format!(
            "# hubwatch bolt calibration {lab} with install references of {} bolts, made by\n\
             # `hubwatch calibrate --reference --in {}`; factor = expected / measured damping.\n",
            cal.references.len(),
            self.input.display()
        );
        text.push_str(&cal.to_toml().context("serialising the calibration")?);
        std::fs::write(&self.out, text)
            .with_context(|| format!("writing {}", self.out.display()))?;
        for r in &cal.references {
            writeln!(
                out,
                "bolt {}: {:.4} % at {} ft-lb, factor {:.4}",
                r.bolt_id,
                100.0 * r.damping_ratio,
                r.torque_ftlb,
                r.factor
            )?;
        }
        writeln!(out, "wrote {}", self.out.display())?;
        Ok(())
    }
}

/// Loads a calibration file, or the shipped default when `path` is `None`.
///
/// # Errors
/// Unreadable or invalid file.
pub fn load_calibration(path: Option<&Path>) -> anyhow::Result<Calibration> {
    match path {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Calibration::from_toml(&text).with_context(|| format!("parsing {}", p.display()))
        }
        None => Calibration::default_shipped().context("the shipped calibration/default.toml"),
    }
}
