//! Kalman filters for blade-tip deflection from one accelerometer with an unknown input force.
//!
//! Six filters share the [`TipFilter`] trait and are built from a [`TipFilterConfig`]
//! (the `[tip]` section of `hubwatch.toml`) by [`build`]:
//! [`Sskf`] (steady-state, DARE gain, drift-free), [`Tvkf`] (time-varying, Joseph form),
//! [`Gdm`] (joint input-state inversion with a drift-control high-pass; refuses
//! non-minimum-phase pairs) and [`DmAkf`] (augmented force state plus a dummy displacement
//! measurement: real time, no high-pass) and [`GmAkf`] (a band-limited Gauss–Markov force
//! state discretised jointly with the beam: no hold, no dummy), and [`GmAkfAdaptive`] (a bank
//! of GM-AKF gains over force levels, one chosen per sample by innovation covariance matching).
//! A step takes one acceleration sample (m/s²) and allocates nothing; a non-finite sample is
//! rejected with [`KalmanError::NonFiniteSample`], counted, and leaves the state untouched, and
//! so is a finite one beyond the accelerometer's full scale ([`KalmanError::OutOfRange`]); an
//! implausible estimate resets the filter ([`KalmanError::StateGuard`], [`guard`]);
//! [`TipFilter::skip`] predicts through a missing sample.
//!
//! # Live use
//! ```
//! use hubwatch::kalman::{TipFilterConfig, build};
//! let config: TipFilterConfig = toml::from_str("filter = \"sskf\"\nrate_hz = 1000.0").unwrap();
//! let mut filter = build(&config).unwrap(); // allocates; do it before the loop
//! for accel_mps2 in [0.1, -0.2, f64::NAN, 0.3] {
//!     match filter.step(accel_mps2) {
//!         Ok(est) => assert!(est.deflection_m.is_finite() && est.sigma_m > 0.0),
//!         Err(_) => { /* counted in filter.counters().rejected; state untouched */ }
//!     }
//! }
//! let _predicted = filter.skip(); // one missing sample (seq gap)
//! assert_eq!(filter.counters().rejected, 1);
//! ```
//!
//! # Glossary (math names are used inside this module only)
//! A_d, B_d: ZOH state and input matrices; C, D: accelerometer row and feedthrough;
//! Q, R, S: process, output and cross covariances; Ã, Q̃: their decorrelated forms;
//! P⁻/P⁺: prior/posterior covariance; K: Kalman gain; d_row: tip-deflection row.
#![forbid(unsafe_code)]

pub mod biquad;
pub mod build;
pub mod config;
pub mod covariance;
pub mod dare;
pub mod design;
pub mod dmakf;
pub mod filter;
pub mod gdm;
pub mod gmakf;
pub mod gmakf_adaptive;
pub mod guard;
pub mod live_score;
pub mod metrics;
pub mod report;
pub mod sskf;
pub mod tvkf;

#[cfg(test)]
mod test_support;
#[cfg(test)]
mod tests;

pub use build::{build, build_from_model, estimate_record};
pub use config::TipFilterConfig;
pub use design::FilterModel;
pub use dmakf::DmAkf;
pub use filter::{FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter};
pub use gdm::Gdm;
pub use gmakf::GmAkf;
pub use gmakf_adaptive::GmAkfAdaptive;
pub use guard::Guarded;
pub use sskf::Sskf;
pub use tvkf::Tvkf;
