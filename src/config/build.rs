//! The one construction path of a live set: the tip filter, the truth simulator, the hub
//! scenario and the bolt classifier, built from a [`Config`] exactly as the services build
//! them (they call these functions). [`Config::check_runnable`] builds every one of them once,
//! so `hubwatch config check` and `hubwatch up` (before it starts anything) run what every
//! service will run; a failure names the key.

use super::{Config, ConfigError};
use crate::bolts::{BoltClassifier, Calibration, ClassifierError};
use crate::impedance::SweepBuffer;
use crate::kalman::{self, KalmanError, TipFilter, TipFilterConfig};
use crate::sim::bolts::SimError as HubError;
use crate::sim::bolts::hub::{HubScenario, HubScenarioConfig};
use crate::sim::tip::{SimError, TipSimConfig, TipSimulator};

fn invalid(key: impl Into<String>, why: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        why: why.to_string(),
    }
}

/// An error's text with its causes (`a: b: c`).
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    s
}

fn kalman_err(e: &KalmanError) -> ConfigError {
    match e {
        // The live rate is the stream's, whatever `[tip] rate_hz` says.
        KalmanError::BadConfig {
            field: "rate_hz", ..
        } => invalid("stream.accel_rate_hz", chain(e)),
        KalmanError::BadConfig { field, .. } => invalid(format!("tip.{field}"), chain(e)),
        _ => invalid("tip", chain(e)),
    }
}

fn sim_err(e: &SimError) -> ConfigError {
    match e {
        SimError::BadConfig {
            field: "rate_hz", ..
        } => invalid("stream.accel_rate_hz", chain(e)),
        SimError::BadConfig { field, .. } => invalid(format!("sim.tip.{field}"), chain(e)),
        _ => invalid("sim.tip", chain(e)),
    }
}

fn hub_err(e: &HubError) -> ConfigError {
    match e {
        HubError::BadSweep { .. } | HubError::BufferTooSmall { .. } => {
            invalid("sim.bolts.washer.sweep", chain(e))
        }
        HubError::UnknownBolt { .. } => invalid("sim.bolts.events", chain(e)),
        HubError::BadBoltList { .. } => invalid("hub.bolt_ids", chain(e)),
    }
}

impl Config {
    /// The estimator's filter configuration: `[tip]` at the stream's rate.
    #[must_use]
    pub fn live_tip_filter_config(&self) -> TipFilterConfig {
        TipFilterConfig {
            rate_hz: self.stream.accel_rate_hz,
            ..self.tip.clone()
        }
    }

    /// The estimator's tip filter.
    ///
    /// # Errors
    /// A value the filter design refuses, naming its key.
    pub fn tip_filter(&self) -> Result<Box<dyn TipFilter>, ConfigError> {
        kalman::build(&self.live_tip_filter_config()).map_err(|e| kalman_err(&e))
    }

    /// The simulator's truth configuration: `[sim.tip]` at the stream's rate.
    #[must_use]
    pub fn live_tip_sim_config(&self) -> TipSimConfig {
        TipSimConfig {
            rate_hz: self.stream.accel_rate_hz,
            ..self.sim.tip.clone()
        }
    }

    /// The simulator's truth beam.
    ///
    /// # Errors
    /// A value the truth model refuses, naming its key.
    pub fn tip_simulator(&self) -> Result<TipSimulator, ConfigError> {
        TipSimulator::new(&self.live_tip_sim_config()).map_err(|e| sim_err(&e))
    }

    /// The simulator's hub scenario: `[sim.bolts]` with the hub's bolts at the stream's
    /// sweep cadence.
    #[must_use]
    pub fn live_scenario_config(&self) -> HubScenarioConfig {
        HubScenarioConfig {
            bolt_ids: self.hub.bolt_ids.clone(),
            sweep_period_s: self.stream.sweep_period_s,
            ..self.sim.bolts.clone()
        }
    }

    /// The simulator's hub scenario.
    ///
    /// # Errors
    /// A scenario the simulator refuses, naming its key.
    pub fn hub_scenario(&self) -> Result<HubScenario, ConfigError> {
        HubScenario::new(self.live_scenario_config()).map_err(|e| hub_err(&e))
    }

    /// The calibration `[bolts] calibration_file` names, or the shipped one.
    ///
    /// # Errors
    /// The file cannot be read or is not a calibration (`bolts.calibration_file`).
    pub fn calibration(&self) -> Result<Calibration, ConfigError> {
        let key = "bolts.calibration_file";
        match &self.bolts.calibration_file {
            Some(f) => {
                let text = std::fs::read_to_string(f)
                    .map_err(|e| invalid(key, format!("reading `{f}`: {e}")))?;
                Calibration::from_toml(&text).map_err(|e| invalid(key, format!("`{f}`: {e}")))
            }
            None => Calibration::default_shipped().map_err(|e| invalid(key, chain(&e))),
        }
    }

    /// The classifier's bolt classifier with its calibration.
    ///
    /// # Errors
    /// An unreadable calibration or a classifier setting it refuses, naming the key.
    pub fn bolt_classifier(&self) -> Result<BoltClassifier, ConfigError> {
        let key = "bolts.classifier";
        BoltClassifier::new(self.bolts.classifier, self.calibration()?).map_err(|e| match &e {
            ClassifierError::BadThresholds { .. } => {
                invalid(format!("{key}.thresholds"), chain(&e))
            }
            ClassifierError::Estimator(x) => {
                invalid(format!("{key}.estimator.{}", x.key), chain(&e))
            }
            ClassifierError::BadMaxBolts { .. } => invalid(format!("{key}.max_bolts"), chain(&e)),
        })
    }

    /// Builds everything the services of a set build (tip filter, truth beam, hub scenario
    /// with one sweep of every bolt into the contract's largest sweep, classifier with its
    /// calibration), after [`Config::validate`]. `config check` and `up` run this.
    ///
    /// # Errors
    /// The first part that cannot be built, naming the key.
    pub fn check_runnable(&self) -> Result<(), ConfigError> {
        self.validate()?;
        self.tip_filter()?;
        self.tip_simulator()?;
        let mut hub = self.hub_scenario()?;
        let mut buf = SweepBuffer::with_capacity(crate::contract::service::MAX_SWEEP_POINTS);
        for &id in &self.hub.bolt_ids {
            hub.sweep_into(id, 0.0, &mut buf).map_err(|e| hub_err(&e))?;
        }
        self.bolt_classifier()?;
        Ok(())
    }
}
