//! Per-step cost of the tip filters (release build): `cargo bench --bench kalman`.
//!
//! For each filter: throughput over 2 M steps of a 40 s blade truth record (repeated), and the
//! per-step latency distribution (p50/p99/p99.9/max, each step timed alone; includes ~20 ns
//! of `Instant` overhead). Compared in the same run with a naive dynamic-matrix SSKF that
//! allocates its products every step; then the cost of one streaming truth sample.
//! (A static-size `SskfN<20>` was measured here in round 1 and was no faster than the
//! dynamic SSKF, p50 133 vs 118 ns, so it was removed.)

use std::hint::black_box;
use std::time::Instant;

use hubwatch::kalman::{
    FilterKind, FilterModel, Sskf, TipFilter, TipFilterConfig, build_from_model,
};
use hubwatch::model::Mismatch;
use hubwatch::sim::tip::{Hold, TipSimConfig, TipSimulator, simulate};
use nalgebra::{DMatrix, DVector};

const STEPS: usize = 2_000_000;

fn percentile(sorted: &[u64], p: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * p) as usize]
}

fn measure(name: &str, input: &[f64], mut step: impl FnMut(f64) -> f64) {
    let start = Instant::now();
    let mut acc = 0.0;
    for i in 0..STEPS {
        acc += step(input[i % input.len()]);
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / STEPS as f64;
    let n_lat = 200_000.min(STEPS);
    let mut lat = Vec::with_capacity(n_lat);
    for i in 0..n_lat {
        let t = Instant::now();
        acc += step(input[i % input.len()]);
        lat.push(t.elapsed().as_nanos() as u64);
    }
    lat.sort_unstable();
    black_box(acc);
    println!(
        "{name:<28} {ns:8.1} ns/step  {:6.2} M steps/s   latency p50 {} p99 {} p99.9 {} max {} ns",
        1e3 / ns,
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        percentile(&lat, 0.999),
        lat[lat.len() - 1]
    );
}

/// The textbook form: allocate x⁺, then Ãx⁺ + SR⁻¹y, every step.
struct NaiveSskf {
    a_tilde: DMatrix<f64>,
    s_over_r: DVector<f64>,
    k: DVector<f64>,
    c: DVector<f64>,
    d_row: DVector<f64>,
    x: DVector<f64>,
}

impl NaiveSskf {
    fn step(&mut self, y: f64) -> f64 {
        let e = y - self.c.dot(&self.x);
        let x_post = &self.x + &self.k * e;
        let d = self.d_row.dot(&x_post);
        self.x = &self.a_tilde * x_post + &self.s_over_r * y;
        d
    }
}

fn main() {
    let truth = match simulate(&TipSimConfig::default()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("truth simulation failed: {e}");
            return;
        }
    };
    let input = truth.accel_mps2;
    let mut config = TipFilterConfig::default();
    config.set_sensor_sigma(truth.sigma_v_mps2);
    let model = match FilterModel::new(&config) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("model failed: {e}");
            return;
        }
    };
    println!(
        "blade-1m-tip, {} states, 1 kHz model, {STEPS} steps per filter",
        model.n_states()
    );
    for kind in FilterKind::ALL {
        let fc = TipFilterConfig {
            filter: kind,
            ..config.clone()
        };
        let Ok(mut f) = build_from_model(&fc, &model) else {
            continue;
        };
        measure(&format!("{kind} (Box<dyn TipFilter>)"), &input, |y| {
            f.step(y).map_or(0.0, |e| e.deflection_m)
        });
    }
    let Ok(sskf) = Sskf::new(&model) else { return };
    let mut direct = sskf.clone();
    measure("sskf (dynamic, direct)", &input, |y| {
        direct.step(y).map_or(0.0, |e| e.deflection_m)
    });
    let mut naive = NaiveSskf {
        a_tilde: model.a_tilde.clone(),
        s_over_r: &model.s / model.r,
        k: sskf.design().k.clone(),
        c: model.dm.c.transpose(),
        d_row: model.dm.d_row.transpose(),
        x: DVector::zeros(model.n_states()),
    };
    measure("sskf (naive, allocating)", &input, |y| naive.step(y));
    // The streaming truth generator (sensor-sim calls it once per published sample).
    for (label, cfg) in [
        (
            "sim next_sample, 5 el ZOH",
            TipSimConfig {
                noise_sigma_mps2: Some(0.6),
                ..TipSimConfig::default()
            },
        ),
        (
            "sim next_sample, 20 el FOH×10",
            TipSimConfig {
                noise_sigma_mps2: Some(0.6),
                truth_elements: Some(20),
                mismatch: Mismatch {
                    e_pct: 1.0,
                    ..Mismatch::default()
                },
                hold: Hold::Foh,
                oversample: 10,
                ..TipSimConfig::default()
            },
        ),
        (
            "sim next_sample, 5 el at 50 kHz",
            TipSimConfig {
                noise_sigma_mps2: Some(0.6),
                rate_hz: 50_000.0,
                ..TipSimConfig::default()
            },
        ),
    ] {
        if let Ok(mut sim) = TipSimulator::new(&cfg) {
            measure(label, &input, |_| sim.next_sample().accel_mps2);
        }
    }
}
