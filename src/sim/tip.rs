//! Truth simulation of the beam: excitation, exact discrete response, noisy accelerometer.
