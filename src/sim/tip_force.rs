//! Force waveforms of the truth simulator: chirp, sine, impulse chain, band-limited random.
//! Stateful and allocation-free after construction; times must be non-decreasing.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::tip::{SimError, TipSimConfig};
use crate::kalman::biquad::{Band, Butterworth};

/// Force waveform family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExcitationKind {
    /// Linear chirp `f_lo_hz → f_hi_hz` over `seconds`, amplitude `amplitude_n`; a stream
    /// that runs longer restarts the sweep every `seconds`.
    #[default]
    Chirp,
    /// Sine at `sine_hz`, amplitude `amplitude_n`.
    Sine,
    /// Half-sine impulses of `impulse_s`, uniform 4–12 N, every uniform 1–2 s.
    Impulses,
    /// Gaussian white noise low-passed (4th-order Butterworth) at `f_hi_hz`, RMS `amplitude_n`.
    Random,
}

impl ExcitationKind {
    /// All kinds.
    pub const ALL: [ExcitationKind; 4] = [Self::Chirp, Self::Sine, Self::Impulses, Self::Random];

    /// Command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Chirp => "chirp",
            Self::Sine => "sine",
            Self::Impulses => "impulses",
            Self::Random => "random",
        }
    }
}

impl fmt::Display for ExcitationKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ExcitationKind {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or(SimError::BadConfig {
                field: "excitation",
                value: f64::NAN,
            })
    }
}

/// How the force varies between sub-steps of the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Hold {
    /// Held constant over each sub-step (exactly what a ZOH filter model assumes).
    #[default]
    Zoh,
    /// Linear between sub-steps (first-order hold): a continuous force, as a real one is.
    Foh,
}

impl FromStr for Hold {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "zoh" => Ok(Hold::Zoh),
            "foh" => Ok(Hold::Foh),
            _ => Err(SimError::BadConfig {
                field: "hold",
                value: f64::NAN,
            }),
        }
    }
}

/// Stateful force waveform (allocation-free after construction).
#[derive(Debug, Clone)]
pub(crate) struct ForceGen {
    kind: ExcitationKind,
    amplitude_n: f64,
    f_lo_hz: f64,
    sweep_rate_hzps: f64,
    sweep_s: f64,
    sine_hz: f64,
    impulse_s: f64,
    next_impulse_s: f64,
    impulse_start_s: f64,
    impulse_n: f64,
    lowpass: Option<Butterworth>,
    white_scale: f64,
    rng: ChaCha8Rng,
}

impl ForceGen {
    pub(crate) fn new(c: &TipSimConfig, sub_rate_hz: f64) -> Result<Self, SimError> {
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        rng.set_stream(2 * c.channel);
        let (lowpass, white_scale) = if c.excitation == ExcitationKind::Random {
            let lp = Butterworth::new(Band::LowPass, 4, c.f_hi_hz, sub_rate_hz).map_err(|_| {
                SimError::BadConfig {
                    field: "f_hi_hz",
                    value: c.f_hi_hz,
                }
            })?;
            // Math note: a 4th-order Butterworth has noise bandwidth B·(π/8)/sin(π/8) = 1.026B,
            // so white noise of σ_w gives σ_w²·2·1.026B/f_s out; scale σ_w to the target RMS.
            let enbw = (std::f64::consts::PI / 8.0) / (std::f64::consts::PI / 8.0).sin();
            (
                Some(lp),
                c.amplitude_n * (sub_rate_hz / (2.0 * enbw * c.f_hi_hz)).sqrt(),
            )
        } else {
            (None, 0.0)
        };
        let mut g = Self {
            kind: c.excitation,
            amplitude_n: c.amplitude_n,
            f_lo_hz: c.f_lo_hz,
            sweep_rate_hzps: (c.f_hi_hz - c.f_lo_hz) / c.seconds,
            sweep_s: c.seconds,
            sine_hz: c.sine_hz,
            impulse_s: c.impulse_s,
            next_impulse_s: 0.0,
            impulse_start_s: f64::NEG_INFINITY,
            impulse_n: 0.0,
            lowpass,
            white_scale,
            rng,
        };
        g.next_impulse_s = g.rng.gen_range(0.5..1.0);
        Ok(g)
    }

    /// Force at time `t_s`; times must be non-decreasing.
    pub(crate) fn at(&mut self, t_s: f64) -> f64 {
        use std::f64::consts::{PI, TAU};
        match self.kind {
            ExcitationKind::Chirp => {
                let t_s = t_s % self.sweep_s;
                self.amplitude_n
                    * (TAU * (self.f_lo_hz * t_s + 0.5 * self.sweep_rate_hzps * t_s * t_s)).sin()
            }
            ExcitationKind::Sine => self.amplitude_n * (TAU * self.sine_hz * t_s).sin(),
            ExcitationKind::Impulses => {
                if t_s >= self.next_impulse_s {
                    self.impulse_start_s = self.next_impulse_s;
                    self.impulse_n = self.rng.gen_range(4.0..12.0);
                    self.next_impulse_s += self.rng.gen_range(1.0..2.0);
                }
                let tau = t_s - self.impulse_start_s;
                if (0.0..self.impulse_s).contains(&tau) {
                    self.impulse_n * (PI * tau / self.impulse_s).sin()
                } else {
                    0.0
                }
            }
            ExcitationKind::Random => {
                let w: f64 = StandardNormal.sample(&mut self.rng);
                match self.lowpass.as_mut() {
                    Some(lp) => lp.process(w * self.white_scale),
                    None => 0.0,
                }
            }
        }
    }
}
