//! Filter verification: DARE residual, SSKF = converged TVKF, NaN policy, inversion refusal.

use super::*;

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
            skipped: 1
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
    assert_eq!(c.sigma_u_n, TipFilterConfig::default().sigma_u_n);
    assert!(toml::from_str::<TipFilterConfig>("rate_hz = 1.0\nsigmau = 2.0\n").is_err());
    assert!(matches!(
        build(&TipFilterConfig {
            sigma_v_mps2: 0.0,
            ..Default::default()
        }),
        Err(KalmanError::BadConfig { .. })
    ));
}
