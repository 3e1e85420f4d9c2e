//! The bolt evaluation behind `hubwatch eval bolts`: estimators against the exact coupled-mode
//! damping, the calibration campaign, the hub torque campaign, accuracy against washer
//! scatter and the CX-100 scenario ([`cx100`]). Pure computation returning report structs;
//! the command prints them and [`crate::plot::bolts`] draws them.
#![forbid(unsafe_code)]

use super::campaign::{CalibrationCampaign, CampaignError, HubTorqueCampaign, Score};
use super::{SimError, WasherConfig, WasherSim};
use crate::bolts::{
    Calibration, CalibrationError, CalibrationSample, ClassifierConfig, FitOptions,
};
use crate::impedance::wrong;
use crate::impedance::{DampingEstimator, EstimatorConfig, MAX_SWEEP_POINTS, Method, SweepBuffer};

pub mod cx100;
pub mod markdown;
mod markdown_install;
pub mod reference;
pub mod temperature;

pub use cx100::{Cx100Report, ParkRow, PhaseDamage};

/// What to evaluate (the command's flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Smaller campaigns (about 10× faster, noisier numbers).
    pub quick: bool,
    /// Seed of the calibration campaign (the shipped calibration uses 1).
    pub seed_cal: u64,
    /// Seed of the test washers and noise.
    pub seed_test: u64,
    /// Washer-to-washer damping scatter, 1σ fraction (calibration and test populations).
    pub scatter: f64,
    /// Measurement noise, std of Re and Im relative to |Z|.
    pub noise_rel: f64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            quick: false,
            seed_cal: 1,
            seed_test: 2,
            scatter: 0.04,
            noise_rel: 0.002,
        }
    }
}

/// Evaluation errors.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// Scatter outside 0–0.2 or noise outside 0–0.1.
    #[error("--scatter must be in 0-0.2 and --noise-rel in 0-0.1 (got {scatter}, {noise_rel})")]
    BadOptions {
        /// Requested scatter.
        scatter: f64,
        /// Requested noise.
        noise_rel: f64,
    },
    /// A campaign failed.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// A calibration fit failed.
    #[error("fitting the calibration: {0}")]
    Calibration(#[from] CalibrationError),
}

impl From<SimError> for EvalError {
    fn from(e: SimError) -> Self {
        Self::Campaign(e.into())
    }
}

/// Relative-error statistics of one estimator at one noise level.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorRow {
    /// Estimator name (Markdown).
    pub name: &'static str,
    /// Measurement noise of the sweeps.
    pub noise_rel: f64,
    /// Σe, Σe² and count of the relative errors e = ζ̂/ζ_e − 1.
    pub sum: f64,
    /// Σe².
    pub sum_sq: f64,
    /// Sweeps with a result.
    pub n: usize,
    /// Sweeps without a result.
    pub failed: usize,
    /// Largest per-torque mean error (by magnitude).
    pub worst_mean: f64,
}

impl EstimatorRow {
    /// Mean relative error.
    #[must_use]
    pub fn mean(&self) -> f64 {
        self.sum / self.n.max(1) as f64
    }

    /// Standard deviation of the relative error (population form).
    #[must_use]
    pub fn std(&self) -> f64 {
        let m = self.mean();
        (self.sum_sq / self.n.max(1) as f64 - m * m).max(0.0).sqrt()
    }
}

/// Names of the compared estimators, in table order.
pub const ESTIMATOR_NAMES: [&str; 5] = [
    "RFP on Y (primary)",
    "RFP on Y + 1 Gauss–Newton pass (`gauss_newton_passes = 1`)",
    "half-power, Re(Y) half-max above baseline, exact mobility formula",
    "Re(Y) at 1/√2 (wrong level)",
    "naive −3 dB on raw \\|Z\\|",
];

/// The calibration fitted in the evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRun {
    /// The campaign.
    pub campaign: CalibrationCampaign,
    /// Its valid samples.
    pub samples: Vec<CalibrationSample>,
    /// Sweeps without an estimate.
    pub n_invalid: usize,
    /// The fit.
    pub calibration: Calibration,
    /// Whether the shipped `calibration/default.toml` has the same line (`None`: unreadable).
    pub shipped_matches: Option<bool>,
}

/// One row of the accuracy-against-scatter table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScatterRow {
    /// Damping scatter, 1σ fraction.
    pub scatter: f64,
    /// s/b of the calibration refitted at this scatter, ft-lb.
    pub s_over_b_ftlb: f64,
    /// Hub campaign score.
    pub score: Score,
}

/// Everything `hubwatch eval bolts` prints.
#[derive(Debug, Clone, PartialEq)]
pub struct BoltsEval {
    /// The options.
    pub options: EvalOptions,
    /// Washer population of calibration and test.
    pub washer: WasherConfig,
    /// Test washers per torque in the estimator table.
    pub estimator_washers: u32,
    /// Estimator rows, noiseless first, then at the configured noise.
    pub estimators: Vec<EstimatorRow>,
    /// The calibration.
    pub calibration: CalibrationRun,
    /// The hub torque campaign.
    pub hub: HubTorqueCampaign,
    /// Its score.
    pub hub_score: Score,
    /// (true torque, estimated damping) of its valid readings (Figure 7).
    pub hub_points: Vec<(f64, f64)>,
    /// Hubs per scatter level.
    pub scatter_hubs: u32,
    /// Accuracy against scatter, 2–5 %.
    pub scatter_rows: Vec<ScatterRow>,
    /// The CX-100 scenario.
    pub cx100: Cx100Report,
    /// With and without install references, over seeds.
    pub reference: reference::ReferenceReport,
    /// Across a ±20 °C swing, with and without compensation.
    pub temperature: temperature::TemperatureReport,
}

/// Runs the whole evaluation.
///
/// # Errors
/// [`EvalError::BadOptions`], or a campaign / fit failure.
pub fn run(options: EvalOptions) -> Result<BoltsEval, EvalError> {
    run_with(options, &mut |_, _, _| {})
}

/// The stages of [`run_with`]'s progress.
pub const STAGES: usize = 11;

/// [`run`], calling `stage(done, STAGES, what)` before each stage (and at the end).
///
/// # Errors
/// As [`run`].
pub fn run_with(
    options: EvalOptions,
    stage: &mut dyn FnMut(usize, usize, &str),
) -> Result<BoltsEval, EvalError> {
    let mut step = 0;
    let mut next = |what: &str| {
        stage(step, STAGES, what);
        step += 1;
    };
    let o = options;
    if !(0.0..=0.2).contains(&o.scatter) || !(0.0..=0.1).contains(&o.noise_rel) {
        return Err(EvalError::BadOptions {
            scatter: o.scatter,
            noise_rel: o.noise_rel,
        });
    }
    let washer = WasherConfig {
        damping_scatter: o.scatter,
        noise_rel: o.noise_rel,
        ..WasherConfig::default()
    };
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let estimator_washers = if o.quick { 8 } else { 40 };
    let mut estimators = Vec::new();
    for noise in [0.0, washer.noise_rel] {
        next("damping estimators");
        let cfg = WasherConfig {
            noise_rel: noise,
            ..washer
        };
        estimators.extend(estimator_rows(
            cfg,
            o.seed_test,
            estimator_washers,
            &mut est,
        )?);
    }
    next("calibration");
    let calibration = calibrate(washer, o.seed_cal, &mut est)?;
    let cal = &calibration.calibration;
    let hub = HubTorqueCampaign::uniform(washer, o.seed_test, if o.quick { 60 } else { 1000 });
    let mut hub_points = Vec::new();
    next("hub campaign");
    let hub_score = hub.run(ClassifierConfig::default(), cal, |t, r| {
        if r.invalid.is_none() {
            hub_points.push((t, r.damping_ratio));
        }
    })?;
    let scatter_hubs = if o.quick { 30 } else { 300 };
    let mut scatter_rows = Vec::new();
    for scatter in [0.02, 0.03, 0.04, 0.05] {
        next("washer scatter");
        let w = WasherConfig {
            damping_scatter: scatter,
            ..washer
        };
        let (smp, _) = CalibrationCampaign::paper_procedure(w, o.seed_cal).samples(&mut est)?;
        let c = Calibration::fit(&smp, FitOptions::default())?;
        let hc = HubTorqueCampaign {
            washer: w,
            n_hubs: scatter_hubs,
            ..hub
        };
        scatter_rows.push(ScatterRow {
            scatter,
            s_over_b_ftlb: c.residual_std / c.damping_per_ftlb,
            score: hc.run(ClassifierConfig::default(), &c, |_, _| {})?,
        });
    }
    next("CX-100 scenario");
    let cx100 = cx100::run(o.seed_test, cal)?;
    let n_seeds = if o.quick { 2 } else { 10 };
    let seeds: Vec<u64> = (o.seed_test..o.seed_test + n_seeds).collect();
    let n_hubs = if o.quick { 60 } else { 1000 };
    next("install references");
    let reference = reference::run(washer, o.seed_cal, &seeds, n_hubs, &mut est)?;
    next("temperature");
    let temperature = temperature::run(
        washer,
        o.seed_cal,
        o.seed_test,
        &reference.calibration,
        o.quick,
        &mut est,
    )?;
    stage(STAGES, STAGES, "done");
    Ok(BoltsEval {
        options,
        washer,
        estimator_washers,
        estimators,
        calibration,
        hub,
        hub_score,
        hub_points,
        scatter_hubs,
        scatter_rows,
        cx100,
        reference,
        temperature,
    })
}

/// Relative errors of the five estimators on `n_w` washers × torques 0, 5, …, 25 ft-lb.
fn estimator_rows(
    cfg: WasherConfig,
    seed: u64,
    n_w: u32,
    est: &mut DampingEstimator,
) -> Result<[EstimatorRow; 5], SimError> {
    let mut est_gn = DampingEstimator::new(EstimatorConfig {
        gauss_newton_passes: 1,
        ..EstimatorConfig::default()
    });
    let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let mut acc = ESTIMATOR_NAMES.map(|name| EstimatorRow {
        name,
        noise_rel: cfg.noise_rel,
        ..EstimatorRow::default()
    });
    for ti in 0..=5 {
        let t = 5.0 * f64::from(ti);
        let mut per_t = [(0.0, 0usize); 5];
        for w in 0..n_w {
            let ws = WasherSim::draw(cfg, seed, w);
            let mut rng = WasherSim::noise_rng(seed, w + 1000 * ti);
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
                        acc[k].sum += e;
                        acc[k].sum_sq += e * e;
                        acc[k].n += 1;
                        per_t[k].0 += e;
                        per_t[k].1 += 1;
                    }
                    Err(_) => acc[k].failed += 1,
                }
            }
        }
        for (a, &(s, n)) in acc.iter_mut().zip(&per_t) {
            if n > 0 {
                let m = s / n as f64;
                if m.abs() > a.worst_mean.abs() {
                    a.worst_mean = m;
                }
            }
        }
    }
    Ok(acc)
}

/// The paper's calibration procedure on `washer`, fitted with the default options, and
/// whether the shipped file has the same line.
///
/// # Errors
/// Simulator or fit errors.
pub fn calibrate(
    washer: WasherConfig,
    seed: u64,
    est: &mut DampingEstimator,
) -> Result<CalibrationRun, EvalError> {
    let campaign = CalibrationCampaign::paper_procedure(washer, seed);
    let (samples, n_invalid) = campaign.samples(est)?;
    let calibration = Calibration::fit(&samples, FitOptions::default())?;
    let shipped_matches = Calibration::default_shipped().ok().map(|s| {
        (s.damping_per_ftlb - calibration.damping_per_ftlb).abs()
            <= 1e-12 * calibration.damping_per_ftlb
            && (s.damping_intercept - calibration.damping_intercept).abs()
                <= 1e-12 * calibration.damping_intercept
    });
    Ok(CalibrationRun {
        campaign,
        samples,
        n_invalid,
        calibration,
        shipped_matches,
    })
}
