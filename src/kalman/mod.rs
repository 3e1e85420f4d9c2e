//! Kalman filters for blade-tip deflection from one accelerometer with an unknown input force.
#![forbid(unsafe_code)]
