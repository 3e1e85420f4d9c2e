//! The beam driven by a band-limited (Gauss–Markov) force, discretised jointly: the force
//! is a state of a stationary 2nd-order low-pass driven by white noise, so it varies
//! continuously inside each sample (no hold) and its low-frequency content is bounded.
//!
//! Math note: z = [x; u; u̇] with ẋ = A_c x + B_c u and ü + 2ζω_u u̇ + ω_u² u = w(t),
//! E[w(t)w(t+τ)] = S_w δ(τ). The stationary variance of u is S_w/(4ζω_u³), so
//! S_w = 4ζω_u³σ_F² gives Var u = σ_F² and Var u̇ = ω_u²σ_F² (two-sided force PSD
//! S_u(ω) = S_w/|ω_u² − ω² + 2jζω_uω|², flat at 4ζσ_F²/ω_u below ω_u). A_aug =
//! [[A_c, B_c, 0], [0, 0, 1], [0, −ω_u², −2ζω_u]], W = blockdiag(W_m, 0, S_w) with W_m the
//! model-error forces on every DOF; Φ = e^{A_aug Δt}, Q = ∫₀^Δt e^{A_aug s} W e^{A_augᵀ s} ds
//! (Van Loan). The accelerometer reads y = [C, D, 0]z + v.

use nalgebra::{DMatrix, RowDVector};

use super::discrete::{ContinuousModel, van_loan};
use super::error::ModelError;

/// The damping of the force's shaping filter: 1/√2, a 2nd-order Butterworth (maximally flat
/// up to f_u).
pub const FORCE_DAMPING: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The continuous augmented system (beam + force shaping filter).
#[derive(Debug, Clone)]
pub struct GaussMarkovModel {
    /// A_aug, (n+2)×(n+2).
    pub a: DMatrix<f64>,
    /// W, the white-noise intensity GQ_cGᵀ of the augmented state.
    pub w: DMatrix<f64>,
    /// Accelerometer row [C, D, 0].
    pub h: RowDVector<f64>,
    /// Deflection row [d_row, 0, 0].
    pub d_row: RowDVector<f64>,
    /// Deflection-rate row [v_row, 0, 0].
    pub v_row: RowDVector<f64>,
}

impl GaussMarkovModel {
    /// Augments `cm` with a force of stationary σ `sigma_f_n` (N) and bandwidth
    /// `bandwidth_hz` (the shaping filter's natural frequency), plus model-error forces on
    /// every DOF of intensity `model_error_ratio²` times the force's low-frequency PSD.
    ///
    /// # Errors
    /// [`ModelError::BadProperty`] (index 0: σ, 1: bandwidth, 2: ratio) for a non-positive
    /// or non-finite σ or bandwidth, or a negative ratio.
    pub fn new(
        cm: &ContinuousModel,
        sigma_f_n: f64,
        bandwidth_hz: f64,
        model_error_ratio: f64,
    ) -> Result<Self, ModelError> {
        for (index, value, ok) in [
            (0, sigma_f_n, sigma_f_n > 0.0),
            (1, bandwidth_hz, bandwidth_hz > 0.0),
            (2, model_error_ratio, model_error_ratio >= 0.0),
        ] {
            if !(ok && value.is_finite()) {
                return Err(ModelError::BadProperty { index, value });
            }
        }
        let n = cm.n_states();
        let (wu, z) = (2.0 * std::f64::consts::PI * bandwidth_hz, FORCE_DAMPING);
        let mut a = DMatrix::zeros(n + 2, n + 2);
        a.view_mut((0, 0), (n, n)).copy_from(&cm.a);
        a.view_mut((0, n), (n, 1)).copy_from(&cm.b);
        a[(n, n + 1)] = 1.0;
        a[(n + 1, n)] = -wu * wu;
        a[(n + 1, n + 1)] = -2.0 * z * wu;
        let s_w = 4.0 * z * wu.powi(3) * sigma_f_n * sigma_f_n;
        // Two-sided PSD of u at low frequency: S_w/ω_u⁴ = 4ζσ_F²/ω_u.
        let q_m = model_error_ratio * model_error_ratio * 4.0 * z * sigma_f_n * sigma_f_n / wu;
        let mut w = DMatrix::zeros(n + 2, n + 2);
        w.view_mut((0, 0), (n, n))
            .copy_from(&(&cm.b_all * cm.b_all.transpose() * q_m));
        w[(n + 1, n + 1)] = s_w;
        let mut h = RowDVector::zeros(n + 2);
        h.columns_mut(0, n).copy_from(&cm.c);
        h[n] = cm.d;
        let mut d_row = RowDVector::zeros(n + 2);
        d_row.columns_mut(0, n).copy_from(&cm.d_row);
        let mut v_row = RowDVector::zeros(n + 2);
        v_row.columns_mut(0, n).copy_from(&cm.v_row);
        Ok(Self {
            a,
            w,
            h,
            d_row,
            v_row,
        })
    }

    /// Number of states (beam + 2).
    #[must_use]
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// Φ = e^{A_aug Δt} and Q (Van Loan) at `rate_hz`.
    ///
    /// Math note: the Van Loan block holds e^{−AΔt}, which grows like e^{ζ_max ω_max Δt} for
    /// the heavily damped top modes (≈ e^{150} at 1 kHz for `blade-1m-tip`) and would lose
    /// Q's digits; so the block exponential is taken over h = Δt/2^k with ‖A‖₁h ≤ 1 and the
    /// step composed exactly: Φ(2h) = Φ(h)², Q(2h) = Q(h) + Φ(h)Q(h)Φ(h)ᵀ.
    ///
    /// # Errors
    /// [`ModelError::BadRate`] outside [`super::discrete::RATE_RANGE_HZ`],
    /// [`ModelError::NonFinite`] if the exponential overflows.
    pub fn discretise(&self, rate_hz: f64) -> Result<(DMatrix<f64>, DMatrix<f64>), ModelError> {
        let (lo, hi) = super::discrete::RATE_RANGE_HZ;
        if !(rate_hz.is_finite() && (lo..=hi).contains(&rate_hz)) {
            return Err(ModelError::BadRate { rate_hz });
        }
        let dt = 1.0 / rate_hz;
        let norm1 = (0..self.a.ncols())
            .map(|j| self.a.column(j).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let k = (norm1 * dt).log2().ceil().clamp(0.0, 60.0) as i32;
        let (mut phi, mut q) = van_loan(&self.a, &self.w, dt / 2f64.powi(k))?;
        for _ in 0..k {
            q = &q + &phi * &q * phi.transpose();
            q = (&q + q.transpose()) * 0.5;
            phi = &phi * &phi;
        }
        if phi.iter().chain(q.iter()).any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite);
        }
        Ok((phi, q))
    }
}

#[cfg(test)]
#[path = "gauss_markov_tests.rs"]
mod tests;
