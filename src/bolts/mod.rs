//! Bolt calibration (damping vs torque), torque inversion, red/yellow/green status, damage indices.
#![forbid(unsafe_code)]
