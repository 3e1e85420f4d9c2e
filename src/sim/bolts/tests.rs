//! Estimators on simulated PZT sweeps against the exact coupled-mode damping.

use super::*;
use crate::impedance::wrong;
use crate::impedance::{DampingEstimator, EstimatorConfig, MAX_SWEEP_POINTS, Method};

const TORQUES: [f64; 7] = [0.0, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0];

fn noiseless() -> WasherConfig {
    WasherConfig {
        noise_rel: 0.0,
        ..WasherConfig::default()
    }
}

#[test]
fn true_damping_spans_the_paper_range() {
    // SCIENCE §7: ζ_e = 0.61 % at 0 ft-lb to 2.72 % at 25 ft-lb for the nominal washer;
    // loose bolts (0–1 ft-lb) below the paper's 1.25 %. 0.02 points: the two-mode coupling
    // moves ζ_e by < 0.01 points against the isolated-mode formula quoted there.
    let w = WasherSim::nominal(noiseless());
    let z0 = w.true_mode(0.0).unwrap().damping_ratio;
    let z25 = w.true_mode(25.0).unwrap().damping_ratio;
    assert!((z0 - 0.0061).abs() < 2e-4, "{z0}");
    assert!((z25 - 0.0272).abs() < 2e-4, "{z25}");
    assert!(w.true_mode(1.0).unwrap().damping_ratio < 0.0125);
    // Stiffening: frequency rises with torque.
    assert!(w.true_mode(25.0).unwrap().freq_hz > w.true_mode(0.0).unwrap().freq_hz);
}

/// SCIENCE §10: PZT damping bias ≤ 1 % of ζ_e on noiseless sweeps (801 points, 40–60 kHz).
#[test]
fn rfp_on_admittance_bias_below_one_percent_noiseless() {
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let w = WasherSim::nominal(noiseless());
    let mut rng = WasherSim::noise_rng(1, 0);
    for &t in &TORQUES {
        w.sweep_into(t, &mut rng, &mut buf).unwrap();
        let truth = w.true_mode(t).unwrap().damping_ratio;
        let rfp = est.estimate(buf.freq_hz(), buf.z_ohm()).unwrap();
        let hp = est
            .estimate_with(buf.freq_hz(), buf.z_ohm(), Method::HalfPower)
            .unwrap();
        let bias_rfp = rfp.damping_ratio / truth - 1.0;
        let bias_hp = hp.damping_ratio / truth - 1.0;
        let wrong_g =
            wrong::conductance_inv_sqrt2(buf.freq_hz(), buf.z_ohm(), 8).unwrap() / truth - 1.0;
        let naive = wrong::naive_abs_z(buf.freq_hz(), buf.z_ohm()).map(|z| z / truth - 1.0);
        eprintln!(
            "T {t:4.1}: zeta_e {:.4} % rfp {:+.3} % hp {:+.3} % G/sqrt2 {:+.1} % naive |Z| {:?}",
            100.0 * truth,
            100.0 * bias_rfp,
            100.0 * bias_hp,
            100.0 * wrong_g,
            naive.map(|b| format!("{:+.0} %", 100.0 * b))
        );
        assert!(bias_rfp.abs() <= 0.01, "T {t}: rfp bias {bias_rfp}");
        // Conductance at 1/√2 reads low by ≈ √(√2 − 1) = 0.644 (−35.6 %); −30 % is a loose
        // floor that still separates it from any right estimator.
        assert!(wrong_g < -0.30, "T {t}: {wrong_g}");
        // Naive −3 dB on |Z|: either no crossing or far too high (SCIENCE: +240 … +550 %).
        if let Ok(b) = naive {
            assert!(b > 1.0, "T {t}: naive bias {b}");
        }
    }
}

/// SCIENCE §10: bias ≤ 1 % also at the default 0.2 % noise; 60 sweeps per torque.
#[test]
fn rfp_on_admittance_bias_with_default_noise() {
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let w = WasherSim::nominal(WasherConfig::default());
    let mut rng = WasherSim::noise_rng(2, 0);
    for &t in &[0.0, 10.0, 25.0] {
        let truth = w.true_mode(t).unwrap().damping_ratio;
        let (mut s1, mut s2, mut sh, mut sd) = (0.0, 0.0, 0.0, 0.0);
        let n = 60;
        for _ in 0..n {
            w.sweep_into(t, &mut rng, &mut buf).unwrap();
            let e = est
                .estimate(buf.freq_hz(), buf.z_ohm())
                .map_err(|e| format!("{e}"))
                .unwrap();
            let b = e.damping_ratio / truth - 1.0;
            s1 += b;
            s2 += b * b;
            sd += e.damping_std / truth;
            sh += e.half_power_damping_ratio / truth - 1.0;
        }
        let mean = s1 / f64::from(n);
        let std = (s2 / f64::from(n) - mean * mean).sqrt();
        eprintln!(
            "T {t}: rfp bias {:+.3} % std {:.3} % (reported std {:.3} %), half-power bias {:+.2} %",
            100.0 * mean,
            100.0 * std,
            100.0 * sd / f64::from(n),
            100.0 * sh / f64::from(n)
        );
        assert!(mean.abs() <= 0.01, "T {t}: bias {mean}");
    }
}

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

use crate::impedance::InvalidReason;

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
    assert_eq!(r.status.code(), 3);
    assert_eq!(r.reason, 16);
    assert_eq!(r.reason_text(), "drifted capacitance");
}

/// Garbage in never panics: random values, huge and tiny magnitudes, random lengths.
#[test]
fn random_sweeps_never_panic() {
    use rand::Rng;
    let mut est = DampingEstimator::new(EstimatorConfig {
        gauss_newton_passes: 1,
        ..EstimatorConfig::default()
    });
    let mut rng = WasherSim::noise_rng(11, 0);
    let good = sweep_with(WasherConfig::default(), 12.0);
    for trial in 0..300 {
        let n = rng.gen_range(0..1700);
        let mut f: Vec<f64> = (0..n).map(|i| 40e3 + 25.0 * i as f64).collect();
        let mut z: Vec<Complex<f64>> = (0..n)
            .map(|i| {
                if i < good.len() {
                    good.z_ohm()[i]
                } else {
                    Complex::new(1.0, -1.0)
                }
            })
            .collect();
        for _ in 0..rng.gen_range(0..5) {
            if n == 0 {
                break;
            }
            let i = rng.gen_range(0..n);
            let scale = 10f64.powi(rng.gen_range(-300..300));
            match trial % 4 {
                0 => {
                    z[i] = Complex::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)) * scale
                }
                1 => f[i] = rng.gen_range(-1e5..1e5),
                2 => z[i] *= scale,
                _ => z[i] = Complex::new(f64::MAX, f64::MIN_POSITIVE),
            }
        }
        let _ = est.estimate(&f, &z);
    }
}
