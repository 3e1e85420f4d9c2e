//! PZT smart-washer admittance model and damping estimation from impedance sweeps.
#![forbid(unsafe_code)]
