//! GM-AKF-adaptive verification: each bank member is the GM-AKF of its σ_F; a truth drawn
//! from one member's model is tracked by that member with NIS ≈ 1; a step in the force level
//! moves the selection to the right member; bad `force_adapt_s` is refused by name.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::*;
use crate::kalman::{TipFilterConfig, build};
use crate::model::{ContinuousModel, GaussMarkovModel, Preset};

const RATE: f64 = 1000.0;
const SIGMA_V: f64 = 0.6;

fn setup() -> (TipFilterConfig, FilterModel) {
    let mut c = TipFilterConfig {
        filter: FilterKind::GmAkfAdaptive,
        rate_hz: RATE,
        ..TipFilterConfig::default()
    };
    c.set_sensor_sigma(SIGMA_V);
    let model = FilterModel::new(&c).unwrap();
    (c, model)
}

/// A sampled truth of the GM model at σ_F = 1 N: Φ, a square root of Q (scaled per state
/// so that every block keeps its digits), and the rows h, d. Q ∝ σ_F², so a truth of level
/// σ draws its process noise as σ·L·ξ.
struct Truth {
    phi: DMatrix<f64>,
    l: DMatrix<f64>,
    h: DVector<f64>,
    d: DVector<f64>,
    z: DVector<f64>,
    xi: DVector<f64>,
    rng: rand_chacha::ChaCha8Rng,
}

impl Truth {
    fn new(c: &TipFilterConfig, seed: u64) -> Self {
        let sys = Preset::Blade1mTip.spec().second_order().unwrap();
        let cm = ContinuousModel::from_second_order(&sys).unwrap();
        let gm = GaussMarkovModel::new(&cm, 1.0, c.force_bandwidth_hz, 0.0).unwrap();
        let (phi, q) = gm.discretise(RATE).unwrap();
        let scale = DMatrix::from_diagonal(&q.diagonal().map(|v| v.max(f64::MIN_POSITIVE).sqrt()));
        let scale_inv = DMatrix::from_diagonal(&scale.diagonal().map(|v| 1.0 / v));
        let eig = (&scale_inv * &q * &scale_inv).symmetric_eigen();
        let l = &scale
            * &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
        let na = gm.n_states();
        Self {
            phi,
            l,
            h: gm.h.transpose(),
            d: gm.d_row.transpose(),
            z: DVector::zeros(na),
            xi: DVector::zeros(na),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One sample at force level `sigma_f`: (measured acceleration, true deflection), then
    /// the state advances.
    fn sample(&mut self, sigma_f: f64) -> (f64, f64) {
        let v: f64 = StandardNormal.sample(&mut self.rng);
        let out = (self.h.dot(&self.z) + SIGMA_V * v, self.d.dot(&self.z));
        for x in self.xi.iter_mut() {
            *x = StandardNormal.sample(&mut self.rng);
        }
        self.z = &self.phi * &self.z + &self.l * &self.xi * sigma_f;
        out
    }
}

#[test]
fn each_bank_member_is_the_gm_akf_of_its_force_level() {
    let (c, model) = setup();
    let f = GmAkfAdaptive::new(&model, c.force_sigma_n, c.force_bandwidth_hz, 0.1).unwrap();
    let sigmas: Vec<f64> = f.bank_sigmas_n().collect();
    let vars: Vec<f64> = f.bank_innovation_vars().collect();
    assert_eq!(sigmas.len(), BANK_RATIOS.len());
    for (i, (&s, &var)) in sigmas.iter().zip(&vars).enumerate() {
        assert!((s - c.force_sigma_n * BANK_RATIOS[i]).abs() <= 1e-15 * s);
        let g = GmAkf::new(&model, s, c.force_bandwidth_hz, 0.0).unwrap();
        let (k, kb) = (g.gain().unwrap(), f.member_gain(i).unwrap());
        let rel = (k - kb).norm() / k.norm();
        assert!(
            rel <= 1e-12,
            "member {i} (σ_F {s} N): gain differs by {rel:e}"
        );
        assert!(
            (var - g.s_acc).abs() <= 1e-12 * var,
            "member {i}: S {var} vs {}",
            g.s_acc
        );
        // The bank is ordered: a larger force level predicts a larger innovation.
        if i > 0 {
            assert!(
                var > vars[i - 1],
                "S not increasing at member {i}: {vars:?}"
            );
        }
    }
    // σ_v² is the floor of every S_i; the top member sees much more than the sensor noise.
    assert!(
        vars[0] > SIGMA_V * SIGMA_V && vars[3] > 2.0 * vars[0],
        "{vars:?}"
    );
    // A new filter starts on the configured level.
    assert_eq!(f.selected(), (0, c.force_sigma_n));
}

/// Truth drawn from member 2's model (σ_F = 10 × 0.707 N): starting at member 0, the filter
/// moves to member 2 and then stays there, and its innovations are consistent (NIS = 1;
/// χ²(1) has mean 1, variance 2: 4σ of the mean of 100 000 samples is ±0.018).
#[test]
fn a_truth_of_one_member_is_tracked_by_that_member_with_nis_one() {
    let (c, model) = setup();
    let mut f = GmAkfAdaptive::new(&model, c.force_sigma_n, c.force_bandwidth_hz, 0.1).unwrap();
    let level = c.force_sigma_n * BANK_RATIOS[2];
    let mut truth = Truth::new(&c, 5);
    for _ in 0..20_000 {
        truth.sample(level); // stationary truth before the filter starts
    }
    let (settle, n) = (5000, 100_000);
    let (mut nis, mut on_member) = (0.0, 0usize);
    for k in 0..settle + n {
        let (y, _) = truth.sample(level);
        let e = f.step(y).unwrap();
        if k >= settle {
            nis += e.innovation_mps2 * e.innovation_mps2 / e.innovation_var;
            on_member += usize::from(f.selected().0 == 2);
        }
    }
    let nis = nis / n as f64;
    let share = on_member as f64 / n as f64;
    assert!(share >= 0.95, "on member 2 for {share} of the samples");
    assert!(
        (nis - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(),
        "NIS {nis} (on member 2 for {share})"
    );
}

/// A step of the truth's force level from member 0's (0.707 N) to member 3's (22.4 N): the
/// selection sits at member 0 before the step and at member 3 after it, within a few time
/// constants (τ = 0.1 s).
#[test]
fn a_step_in_the_force_level_moves_the_selection_to_the_right_member() {
    let (c, model) = setup();
    let mut f = GmAkfAdaptive::new(&model, c.force_sigma_n, c.force_bandwidth_hz, 0.1).unwrap();
    let (lo, hi) = (
        c.force_sigma_n * BANK_RATIOS[0],
        c.force_sigma_n * BANK_RATIOS[3],
    );
    let mut truth = Truth::new(&c, 9);
    for _ in 0..20_000 {
        truth.sample(lo);
    }
    let count = |f: &mut GmAkfAdaptive, truth: &mut Truth, level: f64, member: usize| {
        let (mut on, n) = (0usize, 9000);
        for k in 0..10_000 {
            let (y, _) = truth.sample(level);
            f.step(y).unwrap();
            // Judge after 1 s (10 τ; the beam's own response to the new level takes
            // ~1/(ζ₁ω₁) as well).
            if k >= 1000 {
                on += usize::from(f.selected().0 == member);
            }
        }
        on as f64 / n as f64
    };
    let before = count(&mut f, &mut truth, lo, 0);
    let after = count(&mut f, &mut truth, hi, 3);
    assert!(before >= 0.95, "at 0.707 N on member 0 for {before}");
    assert!(after >= 0.95, "at 22.4 N on member 3 for {after}");
    assert!(f.switches() >= 1);
}

#[test]
fn a_bad_force_adapt_s_is_refused_by_name() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let c = TipFilterConfig {
            filter: FilterKind::GmAkfAdaptive,
            force_adapt_s: bad,
            ..TipFilterConfig::default()
        };
        match build(&c) {
            Err(KalmanError::BadConfig { field, .. }) => assert_eq!(field, "force_adapt_s"),
            other => panic!("{bad}: {other:?}"),
        }
    }
    let c: TipFilterConfig =
        toml::from_str("filter = \"gm-akf-adaptive\"\nforce_adapt_s = 0.25").unwrap();
    assert_eq!(
        (c.filter, c.force_adapt_s),
        (FilterKind::GmAkfAdaptive, 0.25)
    );
}

/// What the selection does on the science truths (mismatched, 10 kHz, seed 1, the embedded
/// `[tip]`, τ = 3 ms): on the chirp (constant level) it stays mostly on the configured member
/// (measured 73 %, the rest on the next one: with 30 samples per τ the power is noisy) and
/// never reaches the top; on the impulse chain it sits on the floor between pulses and rises
/// during them. The shares are printed (`--nocapture`) for docs/accuracy.md.
#[test]
fn the_selection_on_the_science_truths_at_ten_khz() {
    use crate::sim::tip::ExcitationKind;
    use crate::sim::tip::eval::{Case, prepare};
    use crate::sim::tip::matrix::{noise_pct_at, oversample_at};
    let cfg = crate::config::Config::load(None).unwrap();
    let mut shares = Vec::new();
    for ex in [ExcitationKind::Chirp, ExcitationKind::Impulses] {
        let mut case = Case::science(ex, FilterKind::GmAkfAdaptive, false);
        case.rate_hz = 10_000.0;
        case.noise_pct = noise_pct_at(5.0, case.rate_hz);
        case.oversample = oversample_at(10, case.rate_hz);
        case.tuning = cfg.tip.tuning();
        let p = prepare(&case).unwrap();
        let c = &p.filter_config;
        let mut f = GmAkfAdaptive::new(
            &p.model,
            c.force_sigma_n,
            c.force_bandwidth_hz,
            c.force_adapt_s,
        )
        .unwrap();
        let mut share = [0usize; BANK_RATIOS.len()];
        for &y in &p.truth.accel_mps2 {
            f.step(y).unwrap();
            share[f.selected().0] += 1;
        }
        let n = p.truth.accel_mps2.len() as f64;
        let share: Vec<f64> = share.iter().map(|&k| k as f64 / n).collect();
        let vars: Vec<f64> = f.bank_innovation_vars().collect();
        println!(
            "{ex:?}: τ {} s, S {vars:.3?}, share {share:.4?}, switches {}",
            c.force_adapt_s,
            f.switches()
        );
        shares.push(share);
    }
    assert!(
        shares[0][0] >= 0.6 && shares[0][3] == 0.0,
        "chirp: {:?}",
        shares[0]
    );
    assert!(shares[1][0] >= 0.8, "impulses: {:?}", shares[1]);
    assert!(
        shares[1][2..].iter().sum::<f64>() > 0.0,
        "impulses: {:?}",
        shares[1]
    );
}
