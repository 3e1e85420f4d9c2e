//! `hubwatch model` (report, `--convergence`, `--json`) and `hubwatch model calibrate`:
//! prints [`ModelReport`] and [`ConvergenceTable`].

use std::io::Write;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use crate::kalman::report::ModelReport;
use crate::kalman::{TipFilterConfig, gdm};
use crate::model::analytic::ConvergenceTable;
use crate::model::{ModelSpec, Preset};

/// `hubwatch model`
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ModelArgs {
    /// Model updating instead of a report.
    #[command(subcommand)]
    pub action: Option<ModelAction>,
    /// Preset: lab-beam, blade-1m, blade-1m-tip, smd-2dof.
    #[arg(long, default_value = "blade-1m-tip")]
    pub preset: Preset,
    /// Sample rate of the discrete model, Hz (1 – 50 000).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Override the preset's element count.
    #[arg(long)]
    pub elements: Option<usize>,
    /// Keep only the first k modes.
    #[arg(long)]
    pub modes: Option<usize>,
    /// Accelerometer noise σ per sample at --rate-hz for the gain, m/s² (converted to a
    /// density over the Nyquist band).
    #[arg(long, default_value_t = 0.6)]
    pub sigma_v_mps2: f64,
    /// The unknown force's one-sided white PSD, N²/Hz (2e-3: σ_u = 1 N at 1 kHz).
    #[arg(long, default_value_t = 2e-3)]
    pub force_psd_n2_per_hz: f64,
    /// The force statistics the DM-AKF's σ is stated for: stationary σ, N (`[tip]
    /// force_sigma_n`).
    #[arg(long, default_value_t = 0.707)]
    pub force_sigma_n: f64,
    /// ... and the corner of its spectrum, Hz (`[tip] force_bandwidth_hz`).
    #[arg(long, default_value_t = 50.0)]
    pub force_bandwidth_hz: f64,
    /// Print matrices and gains as JSON.
    #[arg(long)]
    pub json: bool,
    /// Print the FE convergence table (N = 1, 2, 3, 5, 10, 20 by modes 1–4) instead.
    #[arg(long)]
    pub convergence: bool,
}

/// `hubwatch model <action>`
#[derive(Debug, Subcommand)]
pub enum ModelAction {
    /// Fit E so the first natural frequency matches a measured one.
    Calibrate(CalibrateArgs),
}

/// `hubwatch model calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Preset to update (beams only).
    #[arg(long, default_value = "blade-1m")]
    pub preset: Preset,
    /// Measured first natural frequency, Hz.
    #[arg(long)]
    pub f1_hz: f64,
}

impl ModelArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Invalid presets, rates or noise levels; DARE failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if let Some(ModelAction::Calibrate(c)) = &self.action {
            return c.run(out);
        }
        if self.convergence {
            return print_convergence(out, &ConvergenceTable::blade()?);
        }
        let mut config = TipFilterConfig {
            preset: self.preset,
            rate_hz: self.rate_hz,
            n_elements: self.elements,
            modes: self.modes,
            force_psd_n2_per_hz: self.force_psd_n2_per_hz,
            force_sigma_n: self.force_sigma_n,
            force_bandwidth_hz: self.force_bandwidth_hz,
            ..TipFilterConfig::default()
        };
        config.set_sensor_sigma(self.sigma_v_mps2);
        config.validate().context("the model's settings")?;
        let report = ModelReport::new(&config).context("building the model and its filter")?;
        if self.json {
            serde_json::to_writer_pretty(&mut *out, &report)?;
            writeln!(out)?;
            return Ok(());
        }
        print_report(out, &report, self)
    }
}

fn print_convergence(out: &mut dyn Write, table: &ConvergenceTable) -> anyhow::Result<()> {
    writeln!(
        out,
        "FE relative frequency error (f_FE/f_exact - 1), uniform blade, consistent mass"
    )?;
    writeln!(out, "| N | mode 1 | mode 2 | mode 3 | mode 4 |")?;
    writeln!(out, "|---|---|---|---|---|")?;
    for (n, e) in &table.rows {
        let cells: Vec<String> = e
            .iter()
            .map(|v| {
                if v.is_nan() {
                    "–".into()
                } else {
                    format!("{v:.3e}")
                }
            })
            .collect();
        writeln!(out, "| {n} | {} |", cells.join(" | "))?;
    }
    let orders: Vec<String> = table
        .observed_order(3)
        .iter()
        .map(|p| format!("{p:.2}"))
        .collect();
    writeln!(
        out,
        "observed order p = log2(e_N / e_2N) for N = 5 → 10: {}",
        orders.join(", ")
    )?;
    Ok(())
}

fn print_report(out: &mut dyn Write, report: &ModelReport, args: &ModelArgs) -> anyhow::Result<()> {
    writeln!(
        out,
        "preset {}: {} states at {} Hz",
        report.preset, report.n_states, report.rate_hz
    )?;
    let analytic = report.analytic_freq_hz;
    writeln!(
        out,
        "natural frequencies, Hz (FE{}):",
        if analytic.is_some() {
            " / Euler–Bernoulli"
        } else {
            ""
        }
    )?;
    for (i, f) in report.freq_hz.iter().enumerate() {
        match analytic.as_ref().and_then(|a| a.get(i)) {
            Some(a) => writeln!(
                out,
                "  mode {:2}: {f:10.4} / {a:10.4}  ({:+.2e})",
                i + 1,
                f / a - 1.0
            )?,
            None => writeln!(out, "  mode {:2}: {f:10.4}", i + 1)?,
        }
    }
    writeln!(
        out,
        "feedthrough D = {:.4} (m/s²)/N",
        report.feedthrough_mps2_per_n
    )?;
    writeln!(
        out,
        "DARE residual: {:.2e} balanced, {:.2e} raw{} ({} doubling steps)",
        report.dare_residual_balanced,
        report.dare_residual_raw,
        report
            .dare_residual_modal
            .map_or(String::new(), |r| format!(", {r:.2e} modal")),
        report.dare_iterations
    )?;
    if let Some(s) = report.sskf_sigma_m {
        writeln!(
            out,
            "SSKF deflection σ = {:.3e} m (force PSD {} N²/Hz: σ_u = {:.4} N per sample; σ_v = {} m/s²)",
            s,
            args.force_psd_n2_per_hz,
            crate::kalman::config::rate_free::sigma_u_n(args.force_psd_n2_per_hz, args.rate_hz),
            args.sigma_v_mps2
        )?;
    }
    if let Some(d) = report.dm_akf {
        writeln!(
            out,
            "DM-AKF deflection σ = {:.3e} m (its gain's error σ with a Gauss–Markov force of σ_F {} N to {} Hz; its walk model's P⁺ gives {:.3e} m); memory {:.3} s; DARE residual {:.2e}",
            d.sigma_m, d.force.0, d.force.1, d.walk_model_sigma_m, d.memory_s, d.dare_residual
        )?;
    }
    if let Some(why) = &report.dm_akf_refused {
        writeln!(out, "DM-AKF: not designed for this model: {why}")?;
    }
    let gain: Vec<String> = report
        .sskf_gain
        .iter()
        .map(|k| format!("{k:.3e}"))
        .collect();
    writeln!(out, "SSKF gain K = [{}]", gain.join(", "))?;
    match report.max_zero_radius {
        Some(z) if z <= 1.0 + gdm::ZERO_RADIUS_TOL => writeln!(
            out,
            "invariant zeros: max |z| = {z:.6} (GDM inversion allowed)"
        )?,
        Some(z) => writeln!(
            out,
            "invariant zeros: max |z| = {z:.4} > 1: non-minimum-phase, GDM refused"
        )?,
        None => writeln!(out, "no feedthrough: GDM not applicable")?,
    }
    Ok(())
}

impl CalibrateArgs {
    /// Runs `model calibrate`.
    ///
    /// # Errors
    /// Non-beam presets, non-positive frequencies.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let spec = self.preset.spec();
        let cal = spec.calibrated_to_f1(self.f1_hz).context("calibrating E")?;
        let (ModelSpec::Beam(b0), ModelSpec::Beam(b1)) = (&spec, &cal) else {
            bail!("not a beam preset")
        };
        let f_before = spec.freq_hz()?;
        let f_after = cal.freq_hz()?;
        writeln!(
            out,
            "preset {}: f1 {:.4} Hz with E = {:.4} GPa",
            self.preset,
            f_before[0],
            b0.e_pa / 1e9
        )?;
        writeln!(
            out,
            "calibrated E = {:.4} GPa ({:+.2} %), f1 = {:.6} Hz (target {} Hz), f2 = {:.4} Hz",
            b1.e_pa / 1e9,
            100.0 * (b1.e_pa / b0.e_pa - 1.0),
            f_after[0],
            self.f1_hz,
            f_after[1]
        )?;
        writeln!(out, "use it with: [tip] calibrate_f1_hz = {}", self.f1_hz)?;
        Ok(())
    }
}
