//! The CX-100 hub scenario (paper, "Experimental Procedures"): six instrumented bolts at
//! 25 ft-lb, then bolt 4 loosened to 0, then bolts 4 and 9, then both retightened.
//!
//! Bolt ids: the paper names bolts 4 and 9 among six evenly spaced instrumented bolts and
//! gives no other labels; we use **1, 4, 6, 9, 12, 14** [ours]. Bolt at position `i` of
//! `bolt_ids` is washer `i` of `seed` (scatter stream `i`, noise stream `2³² + i`).
//!
//! Torque is piecewise linear: each [`TorqueEvent`] ramps its bolt from whatever torque it
//! has at `t_start_s` to `torque_ftlb` over `ramp_s`. Default timeline (s): 0–60 all tight;
//! 60–70 bolt 4 → 0; 120–130 bolt 9 → 0; 180–190 bolts 4 and 9 → 25; ends at 240.
#![forbid(unsafe_code)]

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{SimError, WasherConfig, WasherSim};
use crate::impedance::SweepBuffer;

/// One torque change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueEvent {
    /// Bolt whose torque changes.
    pub bolt_id: u32,
    /// Start of the ramp, s.
    pub t_start_s: f64,
    /// Ramp duration, s (0 = step).
    pub ramp_s: f64,
    /// Torque at the end of the ramp, ft-lb.
    pub torque_ftlb: f64,
}

/// Hub scenario parameters (embeddable as `[bolts.scenario]` in `hubwatch.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HubScenarioConfig {
    /// Seed of the washer population and the noise.
    pub seed: u64,
    /// Instrumented bolt ids.
    pub bolt_ids: Vec<u32>,
    /// Torque of every bolt at t = 0, ft-lb.
    pub initial_torque_ftlb: f64,
    /// Time between sweeps of one bolt, s (0.1–10).
    pub sweep_period_s: f64,
    /// Scenario length, s.
    pub duration_s: f64,
    /// Torque changes, in any order.
    pub events: Vec<TorqueEvent>,
    /// Washer population and analyser.
    pub washer: WasherConfig,
}

impl Default for HubScenarioConfig {
    fn default() -> Self {
        let ev = |bolt_id, t_start_s, torque_ftlb| TorqueEvent {
            bolt_id,
            t_start_s,
            ramp_s: 10.0,
            torque_ftlb,
        };
        Self {
            seed: 42,
            bolt_ids: vec![1, 4, 6, 9, 12, 14],
            initial_torque_ftlb: 25.0,
            sweep_period_s: 1.0,
            duration_s: 240.0,
            events: vec![
                ev(4, 60.0, 0.0),
                ev(9, 120.0, 0.0),
                ev(4, 180.0, 25.0),
                ev(9, 180.0, 25.0),
            ],
            washer: WasherConfig::default(),
        }
    }
}

/// Truth that goes with one simulated sweep (`BoltTruth` on the wire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoltTruthSample {
    /// Applied torque, ft-lb.
    pub torque_ftlb: f64,
    /// Exact damping of the coupled mode (fraction), NaN if the pole search failed.
    pub damping_ratio: f64,
    /// Its natural frequency, Hz (NaN likewise).
    pub natural_freq_hz: f64,
}

/// The running hub: one washer and one noise stream per bolt.
#[derive(Debug, Clone)]
pub struct HubScenario {
    cfg: HubScenarioConfig,
    washers: Vec<WasherSim>,
    noise: Vec<ChaCha8Rng>,
}

impl HubScenario {
    /// Draws the washers.
    ///
    /// # Errors
    /// [`SimError::BadBoltList`] for an empty list or a duplicate id,
    /// [`SimError::UnknownBolt`] for an event on a bolt not in the list.
    pub fn new(cfg: HubScenarioConfig) -> Result<Self, SimError> {
        if cfg.bolt_ids.is_empty() {
            return Err(SimError::BadBoltList { bolt_id: 0 });
        }
        for (i, id) in cfg.bolt_ids.iter().enumerate() {
            if cfg.bolt_ids[..i].contains(id) {
                return Err(SimError::BadBoltList { bolt_id: *id });
            }
        }
        if let Some(e) = cfg
            .events
            .iter()
            .find(|e| !cfg.bolt_ids.contains(&e.bolt_id))
        {
            return Err(SimError::UnknownBolt { bolt_id: e.bolt_id });
        }
        let mut events = cfg.events.clone();
        events.sort_by(|a, b| a.t_start_s.total_cmp(&b.t_start_s));
        let cfg = HubScenarioConfig { events, ..cfg };
        let idx = 0..cfg.bolt_ids.len() as u32;
        let washers = idx
            .clone()
            .map(|i| WasherSim::draw(cfg.washer, cfg.seed, i))
            .collect();
        let noise = idx.map(|i| WasherSim::noise_rng(cfg.seed, i)).collect();
        Ok(Self {
            cfg,
            washers,
            noise,
        })
    }

    /// The configuration (events sorted by start time).
    #[must_use]
    pub fn config(&self) -> &HubScenarioConfig {
        &self.cfg
    }

    /// Instrumented bolt ids.
    #[must_use]
    pub fn bolt_ids(&self) -> &[u32] {
        &self.cfg.bolt_ids
    }

    fn index(&self, bolt_id: u32) -> Option<usize> {
        self.cfg.bolt_ids.iter().position(|&b| b == bolt_id)
    }

    /// The washer on `bolt_id`.
    #[must_use]
    pub fn washer(&self, bolt_id: u32) -> Option<&WasherSim> {
        self.index(bolt_id).map(|i| &self.washers[i])
    }

    /// True torque of `bolt_id` at `t_s`, ft-lb; `None` for an unknown bolt.
    #[must_use]
    pub fn torque_ftlb(&self, bolt_id: u32, t_s: f64) -> Option<f64> {
        self.index(bolt_id)?;
        let mut torque = self.cfg.initial_torque_ftlb;
        for e in self.cfg.events.iter().filter(|e| e.bolt_id == bolt_id) {
            if t_s <= e.t_start_s {
                break;
            }
            let frac = if e.ramp_s > 0.0 {
                ((t_s - e.t_start_s) / e.ramp_s).min(1.0)
            } else {
                1.0
            };
            torque += (e.torque_ftlb - torque) * frac;
        }
        Some(torque)
    }

    /// Simulates the sweep of `bolt_id` at `t_s` into `buf` and returns its truth.
    /// Allocates nothing.
    ///
    /// # Errors
    /// [`SimError::UnknownBolt`], or the sweep errors of [`WasherSim::sweep_into`].
    pub fn sweep_into(
        &mut self,
        bolt_id: u32,
        t_s: f64,
        buf: &mut SweepBuffer,
    ) -> Result<BoltTruthSample, SimError> {
        let i = self
            .index(bolt_id)
            .ok_or(SimError::UnknownBolt { bolt_id })?;
        let torque_ftlb = self
            .torque_ftlb(bolt_id, t_s)
            .ok_or(SimError::UnknownBolt { bolt_id })?;
        let w = self.washers[i];
        w.sweep_into(torque_ftlb, &mut self.noise[i], buf)?;
        let m = w.true_mode(torque_ftlb);
        Ok(BoltTruthSample {
            torque_ftlb,
            damping_ratio: m.map_or(f64::NAN, |m| m.damping_ratio),
            natural_freq_hz: m.map_or(f64::NAN, |m| m.freq_hz),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_timeline() {
        let h = HubScenario::new(HubScenarioConfig::default()).unwrap();
        assert_eq!(h.torque_ftlb(4, 30.0), Some(25.0));
        assert_eq!(h.torque_ftlb(4, 65.0), Some(12.5));
        assert_eq!(h.torque_ftlb(4, 100.0), Some(0.0));
        assert_eq!(h.torque_ftlb(9, 100.0), Some(25.0));
        assert_eq!(h.torque_ftlb(9, 150.0), Some(0.0));
        assert_eq!(h.torque_ftlb(4, 185.0), Some(12.5));
        assert_eq!(h.torque_ftlb(9, 239.0), Some(25.0));
        assert_eq!(h.torque_ftlb(1, 150.0), Some(25.0));
        assert_eq!(h.torque_ftlb(5, 0.0), None);
    }

    #[test]
    fn bad_lists() {
        let mut c = HubScenarioConfig {
            bolt_ids: vec![1, 1],
            ..Default::default()
        };
        assert!(matches!(
            HubScenario::new(c.clone()),
            Err(SimError::BadBoltList { bolt_id: 1 })
        ));
        c.bolt_ids = vec![1, 2];
        assert!(matches!(
            HubScenario::new(c),
            Err(SimError::UnknownBolt { bolt_id: 4 })
        ));
    }

    #[test]
    fn config_toml_defaults_and_typos() {
        // An empty table is the default scenario; a typo is an error (deny_unknown_fields).
        let c: HubScenarioConfig = toml::from_str("").unwrap();
        assert_eq!(c, HubScenarioConfig::default());
        let c: HubScenarioConfig =
            toml::from_str("seed = 7\n[washer]\ndamping_scatter = 0.03\n").unwrap();
        assert_eq!(c.seed, 7);
        assert_eq!(c.washer.damping_scatter, 0.03);
        assert!(toml::from_str::<HubScenarioConfig>("sede = 7\n").is_err());
        let c: HubScenarioConfig = toml::from_str(
            "[washer]\ncoupled = { freq_ratio = 1.04, damping_ratio = 0.005, mass_kg = 0.05, above_ftlb = 10.0 }\n",
        )
        .unwrap();
        assert_eq!(c.washer.coupled.map(|c| c.freq_ratio), Some(1.04));
        let text = toml::to_string(&HubScenarioConfig::default()).unwrap();
        eprintln!("{text}");
        assert_eq!(
            toml::from_str::<HubScenarioConfig>(&text).unwrap(),
            HubScenarioConfig::default()
        );
    }
}
