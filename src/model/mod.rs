//! Structural models of the blade: the finite-element Euler–Bernoulli cantilever
//! ([`beam`]), modes, damping and modal reduction ([`modal`]), the 2-DOF verification chain
//! and named rigs ([`presets`]), continuous → discrete state space ([`discrete`]; with a Gauss–Markov force state,
//! [`gauss_markov`]), and the
//! closed-form cantilever it is checked against ([`analytic`]).
//!
//! Units are SI throughout (m, N, kg, s, rad/s; Hz only where a name says `_hz`). Nothing
//! here reads files or clocks; filters live in [`crate::kalman`], truth runs in [`crate::sim`].
#![forbid(unsafe_code)]

pub mod analytic;
pub mod beam;
pub mod discrete;
pub mod error;
pub mod expm;
pub mod foh;
pub mod gauss_markov;
pub mod modal;
pub mod presets;

pub use beam::{Beam, Element};
pub use discrete::{ContinuousModel, DiscreteModel, expm, van_loan, zoh};
pub use error::ModelError;
pub use foh::{InputHold, discretise, foh};
pub use gauss_markov::GaussMarkovModel;
pub use modal::{Damping, Modes, SecondOrder, modes};
pub use presets::{BeamSpec, Mismatch, ModelSpec, Preset, TwoDofSpec};
