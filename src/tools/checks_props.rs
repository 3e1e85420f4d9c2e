//! Properties of the value checks in [`super::checks`] over generated sweeps and samples:
//! never a panic, `Ok` exactly when an independent restatement of the rule holds, and every
//! point-level refusal names the first offending point.

use proptest::prelude::*;

use super::checks::{check_accel, check_sweep, check_sweep_for};
use crate::contract::{AccelSample, ImpedancePoint, SweepHeader, service};

/// Mostly ordinary numbers, sometimes the values a hostile publisher sends.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -1e6f64..1e6,
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            Just(f64::MAX),
        ],
    ]
}

/// A sweep: increasing frequencies with, sometimes, one point replaced by a hostile value or
/// repeating its neighbour's frequency, and a header that usually (not always) matches.
fn sweep() -> impl Strategy<Value = (SweepHeader, Vec<ImpedancePoint>)> {
    let n = prop_oneof![8 => 0usize..40, 1 => 1590usize..1612];
    (
        n,
        any::<u64>(),
        value(),
        value(),
        0u8..5,
        any::<u16>(),
        any::<u32>(),
    )
        .prop_map(|(n, seed, bad, z, how, at, bolt)| {
            let mut pts: Vec<ImpedancePoint> = (0..n)
                .map(|i| ImpedancePoint {
                    freq_hz: 1e3 + i as f64 * 10.0,
                    z_re_ohm: z,
                    z_im_ohm: (seed % 1000) as f64 - i as f64,
                })
                .collect();
            let at = usize::from(at) % n.max(1);
            if n > 0 {
                match how {
                    0 => pts[at].freq_hz = bad,
                    1 => pts[at].z_im_ohm = bad,
                    4 if at > 0 => pts[at].freq_hz = pts[at - 1].freq_hz,
                    _ => {}
                }
            }
            let mut h = SweepHeader {
                seq: seed,
                bolt_id: bolt % 3,
                n_points: n as u32,
                f_start_hz: pts.first().map_or(0.0, |p| p.freq_hz),
                f_stop_hz: pts.last().map_or(0.0, |p| p.freq_hz),
                ..SweepHeader::default()
            };
            match how {
                2 => h.n_points = h.n_points.wrapping_add(seed as u32 % 3),
                3 => h.f_stop_hz += (seed % 2) as f64,
                _ => {}
            }
            (h, pts)
        })
}

/// The rule of `check_sweep`, restated: the index of the first bad point, or whether the
/// sweep passes as a whole.
fn first_bad_point(pts: &[ImpedancePoint]) -> Option<usize> {
    let finite = |p: &ImpedancePoint| {
        [p.freq_hz, p.z_re_ohm, p.z_im_ohm]
            .iter()
            .all(|v| v.is_finite())
    };
    (0..pts.len()).find(|&i| !finite(&pts[i]) || (i > 0 && pts[i].freq_hz <= pts[i - 1].freq_hz))
}

fn passes(h: &SweepHeader, pts: &[ImpedancePoint]) -> bool {
    (1..=service::MAX_SWEEP_POINTS).contains(&pts.len())
        && h.n_points as usize == pts.len()
        && first_bad_point(pts).is_none()
        && h.f_start_hz == pts[0].freq_hz
        && h.f_stop_hz == pts[pts.len() - 1].freq_hz
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn a_sweep_passes_exactly_when_the_rule_holds((h, pts) in sweep(), id in 0u32..3) {
        let r = check_sweep(&h, &pts);
        prop_assert_eq!(r.is_ok(), passes(&h, &pts), "{:?}", r);
        let count_ok = (1..=service::MAX_SWEEP_POINTS).contains(&pts.len())
            && h.n_points as usize == pts.len();
        if let (Err(e), true, Some(i)) = (&r, count_ok, first_bad_point(&pts)) {
            prop_assert!(e.contains(&format!("point {i}")), "{e} (first bad point {i})");
        }
        let for_bolt = check_sweep_for(&h, &pts, Some(id));
        prop_assert_eq!(for_bolt.is_ok(), r.is_ok() && h.bolt_id == id);
    }

    #[test]
    fn a_sample_passes_exactly_when_finite_in_range_and_from_its_sensor(
        a in value(),
        max in prop_oneof![0.0f64..1e7, Just(f64::INFINITY)],
        id in 0u32..3,
        sensor in prop::option::of(0u32..3),
    ) {
        let s = AccelSample { accel_mps2: a, sensor_id: id, ..AccelSample::default() };
        let ok = a.is_finite() && a.abs() <= max && sensor == Some(id);
        prop_assert_eq!(check_accel(&s, sensor, max).is_ok(), ok);
    }
}
