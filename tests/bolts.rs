//! Integration tests for the bolt path: the live entry points allocate nothing per sweep,
//! and the shipped calibration classifies the CX-100 scenario.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use hubwatch::bolts::{BoltClassifier, BoltStatusCode, Calibration, ClassifierConfig};
use hubwatch::impedance::{EstimatorConfig, MAX_SWEEP_POINTS, SweepBuffer};
use hubwatch::sim::bolts::hub::{HubScenario, HubScenarioConfig};

/// Counts every allocation made in this test binary (it holds one test, so no other
/// thread allocates while counting).
struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn live_path_is_allocation_free_and_scenario_reads_right() {
    let cal = Calibration::default_shipped().unwrap();
    let mut clf = BoltClassifier::new(ClassifierConfig::default(), cal).unwrap();
    let gn = ClassifierConfig {
        estimator: EstimatorConfig {
            gauss_newton_passes: 1,
            ..EstimatorConfig::default()
        },
        ..ClassifierConfig::default()
    };
    let mut clf_gn = BoltClassifier::new(gn, cal).unwrap();
    let mut hub = HubScenario::new(HubScenarioConfig::default()).unwrap();
    let mut buf = SweepBuffer::with_capacity(MAX_SWEEP_POINTS);
    let ids = hub.bolt_ids().to_vec();
    let mut wrong = 0;
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..40u32 {
        // 0, 6, …, 234 s: tight, bolt 4 loose, bolts 4 and 9 loose, retightened.
        let t_s = 6.0 * f64::from(k);
        for &id in &ids {
            let truth = hub.sweep_into(id, t_s, &mut buf).unwrap();
            let r = clf.classify(id, buf.freq_hz(), buf.z_ohm());
            let g = clf_gn.classify(id, buf.freq_hz(), buf.z_ohm());
            let expect = if truth.torque_ftlb <= 0.0 {
                BoltStatusCode::Red
            } else if truth.torque_ftlb >= 25.0 {
                BoltStatusCode::Green
            } else {
                continue; // on a ramp
            };
            wrong += usize::from(r.status != expect) + usize::from(g.status != expect);
        }
    }
    let after = ALLOCS.load(Ordering::Relaxed);
    assert_eq!(
        after - before,
        0,
        "allocations on the live path (simulate + classify, with and without Gauss-Newton)"
    );
    assert_eq!(wrong, 0);
}
