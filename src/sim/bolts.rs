//! Truth simulation of the bolted hub: smart-washer impedance sweeps under a torque scenario.
