//! `hubwatch eval bolts`: the bolt-classifier campaign (calibration on one seed, test on
//! another), printed as Markdown tables; `--plot DIR` reproduces the paper's Figures 5 and 7.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::describe_calibration;
use super::plots;
use crate::bolts::damage::{ccd, mapd_pct, rmsd_pct};
use crate::bolts::{BoltClass, Calibration, CalibrationSample, ClassifierConfig, FitOptions};
use crate::impedance::wrong;
use crate::impedance::{DampingEstimator, EstimatorConfig, MAX_SWEEP_POINTS, Method, SweepBuffer};
use crate::sim::bolts::campaign::{CalibrationCampaign, HubTorqueCampaign, Score, cx100_campaign};
use crate::sim::bolts::hub::{HubScenario, HubScenarioConfig};
use crate::sim::bolts::{WasherConfig, WasherSim};

/// `hubwatch eval bolts`
#[derive(Debug, Args)]
pub struct EvalBoltsArgs {
    /// Write the figures (PNG) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Smaller campaign (about 10x faster; numbers are noisier).
    #[arg(long)]
    pub quick: bool,
    /// Seed of the calibration campaign (the shipped calibration uses 1).
    #[arg(long, default_value_t = 1)]
    pub seed_cal: u64,
    /// Seed of the test washers and noise.
    #[arg(long, default_value_t = 2)]
    pub seed_test: u64,
    /// Washer-to-washer damping scatter, 1σ fraction (calibration and test populations).
    #[arg(long, default_value_t = 0.04)]
    pub scatter: f64,
    /// Measurement noise, std of Re and Im relative to |Z|.
    #[arg(long, default_value_t = 0.002)]
    pub noise_rel: f64,
}

/// The calibration campaign behind `calibration/default.toml`.
#[must_use]
pub fn default_calibration_campaign(seed: u64) -> CalibrationCampaign {
    CalibrationCampaign {
        washer: WasherConfig::default(),
        seed,
        torques_ftlb: vec![0.0, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0],
        washers: 24,
        repeats: 3,
    }
}

#[derive(Default)]
struct Acc {
    s1: f64,
    s2: f64,
    n: usize,
    failed: usize,
    worst_mean: f64,
}

impl Acc {
    fn mean(&self) -> f64 {
        self.s1 / self.n.max(1) as f64
    }
    fn std(&self) -> f64 {
        let m = self.mean();
        (self.s2 / self.n.max(1) as f64 - m * m).max(0.0).sqrt()
    }
}

fn pct(x: f64) -> String {
    format!("{:+.2} %", 100.0 * x)
}

fn confusion(out: &mut dyn Write, title: &str, m: &[[usize; 3]; 3]) -> std::io::Result<()> {
    writeln!(out, "\n{title} (rows: true class, columns: reported)\n")?;
    writeln!(out, "| true \\ reported | green | yellow | red |")?;
    writeln!(out, "|---|---|---|---|")?;
    for (i, name) in ["green", "yellow", "red"].iter().enumerate() {
        writeln!(out, "| {name} | {} | {} | {} |", m[i][0], m[i][1], m[i][2])?;
    }
    Ok(())
}

fn score_table(out: &mut dyn Write, s: &Score) -> std::io::Result<()> {
    writeln!(
        out,
        "| readings | invalid | nominal accuracy | torque RMSE | interval coverage | status accuracy | red<->green (status) | red<->green (nominal) | under-calls (status) |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|---|---|---|")?;
    writeln!(
        out,
        "| {} | {} | {:.2} % | {:.3} ft-lb | {:.2} % | {:.2} % | {} | {} | {} |",
        s.n,
        s.n_invalid,
        100.0 * s.accuracy(),
        s.rmse_ftlb(),
        100.0 * s.coverage(),
        100.0 * s.status_accuracy(),
        s.red_green_status(),
        s.red_green_nominal(),
        s.under_calls
    )?;
    confusion(out, "Nominal class", &s.nominal)?;
    confusion(out, "Status (worse class over the interval)", &s.status)
}

impl EvalBoltsArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Simulator or classifier set-up errors, or when a figure cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        if !(0.0..=0.2).contains(&self.scatter) || !(0.0..=0.1).contains(&self.noise_rel) {
            anyhow::bail!("--scatter must be in 0-0.2 and --noise-rel in 0-0.1");
        }
        let washer = WasherConfig {
            damping_scatter: self.scatter,
            noise_rel: self.noise_rel,
            ..WasherConfig::default()
        };
        let sw = washer.sweep;
        writeln!(
            out,
            "# hubwatch eval bolts{}\n",
            if self.quick { " --quick" } else { "" }
        )?;
        writeln!(
            out,
            "Washer damping scatter {:.1} % (1σ, multiplicative), frequency scatter {:.1} %, noise {:.1} % of |Z| on Re and Im, \
             {} points over {:.0}-{:.0} kHz; calibration seed {}, test seed {}.",
            100.0 * washer.damping_scatter,
            100.0 * washer.freq_scatter,
            100.0 * washer.noise_rel,
            sw.n_points,
            sw.f_start_hz / 1e3,
            sw.f_stop_hz / 1e3,
            self.seed_cal,
            self.seed_test
        )?;

        // 1. Estimators against the exact coupled-mode damping.
        let n_w: u32 = if self.quick { 8 } else { 40 };
        writeln!(
            out,
            "\n## Damping estimators vs exact ζ_e\n\n{n_w} test washers x torques 0, 5, …, 25 ft-lb, one sweep each; \
             relative error of ζ. \"worst mean\" is the largest per-torque mean error.\n"
        )?;
        writeln!(
            out,
            "| estimator | noise | bias | std | worst mean | no result |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|")?;
        let mut est = DampingEstimator::new(EstimatorConfig::default());
        let mut est_gn = DampingEstimator::new(EstimatorConfig {
            gauss_newton_passes: 1,
            ..EstimatorConfig::default()
        });
        let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
        for &noise in &[0.0, washer.noise_rel] {
            let cfg = WasherConfig {
                noise_rel: noise,
                ..washer
            };
            let mut acc: [Acc; 5] = Default::default();
            for ti in 0..=5 {
                let t = 5.0 * f64::from(ti);
                let mut per_t = [(0.0, 0usize); 5];
                for w in 0..n_w {
                    let ws = WasherSim::draw(cfg, self.seed_test, w);
                    let mut rng = WasherSim::noise_rng(self.seed_test, w + 1000 * ti);
                    ws.sweep_into(t, &mut rng, &mut buf)?;
                    let truth = ws.true_mode(t).map_or(f64::NAN, |m| m.damping_ratio);
                    let (f, z) = (buf.freq_hz(), buf.z_ohm());
                    let r = [
                        est.estimate_with(f, z, Method::Rfp)
                            .map(|e| e.damping_ratio),
                        est_gn
                            .estimate_with(f, z, Method::Rfp)
                            .map(|e| e.damping_ratio),
                        est.estimate_with(f, z, Method::HalfPower)
                            .map(|e| e.damping_ratio),
                        wrong::conductance_inv_sqrt2(f, z, 8),
                        wrong::naive_abs_z(f, z),
                    ];
                    for (k, v) in r.iter().enumerate() {
                        match v {
                            Ok(v) => {
                                let e = v / truth - 1.0;
                                acc[k].s1 += e;
                                acc[k].s2 += e * e;
                                acc[k].n += 1;
                                per_t[k].0 += e;
                                per_t[k].1 += 1;
                            }
                            Err(_) => acc[k].failed += 1,
                        }
                    }
                }
                for k in 0..5 {
                    if per_t[k].1 > 0 {
                        let m = per_t[k].0 / per_t[k].1 as f64;
                        if m.abs() > acc[k].worst_mean.abs() {
                            acc[k].worst_mean = m;
                        }
                    }
                }
            }
            let names = [
                "RFP on Y (primary)",
                "RFP on Y + 1 Gauss–Newton pass (`gauss_newton_passes = 1`)",
                "half-power, Re(Y) half-max above baseline, exact mobility formula",
                "Re(Y) at 1/√2 (wrong level)",
                "naive −3 dB on raw \\|Z\\|",
            ];
            for (k, name) in names.iter().enumerate() {
                let a = &acc[k];
                writeln!(
                    out,
                    "| {name} | {:.1} % | {} | {:.2} % | {} | {} |",
                    100.0 * noise,
                    if a.n > 0 { pct(a.mean()) } else { "-".into() },
                    100.0 * a.std(),
                    if a.n > 0 {
                        pct(a.worst_mean)
                    } else {
                        "-".into()
                    },
                    a.failed
                )?;
            }
        }

        // 2. Calibration.
        let camp = CalibrationCampaign {
            washer,
            ..default_calibration_campaign(self.seed_cal)
        };
        let mut samples: Vec<CalibrationSample> = Vec::new();
        let mut n_invalid = 0;
        camp.run(|s| match est.estimate(s.sweep.freq_hz(), s.sweep.z_ohm()) {
            Ok(e) => samples.push(CalibrationSample {
                torque_ftlb: s.torque_ftlb,
                damping_ratio: e.damping_ratio,
                resonant_peak_s: e.resonant_peak_s,
                c0_f: e.c0_f,
            }),
            Err(_) => n_invalid += 1,
        })?;
        let cal =
            Calibration::fit(&samples, FitOptions::default()).context("fitting the calibration")?;
        writeln!(
            out,
            "\n## Calibration (seed {}: {} washers x torques {:?} ft-lb x {} repeats, {} invalid)\n",
            self.seed_cal, camp.washers, camp.torques_ftlb, camp.repeats, n_invalid
        )?;
        writeln!(out, "{}", describe_calibration(&cal).replace('\n', "\n\n"))?;
        if let Ok(shipped) = Calibration::default_shipped() {
            let same = (shipped.damping_per_ftlb - cal.damping_per_ftlb).abs()
                <= 1e-12 * cal.damping_per_ftlb
                && (shipped.damping_intercept - cal.damping_intercept).abs()
                    <= 1e-12 * cal.damping_intercept;
            writeln!(
                out,
                "\nShipped calibration/default.toml {} this fit.",
                if same { "matches" } else { "differs from" }
            )?;
        }

        // 3. Hub torque campaign.
        let n_hubs = if self.quick { 60 } else { 1000 };
        let hc = HubTorqueCampaign {
            washer,
            seed: self.seed_test,
            n_hubs,
            bolts_per_hub: 6,
            max_torque_ftlb: 25.0,
        };
        let mut torque_pts = Vec::new();
        let s = hc.run(ClassifierConfig::default(), cal, |t, r| {
            if r.invalid.is_none() {
                torque_pts.push((t, r.damping_ratio));
            }
        })?;
        writeln!(
            out,
            "\n## Hub torque campaign (seed {}: {n_hubs} hubs x 6 fresh washers, T ~ U(0, 25) ft-lb, one sweep each; \
             scatter {:.1} %)\n",
            self.seed_test,
            100.0 * washer.damping_scatter
        )?;
        score_table(out, &s)?;

        // 3b. Scatter sets the ceiling: recalibrate and retest at other scatter levels.
        let n_hubs_s = if self.quick { 30 } else { 300 };
        writeln!(
            out,
            "\n## Accuracy against washer scatter (calibration seed {} recalibrated at each level, test seed {}, \
             {n_hubs_s} hubs x 6)\n",
            self.seed_cal, self.seed_test
        )?;
        writeln!(
            out,
            "| damping scatter (1σ) | s/b | nominal accuracy | torque RMSE | coverage | status accuracy | red<->green (status) | under-calls |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|---|---|")?;
        for &sc in &[0.02, 0.03, 0.04, 0.05] {
            let w = WasherConfig {
                damping_scatter: sc,
                ..washer
            };
            let camp = CalibrationCampaign {
                washer: w,
                ..default_calibration_campaign(self.seed_cal)
            };
            let (smp, _) = camp.samples(&mut est)?;
            let c =
                Calibration::fit(&smp, FitOptions::default()).context("fitting the calibration")?;
            let hc = HubTorqueCampaign {
                washer: w,
                n_hubs: n_hubs_s,
                ..hc
            };
            let s = hc.run(ClassifierConfig::default(), c, |_, _| {})?;
            writeln!(
                out,
                "| {:.0} % | {:.2} ft-lb | {:.2} % | {:.3} ft-lb | {:.2} % | {:.2} % | {} | {} |",
                100.0 * sc,
                c.residual_std / c.damping_per_ftlb,
                100.0 * s.accuracy(),
                s.rmse_ftlb(),
                100.0 * s.coverage(),
                100.0 * s.status_accuracy(),
                s.red_green_status(),
                s.under_calls
            )?;
        }

        // 4. CX-100 scenario.
        let scen = HubScenarioConfig {
            seed: self.seed_test,
            ..HubScenarioConfig::default()
        };
        let (s2, readings) = cx100_campaign(scen.clone(), ClassifierConfig::default(), cal)?;
        writeln!(
            out,
            "\n## CX-100 scenario (bolts {:?} at 25 ft-lb; bolt 4 loosened at 60 s, bolt 9 at 120 s, both retightened at 180 s; \
             10 s ramps; a sweep per bolt every {} s)\n",
            scen.bolt_ids, scen.sweep_period_s
        )?;
        score_table(out, &s2)?;
        let phases: [(&str, f64, f64); 4] = [
            ("all tight", 0.0, 60.0),
            ("bolt 4 loose", 70.0, 120.0),
            ("bolts 4, 9 loose", 130.0, 180.0),
            ("retightened", 190.0, 240.0),
        ];
        writeln!(
            out,
            "\nMean amplitude damage index per bolt (steady parts of each phase; 1 = loose reference)\n"
        )?;
        write!(out, "| phase |")?;
        for id in &scen.bolt_ids {
            write!(out, " bolt {id} |")?;
        }
        writeln!(out)?;
        writeln!(out, "|---|{}", "---|".repeat(scen.bolt_ids.len()))?;
        let mut fig5 = Vec::new();
        for (name, t0, t1) in phases {
            write!(out, "| {name} |")?;
            for &id in &scen.bolt_ids {
                let v: Vec<f64> = readings
                    .iter()
                    .filter(|r| {
                        r.reading.bolt_id == id
                            && r.t_s >= t0
                            && r.t_s < t1
                            && r.reading.invalid.is_none()
                    })
                    .map(|r| r.reading.damage_index)
                    .collect();
                let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
                write!(out, " {m:.3} |")?;
                fig5.push((name, id, v));
            }
            writeln!(out)?;
        }
        // Park et al. metrics of Re(Y) against each bolt's own baseline sweep (t = 5 s).
        writeln!(
            out,
            "\nPark et al. metrics of Re(Y) against each bolt's baseline sweep at 5 s, one sweep per phase \
             (30, 95, 155, 215 s): RMSD % / MAPD % / CCD\n"
        )?;
        write!(out, "| phase |")?;
        for id in &scen.bolt_ids {
            write!(out, " bolt {id} |")?;
        }
        writeln!(out)?;
        writeln!(out, "|---|{}", "---|".repeat(scen.bolt_ids.len()))?;
        let mut hub = HubScenario::new(scen.clone())?;
        let re_y = |b: &SweepBuffer| -> Vec<f64> { b.z_ohm().iter().map(|z| z.inv().re).collect() };
        let mut base = Vec::new();
        for &id in &scen.bolt_ids {
            hub.sweep_into(id, 5.0, &mut buf)?;
            base.push(re_y(&buf));
        }
        for (name, t_s) in [
            ("all tight", 30.0),
            ("bolt 4 loose", 95.0),
            ("bolts 4, 9 loose", 155.0),
            ("retightened", 215.0),
        ] {
            write!(out, "| {name} |")?;
            for (i, &id) in scen.bolt_ids.iter().enumerate() {
                hub.sweep_into(id, t_s, &mut buf)?;
                let r1 = re_y(&buf);
                let r0 = &base[i];
                let f = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
                write!(
                    out,
                    " {} / {} / {} |",
                    f(rmsd_pct(r0, &r1)),
                    f(mapd_pct(r0, &r1)),
                    f(ccd(r0, &r1))
                )?;
            }
            writeln!(out)?;
        }
        // Hysteresis: light changes over the scenario with and without it.
        let flips = |rs: &[crate::sim::bolts::campaign::ScenarioReading]| -> usize {
            let mut last: Vec<(u32, Option<BoltClass>)> = Vec::new();
            let mut n = 0;
            for r in rs {
                let Some(c) = r.reading.status.class() else {
                    continue;
                };
                match last.iter_mut().find(|(id, _)| *id == r.reading.bolt_id) {
                    Some((_, prev)) => {
                        n += usize::from(*prev != Some(c));
                        *prev = Some(c);
                    }
                    None => last.push((r.reading.bolt_id, Some(c))),
                }
            }
            n
        };
        let true_changes = {
            let th = ClassifierConfig::default().thresholds;
            let mut last: Vec<(u32, BoltClass)> = Vec::new();
            let mut n = 0;
            for r in &readings {
                let c = th.class(r.true_torque_ftlb);
                match last.iter_mut().find(|(id, _)| *id == r.reading.bolt_id) {
                    Some((_, prev)) => {
                        n += usize::from(*prev != c);
                        *prev = c;
                    }
                    None => last.push((r.reading.bolt_id, c)),
                }
            }
            n
        };
        let hyst = ClassifierConfig {
            hysteresis_sweeps: 2,
            ..ClassifierConfig::default()
        };
        let (s_h, readings_h) = cx100_campaign(scen.clone(), hyst, cal)?;
        writeln!(
            out,
            "\nStatus changes over the scenario (the true class changes {true_changes} times): \
             {} without hysteresis, {} with `hysteresis_sweeps = 2` (red↔green {}, under-calls {}).",
            flips(&readings),
            flips(&readings_h),
            s_h.red_green_status(),
            s_h.under_calls
        )?;
        let loose_green = readings
            .iter()
            .filter(|r| {
                r.true_torque_ftlb < 6.0 && r.reading.status.class() == Some(BoltClass::Green)
            })
            .count();
        writeln!(
            out,
            "\nLoose (< 6 ft-lb) readings shown green: {loose_green}."
        )?;

        if let Some(dir) = &self.plot {
            let p7 = plots::figure7(
                dir,
                &samples,
                &torque_pts,
                &cal,
                &ClassifierConfig::default().thresholds,
            )?;
            let p5 = plots::figure5(dir, &scen.bolt_ids, &fig5)?;
            writeln!(out, "\nwrote {} and {}", p7.display(), p5.display())?;
        }
        Ok(())
    }
}
