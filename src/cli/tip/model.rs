//! `hubwatch model` (report, `--convergence`, `--json`) and `hubwatch model calibrate`.

use std::io::Write;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use serde::Serialize;

use crate::kalman::{FilterModel, Sskf, TipFilterConfig, build_from_model, gdm};
use crate::model::{Mismatch, ModelSpec, Preset};

/// Euler–Bernoulli clamped-free roots β_nL of cos βL cosh βL + 1 = 0 (SCIENCE §5).
const BETA_L: [f64; 4] = [
    1.875104068711961,
    4.694091132974175,
    7.854757438237613,
    10.995540734875467,
];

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
    /// Accelerometer noise σ for the gain, m/s².
    #[arg(long, default_value_t = 0.6)]
    pub sigma_v_mps2: f64,
    /// Assumed RMS of the unknown force, N.
    #[arg(long, default_value_t = 1.0)]
    pub sigma_u_n: f64,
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

#[derive(Serialize)]
struct ModelReport {
    preset: String,
    rate_hz: f64,
    n_states: usize,
    freq_hz: Vec<f64>,
    feedthrough_mps2_per_n: f64,
    a_d: Vec<Vec<f64>>,
    b_d: Vec<f64>,
    c: Vec<f64>,
    d_row: Vec<f64>,
    sskf_gain: Vec<f64>,
    sskf_sigma_m: Option<f64>,
    dare_residual_balanced: f64,
    dare_residual_raw: f64,
    dare_residual_modal: Option<f64>,
    max_zero_radius: Option<f64>,
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// Analytic Euler–Bernoulli frequencies of a uniform beam spec, Hz (modes 1–4).
fn analytic_freq_hz(spec: &ModelSpec) -> Option<Vec<f64>> {
    let ModelSpec::Beam(b) = spec else {
        return None;
    };
    if b.tip_thickness_ratio != 1.0 {
        return None;
    }
    let (ei, rho_a) =
        crate::model::beam::rectangular_section(b.e_pa, b.rho_kgpm3, b.width_m, b.thickness_m);
    let scale = (ei / (rho_a * b.length_m.powi(4))).sqrt() / std::f64::consts::TAU;
    Some(BETA_L.iter().map(|bl| bl * bl * scale).collect())
}

/// FE relative frequency errors for N = 1, 2, 3, 5, 10, 20 (rows) by modes 1–4 (columns).
pub(crate) fn convergence_table() -> anyhow::Result<Vec<(usize, [f64; 4])>> {
    let base = Preset::Blade1m.spec();
    let exact = analytic_freq_hz(&base).context("blade preset is uniform")?;
    let mut table = Vec::new();
    for n in [1usize, 2, 3, 5, 10, 20] {
        let f = base.perturbed(&Mismatch::default(), Some(n)).freq_hz()?;
        let mut e = [f64::NAN; 4];
        for (i, ex) in exact.iter().enumerate() {
            if let Some(fi) = f.get(i) {
                e[i] = fi / ex - 1.0;
            }
        }
        table.push((n, e));
    }
    Ok(table)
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
            writeln!(
                out,
                "FE relative frequency error (f_FE/f_exact - 1), uniform blade, consistent mass"
            )?;
            writeln!(out, "| N | mode 1 | mode 2 | mode 3 | mode 4 |")?;
            writeln!(out, "|---|---|---|---|---|")?;
            let table = convergence_table()?;
            for (n, e) in &table {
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
            writeln!(
                out,
                "observed order p = log2(e_N / e_2N) for N = 5 → 10: {}",
                {
                    let orders: Vec<String> = (0..4)
                        .map(|m| format!("{:.2}", (table[3].1[m] / table[4].1[m]).log2()))
                        .collect();
                    orders.join(", ")
                }
            )?;
            return Ok(());
        }
        let config = TipFilterConfig {
            preset: self.preset,
            rate_hz: self.rate_hz,
            n_elements: self.elements,
            modes: self.modes,
            sigma_u_n: self.sigma_u_n,
            sigma_v_mps2: self.sigma_v_mps2,
            ..TipFilterConfig::default()
        };
        let model = FilterModel::new(&config).context("building the model")?;
        let sskf = Sskf::new(&model).context("designing the steady-state filter")?;
        let sol = sskf.design();
        let zero = gdm::max_zero_radius(&model).ok();
        let sigma = {
            let mut f = build_from_model(&config, &model)?;
            f.step(0.0).ok().map(|e| e.sigma_m)
        };
        let report = ModelReport {
            preset: self.preset.to_string(),
            rate_hz: self.rate_hz,
            n_states: model.n_states(),
            freq_hz: model.freq_hz.clone(),
            feedthrough_mps2_per_n: model.dm.d,
            a_d: rows(&model.dm.a),
            b_d: model.dm.b.iter().copied().collect(),
            c: model.dm.c.iter().copied().collect(),
            d_row: model.dm.d_row.iter().copied().collect(),
            sskf_gain: sol.k.iter().copied().collect(),
            sskf_sigma_m: sigma,
            dare_residual_balanced: sol.residual_balanced,
            dare_residual_raw: sol.residual_raw,
            dare_residual_modal: sol.residual_modal,
            max_zero_radius: zero,
        };
        if self.json {
            serde_json::to_writer_pretty(&mut *out, &report)?;
            writeln!(out)?;
            return Ok(());
        }
        let spec = crate::kalman::design::model_spec(&config)?;
        writeln!(
            out,
            "preset {}: {} states at {} Hz",
            report.preset, report.n_states, report.rate_hz
        )?;
        let analytic = analytic_freq_hz(&spec);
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
            sol.residual_balanced,
            sol.residual_raw,
            sol.residual_modal
                .map_or(String::new(), |r| format!(", {r:.2e} modal")),
            sol.iterations
        )?;
        if let Some(s) = sigma {
            writeln!(
                out,
                "SSKF deflection σ = {:.3e} m (σ_u = {} N, σ_v = {} m/s²)",
                s, self.sigma_u_n, self.sigma_v_mps2
            )?;
        }
        let gain: Vec<String> = report
            .sskf_gain
            .iter()
            .map(|k| format!("{k:.3e}"))
            .collect();
        writeln!(out, "SSKF gain K = [{}]", gain.join(", "))?;
        match zero {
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
