//! Adaptive-level GM-AKF (`gm-akf-adaptive`): a bank of steady-state GM-AKF gains for force
//! levels σ_F on a log grid (same band f_u, same Φ), one selected per sample by covariance
//! matching of the accelerometer innovation; the state carries over on a switch and σ is the
//! selected member's.
//!
//! Math note: member i is the GM-AKF of σ_i = σ_F·r_i ([`BANK_RATIOS`]); Φ does not depend on
//! σ_i (only Q ∝ σ_i² does), so every member propagates the same state z. Each sample the
//! innovation e = y − h·z⁻ (independent of the member) updates the innovation power
//! p ← p + α(e² − p), α = 1 − e^{−Δt/τ} (τ = `force_adapt_s`, seconds: rate-free), and the
//! member with the predicted innovation variance S_i = hP_i⁻hᵀ + σ_v² nearest to p in
//! log (|ln p − ln S_i| smallest) is applied: z⁺ = z⁻ + K_i e, z⁻' = Φ_cl,i z⁻ + ΦK_i y.
//! σ = √(d P_i⁺ dᵀ), the selected member's. The gains are designed at construction (one DARE
//! per member); a step is one gemv, as in the GM-AKF, plus a scan of the bank.

use nalgebra::{DMatrix, DVector};

use super::design::FilterModel;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};
use super::gmakf::GmAkf;

/// The bank's force levels relative to the configured `force_sigma_n`: a half-decade log
/// grid from 1 to 10√10 (0.707 – 22.4 N at the default 0.707 N; a member at 100× failed the
/// DARE residual bound, 1.05e-9 > 1e-9, at 1 kHz). The configured level is the
/// floor: a grid reaching down to 1/√10 let the chirp sit at 0.22 N half of the time (its
/// innovations cannot tell 0.22 from 0.707 N: S differs by 11 % at 10 kHz), which made σ too
/// narrow (2σ coverage 83–86 %) and the estimate smaller (band NRMSE 10–12 %);
/// docs/accuracy.md, "An adaptive force level".
pub const BANK_RATIOS: [f64; 4] = [1.0, 3.162_277_660_168_379_5, 10.0, 31.622_776_601_683_793];

/// The member a (re)started filter uses: ratio 1, the configured `force_sigma_n`.
const START: usize = 0;

/// One bank member: what a GM-AKF of that σ_F applies per sample.
#[derive(Debug, Clone)]
struct Member {
    sigma_f_n: f64,
    phi_cl: DMatrix<f64>,
    gamma: DVector<f64>,
    k: DVector<f64>,
    d_k: f64,
    v_k: f64,
    s_acc: f64,
    ln_s: f64,
    sigma_m: f64,
}

/// The adaptive-level Gauss–Markov augmented filter.
#[derive(Debug, Clone)]
pub struct GmAkfAdaptive {
    bank: Vec<Member>,
    phi: DMatrix<f64>,
    h: DVector<f64>,
    d_a: DVector<f64>,
    v_a: DVector<f64>,
    /// EW smoothing factor per sample, α = 1 − e^{−Δt/τ}.
    alpha: f64,
    /// EW innovation power, (m/s²)².
    power: f64,
    selected: usize,
    switches: u64,
    z: DVector<f64>,
    tmp: DVector<f64>,
    counters: FilterCounters,
}

impl GmAkfAdaptive {
    /// Designs the bank for force levels `force_sigma_n`·[`BANK_RATIOS`], bandwidth
    /// `force_bandwidth_hz`, and the innovation-power time constant `adapt_s` (seconds).
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] naming `force_adapt_s` (not > 0 and finite) or a GM-AKF key;
    /// the GM-AKF's design errors for any member.
    pub fn new(
        model: &FilterModel,
        force_sigma_n: f64,
        force_bandwidth_hz: f64,
        adapt_s: f64,
    ) -> Result<Self, KalmanError> {
        if !(adapt_s.is_finite() && adapt_s > 0.0) {
            return Err(KalmanError::BadConfig {
                field: "force_adapt_s",
                value: adapt_s,
            });
        }
        let mut bank = Vec::with_capacity(BANK_RATIOS.len());
        let mut first: Option<GmAkf> = None;
        for r in BANK_RATIOS {
            let sigma_f_n = force_sigma_n * r;
            let g = GmAkf::new(model, sigma_f_n, force_bandwidth_hz, 0.0)?;
            bank.push(Member {
                sigma_f_n,
                phi_cl: g.phi_cl.clone(),
                gamma: g.gamma.clone(),
                k: g.gain().cloned().unwrap_or_else(|| DVector::zeros(0)),
                d_k: g.d_k,
                v_k: g.v_k,
                s_acc: g.s_acc,
                ln_s: g.s_acc.ln(),
                sigma_m: g.sigma_m,
            });
            first.get_or_insert(g);
        }
        let g = first.ok_or(KalmanError::BadConfig {
            field: "force_sigma_n",
            value: force_sigma_n,
        })?;
        let na = g.h.len();
        let alpha = -(-model.dm.dt_s / adapt_s).exp_m1();
        Ok(Self {
            power: bank[START].s_acc,
            bank,
            phi: g.phi.clone(),
            h: g.h.clone(),
            d_a: g.d_a.clone(),
            v_a: g.v_a.clone(),
            alpha,
            selected: START,
            switches: 0,
            z: DVector::zeros(na),
            tmp: DVector::zeros(na),
            counters: FilterCounters::default(),
        })
    }

    /// The bank's force levels σ_F, N, in bank order.
    pub fn bank_sigmas_n(&self) -> impl Iterator<Item = f64> + '_ {
        self.bank.iter().map(|m| m.sigma_f_n)
    }

    /// The bank's predicted innovation variances S_i, (m/s²)², in bank order.
    pub fn bank_innovation_vars(&self) -> impl Iterator<Item = f64> + '_ {
        self.bank.iter().map(|m| m.s_acc)
    }

    /// The selected member (index into the bank) and its force level σ_F, N.
    #[must_use]
    pub fn selected(&self) -> (usize, f64) {
        (self.selected, self.bank[self.selected].sigma_f_n)
    }

    /// Member switches so far.
    #[must_use]
    pub fn switches(&self) -> u64 {
        self.switches
    }

    /// The EW innovation power, (m/s²)².
    #[must_use]
    pub fn innovation_power(&self) -> f64 {
        self.power
    }

    /// The gain of member `i` (the bank's `K_i`), if there is one.
    #[must_use]
    pub fn member_gain(&self, i: usize) -> Option<&DVector<f64>> {
        self.bank.get(i).map(|m| &m.k)
    }

    /// The member whose S_i is nearest the innovation power in log.
    fn nearest(&self) -> usize {
        let lp = self.power.max(f64::MIN_POSITIVE).ln();
        let mut best = (self.selected, f64::INFINITY);
        for (i, m) in self.bank.iter().enumerate() {
            let d = (lp - m.ln_s).abs();
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }
}

impl TipFilter for GmAkfAdaptive {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let e = accel_mps2 - self.h.dot(&self.z);
        self.power += self.alpha * (e * e - self.power);
        let next = self.nearest();
        if next != self.selected {
            self.selected = next;
            self.switches += 1;
        }
        let m = &self.bank[self.selected];
        let est = TipEstimate {
            deflection_m: self.d_a.dot(&self.z) + m.d_k * e,
            velocity_mps: self.v_a.dot(&self.z) + m.v_k * e,
            sigma_m: m.sigma_m,
            innovation_mps2: e,
            innovation_var: m.s_acc,
        };
        self.tmp.gemv(1.0, &m.phi_cl, &self.z, 0.0);
        self.tmp.axpy(accel_mps2, &m.gamma, 1.0);
        std::mem::swap(&mut self.z, &mut self.tmp);
        self.counters.steps += 1;
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        let m = &self.bank[self.selected];
        let est = TipEstimate {
            deflection_m: self.d_a.dot(&self.z),
            velocity_mps: self.v_a.dot(&self.z),
            sigma_m: m.sigma_m,
            innovation_mps2: 0.0,
            innovation_var: m.s_acc,
        };
        self.tmp.gemv(1.0, &self.phi, &self.z, 0.0);
        std::mem::swap(&mut self.z, &mut self.tmp);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.z.fill(0.0);
        self.selected = START;
        self.power = self.bank[START].s_acc;
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::GmAkfAdaptive
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        Some(&self.bank[self.selected].k)
    }
}

#[cfg(test)]
#[path = "gmakf_adaptive_tests.rs"]
mod tests;
