//! Truth simulation of the beam: excitation, exact discrete response, noisy accelerometer.
//!
//! The "true" beam is a [`ModelSpec`] (normally finer than the filter's, optionally with
//! E/mass/damping/sensor-position mismatch: no inverse crime). Its damping is proportional,
//! so it decouples into modes, each propagated exactly by its own 2×2 ZOH map with the force
//! held over each sub-step (`oversample` sub-steps per output sample). Per sample that is
//! ~12 flops per mode and no allocation, cheap enough for 50 kHz streaming.
//!
//! Random streams are ChaCha8 seeded by `seed`; channel `c` uses stream 2c for the force and
//! 2c + 1 for the sensor noise, so channels are independent and each reproducible alone.
//! Units: s, N, m, m/s, m/s².
//!
//! # Streaming use (the sensor simulator)
//! ```
//! use hubwatch::sim::tip::{TipSimConfig, TipSimulator};
//! let config = TipSimConfig { noise_sigma_mps2: Some(0.6), ..TipSimConfig::default() };
//! let mut sim = TipSimulator::new(&config).unwrap(); // allocates; do it before the loop
//! for _ in 0..1000 {
//!     let s = sim.next_sample(); // allocation-free
//!     assert!(s.accel_mps2.is_finite() && s.deflection_m.is_finite());
//! }
//! ```

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::model::{ModelSpec, expm, modes};

use force::ForceGen;

pub mod config;
pub mod eval;
mod force;
pub mod matrix;
pub mod sensitivity;
pub mod targets;

pub use config::{ExcitationKind, Hold, SimError, TipSimConfig};

/// One output sample of the truth run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthSample {
    /// Sample time, s.
    pub t_s: f64,
    /// Force held from this sample to the next, N.
    pub force_n: f64,
    /// True tip deflection, m.
    pub deflection_m: f64,
    /// True tip velocity, m/s.
    pub velocity_mps: f64,
    /// Noise-free acceleration at the sensor, m/s².
    pub accel_true_mps2: f64,
    /// Measured acceleration (with noise), m/s².
    pub accel_mps2: f64,
}

/// One mode's exact 2×2 discrete map and its output weights.
#[derive(Debug, Clone, Copy)]
struct ModeMap {
    a: [[f64; 2]; 2],
    b: [f64; 2],
    /// FOH slope term: response to the force ramp over a sub-step (zero for ZOH).
    b1: [f64; 2],
    /// φᵀs_p, N → modal force.
    p: f64,
    /// ω², 2ζω.
    k: f64,
    c: f64,
    /// s_aᵀφ, s_dᵀφ.
    sa: f64,
    sd: f64,
}

/// The streaming truth generator: call [`TipSimulator::next_sample`] once per sample.
#[derive(Debug, Clone)]
pub struct TipSimulator {
    maps: Vec<ModeMap>,
    state: Vec<[f64; 2]>,
    force: ForceGen,
    noise_rng: ChaCha8Rng,
    sigma_v_mps2: f64,
    dt_s: f64,
    sub_dt_s: f64,
    oversample: usize,
    k: u64,
    /// Force at the current sub-step, and whether it has been drawn yet.
    u_now: Option<f64>,
    freq_hz: Vec<f64>,
}

impl TipSimulator {
    /// Builds the truth model and, for `noise_pct`, measures the RMS acceleration in a
    /// noise-free pre-run of `rms_window_s` (default the whole run).
    ///
    /// # Errors
    /// [`SimError::BadConfig`] for out-of-range values, model errors,
    /// [`SimError::NonProportionalDamping`].
    pub fn new(config: &TipSimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let spec = truth_spec(config);
        let mut sim = Self::from_spec(&spec, config)?;
        sim.sigma_v_mps2 = match config.noise_sigma_mps2 {
            Some(s) if s.is_finite() && s >= 0.0 => s,
            Some(s) => {
                return Err(SimError::BadConfig {
                    field: "noise_sigma_mps2",
                    value: s,
                });
            }
            None => {
                let window_s = config
                    .rms_window_s
                    .unwrap_or(config.seconds)
                    .clamp(0.0, config.seconds);
                let n = ((window_s * config.rate_hz) as usize).max(1);
                let mut pre = sim.clone();
                let sum_sq: f64 = (0..n)
                    .map(|_| pre.next_sample().accel_true_mps2.powi(2))
                    .sum();
                config.noise_pct / 100.0 * (sum_sq / n as f64).sqrt()
            }
        };
        Ok(sim)
    }

    fn from_spec(spec: &ModelSpec, config: &TipSimConfig) -> Result<Self, SimError> {
        let sys = spec.second_order()?;
        let md = modes(&sys.k, &sys.m)?;
        let phi = &md.shapes;
        let cm = phi.transpose() * &sys.c * phi;
        let n = sys.n_dof();
        let mut coupling = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    coupling = coupling.max(
                        cm[(i, j)].abs()
                            / (cm[(i, i)] * cm[(j, j)])
                                .abs()
                                .sqrt()
                                .max(f64::MIN_POSITIVE),
                    );
                }
            }
        }
        // Rayleigh and modal damping decouple to round-off (~1e-12 relative); anything at
        // 1e-8 is a genuinely non-proportional damper.
        if coupling > 1e-8 {
            return Err(SimError::NonProportionalDamping { coupling });
        }
        let sub_dt_s = 1.0 / (config.rate_hz * config.oversample as f64);
        let mut maps = Vec::with_capacity(n);
        for i in 0..n {
            let (w, c) = (md.omega_rps[i], cm[(i, i)]);
            // Math note: with z = [η, η', u, u̇] and ü = 0, expm(MΔt) gives the ZOH term in
            // column 2 and ∫₀^Δt e^{A(Δt−s)}B s ds in column 3; dividing the latter by Δt gives
            // the response to a unit force change spread linearly over the sub-step.
            #[rustfmt::skip]
            let aug = DMatrix::from_row_slice(4, 4, &[
                0.0, 1.0, 0.0, 0.0,
                -w * w, -c, 1.0, 0.0,
                0.0, 0.0, 0.0, 1.0,
                0.0, 0.0, 0.0, 0.0,
            ]) * sub_dt_s;
            let e = expm(&aug)?;
            let foh = config.hold == Hold::Foh;
            maps.push(ModeMap {
                a: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]],
                b: [e[(0, 2)], e[(1, 2)]],
                b1: if foh {
                    [e[(0, 3)] / sub_dt_s, e[(1, 3)] / sub_dt_s]
                } else {
                    [0.0; 2]
                },
                p: phi.column(i).dot(&sys.s_p),
                k: w * w,
                c,
                sa: phi.column(i).dot(&sys.s_a),
                sd: phi.column(i).dot(&sys.s_d),
            });
        }
        let mut noise_rng = ChaCha8Rng::seed_from_u64(config.seed);
        noise_rng.set_stream(2 * config.channel + 1);
        Ok(Self {
            state: vec![[0.0; 2]; n],
            maps,
            force: ForceGen::new(config, config.rate_hz * config.oversample as f64)?,
            noise_rng,
            sigma_v_mps2: 0.0,
            dt_s: 1.0 / config.rate_hz,
            sub_dt_s,
            oversample: config.oversample,
            k: 0,
            u_now: None,
            freq_hz: md.freq_hz(),
        })
    }

    /// Sensor noise σ in use, m/s².
    #[must_use]
    pub fn sigma_v_mps2(&self) -> f64 {
        self.sigma_v_mps2
    }

    /// Natural frequencies of the true beam, Hz.
    #[must_use]
    pub fn freq_hz(&self) -> &[f64] {
        &self.freq_hz
    }

    /// The next sample: outputs at t_k = k/rate, then the state advances to t_{k+1}.
    /// No allocation; ~12 flops per mode and sub-step.
    pub fn next_sample(&mut self) -> TruthSample {
        let t_s = self.k as f64 * self.dt_s;
        let u = match self.u_now {
            Some(u) => u,
            None => self.force.at(t_s),
        };
        let (mut d, mut v, mut a) = (0.0, 0.0, 0.0);
        for (m, x) in self.maps.iter().zip(&self.state) {
            d += m.sd * x[0];
            v += m.sd * x[1];
            a += m.sa * (m.p * u - m.k * x[0] - m.c * x[1]);
        }
        let noise: f64 = if self.sigma_v_mps2 > 0.0 {
            StandardNormal.sample(&mut self.noise_rng)
        } else {
            0.0
        };
        let sample = TruthSample {
            t_s,
            force_n: u,
            deflection_m: d,
            velocity_mps: v,
            accel_true_mps2: a,
            accel_mps2: a + self.sigma_v_mps2 * noise,
        };
        let mut us = u;
        for sub in 1..=self.oversample {
            // The force at the end of the sub-step (ZOH ignores it through b1 = 0 but still
            // draws it, so both holds see the same waveform and random stream).
            let u_next = self.force.at(t_s + sub as f64 * self.sub_dt_s);
            let du = u_next - us;
            for (m, x) in self.maps.iter().zip(self.state.iter_mut()) {
                let (f, df) = (m.p * us, m.p * du);
                *x = [
                    m.a[0][0] * x[0] + m.a[0][1] * x[1] + m.b[0] * f + m.b1[0] * df,
                    m.a[1][0] * x[0] + m.a[1][1] * x[1] + m.b[1] * f + m.b1[1] * df,
                ];
            }
            us = u_next;
        }
        self.u_now = Some(us);
        self.k += 1;
        sample
    }
}

/// The truth model a config describes: the preset, re-meshed and mismatched.
#[must_use]
pub fn truth_spec(config: &TipSimConfig) -> ModelSpec {
    config
        .preset
        .spec()
        .perturbed(&config.mismatch, config.truth_elements)
}

/// A whole run in columns.
#[derive(Debug, Clone, Default)]
pub struct TruthRecord {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Force, N.
    pub force_n: Vec<f64>,
    /// True deflection, m.
    pub deflection_m: Vec<f64>,
    /// True velocity, m/s.
    pub velocity_mps: Vec<f64>,
    /// Noise-free acceleration, m/s².
    pub accel_true_mps2: Vec<f64>,
    /// Measured acceleration, m/s².
    pub accel_mps2: Vec<f64>,
    /// Noise σ used, m/s².
    pub sigma_v_mps2: f64,
}

/// Batch run: `seconds·rate_hz` samples of the streaming generator.
///
/// # Errors
/// As [`TipSimulator::new`].
pub fn simulate(config: &TipSimConfig) -> Result<TruthRecord, SimError> {
    simulate_with(config, &mut |_, _| {})
}

/// [`simulate`], calling `progress(done, total)` every 1 % of the samples (for a progress
/// bar; it cannot change the record).
///
/// # Errors
/// As [`TipSimulator::new`].
pub fn simulate_with(
    config: &TipSimConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TruthRecord, SimError> {
    let mut sim = TipSimulator::new(config)?;
    let n = (config.seconds * config.rate_hz).round() as usize;
    let mut r = TruthRecord {
        sigma_v_mps2: sim.sigma_v_mps2(),
        ..Default::default()
    };
    for v in [
        &mut r.t_s,
        &mut r.force_n,
        &mut r.deflection_m,
        &mut r.velocity_mps,
        &mut r.accel_true_mps2,
        &mut r.accel_mps2,
    ] {
        v.reserve(n);
    }
    let every = (n / 100).max(1);
    for k in 0..n {
        if k % every == 0 {
            progress(k, n);
        }
        let s = sim.next_sample();
        r.t_s.push(s.t_s);
        r.force_n.push(s.force_n);
        r.deflection_m.push(s.deflection_m);
        r.velocity_mps.push(s.velocity_mps);
        r.accel_true_mps2.push(s.accel_true_mps2);
        r.accel_mps2.push(s.accel_mps2);
    }
    progress(n, n);
    Ok(r)
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
