//! Tip-deflection subcommands: `model` (and `model calibrate`), `simulate tip`, `estimate`,
//! `eval tip`. The science is in [`crate::model`], [`crate::kalman`] and [`crate::sim`];
//! this file parses arguments, does file I/O and timing, and prints reports.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use serde::Serialize;

use crate::kalman::{FilterKind, FilterModel, Sskf, TipFilterConfig, build_from_model, gdm};
use crate::model::{Mismatch, ModelSpec, Preset};
use crate::sim::tip::{ExcitationKind, Hold, TipSimConfig, TruthRecord, simulate};

mod eval;
mod plots;

pub use eval::EvalTipArgs;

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
    #[arg(long, default_value_t = 2.0)]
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

/// `hubwatch simulate tip`
#[derive(Debug, Args)]
pub struct SimulateTipArgs {
    /// Preset the truth is derived from.
    #[arg(long, default_value = "blade-1m-tip")]
    pub preset: Preset,
    /// Excitation: chirp, sine, impulses, random.
    #[arg(long, default_value = "chirp")]
    pub excitation: ExcitationKind,
    /// Sample rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Run length, s.
    #[arg(long, default_value_t = 40.0)]
    pub seconds: f64,
    /// RNG seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Channel index (independent random streams).
    #[arg(long, default_value_t = 0)]
    pub channel: u64,
    /// Sensor noise, % of the RMS true acceleration.
    #[arg(long, default_value_t = 5.0)]
    pub noise_pct: f64,
    /// Absolute sensor noise σ, m/s² (overrides --noise-pct).
    #[arg(long)]
    pub noise_sigma_mps2: Option<f64>,
    /// Element count of the true beam (default: the preset's).
    #[arg(long)]
    pub truth_elements: Option<usize>,
    /// Young's modulus mismatch of the truth, %.
    #[arg(long, default_value_t = 0.0)]
    pub mismatch_e_pct: f64,
    /// Mass (density) mismatch, %.
    #[arg(long, default_value_t = 0.0)]
    pub mismatch_mass_pct: f64,
    /// Damping-ratio mismatch, %.
    #[arg(long, default_value_t = 0.0)]
    pub mismatch_damping_pct: f64,
    /// Accelerometer-position mismatch, % of its distance from the root.
    #[arg(long, default_value_t = 0.0)]
    pub mismatch_accel_pos_pct: f64,
    /// Exact sub-steps per sample.
    #[arg(long, default_value_t = 1)]
    pub oversample: usize,
    /// Force interpolation between sub-steps: zoh or foh.
    #[arg(long, default_value = "zoh")]
    pub hold: Hold,
    /// Force amplitude, N (random: RMS).
    #[arg(long, default_value_t = 1.0)]
    pub amplitude_n: f64,
    /// Chirp start frequency, Hz.
    #[arg(long, default_value_t = 0.5)]
    pub f_lo_hz: f64,
    /// Chirp end frequency and random-force band edge, Hz.
    #[arg(long, default_value_t = 50.0)]
    pub f_hi_hz: f64,
    /// Sine frequency, Hz.
    #[arg(long, default_value_t = 6.0)]
    pub sine_hz: f64,
    /// Output CSV (see docs/csv.md, "Tip CSV").
    #[arg(long)]
    pub out: PathBuf,
}

impl SimulateTipArgs {
    fn config(&self) -> TipSimConfig {
        TipSimConfig {
            preset: self.preset,
            excitation: self.excitation,
            rate_hz: self.rate_hz,
            seconds: self.seconds,
            seed: self.seed,
            channel: self.channel,
            noise_pct: self.noise_pct,
            noise_sigma_mps2: self.noise_sigma_mps2,
            rms_window_s: None,
            truth_elements: self.truth_elements,
            mismatch: Mismatch {
                e_pct: self.mismatch_e_pct,
                mass_pct: self.mismatch_mass_pct,
                damping_pct: self.mismatch_damping_pct,
                accel_pos_pct: self.mismatch_accel_pos_pct,
            },
            oversample: self.oversample,
            hold: self.hold,
            amplitude_n: self.amplitude_n,
            f_lo_hz: self.f_lo_hz,
            f_hi_hz: self.f_hi_hz,
            sine_hz: self.sine_hz,
            impulse_s: 0.008,
        }
    }

    /// Runs the command.
    ///
    /// # Errors
    /// Invalid parameters; the output file cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let config = self.config();
        let rec = simulate(&config).context("simulating the truth")?;
        write_truth_csv(&self.out, &config, &rec)
            .with_context(|| format!("writing {}", self.out.display()))?;
        let peak = rec.deflection_m.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        writeln!(
            out,
            "wrote {} samples to {} (seed {}, σ_v = {:.4e} m/s², peak deflection {:.4e} m)",
            rec.t_s.len(),
            self.out.display(),
            config.seed,
            rec.sigma_v_mps2,
            peak
        )?;
        Ok(())
    }
}

/// Writes a truth record as a Tip CSV.
///
/// # Errors
/// I/O errors.
pub fn write_truth_csv(
    path: &Path,
    config: &TipSimConfig,
    rec: &TruthRecord,
) -> anyhow::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "# hubwatch simulate tip: preset={} excitation={} rate_hz={} seed={} channel={} sigma_v_mps2={:e}",
        config.preset,
        config.excitation,
        config.rate_hz,
        config.seed,
        config.channel,
        rec.sigma_v_mps2
    )?;
    writeln!(
        w,
        "t_s,force_n,deflection_m,velocity_mps,accel_true_mps2,accel_mps2"
    )?;
    for i in 0..rec.t_s.len() {
        writeln!(
            w,
            "{},{:e},{:e},{:e},{:e},{:e}",
            rec.t_s[i],
            rec.force_n[i],
            rec.deflection_m[i],
            rec.velocity_mps[i],
            rec.accel_true_mps2[i],
            rec.accel_mps2[i]
        )?;
    }
    w.flush()?;
    Ok(())
}

/// Reads the `accel_mps2` column (and `t_s` if present) of a Tip CSV.
///
/// # Errors
/// Unreadable file, missing column, or a malformed line (the error names file and line).
pub fn read_accel_csv(path: &Path) -> anyhow::Result<(Vec<f64>, Option<Vec<f64>>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        bail!("{}: no header line", path.display())
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let Some(col_a) = names.iter().position(|n| *n == "accel_mps2") else {
        bail!("{}: header has no accel_mps2 column", path.display())
    };
    let col_t = names.iter().position(|n| *n == "t_s");
    let mut accel = Vec::new();
    let mut times = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            bail!(
                "{}:{}: expected {} fields, found {}",
                path.display(),
                i + 1,
                names.len(),
                fields.len()
            );
        }
        let parse = |c: usize| {
            fields[c].parse::<f64>().with_context(|| {
                format!(
                    "{}:{}: field {} = {:?} is not a number",
                    path.display(),
                    i + 1,
                    names[c],
                    fields[c]
                )
            })
        };
        accel.push(parse(col_a)?);
        if let Some(c) = col_t {
            times.push(parse(c)?);
        }
    }
    Ok((accel, col_t.map(|_| times)))
}

/// `hubwatch estimate`
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// Model preset.
    #[arg(long, default_value = "blade-1m-tip")]
    pub preset: Preset,
    /// Filter: sskf, tvkf, gdm (alias aug).
    #[arg(long, default_value = "sskf")]
    pub filter: FilterKind,
    /// Sample rate of the input, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Accelerometer noise σ, m/s² (the `sigma_v_mps2` of the truth CSV's comment line).
    #[arg(long, default_value_t = 2.0)]
    pub sigma_v_mps2: f64,
    /// Assumed RMS of the unknown force, N.
    #[arg(long, default_value_t = 1.0)]
    pub sigma_u_n: f64,
    /// GDM drift-control high-pass, Hz (default f1/10; 0 = off).
    #[arg(long)]
    pub hp_cutoff_hz: Option<f64>,
    /// Model updating: fit E to this first natural frequency, Hz.
    #[arg(long)]
    pub calibrate_f1_hz: Option<f64>,
    /// Input CSV with an accel_mps2 column.
    #[arg(long = "in")]
    pub input: PathBuf,
    /// Output CSV: t_s,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags.
    #[arg(long)]
    pub out: PathBuf,
}

impl EstimateArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Bad input file or line, invalid filter configuration, unwritable output.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let config = TipFilterConfig {
            preset: self.preset,
            filter: self.filter,
            rate_hz: self.rate_hz,
            sigma_u_n: self.sigma_u_n,
            sigma_v_mps2: self.sigma_v_mps2,
            hp_cutoff_hz: self.hp_cutoff_hz,
            calibrate_f1_hz: self.calibrate_f1_hz,
            ..TipFilterConfig::default()
        };
        let (accel, times) = read_accel_csv(&self.input)?;
        let model = FilterModel::new(&config).context("building the filter model")?;
        let mut filter = build_from_model(&config, &model).context("designing the filter")?;
        let mut est = Vec::with_capacity(accel.len());
        let start = Instant::now();
        for &y in &accel {
            est.push(match filter.step(y) {
                Ok(e) => (e, 0u32),
                Err(_) => (filter.skip(), 1u32),
            });
        }
        let elapsed = start.elapsed();
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(&self.out)
                .with_context(|| format!("creating {}", self.out.display()))?,
        );
        writeln!(
            w,
            "# hubwatch estimate: preset={} filter={} rate_hz={}",
            self.preset, self.filter, self.rate_hz
        )?;
        writeln!(
            w,
            "t_s,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags"
        )?;
        for (i, (e, flags)) in est.iter().enumerate() {
            let t = times.as_ref().map_or(i as f64 / self.rate_hz, |t| t[i]);
            writeln!(
                w,
                "{t},{:e},{:e},{:e},{:e},{flags}",
                e.deflection_m, e.velocity_mps, e.sigma_m, e.innovation_mps2
            )?;
        }
        w.flush()
            .with_context(|| format!("writing {}", self.out.display()))?;
        let n = accel.len().max(1) as f64;
        let c = filter.counters();
        writeln!(
            out,
            "{} samples ({} rejected) through {} in {:.3} ms: {:.0} ns/step, {:.2} M samples/s; wrote {}",
            accel.len(),
            c.rejected,
            self.filter,
            elapsed.as_secs_f64() * 1e3,
            elapsed.as_secs_f64() * 1e9 / n,
            n / elapsed.as_secs_f64().max(1e-12) / 1e6,
            self.out.display()
        )?;
        Ok(())
    }
}
