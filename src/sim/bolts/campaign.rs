//! Campaigns: the calibration campaign (torques × washers × repeats, the paper's procedure),
//! the hub torque campaign (many hubs, each bolt at a uniform random torque) and the CX-100
//! scenario, with the scores the issue asks for. Pure computation; the CLI prints and plots.
#![forbid(unsafe_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::hub::{HubScenario, HubScenarioConfig};
use super::{SimError, WasherConfig, WasherSim};
use crate::bolts::{
    BoltClass, BoltClassifier, BoltReading, Calibration, CalibrationError, CalibrationSample,
    ClassifierConfig, ClassifierError, InstallSweep, Thresholds,
};
use crate::impedance::{DampingEstimator, MAX_SWEEP_POINTS, SweepBuffer};

/// The paper's calibration procedure: for each washer, each torque, `repeats` sweeps.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationCampaign {
    /// Washer population and analyser.
    pub washer: WasherConfig,
    /// Population seed.
    pub seed: u64,
    /// Torques, ft-lb (paper: 0, ~1, 5, 10, 15, 20).
    pub torques_ftlb: Vec<f64>,
    /// Washers (paper: 7).
    pub washers: u32,
    /// Sweeps per washer and torque.
    pub repeats: u32,
    /// Patch temperatures, °C, each torque swept at every one (empty: the reference
    /// temperature only, the paper's procedure).
    pub temperatures_c: Vec<f64>,
}

/// One sweep of a campaign, handed to the caller's closure.
#[derive(Debug)]
pub struct CampaignSweep<'a> {
    /// Washer index in the population.
    pub washer_index: u32,
    /// Repeat number.
    pub repeat: u32,
    /// Applied torque, ft-lb.
    pub torque_ftlb: f64,
    /// Patch temperature, °C.
    pub temperature_c: f64,
    /// Exact damping of the coupled mode (NaN if the pole search failed).
    pub true_damping_ratio: f64,
    /// The sweep.
    pub sweep: &'a SweepBuffer,
}

impl CalibrationCampaign {
    /// The paper's procedure as run for `calibration/default.toml` (with the default washer
    /// and seed 1): 24 washers × torques 0, 1, 5, 10, 15, 20, 25 ft-lb × 3 repeats, i.e.
    /// `hubwatch simulate bolts --torques 0,1,5,10,15,20,25 --washers 24 --repeats 3 --seed 1`.
    #[must_use]
    pub fn paper_procedure(washer: WasherConfig, seed: u64) -> Self {
        Self {
            washer,
            seed,
            torques_ftlb: vec![0.0, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0],
            washers: 24,
            repeats: 3,
            temperatures_c: Vec::new(),
        }
    }

    /// Runs the campaign, calling `f` for each sweep.
    ///
    /// # Errors
    /// Sweep errors from [`WasherSim::sweep_into`].
    pub fn run(&self, mut f: impl FnMut(&CampaignSweep<'_>)) -> Result<(), SimError> {
        let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS.max(self.washer.sweep.n_points));
        let reference = [self.washer.pzt_temperature.reference_c];
        let temps = if self.temperatures_c.is_empty() {
            &reference[..]
        } else {
            &self.temperatures_c[..]
        };
        for w in 0..self.washers {
            let washer = WasherSim::draw(self.washer, self.seed, w);
            let mut rng = WasherSim::noise_rng(self.seed, w);
            for &t in &self.torques_ftlb {
                for &temperature_c in temps {
                    let truth = washer
                        .true_mode_at(t, temperature_c)
                        .map_or(f64::NAN, |m| m.damping_ratio);
                    for r in 0..self.repeats {
                        washer.sweep_at_into(t, temperature_c, &mut rng, &mut buf)?;
                        f(&CampaignSweep {
                            washer_index: w,
                            repeat: r,
                            torque_ftlb: t,
                            temperature_c,
                            true_damping_ratio: truth,
                            sweep: &buf,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Estimates every sweep; returns the calibration samples and the number of invalid
    /// sweeps.
    ///
    /// # Errors
    /// As [`Self::run`].
    pub fn samples(
        &self,
        est: &mut DampingEstimator,
    ) -> Result<(Vec<CalibrationSample>, usize), SimError> {
        let mut out = Vec::new();
        let mut invalid = 0;
        self.run(|s| match est.estimate(s.sweep.freq_hz(), s.sweep.z_ohm()) {
            Ok(e) => out.push(CalibrationSample::from_estimate(
                s.torque_ftlb,
                s.washer_index,
                &e,
            )),
            Err(_) => invalid += 1,
        })?;
        Ok((out, invalid))
    }
}

/// Scores of a classifier against true torques.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Score {
    /// Readings scored (valid + invalid).
    pub n: usize,
    /// Invalid readings.
    pub n_invalid: usize,
    /// Nominal class confusion, `[truth][predicted]`, index = class code (green, yellow, red).
    pub nominal: [[usize; 3]; 3],
    /// Status confusion, same layout.
    pub status: [[usize; 3]; 3],
    /// Σ(T̂ − T)², ft-lb².
    pub sq_err_ftlb2: f64,
    /// Σ(T̂ − T), ft-lb.
    pub err_sum_ftlb: f64,
    /// Readings whose interval contains the true torque.
    pub covered: usize,
    /// Status better (greener) than the true class.
    pub under_calls: usize,
    /// Status green while the true class is yellow or red (a kind of under-call).
    pub false_green: usize,
}

impl Score {
    /// The sum of two scores (readings pooled).
    #[must_use]
    pub fn merged(&self, o: &Score) -> Score {
        let mut s = *self;
        s.n += o.n;
        s.n_invalid += o.n_invalid;
        for i in 0..3 {
            for j in 0..3 {
                s.nominal[i][j] += o.nominal[i][j];
                s.status[i][j] += o.status[i][j];
            }
        }
        s.sq_err_ftlb2 += o.sq_err_ftlb2;
        s.err_sum_ftlb += o.err_sum_ftlb;
        s.covered += o.covered;
        s.under_calls += o.under_calls;
        s.false_green += o.false_green;
        s
    }

    /// Adds one reading with its true torque.
    pub fn add(&mut self, th: &Thresholds, true_torque_ftlb: f64, r: &BoltReading) {
        self.n += 1;
        let (Some(nom), Some(st)) = (r.nominal.class(), r.raw_status.class()) else {
            self.n_invalid += 1;
            return;
        };
        let truth = th.class(true_torque_ftlb);
        self.nominal[truth as usize][nom as usize] += 1;
        self.status[truth as usize][st as usize] += 1;
        self.sq_err_ftlb2 += (r.torque_ftlb - true_torque_ftlb).powi(2);
        self.err_sum_ftlb += r.torque_ftlb - true_torque_ftlb;
        if r.torque_lo_ftlb <= true_torque_ftlb && true_torque_ftlb <= r.torque_hi_ftlb {
            self.covered += 1;
        }
        if st < truth {
            self.under_calls += 1;
            self.false_green += usize::from(st == BoltClass::Green);
        }
    }

    /// Valid readings.
    #[must_use]
    pub fn n_valid(&self) -> usize {
        self.n - self.n_invalid
    }

    /// 3-class accuracy of the nominal class over valid readings.
    #[must_use]
    pub fn accuracy(&self) -> f64 {
        let ok: usize = (0..3).map(|i| self.nominal[i][i]).sum();
        ok as f64 / self.n_valid().max(1) as f64
    }

    /// Status accuracy over valid readings.
    #[must_use]
    pub fn status_accuracy(&self) -> f64 {
        let ok: usize = (0..3).map(|i| self.status[i][i]).sum();
        ok as f64 / self.n_valid().max(1) as f64
    }

    /// Torque RMSE, ft-lb.
    #[must_use]
    pub fn rmse_ftlb(&self) -> f64 {
        (self.sq_err_ftlb2 / self.n_valid().max(1) as f64).sqrt()
    }

    /// Mean torque error T̂ − T, ft-lb.
    #[must_use]
    pub fn bias_ftlb(&self) -> f64 {
        self.err_sum_ftlb / self.n_valid().max(1) as f64
    }

    /// Fraction of intervals that contain the truth.
    #[must_use]
    pub fn coverage(&self) -> f64 {
        self.covered as f64 / self.n_valid().max(1) as f64
    }

    /// Red↔green confusions in the status.
    #[must_use]
    pub fn red_green_status(&self) -> usize {
        let (g, r) = (BoltClass::Green as usize, BoltClass::Red as usize);
        self.status[g][r] + self.status[r][g]
    }

    /// Red↔green confusions in the nominal class.
    #[must_use]
    pub fn red_green_nominal(&self) -> usize {
        let (g, r) = (BoltClass::Green as usize, BoltClass::Red as usize);
        self.nominal[g][r] + self.nominal[r][g]
    }
}

/// The hub torque campaign: `n_hubs` hubs of `bolts_per_hub` fresh washers (population
/// `seed`), every bolt at a torque drawn uniformly from `[0, max_torque_ftlb]`, one sweep
/// each (SCIENCE §8's Monte-Carlo set-up, T ~ U(0, 25)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HubTorqueCampaign {
    /// Washer population and analyser.
    pub washer: WasherConfig,
    /// Population seed (use another than the calibration's).
    pub seed: u64,
    /// Hubs.
    pub n_hubs: u32,
    /// Bolts per hub (CX-100: 6).
    pub bolts_per_hub: u32,
    /// Upper end of the torque distribution, ft-lb.
    pub max_torque_ftlb: f64,
    /// Install reference: every washer is swept once at this torque (its own noise stream,
    /// [`WasherSim::reference_noise_rng`]) before its test sweep; `None`: no reference.
    pub reference_torque_ftlb: Option<f64>,
    /// Patch temperature of every sweep drawn uniformly from this range, °C (the install
    /// reference too); `None`: the reference temperature.
    pub temperature_range_c: Option<[f64; 2]>,
}

impl HubTorqueCampaign {
    /// SCIENCE §8's set-up with `washer`: `n_hubs` hubs of 6, T ~ U(0, 25), no reference, at
    /// the reference temperature.
    #[must_use]
    pub fn uniform(washer: WasherConfig, seed: u64, n_hubs: u32) -> Self {
        Self {
            washer,
            seed,
            n_hubs,
            bolts_per_hub: 6,
            max_torque_ftlb: 25.0,
            reference_torque_ftlb: None,
            temperature_range_c: None,
        }
    }

    /// Runs the campaign; calls `f(true_torque, reading)` per reading and returns the score.
    ///
    /// # Errors
    /// Classifier construction or simulator errors.
    pub fn run(
        &self,
        cfg: ClassifierConfig,
        cal: &Calibration,
        mut f: impl FnMut(f64, &BoltReading),
    ) -> Result<Score, CampaignError> {
        let mut clf = BoltClassifier::new(cfg, cal.clone())?;
        let mut est = DampingEstimator::new(cfg.estimator);
        let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS.max(self.washer.sweep.n_points));
        let mut torque_rng = ChaCha8Rng::seed_from_u64(self.seed);
        torque_rng.set_stream(u64::MAX);
        // Temperatures draw from their own stream so the torques match a run without them.
        let mut temp_rng = ChaCha8Rng::seed_from_u64(self.seed);
        temp_rng.set_stream(u64::MAX - 1);
        let t_ref_c = self.washer.pzt_temperature.reference_c;
        let mut temperature = || match self.temperature_range_c {
            Some([lo, hi]) => temp_rng.gen_range(lo..=hi),
            None => t_ref_c,
        };
        let mut score = Score::default();
        let mut install = Vec::with_capacity(self.bolts_per_hub as usize);
        for h in 0..self.n_hubs {
            clf.reset();
            if let Some(t_ref) = self.reference_torque_ftlb {
                install.clear();
                for b in 0..self.bolts_per_hub {
                    let idx = h * self.bolts_per_hub + b;
                    let w = WasherSim::draw(self.washer, self.seed, idx);
                    let mut rng = WasherSim::reference_noise_rng(self.seed, idx);
                    w.sweep_at_into(t_ref, temperature(), &mut rng, &mut buf)?;
                    if let Ok(e) = est.estimate(buf.freq_hz(), buf.z_ohm()) {
                        install.push(InstallSweep {
                            bolt_id: b + 1,
                            torque_ftlb: t_ref,
                            damping_ratio: e.damping_ratio,
                            c0_f: e.c0_f,
                        });
                    }
                }
                clf = BoltClassifier::new(cfg, cal.with_references(&install)?)?;
            }
            for b in 0..self.bolts_per_hub {
                let idx = h * self.bolts_per_hub + b;
                let w = WasherSim::draw(self.washer, self.seed, idx);
                let mut rng = WasherSim::noise_rng(self.seed, idx);
                let t = torque_rng.gen_range(0.0..=self.max_torque_ftlb);
                w.sweep_at_into(t, temperature(), &mut rng, &mut buf)?;
                let r = clf.classify(b + 1, buf.freq_hz(), buf.z_ohm());
                score.add(&cfg.thresholds, t, &r);
                f(t, &r);
            }
        }
        Ok(score)
    }
}

/// One reading of the CX-100 scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenarioReading {
    /// Time, s.
    pub t_s: f64,
    /// True torque, ft-lb.
    pub true_torque_ftlb: f64,
    /// The classifier's reading.
    pub reading: BoltReading,
}

/// Runs the CX-100 scenario through a classifier: every bolt swept every `sweep_period_s`.
///
/// # Errors
/// As [`HubTorqueCampaign::run`].
pub fn cx100_campaign(
    scenario: HubScenarioConfig,
    cfg: ClassifierConfig,
    cal: &Calibration,
) -> Result<(Score, Vec<ScenarioReading>), CampaignError> {
    let mut hub = HubScenario::new(scenario)?;
    let mut clf = BoltClassifier::new(cfg, cal.clone())?;
    let mut buf =
        SweepBuffer::with_capacity(MAX_SWEEP_POINTS.max(hub.config().washer.sweep.n_points));
    let ids = hub.bolt_ids().to_vec();
    let period = hub.config().sweep_period_s.max(1e-3);
    let n_steps = (hub.config().duration_s / period).floor() as u64;
    let mut score = Score::default();
    let mut out = Vec::new();
    for k in 0..n_steps {
        let t_s = k as f64 * period;
        for &id in &ids {
            let truth = hub.sweep_into(id, t_s, &mut buf)?;
            let r = clf.classify(id, buf.freq_hz(), buf.z_ohm());
            score.add(&cfg.thresholds, truth.torque_ftlb, &r);
            out.push(ScenarioReading {
                t_s,
                true_torque_ftlb: truth.torque_ftlb,
                reading: r,
            });
        }
    }
    Ok((score, out))
}

/// Campaign errors.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// The simulator refused.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The classifier refused its configuration.
    #[error(transparent)]
    Classifier(#[from] ClassifierError),
    /// An install reference was refused.
    #[error(transparent)]
    Reference(#[from] CalibrationError),
}

#[cfg(test)]
#[path = "campaign_tests.rs"]
mod tests;
