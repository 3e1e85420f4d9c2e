//! What `hubwatch model` reports: the discrete model, the steady-state gain and its DARE
//! residuals, the SSKF's σ, the invariant zeros, and the FE against the analytic frequencies.
//! A plain struct (serialisable as the `--json` output); the command only prints it.

use serde::Serialize;

use super::build::build_from_model;
use super::config::TipFilterConfig;
use super::design::{FilterModel, model_spec};
use super::dmakf::{DmAkf, ForceStats};
use super::filter::KalmanError;
use super::gdm;
use super::sskf::Sskf;
use crate::model::analytic::analytic_freq_hz;

/// The model report of one filter configuration.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    /// Preset name.
    pub preset: String,
    /// The physical model the matrices come from (after `n_elements` and `calibrate_f1_hz`):
    /// length, section, E, density, element count, force, sensor and read-out positions,
    /// damping; or the 2-DOF masses, springs and dampers.
    pub physical: crate::model::ModelSpec,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// State count.
    pub n_states: usize,
    /// FE natural frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// Feedthrough D, (m/s²)/N.
    pub feedthrough_mps2_per_n: f64,
    /// A_d, row by row.
    pub a_d: Vec<Vec<f64>>,
    /// B_d.
    pub b_d: Vec<f64>,
    /// Output row C.
    pub c: Vec<f64>,
    /// Deflection row.
    pub d_row: Vec<f64>,
    /// SSKF gain K.
    pub sskf_gain: Vec<f64>,
    /// SSKF deflection σ, m.
    pub sskf_sigma_m: Option<f64>,
    /// The DM-AKF of this configuration's `[tip]` tuning: its σ (covariance analysis) and
    /// round 1's (its walk model's P⁺), and its memory (`None` when it cannot be designed:
    /// then `dm_akf_refused` says why).
    pub dm_akf: Option<DmAkfReport>,
    /// Why the DM-AKF of this configuration could not be designed.
    pub dm_akf_refused: Option<String>,
    /// DARE residual, balanced coordinates.
    pub dare_residual_balanced: f64,
    /// DARE residual, raw coordinates.
    pub dare_residual_raw: f64,
    /// DARE residual in the modal coordinates it was solved in.
    pub dare_residual_modal: Option<f64>,
    /// Largest invariant-zero radius (`None` without feedthrough).
    pub max_zero_radius: Option<f64>,
    /// Doubling steps of the DARE.
    #[serde(skip)]
    pub dare_iterations: usize,
    /// Euler–Bernoulli frequencies of modes 1–4 for a uniform beam, Hz.
    #[serde(skip)]
    pub analytic_freq_hz: Option<[f64; 4]>,
}

/// The DM-AKF's σ as `hubwatch model` reports it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DmAkfReport {
    /// The deflection σ it reports: its gain's stationary error σ when the force is the
    /// `[tip]` Gauss–Markov process and the sensor noise σ_v, m.
    pub sigma_m: f64,
    /// The σ of its own random-walk model (P⁺ of the DARE), m.
    pub walk_model_sigma_m: f64,
    /// −Δt/ln ρ(Φ), s.
    pub memory_s: f64,
    /// DARE residual.
    pub dare_residual: f64,
    /// The force statistics σ is stated for: stationary σ, N, and bandwidth, Hz.
    pub force: (f64, f64),
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

impl ModelReport {
    /// Builds the model and the SSKF of `config` and reports them.
    ///
    /// # Errors
    /// Model, DARE and configuration errors.
    pub fn new(config: &TipFilterConfig) -> Result<Self, KalmanError> {
        let model = FilterModel::new(config)?;
        let sskf = Sskf::new(&model)?;
        let sol = sskf.design();
        let sigma = {
            let mut f = build_from_model(config, &model)?;
            f.step(0.0).ok().map(|e| e.sigma_m)
        };
        let spec = model_spec(config)?;
        let dm_akf = DmAkf::new(
            &model,
            config.walk_per_sample(),
            config.dummy_per_sample(),
            ForceStats {
                sigma_n: config.force_sigma_n,
                bandwidth_hz: config.force_bandwidth_hz,
            },
        )
        .map(|f| DmAkfReport {
            sigma_m: f.step_sigma_m(),
            walk_model_sigma_m: f.walk_model_sigma_m(),
            memory_s: f.memory_s(),
            dare_residual: f.dare_residual(),
            force: (config.force_sigma_n, config.force_bandwidth_hz),
        });
        let (dm_akf, dm_akf_refused) = match dm_akf {
            Ok(d) => (Some(d), None),
            Err(e) => (None, Some(e.to_string())),
        };
        Ok(Self {
            preset: config.preset.to_string(),
            rate_hz: config.rate_hz,
            n_states: model.n_states(),
            freq_hz: model.freq_hz.clone(),
            feedthrough_mps2_per_n: model.dm.d,
            a_d: rows(&model.dm.a),
            b_d: model.dm.b.iter().copied().collect(),
            c: model.dm.c.iter().copied().collect(),
            d_row: model.dm.d_row.iter().copied().collect(),
            sskf_gain: sol.k.iter().copied().collect(),
            sskf_sigma_m: sigma,
            dm_akf,
            dm_akf_refused,
            dare_residual_balanced: sol.residual_balanced,
            dare_residual_raw: sol.residual_raw,
            dare_residual_modal: sol.residual_modal,
            max_zero_radius: gdm::max_zero_radius(&model).ok(),
            dare_iterations: sol.iterations,
            analytic_freq_hz: analytic_freq_hz(&spec),
            physical: spec,
        })
    }
}
