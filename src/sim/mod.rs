//! Seeded truth simulators: the blade under chosen excitations ([`tip`]) and the bolted hub ([`bolts`]).
#![forbid(unsafe_code)]

pub mod bolts;
pub mod tip;
pub mod tip_eval;
pub mod tip_force;
