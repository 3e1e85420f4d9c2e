//! Finite-element Euler–Bernoulli beam, the 2-DOF verification model, damping, modal reduction, discretisation.
#![forbid(unsafe_code)]
