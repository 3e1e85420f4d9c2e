//! Tests of `campaign`.

use super::*;
use crate::bolts::FitOptions;
use crate::impedance::{DampingEstimator, EstimatorConfig};

/// The default calibration campaign (what `calibration/default.toml` is made of).
fn calibration() -> Calibration {
    let camp = CalibrationCampaign::paper_procedure(WasherConfig::default(), 1);
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let (samples, invalid) = camp.samples(&mut est).unwrap();
    assert_eq!(invalid, 0);
    Calibration::fit(&samples, FitOptions::default()).unwrap()
}

/// Issue 4 targets on the hub torque campaign, washer damping scatter 4 % (1σ), 0.2 %
/// noise, 801 points: ≥ 95 % nominal accuracy, RMSE ≤ 1.0 ft-lb, 0 red↔green in the
/// status; interval coverage ≥ 95 % on held-out washers (seed 2 vs calibration seed 1).
#[test]
fn hub_campaign_meets_targets_at_four_percent_scatter() {
    let cal = calibration();
    eprintln!("calibration {cal:?}");
    // Every loose (0–1 ft-lb) calibration bolt below the paper's 1.25 %.
    assert!(cal.loose_damping_max < 0.0125, "{}", cal.loose_damping_max);
    let camp = HubTorqueCampaign::uniform(WasherConfig::default(), 2, 350);
    let s = camp
        .run(ClassifierConfig::default(), &cal, |_, _| {})
        .unwrap();
    eprintln!(
        "n {} invalid {} acc {:.4} status acc {:.4} rmse {:.3} coverage {:.4} under {} rg {} nominal {:?} status {:?}",
        s.n,
        s.n_invalid,
        s.accuracy(),
        s.status_accuracy(),
        s.rmse_ftlb(),
        s.coverage(),
        s.under_calls,
        s.red_green_status(),
        s.nominal,
        s.status
    );
    assert!(s.n >= 2000);
    assert_eq!(s.n_invalid, 0);
    assert_eq!(s.red_green_status(), 0);
    assert!(s.accuracy() >= 0.95, "accuracy {}", s.accuracy());
    assert!(s.rmse_ftlb() <= 1.0, "rmse {}", s.rmse_ftlb());
    assert!(s.coverage() >= 0.95, "coverage {}", s.coverage());
}

/// Issue 15 targets at 4 % scatter with an install reference at 25 ft-lb (one sweep per
/// washer): ≥ 99 % nominal accuracy, RMSE ≤ 0.3 ft-lb, 0 red↔green, 0 false green; and
/// the same test sweeps without it still meet the issue-4 targets.
#[test]
fn install_reference_passes_the_scatter_ceiling() {
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let (samples, _) = CalibrationCampaign::paper_procedure(WasherConfig::default(), 1)
        .samples(&mut est)
        .unwrap();
    let opt = FitOptions {
        reference_torque_ftlb: Some(25.0),
        ..FitOptions::default()
    };
    let cal = Calibration::fit(&samples, opt).unwrap();
    let plain = HubTorqueCampaign::uniform(WasherConfig::default(), 2, 350);
    let referenced = HubTorqueCampaign {
        reference_torque_ftlb: Some(25.0),
        ..plain
    };
    let cfg = ClassifierConfig::default();
    let p = plain.run(cfg, &cal, |_, _| {}).unwrap();
    let r = referenced.run(cfg, &cal, |_, _| {}).unwrap();
    eprintln!(
        "plain acc {:.4} rmse {:.3}; referenced acc {:.4} rmse {:.3} under {} false green {}",
        p.accuracy(),
        p.rmse_ftlb(),
        r.accuracy(),
        r.rmse_ftlb(),
        r.under_calls,
        r.false_green
    );
    assert!(p.accuracy() >= 0.95 && p.rmse_ftlb() <= 1.0 && p.red_green_status() == 0);
    assert_eq!(r.n_invalid, 0);
    assert!(r.accuracy() >= 0.99, "accuracy {}", r.accuracy());
    assert!(r.rmse_ftlb() <= 0.3, "rmse {}", r.rmse_ftlb());
    assert_eq!(r.red_green_status(), 0);
    assert_eq!(r.false_green, 0);
}

/// Temperature: across 0–40 °C the plain calibration's mean torque error drifts with the
/// patch temperature; the capacitance compensation fitted at five lab temperatures must
/// not drift more (one-sided: it may only be flatter).
#[test]
fn temperature_compensation_flattens_the_drift() {
    let mut est = DampingEstimator::new(EstimatorConfig::default());
    let washer = WasherConfig::default();
    let base = CalibrationCampaign::paper_procedure(washer, 1);
    let (samples, _) = base.samples(&mut est).unwrap();
    let plain = Calibration::fit(&samples, FitOptions::default()).unwrap();
    let lab = CalibrationCampaign {
        temperatures_c: vec![0.0, 10.0, 20.0, 30.0, 40.0],
        ..base
    };
    let (samples, _) = lab.samples(&mut est).unwrap();
    let opt = FitOptions {
        compensate_temperature: true,
        ..FitOptions::default()
    };
    let comp = Calibration::fit(&samples, opt).unwrap();
    let bias = |cal: &Calibration, t: f64| {
        let c = HubTorqueCampaign {
            temperature_range_c: Some([t, t]),
            ..HubTorqueCampaign::uniform(washer, 2, 100)
        };
        c.run(ClassifierConfig::default(), cal, |_, _| {})
            .unwrap()
            .bias_ftlb()
    };
    let drift = |cal: &Calibration| bias(cal, 40.0) - bias(cal, 0.0);
    let (dp, dc) = (drift(&plain), drift(&comp));
    eprintln!("bias drift 0 -> 40 °C: plain {dp:+.4} ft-lb, compensated {dc:+.4} ft-lb");
    // The drift is real (the PZT's loss and compliance move ζ_e), so the test can fail.
    assert!(dp.abs() > 0.02, "plain drift {dp}");
    assert!(dc.abs() <= dp.abs(), "compensated {dc} vs plain {dp}");
}
