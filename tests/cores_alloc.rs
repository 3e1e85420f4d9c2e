//! The service cores allocate nothing per message: `EstimatorCore::on_sample` and
//! `ClassifierCore::on_sweep` over the recorded inputs of `tests/data/cores/` (gaps, a filter
//! restart, every kind of invalid message, restarted and rebased sources), counted by an
//! allocator that counts the measuring thread only (tests/alloc_support).

mod alloc_support;
use alloc_support::allocations_during;

use hubwatch::bolts::{BoltClassifier, Calibration};
use hubwatch::config::Config;
use hubwatch::contract::{AccelSample, ImpedancePoint, SweepHeader};
use hubwatch::kalman::{self, TipFilterConfig};
use hubwatch::services::classifier::{ClassifierCore, ClassifierSetup};
use hubwatch::services::estimator::{EstimatorCore, EstimatorSetup, Outcome};

fn rows(name: &str) -> Vec<Vec<String>> {
    let path = format!("{}/tests/data/cores/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

type Sweep = (usize, u128, u64, SweepHeader, Vec<ImpedancePoint>);

fn sweeps() -> Vec<Sweep> {
    let rs = rows("classifier_input.csv");
    let mut out = Vec::new();
    let mut i = 0;
    while i < rs.len() {
        let r = &rs[i];
        let n: usize = r[11].parse().unwrap();
        let h = SweepHeader {
            seq: r[4].parse().unwrap(),
            t_acq_ns: r[5].parse().unwrap(),
            bolt_id: r[6].parse().unwrap(),
            n_points: r[7].parse().unwrap(),
            f_start_hz: r[8].parse().unwrap(),
            f_stop_hz: r[9].parse().unwrap(),
            excitation_v: r[10].parse().unwrap(),
            flags: 0,
            _reserved: 0,
        };
        let pts = rs[i + 1..i + 1 + n]
            .iter()
            .map(|p| ImpedancePoint {
                freq_hz: p[0].parse().unwrap(),
                z_re_ohm: p[1].parse().unwrap(),
                z_im_ohm: p[2].parse().unwrap(),
            })
            .collect();
        out.push((
            r[1].parse().unwrap(),
            r[2].parse().unwrap(),
            r[3].parse().unwrap(),
            h,
            pts,
        ));
        i += 1 + n;
    }
    out
}

#[test]
fn the_cores_allocate_nothing_per_message() {
    let cfg = Config::embedded().unwrap();
    let samples: Vec<(AccelSample, u128, u64)> = rows("estimator_input.csv")
        .iter()
        .map(|r| {
            let s = AccelSample {
                seq: r[1].parse().unwrap(),
                t_acq_ns: r[2].parse().unwrap(),
                accel_mps2: r[3].parse().unwrap(),
                sensor_id: r[4].parse().unwrap(),
                flags: 0,
            };
            (s, r[0].parse().unwrap(), r[5].parse().unwrap())
        })
        .collect();
    let fcfg = TipFilterConfig {
        rate_hz: 10_000.0,
        ..cfg.tip.clone()
    };
    let setup = EstimatorSetup {
        sensor_id: 0,
        rate_hz: 10_000.0,
        stale_after_ns: 500_000_000,
    };
    let mut est = EstimatorCore::new(setup, kalman::build(&fcfg).unwrap(), 0);
    let sweeps = sweeps();
    let clf = BoltClassifier::new(
        cfg.bolts.classifier,
        Calibration::default_shipped().unwrap(),
    )
    .unwrap();
    let csetup = ClassifierSetup {
        sweep_period_s: 0.5,
        stale_after_ns: 2_000_000_000,
    };
    let mut cls = ClassifierCore::new(csetup, clf, &[1, 4, 9], 0);

    alloc_support::assert_counter_sees_an_allocation();
    let mut published = 0u64;
    let mut statuses = 0u64;
    let (allocs, ()) = allocations_during(|| {
        for (s, origin, now) in &samples {
            if let Outcome::Estimate(e) = est.on_sample(s, *origin, *now) {
                published += u64::from(e.deflection_m.is_finite());
            }
        }
        for (bolt, origin, now, h, pts) in &sweeps {
            let s = cls.on_sweep(*bolt, h, pts, *origin, *now);
            statuses += u64::from(s.bolt_id != 0);
        }
    });
    assert_eq!(allocs, 0, "allocations in on_sample / on_sweep");
    // The loops did the work: every estimate finite, a status per sweep.
    assert_eq!(published, est.counters().published);
    assert_eq!(est.counters().received, samples.len() as u64);
    assert_eq!(statuses, sweeps.len() as u64);
}
