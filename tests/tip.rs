//! Integration tests for the tip path: the live entry points (`TipFilter::step`, `skip`, the
//! streaming truth generator) allocate nothing per sample (counted on the measuring thread only).

mod alloc_support;
use alloc_support::allocations_during;

use hubwatch::kalman::{FilterKind, TipFilterConfig, build};
use hubwatch::sim::tip::{ExcitationKind, TipSimConfig, TipSimulator};

#[test]
fn tip_filter_steps_allocate_nothing() {
    let mut sim = TipSimulator::new(&TipSimConfig {
        excitation: ExcitationKind::Impulses,
        noise_sigma_mps2: Some(0.6),
        ..TipSimConfig::default()
    })
    .unwrap();
    let mut filters: Vec<_> = FilterKind::ALL
        .iter()
        .map(|&filter| {
            build(&TipFilterConfig {
                filter,
                ..TipFilterConfig::default()
            })
            .unwrap()
        })
        .collect();
    alloc_support::assert_counter_sees_an_allocation();
    let mut checked = 0u64;
    let (allocs, ()) = allocations_during(|| {
        for k in 0..3000u32 {
            let s = sim.next_sample();
            for f in &mut filters {
                // Every 500th sample is lost (skip) and every 700th is NaN (rejected): the
                // error paths must not allocate either.
                let e = if k % 500 == 499 {
                    f.skip()
                } else if k % 700 == 699 {
                    assert!(f.step(f64::NAN).is_err());
                    continue;
                } else {
                    f.step(s.accel_mps2).unwrap()
                };
                checked += u64::from(e.deflection_m.is_finite());
            }
        }
    });
    assert_eq!(
        allocs, 0,
        "allocations on the live tip path (truth sample + step/skip of sskf, tvkf, gdm, dm-akf, gm-akf, gm-akf-adaptive)"
    );
    // Every filter kind × (3000 − 4 NaN samples) estimates, all finite.
    assert_eq!(FilterKind::ALL.len(), 6);
    assert_eq!(checked, 6 * (3000 - 4));
}
