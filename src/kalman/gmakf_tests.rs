//! GM-AKF verification: its DARE at 1/10/50 kHz, NIS ≈ 1 and 2σ coverage ≈ 95.4 % on a
//! truth drawn from its own model, bounded response to a sensor bias, key-naming refusals.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::*;
use crate::kalman::{TipFilterConfig, build};
use crate::model::{ContinuousModel, Preset};

fn config(rate_hz: f64) -> TipFilterConfig {
    TipFilterConfig {
        filter: FilterKind::GmAkf,
        rate_hz,
        ..TipFilterConfig::default()
    }
}

#[test]
fn gm_akf_dare_is_solved_at_one_ten_and_fifty_khz() {
    for rate in [1000.0, 10_000.0, 50_000.0] {
        let c = config(rate);
        let model = FilterModel::new(&c).unwrap();
        let f = GmAkf::new(&model, 1.0, 50.0, 1e-3).unwrap();
        assert!(f.dare_residual() <= 1e-9, "{rate}: {:e}", f.dare_residual());
        // The accelerometer tells the filter about the force: its posterior σ is below the
        // stationary σ of the model.
        let (prior, post) = f.force_sigma_n();
        assert!(post < prior && post > 0.0, "{rate}: {post} vs {prior}");
    }
}

/// A sensor bias (constant acceleration) gives a bounded, settled deflection: the
/// stationary force model cannot explain a constant offset by an ever-growing force.
#[test]
fn a_sensor_bias_leaves_the_deflection_bounded() {
    let mut f = build(&config(1000.0)).unwrap();
    let d: Vec<f64> = (0..60_000)
        .map(|_| f.step(0.1).unwrap().deflection_m)
        .collect();
    let (late, end) = (d[50_000], d[59_999]);
    assert!(end.is_finite() && (end - late).abs() <= 0.01 * end.abs().max(1e-9));
    // Static compliance 1.36 mm/N: a 0.1 m/s² bias is far less than a 1 m deflection.
    assert!(end.abs() < 1e-2, "{end}");
}

/// Truth drawn from the filter's own model (Φ, Q and σ_v of the joint discretisation):
/// the innovations are consistent (NIS = 1) and the deflection error is inside ±2σ for
/// 95.4 % of the samples. References: χ²(1) has mean 1 and variance 2; the coverage of an
/// honest Gaussian σ is erf(2/√2) = 95.45 %. The bounds allow for the error's correlation
/// (its slowest part lives ~1/(ζ₁ω₁) ≈ 2.7 s, so 200 s hold only ~40 independent stretches).
#[test]
fn nis_and_coverage_are_honest_when_the_truth_is_the_gm_model() {
    let rate = 1000.0;
    let sigma_v = 0.6;
    let mut c = config(rate);
    c.set_sensor_sigma(sigma_v);
    let model = FilterModel::new(&c).unwrap();
    let mut f = GmAkf::new(
        &model,
        c.force_sigma_n,
        c.force_bandwidth_hz,
        c.model_error_ratio,
    )
    .unwrap();
    let sys = Preset::Blade1mTip.spec().second_order().unwrap();
    let cm = ContinuousModel::from_second_order(&sys).unwrap();
    let gm = crate::model::GaussMarkovModel::new(
        &cm,
        c.force_sigma_n,
        c.force_bandwidth_hz,
        c.model_error_ratio,
    )
    .unwrap();
    let (phi, q) = gm.discretise(rate).unwrap();
    // Q spans ~20 decades (force rate vs beam displacements): factor its correlation matrix,
    // then scale back, so every block keeps its digits.
    let scale = DMatrix::from_diagonal(&q.diagonal().map(|v| v.max(f64::MIN_POSITIVE).sqrt()));
    let scale_inv = DMatrix::from_diagonal(&scale.diagonal().map(|v| 1.0 / v));
    let eig = (&scale_inv * &q * &scale_inv).symmetric_eigen();
    let l = &scale
        * &eig.eigenvectors
        * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
    let na = gm.n_states();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    // Start the truth in its stationary state: draw 20 s of warm-up.
    let mut z = DVector::zeros(na);
    let mut xi = DVector::zeros(na);
    let mut draw = |z: &mut DVector<f64>, rng: &mut rand_chacha::ChaCha8Rng| {
        for v in xi.iter_mut() {
            *v = StandardNormal.sample(rng);
        }
        *z = &phi * &*z + &l * &xi;
    };
    for _ in 0..20_000 {
        draw(&mut z, &mut rng);
    }
    let (n, warm) = (200_000, 5000);
    let (mut nis, mut inside, mut nees) = (0.0, 0usize, 0.0);
    for k in 0..n + warm {
        let v: f64 = StandardNormal.sample(&mut rng);
        let y = gm.h.dot(&z.transpose()) + sigma_v * v;
        let e = f.step(y).unwrap();
        if k >= warm {
            nis += e.innovation_mps2 * e.innovation_mps2 / e.innovation_var;
            let err = e.deflection_m - gm.d_row.dot(&z.transpose());
            nees += (err / e.sigma_m).powi(2);
            inside += usize::from(err.abs() <= 2.0 * e.sigma_m);
        }
        draw(&mut z, &mut rng);
    }
    let (nis, nees) = (nis / n as f64, nees / n as f64);
    let cov = 100.0 * inside as f64 / n as f64;
    // The innovations are white for the right filter: 4σ of the mean of n χ²(1) draws.
    assert!(
        (nis - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(),
        "NIS {nis}"
    );
    // ~40 independent stretches: 4σ of the mean of 40 χ²(1) is ±0.9, of the coverage ±13
    // points; the observed values are far tighter (printed on failure), the bounds are the
    // statistics'.
    assert!((nees - 1.0).abs() < 0.9, "NEES {nees}, coverage {cov} %");
    assert!((cov - 95.45).abs() < 4.0, "coverage {cov} %, NEES {nees}");
}

#[test]
fn bad_gm_keys_are_refused_by_name() {
    for (c, key) in [
        (
            TipFilterConfig {
                force_sigma_n: 0.0,
                ..config(1000.0)
            },
            "force_sigma_n",
        ),
        (
            TipFilterConfig {
                force_bandwidth_hz: 500.0,
                ..config(1000.0)
            },
            "force_bandwidth_hz",
        ),
        (
            TipFilterConfig {
                force_bandwidth_hz: f64::NAN,
                ..config(1000.0)
            },
            "force_bandwidth_hz",
        ),
    ] {
        match build(&c) {
            Err(KalmanError::BadConfig { field, .. }) => assert_eq!(field, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    // The parsed key names are the documented ones.
    let c: TipFilterConfig =
        toml::from_str("filter = \"gm-akf\"\nforce_sigma_n = 0.5\nforce_bandwidth_hz = 80.0")
            .unwrap();
    assert_eq!(
        (c.filter, c.force_sigma_n, c.force_bandwidth_hz),
        (FilterKind::GmAkf, 0.5, 80.0)
    );
}
