//! The filter's model: discrete beam plus noise statistics, and the decorrelated form.
//!
//! Math note (SCIENCE §2): with the unknown force held as discrete white noise u ~ (0, σ_u²),
//! x' = A_d x + B_d u + w_m, y = C x + D u + v:
//! Q = σ_u²B_dB_dᵀ + Q_m, R = σ_u²D² + σ_v², S = σ_u²B_dD.
//! Decorrelating, Ã = A_d − SR⁻¹C and Q̃ = Q − SR⁻¹Sᵀ, the prediction gains the term SR⁻¹y_k.
//! Model error enters through forces on every DOF, Q_m = q_f²B_allB_allᵀ (never q·I).

use nalgebra::{DMatrix, DVector};

use super::config::TipFilterConfig;
use super::filter::KalmanError;
use crate::model::{ContinuousModel, DiscreteModel, ModelSpec, discretise, modes};

/// Discrete model and noise of one filter design.
#[derive(Debug, Clone)]
pub struct FilterModel {
    /// The discrete model (ZOH, or FOH in the state ξ = x − Γ₁u: same form, B′ and D′).
    pub dm: DiscreteModel,
    /// Q, full process-noise covariance.
    pub q: DMatrix<f64>,
    /// R, output-noise variance (force through D plus sensor), (m/s²)².
    pub r: f64,
    /// S, process/output cross-covariance.
    pub s: DVector<f64>,
    /// Ã = A_d − SR⁻¹C.
    pub a_tilde: DMatrix<f64>,
    /// Q̃ = Q − SR⁻¹Sᵀ.
    pub q_tilde: DMatrix<f64>,
    /// Velocity scale of the balanced coordinates, 1/√(ω₁ω_max).
    pub vel_scale: f64,
    /// Natural frequencies of the filter model, Hz.
    pub freq_hz: Vec<f64>,
    /// Sensor noise σ_v used, m/s².
    pub sigma_v_mps2: f64,
    /// Force RMS σ_u used, N.
    pub sigma_u_n: f64,
    /// Modal balancing transform T (x_m = T x = [η; η'/ω]) and its inverse, for the DARE.
    pub modal_balance: Option<(DMatrix<f64>, DMatrix<f64>)>,
    /// The continuous model it was discretised from (`None` when built from a discrete one):
    /// the Gauss–Markov filter discretises it jointly with its force state.
    pub continuous: Option<ContinuousModel>,
}

/// The model specification the configuration describes (preset, mesh, calibration).
///
/// # Errors
/// [`KalmanError::Model`] for an invalid preset change.
pub fn model_spec(config: &TipFilterConfig) -> Result<ModelSpec, KalmanError> {
    let mut spec = config
        .preset
        .spec()
        .perturbed(&Default::default(), config.n_elements);
    if let Some(f1_hz) = config.calibrate_f1_hz {
        spec = spec.calibrated_to_f1(f1_hz)?;
    }
    Ok(spec)
}

impl FilterModel {
    /// Builds the design model for `config`.
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] for non-positive noise levels; model errors.
    pub fn new(config: &TipFilterConfig) -> Result<Self, KalmanError> {
        if config.per_sample_key().is_some() {
            return Err(KalmanError::PerSampleKey);
        }
        let (sigma_u_n, sigma_v_mps2) = (config.sigma_u_per_sample(), config.sigma_v_per_sample());
        for (field, value) in [
            ("force_psd_n2_per_hz", sigma_u_n),
            ("accel_noise_mps2_per_rthz", sigma_v_mps2),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KalmanError::BadConfig { field, value });
            }
        }
        if !(config.model_error_ratio.is_finite() && config.model_error_ratio >= 0.0) {
            return Err(KalmanError::BadConfig {
                field: "model_error_ratio",
                value: config.model_error_ratio,
            });
        }
        let spec = model_spec(config)?;
        let mut sys = spec.second_order()?;
        if let Some(k) = config.modes {
            sys = sys.reduced(k)?;
        }
        let md = modes(&sys.k, &sys.m)?;
        let freq_hz = md.freq_hz();
        let (w1, wmax) = (md.omega_rps[0], md.omega_rps[md.omega_rps.len() - 1]);
        let vel_scale = 1.0 / (w1 * wmax).sqrt();
        let cm = ContinuousModel::from_second_order(&sys)?;
        let dm = discretise(&cm, config.rate_hz, config.effective_hold())?;
        let mut fm = Self::from_discrete(
            dm,
            sigma_u_n,
            sigma_v_mps2,
            config.model_error_ratio,
            vel_scale,
            freq_hz,
        );
        // Math note: with ΦᵀMΦ = I, η = ΦᵀM q and Φ⁻¹ = ΦᵀM; T = blockdiag(ΦᵀM, Ω⁻¹ΦᵀM).
        let n = sys.n_dof();
        if md.omega_rps.iter().all(|w| *w > 0.0) {
            let phit_m = md.shapes.transpose() * &sys.m;
            let mut t = DMatrix::zeros(2 * n, 2 * n);
            let mut t_inv = DMatrix::zeros(2 * n, 2 * n);
            t.view_mut((0, 0), (n, n)).copy_from(&phit_m);
            t_inv.view_mut((0, 0), (n, n)).copy_from(&md.shapes);
            for i in 0..n {
                let w = md.omega_rps[i];
                t.view_mut((n + i, n), (1, n))
                    .copy_from(&(phit_m.row(i) / w));
                t_inv
                    .view_mut((n, n + i), (n, 1))
                    .copy_from(&(md.shapes.column(i) * w));
            }
            fm.modal_balance = Some((t, t_inv));
        }
        fm.continuous = Some(cm);
        Ok(fm)
    }

    /// The noise model and decorrelated form of an already discretised model.
    #[must_use]
    pub fn from_discrete(
        dm: DiscreteModel,
        sigma_u_n: f64,
        sigma_v_mps2: f64,
        model_error_ratio: f64,
        vel_scale: f64,
        freq_hz: Vec<f64>,
    ) -> Self {
        let su2 = sigma_u_n * sigma_u_n;
        let qf = model_error_ratio * sigma_u_n;
        let q = &dm.b * dm.b.transpose() * su2 + &dm.b_all * dm.b_all.transpose() * (qf * qf);
        let q = (&q + q.transpose()) * 0.5;
        let r = su2 * dm.d * dm.d + sigma_v_mps2 * sigma_v_mps2;
        let s = &dm.b * (su2 * dm.d);
        let a_tilde = &dm.a - &s * &dm.c / r;
        let q_tilde = &q - &s * s.transpose() / r;
        let q_tilde = (&q_tilde + q_tilde.transpose()) * 0.5;
        Self {
            dm,
            q,
            r,
            s,
            a_tilde,
            q_tilde,
            vel_scale,
            freq_hz,
            sigma_v_mps2,
            sigma_u_n,
            modal_balance: None,
            continuous: None,
        }
    }

    /// Number of states.
    #[must_use]
    pub fn n_states(&self) -> usize {
        self.dm.a.nrows()
    }
}
