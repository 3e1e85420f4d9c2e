//! Tip-deflection subcommands: `model` (and `model calibrate`), `simulate tip`, `estimate`,
//! `eval tip`. Argument structs, calls into the library, output formatting: the science is in
//! [`crate::model`], [`crate::kalman`] and [`crate::sim::tip`], the files in
//! [`crate::formats::tip_csv`], the figures in [`crate::plot::tip`].

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use crate::formats::tip_csv::{EstimateRow, read_accel_csv, write_estimate_csv, write_truth_csv};
use crate::kalman::{FilterKind, FilterModel, TipFilterConfig, build_from_model, estimate_record};
use crate::model::{InputHold, Mismatch, Preset};
use crate::sim::tip::{ExcitationKind, Hold, TipSimConfig};

mod eval;
mod model;

pub use eval::EvalTipArgs;
pub use model::{CalibrateArgs, ModelAction, ModelArgs};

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
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 40.0)]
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
        // A bar only for long records (about 10 s and more of work: millions of samples).
        let samples = (config.seconds * config.rate_hz).round() as u64;
        let work = samples.saturating_mul(config.oversample.max(1) as u64);
        let bar = crate::cli::progress::Bar::new(samples, "simulate tip", work >= 5_000_000);
        let rec = crate::sim::tip::simulate_with(&config, &mut |done, total| {
            bar.set(done as u64, &format!("{done} of {total} samples"));
        })
        .context("simulating the truth")?;
        bar.set(samples, "writing the CSV");
        write_truth_csv(&self.out, &config, &rec)?;
        bar.finish();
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

/// `hubwatch estimate`
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// Model preset.
    #[arg(long, default_value = "blade-1m-tip")]
    pub preset: Preset,
    /// Filter: sskf, tvkf, gdm (alias aug), dm-akf, gm-akf, gm-akf-adaptive.
    #[arg(long, default_value = "sskf")]
    pub filter: FilterKind,
    /// Sample rate of the input, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Accelerometer noise σ per sample at --rate-hz, m/s² (the `sigma_v_mps2` of the truth
    /// CSV's comment line); converted to a density over the Nyquist band.
    #[arg(long, default_value_t = 0.6)]
    pub sigma_v_mps2: f64,
    /// The unknown force's one-sided white PSD, N²/Hz (2e-3: σ_u = 1 N at 1 kHz).
    #[arg(long, default_value_t = 2e-3)]
    pub force_psd_n2_per_hz: f64,
    /// GDM drift-control high-pass, Hz (default f1/10; 0 = off).
    #[arg(long)]
    pub hp_cutoff_hz: Option<f64>,
    /// Model updating: fit E to this first natural frequency, Hz.
    #[arg(long)]
    pub calibrate_f1_hz: Option<f64>,
    /// DM-AKF force random-walk intensity, N/√s (per sample: w/√f_s); default `[tip]`'s.
    #[arg(long)]
    pub force_walk_n_per_rts: Option<f64>,
    /// DM-AKF dummy zero-deflection noise density, m·√s (per sample: s_d·√f_s); default
    /// `[tip]`'s.
    #[arg(long)]
    pub dummy_sigma_m_rts: Option<f64>,
    /// GM-AKF stationary force σ, N; default `[tip]`'s.
    #[arg(long)]
    pub force_sigma_n: Option<f64>,
    /// GM-AKF force bandwidth (Butterworth corner), Hz; default `[tip]`'s.
    #[arg(long)]
    pub force_bandwidth_hz: Option<f64>,
    /// The filter model's input hold: zoh (force held over a sample) or foh (linear between
    /// samples; GDM always runs zoh).
    #[arg(long, default_value = "zoh")]
    pub input_hold: InputHold,
    /// Accelerometer full scale, m/s²: a finite sample beyond it is refused (flags 1).
    #[arg(long, default_value_t = 2000.0)]
    pub full_scale_mps2: f64,
    /// State guard, m: a non-finite estimate or one beyond it resets the filter (flags 11).
    #[arg(long, default_value_t = 10.0)]
    pub guard_deflection_m: f64,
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
        let d = TipFilterConfig::default();
        let mut config = TipFilterConfig {
            preset: self.preset,
            filter: self.filter,
            rate_hz: self.rate_hz,
            force_psd_n2_per_hz: self.force_psd_n2_per_hz,
            hp_cutoff_hz: self.hp_cutoff_hz,
            calibrate_f1_hz: self.calibrate_f1_hz,
            force_walk_n_per_rts: self.force_walk_n_per_rts.unwrap_or(d.force_walk_n_per_rts),
            dummy_sigma_m_rts: self.dummy_sigma_m_rts.unwrap_or(d.dummy_sigma_m_rts),
            force_sigma_n: self.force_sigma_n.unwrap_or(d.force_sigma_n),
            force_bandwidth_hz: self.force_bandwidth_hz.unwrap_or(d.force_bandwidth_hz),
            input_hold: self.input_hold,
            full_scale_mps2: self.full_scale_mps2,
            guard_deflection_m: self.guard_deflection_m,
            ..d
        };
        crate::formats::sniff::expect_csv(&self.input, crate::formats::sniff::FileKind::TipCsv)
            .map_err(|e| anyhow::anyhow!("--in: {e}"))?;
        config.set_sensor_sigma(self.sigma_v_mps2);
        let (accel, times) = read_accel_csv(&self.input)?;
        let model = FilterModel::new(&config).context("building the filter model")?;
        let mut filter = build_from_model(&config, &model).context("designing the filter")?;
        let start = Instant::now();
        let est = estimate_record(filter.as_mut(), &accel);
        let elapsed = start.elapsed();
        let rows: Vec<EstimateRow> = est
            .iter()
            .enumerate()
            .map(|(i, &(estimate, flags))| EstimateRow {
                t_s: times.as_ref().map_or(i as f64 / self.rate_hz, |t| t[i]),
                estimate,
                flags,
            })
            .collect();
        let comment = format!(
            "hubwatch estimate: preset={} filter={} rate_hz={} input_hold={}",
            self.preset, self.filter, self.rate_hz, self.input_hold
        );
        write_estimate_csv(&self.out, &comment, &rows)?;
        let n = accel.len().max(1) as f64;
        let c = filter.counters();
        writeln!(
            out,
            "{} samples ({} rejected, {} beyond full scale, {} guard resets) through {} in {:.3} ms: {:.0} ns/step, {:.2} M samples/s; wrote {}",
            accel.len(),
            c.rejected + c.out_of_range,
            c.out_of_range,
            c.guard_resets,
            self.filter,
            elapsed.as_secs_f64() * 1e3,
            elapsed.as_secs_f64() * 1e9 / n,
            n / elapsed.as_secs_f64().max(1e-12) / 1e6,
            self.out.display()
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("hubwatch-tip-{}-{name}", std::process::id()))
    }

    #[test]
    fn simulate_then_estimate_round_trips_through_csv() {
        let truth = temp("truth.csv");
        let tip = temp("tip.csv");
        let sim = SimulateTipArgs {
            preset: Preset::Blade1mTip,
            excitation: ExcitationKind::Chirp,
            rate_hz: 1000.0,
            seconds: 2.0,
            seed: 3,
            channel: 0,
            noise_pct: 5.0,
            noise_sigma_mps2: None,
            truth_elements: None,
            mismatch_e_pct: 0.0,
            mismatch_mass_pct: 0.0,
            mismatch_damping_pct: 0.0,
            mismatch_accel_pos_pct: 0.0,
            oversample: 1,
            hold: Hold::Zoh,
            amplitude_n: 1.0,
            f_lo_hz: 0.5,
            f_hi_hz: 50.0,
            sine_hz: 6.0,
            out: truth.clone(),
        };
        let mut sink = Vec::new();
        sim.run(&mut sink).unwrap();
        // A NaN sample in the middle is rejected, predicted through and flagged.
        let text = std::fs::read_to_string(&truth).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<String> = lines[500].split(',').map(String::from).collect();
        fields[5] = "NaN".into();
        lines[500] = fields.join(",");
        std::fs::write(&truth, lines.join("\n")).unwrap();
        let est = EstimateArgs {
            preset: Preset::Blade1mTip,
            filter: FilterKind::Sskf,
            rate_hz: 1000.0,
            sigma_v_mps2: 2.0,
            force_psd_n2_per_hz: 2e-3,
            hp_cutoff_hz: None,
            calibrate_f1_hz: None,
            force_walk_n_per_rts: None,
            dummy_sigma_m_rts: None,
            force_sigma_n: None,
            force_bandwidth_hz: None,
            input_hold: InputHold::Foh,
            full_scale_mps2: 2000.0,
            guard_deflection_m: 10.0,
            input: truth.clone(),
            out: tip.clone(),
        };
        est.run(&mut sink).unwrap();
        let report = String::from_utf8(sink).unwrap();
        assert!(
            report.contains("2000 samples (1 rejected, 0 beyond"),
            "{report}"
        );
        let out = std::fs::read_to_string(&tip).unwrap();
        let rows: Vec<&str> = out.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            rows[0],
            "t_s,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags"
        );
        assert_eq!(rows.len(), 2001);
        assert!(rows[499].ends_with(",1"), "{}", rows[499]);
        assert!(rows.iter().skip(1).all(|r| {
            r.split(',')
                .all(|f| f.parse::<f64>().is_ok_and(f64::is_finite))
        }));
        std::fs::remove_file(&truth).unwrap();
        std::fs::remove_file(&tip).unwrap();
    }
}
