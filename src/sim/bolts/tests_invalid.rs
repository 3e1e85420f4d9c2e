//! Bad sweeps: every kind of unusable sweep gives `invalid` with its own reason, and any
//! input at all gives either a physical estimate or a reason (property test).

use nalgebra::Complex;
use proptest::prelude::*;

use super::tests::noiseless;
use super::*;
use crate::impedance::{DampingEstimator, EstimatorConfig, InvalidReason};

fn sweep_with(cfg: WasherConfig, torque: f64) -> SweepBuffer {
    let mut buf = SweepBuffer::with_capacity(4096);
    let mut rng = WasherSim::noise_rng(9, 0);
    WasherSim::nominal(cfg)
        .sweep_into(torque, &mut rng, &mut buf)
        .unwrap();
    buf
}

fn reason(est: &mut DampingEstimator, f: &[f64], z: &[Complex<f64>]) -> InvalidReason {
    match est.estimate(f, z) {
        Ok(e) => panic!("expected invalid, got {e:?}"),
        Err(r) => r,
    }
}

/// Every kind of bad sweep gives `invalid` with its own reason, never a number.
#[test]
fn every_bad_sweep_is_invalid_with_its_reason() {
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let good = sweep_with(noiseless(), 10.0);
    let (f, z) = (good.freq_hz().to_vec(), good.z_ohm().to_vec());
    assert!(est.estimate(&f, &z).is_ok());

    assert_eq!(reason(&mut est, &[], &[]), InvalidReason::EmptySweep);
    assert!(matches!(
        reason(&mut est, &f, &z[..800]),
        InvalidReason::LengthMismatch {
            n_freq: 801,
            n_z: 800
        }
    ));
    assert!(matches!(
        reason(&mut est, &f[..20], &z[..20]),
        InvalidReason::TooFewPoints { n: 20, .. }
    ));
    let big = sweep_with(
        WasherConfig {
            sweep: SweepSettings {
                n_points: 1602,
                ..SweepSettings::default()
            },
            ..noiseless()
        },
        10.0,
    );
    assert!(matches!(
        reason(&mut est, big.freq_hz(), big.z_ohm()),
        InvalidReason::OversizedSweep {
            n: 1602,
            capacity: 1601
        }
    ));

    let mut zn = z.clone();
    zn[10].re = f64::NAN;
    assert_eq!(
        reason(&mut est, &f, &zn),
        InvalidReason::NonFinite { index: 10 }
    );
    let mut zo = z.clone();
    zo[12] = Complex::new(f64::MAX, f64::MAX); // |Z|² overflows
    assert_eq!(
        reason(&mut est, &f, &zo),
        InvalidReason::NonFinite { index: 12 }
    );
    let mut zi = z.clone();
    zi[11].im = f64::INFINITY;
    assert_eq!(
        reason(&mut est, &f, &zi),
        InvalidReason::NonFinite { index: 11 }
    );
    let mut fm = f.clone();
    fm.swap(100, 101);
    assert_eq!(
        reason(&mut est, &fm, &z),
        InvalidReason::NonMonotonicFrequency { index: 101 }
    );

    // A bare capacitor: no resonance at all.
    let zc: Vec<Complex<f64>> = f
        .iter()
        .map(|&x| Complex::new(0.0, -1.0 / (2.0 * std::f64::consts::PI * x * 3.5e-9)))
        .collect();
    assert_eq!(reason(&mut est, &f, &zc), InvalidReason::NoPeak);

    // The mode (≈ 52.2 kHz at 10 ft-lb) below the window: maximum at the first point.
    let edge = sweep_with(
        WasherConfig {
            sweep: SweepSettings {
                f_start_hz: 54e3,
                f_stop_hz: 64e3,
                ..SweepSettings::default()
            },
            ..noiseless()
        },
        10.0,
    );
    assert!(matches!(
        reason(&mut est, edge.freq_hz(), edge.z_ohm()),
        InvalidReason::PeakAtEdge { .. }
    ));

    // Analyser clipping: |Y| held at 90 % of its maximum, phase kept.
    let ymax = z.iter().map(|v| 1.0 / v.norm()).fold(0.0, f64::max);
    let zk: Vec<Complex<f64>> = z
        .iter()
        .map(|v| {
            if 1.0 / v.norm() > 0.9 * ymax {
                *v * (v.norm() * 0.9 * ymax).recip() * (1.0 / v.norm()).recip() * (1.0 / v.norm())
            } else {
                *v
            }
        })
        .collect();
    let zk: Vec<Complex<f64>> = zk
        .iter()
        .zip(&z)
        .map(|(c, v)| {
            if 1.0 / v.norm() > 0.9 * ymax {
                *v / v.norm() / (0.9 * ymax)
            } else {
                *c
            }
        })
        .collect();
    assert!(matches!(
        reason(&mut est, &f, &zk),
        InvalidReason::ClippedPeak { .. }
    ));

    // A window that cuts the lower flank of a broad (25 ft-lb) peak: no lower crossing.
    let cut = sweep_with(
        WasherConfig {
            sweep: SweepSettings {
                f_start_hz: 51.6e3,
                f_stop_hz: 70e3,
                ..SweepSettings::default()
            },
            ..noiseless()
        },
        25.0,
    );
    assert!(
        matches!(
            reason(&mut est, cut.freq_hz(), cut.z_ohm()),
            InvalidReason::MissingCrossing { upper: false }
        ),
        "{:?}",
        est.estimate(cut.freq_hz(), cut.z_ohm())
    );

    // 41 points over 20 kHz: 500 Hz steps against a 640 Hz bandwidth at 0 ft-lb.
    let coarse = sweep_with(
        WasherConfig {
            sweep: SweepSettings {
                n_points: 41,
                ..SweepSettings::default()
            },
            ..noiseless()
        },
        0.0,
    );
    assert!(matches!(
        reason(&mut est, coarse.freq_hz(), coarse.z_ohm()),
        InvalidReason::UnderResolved { .. }
    ));

    // 5 % noise on |Z| buries the 25 ft-lb peak (≈ 17 % of |Y|).
    let noisy = sweep_with(
        WasherConfig {
            noise_rel: 0.05,
            ..WasherConfig::default()
        },
        25.0,
    );
    assert!(matches!(
        reason(&mut est, noisy.freq_hz(), noisy.z_ohm()),
        InvalidReason::LowSnr { .. }
    ));

    // A structural resonance 4 % above the washer peak (the paper's double peaks > 10 ft-lb).
    let coupled = CoupledResonance {
        freq_ratio: 1.04,
        damping_ratio: 0.005,
        mass_kg: 0.05,
        above_ftlb: 10.0,
    };
    let double = sweep_with(
        WasherConfig {
            coupled: Some(coupled),
            ..noiseless()
        },
        15.0,
    );
    assert!(
        matches!(
            reason(&mut est, double.freq_hz(), double.z_ohm()),
            InvalidReason::MultiplePeaks { .. }
        ),
        "{:?}",
        est.estimate(double.freq_hz(), double.z_ohm())
    );
    // Below its onset torque the same washer is fine.
    let single = sweep_with(
        WasherConfig {
            coupled: Some(coupled),
            ..noiseless()
        },
        5.0,
    );
    assert!(est.estimate(single.freq_hz(), single.z_ohm()).is_ok());

    // Non-physical: a 2.7 % mode against a 0.5 % ceiling.
    let mut strict = DampingEstimator::new(EstimatorConfig {
        max_damping_ratio: 0.005,
        ..EstimatorConfig::default()
    });
    assert!(matches!(
        reason(&mut strict, &f, &z),
        InvalidReason::NonPhysicalFit { .. }
    ));
}

/// C0 drift (a PZT, bond or cable fault) is caught by the classifier against the calibration.
#[test]
fn drifted_capacitance_is_invalid() {
    use crate::bolts::{BoltClassifier, Calibration, ClassifierConfig};
    use crate::impedance::pzt::PztPatch;
    let cal = Calibration::default_shipped().unwrap();
    let mut clf = BoltClassifier::new(ClassifierConfig::default(), cal).unwrap();
    let ok = sweep_with(WasherConfig::default(), 20.0);
    let r = clf.classify(1, ok.freq_hz(), ok.z_ohm());
    assert_eq!(r.reason, 0, "{:?}", r.invalid);
    // +20 % capacitance (e.g. a long cable).
    let patch = PztPatch {
        eps33t_rel: 1750.0 * 1.2,
        ..PztPatch::default()
    };
    let bad = sweep_with(
        WasherConfig {
            patch,
            ..WasherConfig::default()
        },
        20.0,
    );
    let r = clf.classify(1, bad.freq_hz(), bad.z_ohm());
    assert!(
        matches!(r.invalid, Some(InvalidReason::DriftedC0 { .. })),
        "{:?}",
        r.invalid
    );
    assert_eq!(r.status.code(), 4, "invalid in hubwatch.BoltStatus.v2");
    assert_eq!(r.reason, 16);
    assert_eq!(r.reason_text(), "drifted capacitance");
}

/// Any input (random lengths, values from 1e-300 to 1e300, NaN/inf, non-monotonic
/// frequencies, overflowing |Z|²) gives either a reason with a wire code in 1–17 or an
/// estimate whose every field is finite and inside the estimator's own gates.
fn check_outcome(
    est: &mut DampingEstimator,
    f: &[f64],
    z: &[Complex<f64>],
) -> Result<(), TestCaseError> {
    let cfg = *est.config();
    match est.estimate(f, z) {
        Err(r) => prop_assert!((1..=17).contains(&r.code()), "{r:?}"),
        Ok(e) => {
            prop_assert!(
                e.damping_ratio > 0.0 && e.damping_ratio <= cfg.max_damping_ratio,
                "{e:?}"
            );
            prop_assert!(e.damping_std.is_finite() && e.damping_std >= 0.0, "{e:?}");
            let (lo, hi) = (f[0], f[f.len() - 1]);
            for v in [e.peak_freq_hz, e.natural_freq_hz] {
                prop_assert!(v >= lo && v <= hi, "{e:?}");
            }
            prop_assert!(e.ppb >= cfg.min_ppb && e.snr >= cfg.min_snr, "{e:?}");
            prop_assert!(
                e.resonant_peak_s > 0.0 && e.resonant_peak_s.is_finite(),
                "{e:?}"
            );
            prop_assert!(
                e.c0_f.is_finite() && e.half_power_damping_ratio.is_finite(),
                "{e:?}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn any_sweep_gives_a_physical_estimate_or_a_reason(
        n in 0usize..1700,
        kind in 0u8..4,
        edits in prop::collection::vec((0.0f64..1.0, -300i32..300, -1.0f64..1.0, -1.0f64..1.0), 0..5),
    ) {
        let mut est = DampingEstimator::new(EstimatorConfig {
            gauss_newton_passes: 1,
            ..EstimatorConfig::default()
        });
        let good = sweep_with(WasherConfig::default(), 12.0);
        let mut f: Vec<f64> = (0..n).map(|i| 40e3 + 25.0 * i as f64).collect();
        let mut z: Vec<Complex<f64>> = (0..n)
            .map(|i| good.z_ohm().get(i).copied().unwrap_or(Complex::new(1.0, -1.0)))
            .collect();
        for &(pos, exp, a, b) in &edits {
            if n == 0 {
                break;
            }
            let i = ((pos * n as f64) as usize).min(n - 1);
            let scale = 10f64.powi(exp);
            match kind {
                0 => z[i] = Complex::new(a, b) * scale,
                1 => f[i] = 1e5 * a,
                2 => z[i] *= scale,
                _ => z[i] = Complex::new(f64::MAX, f64::MIN_POSITIVE),
            }
        }
        check_outcome(&mut est, &f, &z)?;
    }
}
