//! Tests of the joint beam + Gauss–Markov force discretisation against independent
//! references: fine-step RK4 for Φ, the analytic stationary force variance and the
//! continuous Lyapunov equation for Q.

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::model::Preset;

fn blade() -> ContinuousModel {
    let sys = Preset::Blade1mTip.spec().second_order().unwrap();
    ContinuousModel::from_second_order(&sys).unwrap()
}

/// Stationary covariance of z' = Φz + w, Var w = Q, by doubling: P = Σ Φᵏ Q Φᵏᵀ.
fn discrete_stationary(phi: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let (mut a, mut p) = (phi.clone(), q.clone());
    for _ in 0..60 {
        p = &p + &a * &p * a.transpose();
        a = &a * &a;
        if a.amax() < 1e-18 {
            break;
        }
    }
    p
}

/// Φ against classical RK4 of ż = A_aug z with 2000 sub-steps per sample, every column (a
/// unit initial state in each of the beam, force and force-rate coordinates).
#[test]
fn joint_phi_matches_fine_step_rk4_of_the_augmented_system() {
    let gm = GaussMarkovModel::new(&blade(), 1.0, 50.0, 1e-3).unwrap();
    for rate in [1000.0, 10_000.0] {
        let (phi, _) = gm.discretise(rate).unwrap();
        let n = gm.n_states();
        let sub = 2000;
        let h = 1.0 / rate / sub as f64;
        let f = |z: &DVector<f64>| &gm.a * z;
        let mut rk = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut z = DVector::zeros(n);
            z[j] = 1.0;
            for _ in 0..sub {
                let k1 = f(&z);
                let k2 = f(&(&z + &k1 * (h / 2.0)));
                let k3 = f(&(&z + &k2 * (h / 2.0)));
                let k4 = f(&(&z + &k3 * h));
                z += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
            rk.set_column(j, &z);
        }
        let worst = (&rk - &phi).norm() / phi.norm();
        // RK4 truncation is below round-off here (8000 sub-steps give the same difference).
        assert!(worst < 1e-9, "{rate} Hz: {worst:e}");
    }
}

/// The discrete model's stationary force variance is σ_F² and its force-rate variance
/// ω_u²σ_F² (the analytic values of ü + 2ζω_u u̇ + ω_u²u = w), at 1, 10 and 50 kHz.
#[test]
fn the_discrete_force_is_stationary_with_the_configured_sigma() {
    let (sigma, f_u) = (0.7, 50.0);
    let gm = GaussMarkovModel::new(&blade(), sigma, f_u, 0.0).unwrap();
    let n = gm.n_states() - 2;
    let wu = 2.0 * std::f64::consts::PI * f_u;
    for rate in [1000.0, 10_000.0, 50_000.0] {
        let (phi, q) = gm.discretise(rate).unwrap();
        let p = discrete_stationary(&phi, &q);
        let var_u = p[(n, n)];
        let var_du = p[(n + 1, n + 1)];
        // Round-off of the k doublings and of the stationary sum: ~1e-9 relative.
        assert!(
            (var_u / (sigma * sigma) - 1.0).abs() < 1e-8,
            "{rate}: {var_u}"
        );
        assert!(
            (var_du / (wu * wu * sigma * sigma) - 1.0).abs() < 1e-8,
            "{rate}: {var_du}"
        );
        // u and u̇ are uncorrelated at one instant for a stationary process.
        let cross = p[(n, n + 1)] / (sigma * sigma * wu);
        assert!(cross.abs() < 1e-8, "{rate}: {cross:e}");
    }
}

/// The whole Q (beam block included): the stationary covariance of the discrete model must
/// solve the *continuous* Lyapunov equation A P + P Aᵀ + W = 0 (sampling a stationary
/// process does not change its covariance), and Φ, Q must not depend on the number of
/// doublings (a direct Van Loan at 50 kHz, where ‖A‖₁Δt is small enough, agrees).
#[test]
fn joint_q_is_the_sampled_continuous_process() {
    let gm = GaussMarkovModel::new(&blade(), 1.0, 50.0, 1e-3).unwrap();
    for rate in [1000.0, 10_000.0] {
        let (phi, q) = gm.discretise(rate).unwrap();
        let p = discrete_stationary(&phi, &q);
        let lyap = &gm.a * &p + &p * gm.a.transpose() + &gm.w;
        // Relative to the terms' size: ‖AP‖ is the scale of the cancellation.
        let scale = (&gm.a * &p).norm();
        assert!(
            lyap.norm() / scale < 1e-8,
            "{rate}: {:e}",
            lyap.norm() / scale
        );
    }
    let dt = 1.0 / 50_000.0;
    let (phi, q) = gm.discretise(50_000.0).unwrap();
    let (phi_d, q_d) = van_loan(&gm.a, &gm.w, dt).unwrap();
    assert!((&phi - &phi_d).norm() / phi.norm() < 1e-10);
    assert!((&q - &q_d).norm() / q.norm() < 1e-8);
}

#[test]
fn bad_force_parameters_are_refused_by_position() {
    let cm = blade();
    for (s, f, r, index) in [
        (0.0, 50.0, 0.0, 0),
        (1.0, f64::NAN, 0.0, 1),
        (1.0, 50.0, -1.0, 2),
    ] {
        assert!(matches!(
            GaussMarkovModel::new(&cm, s, f, r),
            Err(ModelError::BadProperty { index: i, .. }) if i == index
        ));
    }
    let gm = GaussMarkovModel::new(&cm, 1.0, 50.0, 0.0).unwrap();
    assert!(matches!(
        gm.discretise(0.1),
        Err(ModelError::BadRate { .. })
    ));
}
