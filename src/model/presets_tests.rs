//! Preset checks: frequencies, feedthrough, calibration, modal reduction.

use super::*;
use crate::model::discrete::ContinuousModel;

#[test]
fn two_dof_frequencies_match_the_closed_form() {
    let spec = Preset::Smd2dof.spec();
    let f = spec.freq_hz().unwrap();
    // ω² = (k/m)(3 ∓ √5)/2 for equal masses and springs: 3.11052 and 8.14345 Hz.
    let w = |s: f64| (1000.0 * (3.0 + s * 5f64.sqrt()) / 2.0).sqrt() / std::f64::consts::TAU;
    assert!((f[0] - w(-1.0)).abs() < 1e-10 && (f[1] - w(1.0)).abs() < 1e-10);
    assert!(
        (f[0] - 3.1105).abs() < 5e-5 && (f[1] - 8.1434).abs() < 5e-5,
        "{f:?}"
    );
}

#[test]
fn blade_frequencies_and_feedthrough_match_science_md() {
    let f = Preset::Blade1m.spec().freq_hz().unwrap();
    // Analytic 5.957, 37.33, 104.5, 204.8 Hz; 5 elements sit slightly above (Rayleigh–Ritz).
    assert!(f[0] > 5.957 && f[0] < 5.960, "{f:?}");
    // Mode 4 on 5 elements is ≈1.2 % high (FE error, O(h⁴)); 2 % would catch a wrong mass.
    assert!(f[3] > 204.8 && f[3] < 204.8 * 1.02, "{f:?}");
    // Top FE mode 2.53 kHz (SCIENCE §2).
    assert!((f[9] / 2530.0 - 1.0).abs() < 0.01, "{}", f[9]);
    // D values quoted in SCIENCE §1 (3 significant figures): 4.3 at 0.79 m, 32.1 tip/tip.
    let d = |p: Preset| {
        ContinuousModel::from_second_order(&p.spec().second_order().unwrap())
            .unwrap()
            .d
    };
    assert!(
        (d(Preset::Blade1m) - 4.3).abs() < 0.05,
        "{}",
        d(Preset::Blade1m)
    );
    assert!(
        (d(Preset::Blade1mTip) - 32.1).abs() < 0.05,
        "{}",
        d(Preset::Blade1mTip)
    );
    let f_lab = Preset::LabBeam.spec().freq_hz().unwrap();
    assert!((f_lab[0] - 115.0).abs() < 1.0, "{f_lab:?}");
}

#[test]
fn calibration_hits_the_target_frequency() {
    let spec = Preset::Blade1m.spec();
    let cal = spec.calibrated_to_f1(6.2).unwrap();
    let f = cal.freq_hz().unwrap();
    // f ∝ √E is exact, so only eigen-solver round-off remains (~eps·κ ≈ 1e-12 here).
    assert!((f[0] / 6.2 - 1.0).abs() < 1e-10, "{}", f[0]);
    let ModelSpec::Beam(b) = cal else { panic!() };
    let f0 = spec.freq_hz().unwrap()[0];
    assert!((b.e_pa / 17e9 - (6.2 / f0).powi(2)).abs() < 1e-12);
    assert!(matches!(
        Preset::Smd2dof.spec().calibrated_to_f1(1.0),
        Err(ModelError::NotABeam)
    ));
}

#[test]
fn preset_names_round_trip() {
    for p in Preset::ALL {
        assert_eq!(p.name().parse::<Preset>().unwrap(), p);
    }
    assert!("blade".parse::<Preset>().is_err());
}

fn d_of(preset: Preset, n: usize) -> f64 {
    let spec = preset.spec().perturbed(&Mismatch::default(), Some(n));
    ContinuousModel::from_second_order(&spec.second_order().unwrap())
        .unwrap()
        .d
}

#[test]
fn feedthrough_follows_the_mesh_as_science_md_reports() {
    // SCIENCE §1 (2–3 significant figures): non-collocated lab beam 30, 4.2, 0.05 for
    // 3, 6, 12 elements; collocated blade at 0.79 m 4.3, 9.7, 21.9 for 5, 10, 20.
    for (preset, n, quoted, tol) in [
        (Preset::LabBeam, 3, 30.0, 0.5),
        (Preset::LabBeam, 6, 4.2, 0.05),
        (Preset::LabBeam, 12, 0.05, 0.005),
        (Preset::Blade1m, 5, 4.3, 0.05),
        (Preset::Blade1m, 10, 9.7, 0.05),
        (Preset::Blade1m, 20, 21.9, 0.05),
    ] {
        let d = d_of(preset, n);
        assert!((d.abs() - quoted).abs() <= tol, "{preset} N={n}: D = {d}");
    }
}

#[test]
fn modal_reduction_keeps_frequencies_and_uses_the_consistent_feedthrough() {
    let sys = Preset::Blade1mTip.spec().second_order().unwrap();
    let full = ContinuousModel::from_second_order(&sys).unwrap();
    let all = ContinuousModel::from_second_order(&sys.reduced(sys.n_dof()).unwrap()).unwrap();
    // Keeping every mode is a change of coordinates: D is unchanged (round-off only).
    assert!(
        (all.d / full.d - 1.0).abs() < 1e-9,
        "{} vs {}",
        all.d,
        full.d
    );
    let md = crate::model::modes(&sys.k, &sys.m).unwrap();
    let three = sys.reduced(3).unwrap();
    let cm = ContinuousModel::from_second_order(&three).unwrap();
    let phi = md.shapes.columns(0, 3);
    let d_m = (sys.s_a.transpose() * phi * phi.transpose() * &sys.s_p)[(0, 0)];
    // D_m = s_aᵀΦ_mΦ_mᵀs_p exactly, and far below the full model's 32 (m/s²)/N.
    assert!((cm.d - d_m).abs() < 1e-12 * d_m.abs().max(1.0));
    assert!(cm.d.abs() < 0.5 * full.d.abs(), "{} vs {}", cm.d, full.d);
    let f3 = crate::model::modes(&three.k, &three.m).unwrap().freq_hz();
    for (f_red, f_full) in f3.iter().zip(md.freq_hz()) {
        assert!((f_red / f_full - 1.0).abs() < 1e-12);
    }
    assert!(matches!(
        sys.reduced(0),
        Err(ModelError::BadModeCount { .. })
    ));
}

/// SCIENCE §2: at 1 kHz the blade's top mode has ω_maxΔt ≈ 16, so the first-order
/// Q_d ≈ GQ_cGᵀΔt is off by ~34× the Frobenius norm of the Van Loan Q_d, and the Euler
/// map I + A_cΔt is unstable.
#[test]
fn first_order_process_noise_fails_on_the_blade_at_1_khz() {
    let sys = Preset::Blade1mTip.spec().second_order().unwrap();
    let cm = ContinuousModel::from_second_order(&sys).unwrap();
    let dt = 1e-3;
    let g = nalgebra::DMatrix::from_column_slice(cm.b.len(), 1, cm.b.as_slice());
    let gqg = &g * g.transpose();
    let (_, qd) = crate::model::van_loan(&cm.a, &gqg, dt).unwrap();
    let ratio = (&gqg * dt - &qd).norm() / qd.norm();
    // SCIENCE quotes "34×" (2 significant figures, G unstated); G = B_c gives 34.5 here
    // (G = B_all gives 35.0), so the band is the quoted value ± its last digit.
    assert!((33.5..=35.5).contains(&ratio), "{ratio}");
    let euler = nalgebra::DMatrix::identity(20, 20) + &cm.a * dt;
    let radius = euler
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    assert!(radius > 10.0, "{radius}");
}
