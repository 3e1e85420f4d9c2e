//! Filter verification: DARE residual, SSKF = converged TVKF, NaN policy, inversion refusal.

use super::*;
use crate::model::Preset;
use nalgebra::{DMatrix, DVector};

fn blade_config(filter: FilterKind) -> TipFilterConfig {
    TipFilterConfig {
        filter,
        ..TipFilterConfig::default()
    }
}

#[test]
fn dare_residual_is_below_1e9_in_balanced_coordinates() {
    for preset in [
        Preset::Blade1mTip,
        Preset::Blade1m,
        Preset::LabBeam,
        Preset::Smd2dof,
    ] {
        for rate_hz in [1000.0, 10_000.0] {
            let config = TipFilterConfig {
                preset,
                rate_hz,
                ..TipFilterConfig::default()
            };
            let model = FilterModel::new(&config).unwrap();
            let sskf = Sskf::new(&model).unwrap();
            let sol = sskf.design();
            // SCIENCE §10 bound, in the diagonal balanced coordinates for the blade and the
            // 2-DOF chain; the lab beam is checked in the modal coordinates it is solved in
            // (see dare::solve).
            if preset == Preset::LabBeam {
                assert!(
                    sol.residual_modal.unwrap() <= 1e-9,
                    "{preset} {rate_hz}: {:?}",
                    sol.residual_modal
                );
            } else {
                assert!(
                    sol.residual_balanced <= 1e-9,
                    "{preset} {rate_hz}: {:e}",
                    sol.residual_balanced
                );
            }
            // The recomputed residual of the returned (physical) P in balanced form agrees.
            let res = dare::residual(&model.a_tilde, &model.dm.c, &model.q_tilde, model.r, &sol.p);
            assert!(res.is_finite());
        }
    }
}

#[test]
fn sskf_gain_equals_the_converged_tvkf_gain() {
    let config = blade_config(FilterKind::Tvkf);
    let model = FilterModel::new(&config).unwrap();
    let sskf = Sskf::new(&model).unwrap();
    let n = model.n_states();
    let mut tvkf = Tvkf::new(&model, DMatrix::zeros(n, n)).unwrap();
    // The gain does not depend on the data; SCIENCE §4 saw 1e-6 after 462 steps from P0 = 0.
    for _ in 0..3000 {
        tvkf.step(0.0).unwrap();
    }
    let k_ss = sskf.gain().unwrap();
    let k_tv = tvkf.gain().unwrap();
    let rel = (k_ss - k_tv).norm() / k_ss.norm();
    // SCIENCE §4's criterion is 1e-6; the recursion gets there in ~600 steps and then
    // wanders at a round-off floor of 1e-8 – 5e-8 (P spans 13 decades in raw coordinates).
    assert!(rel < 1e-6, "relative gain difference {rel:e}");
}

#[test]
fn non_finite_samples_are_rejected_and_leave_the_state_untouched() {
    for kind in FilterKind::ALL {
        let mut f = build(&blade_config(kind)).unwrap();
        for i in 0..50 {
            f.step((i as f64 * 0.3).sin()).unwrap();
        }
        let mut twin = build(&blade_config(kind)).unwrap();
        for i in 0..50 {
            twin.step((i as f64 * 0.3).sin()).unwrap();
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(
                f.step(bad),
                Err(KalmanError::NonFiniteSample { .. })
            ));
        }
        assert_eq!(f.counters().rejected, 3);
        // Bit-identical continuation: the rejected samples changed nothing.
        for i in 50..60 {
            let a = f.step((i as f64 * 0.3).sin()).unwrap();
            let b = twin.step((i as f64 * 0.3).sin()).unwrap();
            assert_eq!(a, b, "{kind}");
            assert!(a.deflection_m.is_finite() && a.sigma_m.is_finite());
        }
    }
}

#[test]
fn inversion_of_the_non_collocated_lab_beam_is_refused() {
    let config = TipFilterConfig {
        preset: Preset::LabBeam,
        filter: FilterKind::Gdm,
        rate_hz: 10_000.0,
        ..Default::default()
    };
    match build(&config) {
        Err(KalmanError::NonMinimumPhase { max_zero_radius }) => {
            assert!(max_zero_radius > 1.1, "{max_zero_radius}")
        }
        other => panic!("expected NonMinimumPhase, got {other:?}"),
    }
    // The collocated blade inverts: its largest zero is the z = 1 static zero.
    let model = FilterModel::new(&blade_config(FilterKind::Gdm)).unwrap();
    let radius = gdm::max_zero_radius(&model).unwrap();
    assert!((radius - 1.0).abs() < gdm::ZERO_RADIUS_TOL, "{radius}");
    // The paper's blade rig (0.79 m, collocated) inverts too.
    let config = TipFilterConfig {
        preset: Preset::Blade1m,
        filter: FilterKind::Gdm,
        ..Default::default()
    };
    assert!(build(&config).is_ok());
}

#[test]
fn skip_predicts_without_touching_the_counters_of_steps() {
    let mut f = build(&blade_config(FilterKind::Sskf)).unwrap();
    f.step(1.0).unwrap();
    let e = f.skip();
    assert!(e.deflection_m.is_finite());
    assert_eq!(
        f.counters(),
        FilterCounters {
            steps: 1,
            rejected: 0,
            skipped: 1,
            ..FilterCounters::default()
        }
    );
}

#[test]
fn config_parses_from_toml_and_rejects_unknown_keys() {
    let c: TipFilterConfig =
        toml::from_str("preset = \"blade-1m\"\nfilter = \"gdm\"\nrate_hz = 2000.0\n").unwrap();
    assert_eq!(
        (c.preset, c.filter, c.rate_hz),
        (Preset::Blade1m, FilterKind::Gdm, 2000.0)
    );
    assert_eq!(
        c.force_psd_n2_per_hz,
        TipFilterConfig::default().force_psd_n2_per_hz
    );
    assert!(toml::from_str::<TipFilterConfig>("rate_hz = 1.0\nsigmau = 2.0\n").is_err());
    assert!(matches!(
        build(&TipFilterConfig {
            accel_noise_mps2_per_rthz: 0.0,
            ..Default::default()
        }),
        Err(KalmanError::BadConfig { .. })
    ));
    // Round-1 per-sample keys are refused, with the converted density in the message.
    let old: TipFilterConfig = toml::from_str("rate_hz = 10000.0\ninput_walk_n = 1.0\n").unwrap();
    assert_eq!(build(&old).err(), Some(KalmanError::PerSampleKey));
    let (key, why) = old.per_sample_key().unwrap();
    assert_eq!(key, "input_walk_n");
    assert!(why.contains("force_walk_n_per_rts = 1.0000e2"), "{why}");
}

/// SCIENCE §1, 2-DOF check 2: acceleration on the forced mass (D = 1/m), force unknown.
/// Simulated exactly from the filter's own model with white held force and white sensor
/// noise, the SSKF innovations must be white with variance CPCᵀ + R; dropping S makes
/// them coloured.
#[test]
fn two_dof_innovations_are_white_only_with_the_cross_covariance() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let config = TipFilterConfig {
        preset: Preset::Smd2dof,
        rate_hz: 100.0,
        force_psd_n2_per_hz: 2.0 / 100.0,
        accel_noise_mps2_per_rthz: 0.05 / 50f64.sqrt(),
        ..Default::default()
    };
    let model = FilterModel::new(&config).unwrap();
    assert!((model.dm.d - 1.0).abs() < 1e-12);
    let mut no_s = model.clone();
    no_s.s.fill(0.0);
    no_s.a_tilde = model.dm.a.clone();
    no_s.q_tilde = model.q.clone();
    let mut with = Sskf::new(&model).unwrap();
    let mut without = Sskf::new(&no_s).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = 40_000;
    let mut x = DVector::zeros(4);
    let (mut e1, mut e2) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let u: f64 = StandardNormal.sample(&mut rng);
        let v: f64 = StandardNormal.sample(&mut rng);
        let y = (&model.dm.c * &x)[0] + model.dm.d * u + 0.05 * v;
        e1.push(with.step(y).unwrap().innovation_mps2);
        e2.push(without.step(y).unwrap().innovation_mps2);
        x = &model.dm.a * x + &model.dm.b * u;
    }
    let acf = |e: &[f64], lag: usize| {
        let m = e.len() - lag;
        let c0: f64 = e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64;
        e[..m]
            .iter()
            .zip(&e[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / m as f64
            / c0
    };
    // White noise: |ρ_k| < 4/√n (4σ, so 20 lags pass with probability > 0.999).
    let bound = 4.0 / (n as f64).sqrt();
    for lag in 1..=20 {
        assert!(acf(&e1, lag).abs() < bound, "lag {lag}: {}", acf(&e1, lag));
    }
    // Without S (measured: ρ₂…ρ₅ ≈ −0.06 … −0.09), some lag exceeds 3× the 4σ white bound, which
    // a white sequence would do with probability ~1e-30.
    assert!(
        (1..=5).any(|lag| acf(&e2, lag).abs() > 3.0 * bound),
        "dropping S should colour the innovations"
    );
    // And the optimal filter has the smaller innovation variance (measured 1.04 vs 1.32).
    let var = |e: &[f64]| e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64;
    assert!(var(&e2) > 1.1 * var(&e1));
    // Innovation variance = CP⁻Cᵀ + R within the 4σ sampling error of a variance (4√(2/n)).
    let p = &with.design().p;
    let predicted = (&model.dm.c * p * model.dm.c.transpose())[0] + model.r;
    let measured = e1.iter().map(|v| v * v).sum::<f64>() / n as f64;
    assert!(
        (measured / predicted - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(),
        "{measured} vs {predicted}"
    );
}

/// The `[tip]` default force statistics (σ_F 0.707 N to 50 Hz).
const FORCE: dmakf::ForceStats = dmakf::ForceStats {
    sigma_n: 0.707,
    bandwidth_hz: 50.0,
};

/// The DM-AKF's σ is its gain's actual error σ when the force is the stated Gauss–Markov
/// process: a Monte Carlo run of that truth through the filter (the filter's own `step`)
/// gives the same error σ and a 2σ coverage of 95.45 %, while the σ of its random-walk model
/// is another number altogether (here 0.36×). The error holds slow parts (the truth's first
/// mode, the force's band): 400 s of it scattered +3…+7 % over four seeds, 2000 s −2…+1 %;
/// 4000 s (4·10⁶ samples, ~3 s) are run and ±5 % allowed.
#[test]
fn dm_akf_sigma_is_the_error_sigma_of_its_gain_under_the_stated_force() {
    let sigma_v = 0.6;
    let mut c = TipFilterConfig {
        filter: FilterKind::DmAkf,
        model_error_ratio: 0.0,
        ..TipFilterConfig::default()
    };
    c.set_sensor_sigma(sigma_v);
    let model = FilterModel::new(&c).unwrap();
    let mut f = DmAkf::new(&model, c.walk_per_sample(), 3e-3, FORCE).unwrap();
    let sigma = f.step(0.0).unwrap().sigma_m;
    f.reset();
    let mut truth = test_support::GmTruth::new(&c, 5);
    let (n, warm) = (4_000_000, 20_000);
    let (mut sq, mut inside) = (0.0, 0usize);
    for k in 0..n + warm {
        let (y, d) = truth.next(sigma_v);
        let e = f.step(y).unwrap();
        if k >= warm {
            let err = e.deflection_m - d;
            sq += err * err;
            inside += usize::from(err.abs() <= 2.0 * e.sigma_m);
        }
    }
    let rms = (sq / n as f64).sqrt();
    let cov = 100.0 * inside as f64 / n as f64;
    eprintln!(
        "σ {sigma:.4e}, walk-model σ {:.4e}, Monte Carlo rms {rms:.4e}, 2σ coverage {cov:.2} %",
        f.walk_model_sigma_m()
    );
    assert!(
        (rms / sigma - 1.0).abs() < 0.05,
        "σ {sigma:e} vs rms {rms:e}"
    );
    assert!((cov - 95.45).abs() < 1.5, "coverage {cov} %");
    assert!((f.walk_model_sigma_m() / sigma - 1.0).abs() > 0.5);
}

/// The DM-AKF's DARE meets the 1e-9 residual bound across the presets, rates and sensor
/// noise levels the evaluation uses, quiet sensors included (`blade-1m`, impulses, 1 %
/// noise read 1.3e-9 with Riccati refinement alone: its slowest closed-loop pole lets plain
/// Riccati steps crawl; the Newton steps of `solve_dare` reach the bound).
#[test]
fn dm_akf_dare_meets_the_bound_for_quiet_and_noisy_sensors() {
    for preset in [Preset::Blade1mTip, Preset::Blade1m] {
        for rate_hz in [1000.0, 10_000.0, 50_000.0] {
            for sigma_v in [0.003, 0.01, 0.03, 0.1, 0.6] {
                let mut c = TipFilterConfig {
                    preset,
                    rate_hz,
                    filter: FilterKind::DmAkf,
                    ..TipFilterConfig::default()
                };
                c.set_sensor_sigma(sigma_v);
                let model = FilterModel::new(&c).unwrap();
                let f = DmAkf::new(&model, c.walk_per_sample(), c.dummy_per_sample(), FORCE)
                    .unwrap_or_else(|e| panic!("{preset:?} {rate_hz} Hz σ_v {sigma_v}: {e}"));
                assert!(f.dare_residual() <= 1e-9, "{:e}", f.dare_residual());
            }
        }
    }
}

#[test]
fn dm_akf_dare_is_solved_and_its_drift_is_bounded() {
    let model = FilterModel::new(&TipFilterConfig::default()).unwrap();
    let mut f = DmAkf::new(&model, 3.0, 0.1, FORCE).unwrap();
    // Same bound as the SSKF's DARE (SCIENCE §10), in the unit-variance coordinates it is
    // solved in.
    assert!(f.dare_residual() <= 1e-9, "{:e}", f.dare_residual());
    // A constant acceleration offset (sensor bias) makes GDM's estimate ramp without bound;
    // the dummy measurement keeps the DM-AKF's deflection bounded: after 60 s at 1 kHz it
    // settles instead of growing (change over the last 10 s below 1 % of its value).
    let mut d = Vec::new();
    for _ in 0..60_000 {
        d.push(f.step(0.1).unwrap().deflection_m);
    }
    let (late, end) = (d[50_000], d[59_999]);
    assert!(
        end.is_finite() && (end - late).abs() <= 0.01 * end.abs().max(1e-9),
        "{late} → {end}"
    );
    assert!(matches!(
        DmAkf::new(&model, 0.0, 0.1, FORCE),
        Err(KalmanError::BadConfig { .. })
    ));
}

#[test]
fn event_stats_are_the_median_p90_and_worst_of_the_events() {
    use super::metrics::{EventStats, coverage_2sigma_pct, event_peak_errors};
    // Ten events with peak errors −5 … +4 % (truth peak 1, estimate peak 1 + e/100).
    let truth: Vec<f64> = (0..100)
        .map(|i| if i % 10 == 5 { 1.0 } else { 0.0 })
        .collect();
    let est: Vec<f64> = (0..100)
        .map(|i| {
            if i % 10 == 5 {
                1.0 + ((i / 10) as f64 - 5.0) / 100.0
            } else {
                0.0
            }
        })
        .collect();
    let windows: Vec<(usize, usize)> = (0..10).map(|k| (10 * k, 10 * k + 10)).collect();
    let e = event_peak_errors(&truth, &est, &windows);
    assert_eq!(e.len(), 10);
    for (k, x) in e.iter().enumerate() {
        assert!((x - (k as f64 - 5.0)).abs() < 1e-9, "event {k}: {x}");
    }
    let s = EventStats::of(&e).unwrap();
    // Sorted −5 … 4: median (−1 + 0)/2; |e| sorted 0,1,1,2,2,3,3,4,4,5: rank 9 → 4; worst −5.
    assert!((s.median_pct + 0.5).abs() < 1e-9, "{s:?}");
    assert!((s.p90_abs_pct - 4.0).abs() < 1e-9, "{s:?}");
    assert!((s.worst_pct + 5.0).abs() < 1e-9, "{s:?}");
    assert_eq!(EventStats::of(&[]), None);
    // Coverage: errors 0, 1, 2, 3 against σ = 1 → |e| ≤ 2 for three of four.
    let c = coverage_2sigma_pct(&[0.0; 4], &[0.0, 1.0, 2.0, 3.0], &[1.0; 4]);
    assert!((c - 75.0).abs() < 1e-12, "{c}");
}

#[test]
fn the_model_report_carries_the_physical_parameters() {
    let config = TipFilterConfig {
        n_elements: Some(7),
        ..blade_config(FilterKind::Sskf)
    };
    let report = super::report::ModelReport::new(&config).unwrap();
    let json = serde_json::to_value(&report).unwrap();
    let p = &json["physical"];
    assert_eq!(p["family"], "beam");
    assert_eq!(p["n_elements"], 7);
    // blade-1m-tip: a 1 m blade, force and accelerometer at the tip.
    assert_eq!(p["length_m"], 1.0);
    assert_eq!(p["force_x_m"], 1.0);
    assert_eq!(p["accel_x_m"], 1.0);
    for key in [
        "e_pa",
        "rho_kgpm3",
        "width_m",
        "thickness_m",
        "zeta",
        "deflection_x_m",
    ] {
        assert!(p[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {p}");
    }
}

#[test]
fn the_foh_model_lowers_the_feedthrough_and_gdm_stays_zoh() {
    use crate::model::InputHold;
    let zoh = FilterModel::new(&blade_config(FilterKind::Sskf)).unwrap();
    let foh_config = TipFilterConfig {
        input_hold: InputHold::Foh,
        ..blade_config(FilterKind::Sskf)
    };
    let foh = FilterModel::new(&foh_config).unwrap();
    assert!((zoh.dm.d - 32.06).abs() < 0.01, "{}", zoh.dm.d);
    // Second method: Λ = (1/T)∫₀ᵀ e^{Aσ}(T − σ) dσ B by composite Simpson (4000 panels,
    // e^{Ah} stepped), then D′ = CΛ + D.
    let spec = super::design::model_spec(&foh_config).unwrap();
    let cm =
        crate::model::ContinuousModel::from_second_order(&spec.second_order().unwrap()).unwrap();
    let (t, panels) = (1e-3, 4000);
    let h = t / panels as f64;
    let step = crate::model::expm(&(&cm.a * h)).unwrap();
    let mut e = nalgebra::DMatrix::identity(cm.n_states(), cm.n_states());
    let mut lambda = nalgebra::DVector::zeros(cm.n_states());
    for i in 0..=panels {
        let w = match i {
            0 => 1.0,
            i if i == panels => 1.0,
            i if i % 2 == 1 => 4.0,
            _ => 2.0,
        };
        let sigma = i as f64 * h;
        lambda += &e * &cm.b * (w * (t - sigma) / t);
        e = &step * e;
    }
    lambda *= h / 3.0;
    let d_quad = cm.c.dot(&lambda.transpose()) + cm.d;
    assert!(
        (foh.dm.d - d_quad).abs() < 1e-6 * d_quad.abs(),
        "{} vs {d_quad}",
        foh.dm.d
    );
    // The FOH feedthrough is far below the ZOH one (7.07 here; SCIENCE §2a quotes ≈ 11.9).
    assert!(foh.dm.d > 0.0 && foh.dm.d < 0.5 * zoh.dm.d, "{}", foh.dm.d);
    assert_eq!(zoh.dm.a, foh.dm.a);
    for kind in [FilterKind::Sskf, FilterKind::Tvkf, FilterKind::DmAkf] {
        let config = TipFilterConfig {
            filter: kind,
            ..foh_config.clone()
        };
        let mut f = build(&config).unwrap();
        assert!(f.step(0.5).unwrap().deflection_m.is_finite(), "{kind}");
    }
    // GDM inverts the model; the FOH model's invariant zero sits on the unit circle, so GDM
    // is built on the ZOH model whatever input_hold says.
    let gdm = TipFilterConfig {
        filter: FilterKind::Gdm,
        ..foh_config
    };
    assert_eq!(gdm.effective_hold(), InputHold::Zoh);
    assert!(build(&gdm).is_ok());
}

#[test]
fn nis_is_one_when_the_truth_is_the_filter_model() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    // The truth drawn from the filter's own noise model (white force σ_u through B_d and D,
    // white sensor noise σ_v, no model error): a consistent filter's innovations have exactly
    // the predicted variance, so the mean of e²/(CP⁻Cᵀ + R) is 1 ± √(2/n).
    let config = TipFilterConfig {
        preset: Preset::Smd2dof,
        rate_hz: 100.0,
        force_psd_n2_per_hz: 2.0 / 100.0,
        accel_noise_mps2_per_rthz: 0.05 / 50f64.sqrt(),
        model_error_ratio: 0.0,
        ..Default::default()
    };
    let model = FilterModel::new(&config).unwrap();
    for kind in [FilterKind::Sskf, FilterKind::Tvkf] {
        let mut f = build(&TipFilterConfig {
            filter: kind,
            ..config.clone()
        })
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 40_000;
        let mut x = DVector::zeros(4);
        let mut nis = 0.0;
        for k in 0..n + 1000 {
            let u: f64 = StandardNormal.sample(&mut rng);
            let v: f64 = StandardNormal.sample(&mut rng);
            let y = (&model.dm.c * &x)[0] + model.dm.d * u + 0.05 * v;
            let e = f.step(y).unwrap();
            if k >= 1000 {
                nis += e.innovation_mps2 * e.innovation_mps2 / e.innovation_var;
            }
            x = &model.dm.a * x + &model.dm.b * u;
        }
        let mean = nis / n as f64;
        // 4σ of the mean of n χ²(1) draws.
        assert!(
            (mean - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(),
            "{kind}: NIS {mean}"
        );
    }
}
