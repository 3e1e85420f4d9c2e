//! GM-AKF verification: its DARE at 1/10/50 kHz, NIS ≈ 1 and 2σ coverage ≈ 95.4 % on a
//! truth drawn from its own model, bounded response to a sensor bias, key-naming refusals.

use super::*;
use crate::kalman::test_support::GmTruth;
use crate::kalman::{TipFilterConfig, build};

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
    let mut truth = GmTruth::new(&c, 11);
    let (n, warm) = (200_000, 5000);
    let (mut nis, mut inside, mut nees) = (0.0, 0usize, 0.0);
    for k in 0..n + warm {
        let (y, d) = truth.next(sigma_v);
        let e = f.step(y).unwrap();
        if k >= warm {
            nis += e.innovation_mps2 * e.innovation_mps2 / e.innovation_var;
            let err = e.deflection_m - d;
            nees += (err / e.sigma_m).powi(2);
            inside += usize::from(err.abs() <= 2.0 * e.sigma_m);
        }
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

/// The covariance analysis of a filter against its own model is its own Riccati σ: the
/// GM-AKF's steady-state gain is optimal for its Gauss–Markov model, so the stationary error
/// of that gain when the truth *is* that model equals the DARE's posterior deflection σ
/// (an exact identity, independent of the Lyapunov doubling that computes it; 1e-5 allows for
/// the DARE's own residual, observed 2.4e-6 at 1 kHz).
#[test]
fn the_covariance_analysis_of_the_gm_akf_against_its_own_model_is_its_riccati_sigma() {
    use crate::kalman::covariance::{SteadyFilter, Truth, stationary_error_sigma};
    for rate in [1000.0, 10_000.0, 50_000.0] {
        let mut c = config(rate);
        c.model_error_ratio = 0.0;
        let model = FilterModel::new(&c).unwrap();
        let f = GmAkf::new(&model, c.force_sigma_n, c.force_bandwidth_hz, 0.0).unwrap();
        let cm = model.continuous.as_ref().unwrap();
        let gm =
            crate::model::GaussMarkovModel::new(cm, c.force_sigma_n, c.force_bandwidth_hz, 0.0)
                .unwrap();
        let (phi, q) = gm.discretise(rate).unwrap();
        let (h, g) = (gm.h.transpose(), gm.d_row.transpose());
        // d̂ = d_a·z⁻ + d_k(y − h·z⁻) = (d_a − d_k·h)·z⁻ + d_k·y.
        let c_row = &f.d_a - &f.h * f.d_k;
        let sigma = stationary_error_sigma(
            Truth {
                f: &phi,
                q: &q,
                h: &h,
                g: &g,
                sigma_v: model.sigma_v_mps2,
            },
            SteadyFilter {
                phi: &f.phi_cl,
                gamma: &f.gamma,
                c: &c_row,
                k: f.d_k,
            },
        )
        .unwrap();
        assert!(
            (sigma / f.sigma_m - 1.0).abs() < 1e-5,
            "{rate} Hz: {sigma:e} vs Riccati {:e}",
            f.sigma_m
        );
    }
}
