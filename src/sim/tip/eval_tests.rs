//! The issue-15 accuracy targets ([`crate::sim::tip::targets::TARGETS`]) under SCIENCE §10
//! conditions (blade tip/tip, 1 kHz, 40 s, 5 % noise; mismatched truth = 20 elements, E +1 %,
//! continuous (FOH, 10 sub-steps) force), over seeds 1–8: band scores without 3/f_c at each
//! end, impulse peaks per event, 2σ coverage of the filter's own σ. A target counts as met
//! only in ≥ 7 of the 8 seeds.
//!
//! One-sided: a target met must stay met; a target missed is bounded as achieved (a
//! regression bound on the mean's distance to the bound, and the seeds that met it may not
//! fall), so getting worse fails and an improvement never does. The table below is what
//! `hubwatch eval tip --quick --seeds 1-8` prints (docs/accuracy.md explains the misses); no
//! target was widened.

use std::sync::OnceLock;

use super::*;
use crate::sim::tip::matrix::{MatrixReport, MatrixSpec, run_seeds};
use crate::sim::tip::targets::check_targets;

fn reports() -> &'static [MatrixReport] {
    static REPORTS: OnceLock<Vec<MatrixReport>> = OnceLock::new();
    REPORTS.get_or_init(|| {
        let spec = MatrixSpec {
            quick: true,
            seed: 1,
            truth_hold: Hold::Foh,
            truth_oversample: 10,
            keep_traces: false,
            input_hold: crate::model::InputHold::Zoh,
            rate_hz: 1000.0,
            tuning: crate::kalman::config::Tuning::default(),
        };
        let seeds: Vec<u64> = (1..=8).collect();
        run_seeds(&spec, &seeds, &|| 0).unwrap()
    })
}

/// (target label, filter, seeds of 8 that met it, the mean's distance to the bound in points).
const ACHIEVED: &[(&str, Variant, usize, f64)] = &[
    ("chirp peak, matched", Variant::Sskf, 8, 0.0),
    ("chirp peak, matched", Variant::Gdm, 8, 0.0),
    ("chirp peak, matched", Variant::GdmOffline, 8, 0.0),
    ("chirp peak, matched", Variant::DmAkf, 8, 0.0),
    ("chirp peak, mismatched", Variant::Sskf, 2, 0.19),
    ("chirp peak, mismatched", Variant::Gdm, 4, 0.09),
    ("chirp peak, mismatched", Variant::GdmOffline, 3, 0.15),
    ("chirp peak, mismatched", Variant::DmAkf, 3, 0.15),
    ("impulse event median peak, matched", Variant::Sskf, 0, 3.17),
    ("impulse event median peak, matched", Variant::Gdm, 4, 0.30),
    (
        "impulse event median peak, matched",
        Variant::GdmOffline,
        7,
        0.0,
    ),
    ("impulse event median peak, matched", Variant::DmAkf, 7, 0.0),
    (
        "impulse event median peak, mismatched",
        Variant::Sskf,
        0,
        4.06,
    ),
    (
        "impulse event median peak, mismatched",
        Variant::Gdm,
        3,
        0.18,
    ),
    (
        "impulse event median peak, mismatched",
        Variant::GdmOffline,
        5,
        0.0,
    ),
    (
        "impulse event median peak, mismatched",
        Variant::DmAkf,
        5,
        0.0,
    ),
    ("chirp NRMSE, matched", Variant::Sskf, 0, 8.59),
    ("chirp NRMSE, matched", Variant::Gdm, 0, 11.65),
    ("chirp NRMSE, matched", Variant::GdmOffline, 2, 0.11),
    ("chirp NRMSE, matched", Variant::DmAkf, 2, 0.11),
    ("chirp NRMSE, mismatched", Variant::Sskf, 0, 11.59),
    ("chirp NRMSE, mismatched", Variant::Gdm, 0, 11.77),
    ("chirp NRMSE, mismatched", Variant::GdmOffline, 0, 3.21),
    ("chirp NRMSE, mismatched", Variant::DmAkf, 0, 3.22),
    ("impulse NRMSE, matched", Variant::Sskf, 0, 7.79),
    ("impulse NRMSE, matched", Variant::Gdm, 0, 11.90),
    ("impulse NRMSE, matched", Variant::GdmOffline, 0, 0.99),
    ("impulse NRMSE, matched", Variant::DmAkf, 0, 0.99),
    ("impulse NRMSE, mismatched", Variant::Sskf, 0, 10.93),
    ("impulse NRMSE, mismatched", Variant::Gdm, 0, 12.00),
    ("impulse NRMSE, mismatched", Variant::GdmOffline, 0, 3.30),
    ("impulse NRMSE, mismatched", Variant::DmAkf, 0, 3.31),
    ("chirp 2σ coverage, mismatched", Variant::Sskf, 0, 9.16),
    ("chirp 2σ coverage, mismatched", Variant::Gdm, 0, 12.39),
    (
        "chirp 2σ coverage, mismatched",
        Variant::GdmOffline,
        0,
        3.00,
    ),
    ("chirp 2σ coverage, mismatched", Variant::DmAkf, 0, 0.33),
    ("impulse 2σ coverage, mismatched", Variant::Sskf, 8, 0.0),
    ("impulse 2σ coverage, mismatched", Variant::Gdm, 0, 25.67),
    (
        "impulse 2σ coverage, mismatched",
        Variant::GdmOffline,
        0,
        3.00,
    ),
    ("impulse 2σ coverage, mismatched", Variant::DmAkf, 1, 1.88),
    ("chirp peak, matched", Variant::GmAkf, 0, 0.75),
    ("chirp peak, mismatched", Variant::GmAkf, 7, 0.0),
    (
        "impulse event median peak, matched",
        Variant::GmAkf,
        0,
        63.08,
    ),
    (
        "impulse event median peak, mismatched",
        Variant::GmAkf,
        8,
        0.0,
    ),
    ("chirp NRMSE, matched", Variant::GmAkf, 0, 12.63),
    ("chirp NRMSE, mismatched", Variant::GmAkf, 0, 4.22),
    ("impulse NRMSE, matched", Variant::GmAkf, 0, 18.71),
    ("impulse NRMSE, mismatched", Variant::GmAkf, 0, 3.00),
    ("chirp 2σ coverage, mismatched", Variant::GmAkf, 8, 0.0),
    ("impulse 2σ coverage, mismatched", Variant::GmAkf, 0, 1.08),
    // gm-akf-adaptive (τ = 3 ms): the 1 kHz pass of
    // `hubwatch eval tip --quick --seeds 1-8 --rates 1000,10000,50000` (docs/accuracy.md,
    // "An adaptive force level").
    ("chirp peak, matched", Variant::GmAkfAdaptive, 0, 0.75),
    ("chirp peak, mismatched", Variant::GmAkfAdaptive, 7, 0.0),
    (
        "impulse event median peak, matched",
        Variant::GmAkfAdaptive,
        0,
        40.00,
    ),
    (
        "impulse event median peak, mismatched",
        Variant::GmAkfAdaptive,
        8,
        0.0,
    ),
    ("chirp NRMSE, matched", Variant::GmAkfAdaptive, 0, 13.30),
    ("chirp NRMSE, mismatched", Variant::GmAkfAdaptive, 0, 4.22),
    ("impulse NRMSE, matched", Variant::GmAkfAdaptive, 0, 15.70),
    ("impulse NRMSE, mismatched", Variant::GmAkfAdaptive, 1, 1.17),
    (
        "chirp 2σ coverage, mismatched",
        Variant::GmAkfAdaptive,
        8,
        0.0,
    ),
    (
        "impulse 2σ coverage, mismatched",
        Variant::GmAkfAdaptive,
        0,
        2.60,
    ),
];

#[test]
fn targets_hold_as_achieved_over_seeds_one_to_eight() {
    let checks = check_targets(reports());
    let mut seen = 0;
    for check in &checks {
        for v in &check.cells {
            let Some(&(_, _, k, short)) = ACHIEVED
                .iter()
                .find(|a| a.0 == check.target.label && a.1 == v.variant)
            else {
                panic!(
                    "{} / {}: not in the table",
                    check.target.label,
                    v.variant.name()
                );
            };
            seen += 1;
            let what = format!("{} / {}", check.target.label, v.variant.name());
            assert_eq!(v.seeds, 8, "{what}");
            if k >= 7 {
                assert!(v.met(), "{what}: met in {}/8 only", v.met_in);
            }
            assert!(v.met_in >= k, "{what}: met in {}/8, was {k}/8", v.met_in);
            let got = check.target.shortfall(v.stat.mean);
            // 0.05 points absorbs the two printed decimals of the table; any real regression is larger.
            assert!(
                got <= short + 0.05,
                "{what}: off by {got:.3} points, was {short}"
            );
        }
    }
    assert_eq!(seen, ACHIEVED.len());
}

#[test]
fn event_windows_run_from_pulse_to_pulse_inside_the_trimmed_record() {
    // Pulses start at 2, 10 and 30 (each 3 samples long); record of 40, trimmed to [5, 38).
    let mut force = vec![0.0; 40];
    for start in [2, 10, 30] {
        for f in &mut force[start..start + 3] {
            *f = 1.0;
        }
    }
    assert_eq!(
        event_windows(&force, 0, 40),
        vec![(2, 10), (10, 30), (30, 40)]
    );
    assert_eq!(event_windows(&force, 5, 38), vec![(10, 30)]);
}

#[test]
fn band_scores_leave_out_three_time_constants_at_each_end() {
    let r = run(&Case::science(
        ExcitationKind::Impulses,
        FilterKind::Sskf,
        true,
    ))
    .unwrap();
    // f1/3 ≈ 1.97 Hz at 1 kHz: 3/f_c ≈ 1.5 s = 1523 samples each end.
    let expected = (3.0 * 1000.0 / r.band_cutoff_hz).ceil() as usize;
    assert_eq!(r.trim, expected);
    assert!((1400..1700).contains(&r.trim), "{}", r.trim);
    // The band scores are the untrimmed formulas on the middle of the record.
    let (lo, hi) = (r.trim, r.truth_band_m.len() - r.trim);
    let peak =
        crate::kalman::metrics::peak_error_pct(&r.truth_band_m[lo..hi], &r.estimate_band_m[lo..hi]);
    assert_eq!(r.band.peak_pct, peak);
    let events = r.events.unwrap();
    // 40 s of pulses 1–2 s apart, less 2 × 1.5 s: 18–37 events wholly inside.
    assert!((18..=37).contains(&events.n), "{events:?}");
}

/// The live default (`hubwatch.toml` `[tip]`: filter, input hold, rate-free tuning) at the live
/// rate (`[stream] accel_rate_hz`, 10 kHz), the accelerometer's density of 5 % at 1 kHz kept:
/// (target label, seeds of 8 that met it, the mean's distance to the bound in points), as
/// `hubwatch eval tip --quick --seeds 1-8 --rates 1000,10000,50000` prints it for dm-akf at
/// 10 kHz (docs/accuracy.md explains the misses).
const LIVE_ACHIEVED: &[(&str, usize, f64)] = &[
    ("chirp peak, matched", 8, 0.0),
    ("chirp peak, mismatched", 8, 0.0),
    ("impulse event median peak, matched", 6, 0.0),
    ("impulse event median peak, mismatched", 8, 0.0),
    ("chirp NRMSE, matched", 0, 1.32),
    ("chirp NRMSE, mismatched", 8, 0.0),
    ("impulse NRMSE, matched", 0, 1.41),
    ("impulse NRMSE, mismatched", 7, 0.0),
    ("chirp 2σ coverage, mismatched", 3, 0.0),
    ("impulse 2σ coverage, mismatched", 3, 0.0),
];

#[test]
fn the_live_default_at_the_live_rate_holds_its_targets_over_seeds_one_to_eight() {
    let cfg = crate::config::Config::load(None).unwrap();
    let variant = match cfg.tip.filter {
        FilterKind::Sskf => Variant::Sskf,
        FilterKind::Tvkf => Variant::Tvkf,
        FilterKind::Gdm => Variant::Gdm,
        FilterKind::DmAkf => Variant::DmAkf,
        FilterKind::GmAkf => Variant::GmAkf,
        FilterKind::GmAkfAdaptive => Variant::GmAkfAdaptive,
    };
    holds_at_rate(&cfg, variant, cfg.stream.accel_rate_hz, LIVE_ACHIEVED);
}

/// The GM-AKF (`[tip]`'s rate-free σ_F, f_u) at 10 kHz, as
/// `hubwatch eval tip --quick --seeds 1-8 --rates 1000,10000,50000` prints it (not the live
/// default: it misses the band NRMSE targets dm-akf meets; docs/accuracy.md).
const GM_AKF_10K: &[(&str, usize, f64)] = &[
    ("chirp peak, matched", 7, 0.0),
    ("chirp peak, mismatched", 6, 0.0),
    ("impulse event median peak, matched", 0, 1.04),
    ("impulse event median peak, mismatched", 8, 0.0),
    ("chirp NRMSE, matched", 0, 5.82),
    ("chirp NRMSE, mismatched", 0, 4.23),
    ("impulse NRMSE, matched", 0, 4.40),
    ("impulse NRMSE, mismatched", 0, 2.83),
    ("chirp 2σ coverage, mismatched", 7, 0.0),
    ("impulse 2σ coverage, mismatched", 0, 1.26),
];

#[test]
fn the_gm_akf_at_ten_khz_holds_its_targets_over_seeds_one_to_eight() {
    let mut cfg = crate::config::Config::load(None).unwrap();
    cfg.tip.filter = FilterKind::GmAkf;
    holds_at_rate(&cfg, Variant::GmAkf, 10_000.0, GM_AKF_10K);
}

/// Rate-free by construction: the GM-AKF's mismatched cells at 10 kHz are within 1 point of
/// the same cells at 1 kHz (the 1 kHz matrix of [`reports`], same tuning). The matched cells
/// are not compared: the matched truth holds its force over each sample, which a
/// continuous-force model cannot represent at 1 kHz (docs/accuracy.md).
#[test]
fn the_gm_akf_mismatched_cells_agree_at_one_and_ten_khz() {
    use crate::sim::tip::matrix::{noise_pct_at, oversample_at};
    use crate::sim::tip::targets::cell;
    for excitation in [ExcitationKind::Chirp, ExcitationKind::Impulses] {
        let at_1k: Vec<_> = cell(reports(), excitation, Variant::GmAkf, false).collect();
        assert_eq!(at_1k.len(), 8);
        let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
        let (mut nrmse, mut cov, mut peak) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 1..=8u64 {
            let mut case = Case::science(excitation, FilterKind::GmAkf, false);
            case.rate_hz = 10_000.0;
            case.noise_pct = noise_pct_at(5.0, 10_000.0);
            case.oversample = oversample_at(10, 10_000.0);
            case.seed = seed;
            let r = run(&case).unwrap();
            nrmse.push(r.band.nrmse_pct);
            cov.push(r.coverage_pct);
            peak.push(r.band.peak_pct);
        }
        let lo = |f: &dyn Fn(&crate::sim::tip::matrix::MatrixRow) -> f64| {
            mean(&at_1k.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        for (what, a, b) in [
            ("band NRMSE", lo(&|r| r.band.nrmse_pct), mean(&nrmse)),
            ("2σ coverage", lo(&|r| r.coverage_pct), mean(&cov)),
            ("band peak", lo(&|r| r.band.peak_pct), mean(&peak)),
        ] {
            assert!(
                (a - b).abs() <= 1.0,
                "{excitation:?} {what}: {a:.2} at 1 kHz, {b:.2} at 10 kHz"
            );
        }
    }
}

/// One-sided check of `table` for `variant` at `rate` with `cfg`'s `[tip]` tuning and hold.
fn holds_at_rate(
    cfg: &crate::config::Config,
    variant: Variant,
    rate: f64,
    table: &[(&str, usize, f64)],
) {
    use crate::sim::tip::matrix::{MatrixRow, noise_pct_at, oversample_at};
    use crate::sim::tip::targets::{SeedStat, TARGETS};
    let mut runs: Vec<((ExcitationKind, bool, u64), MatrixRow)> = Vec::new();
    for t in &TARGETS {
        let mut judged = Vec::new();
        for seed in 1..=8u64 {
            let key = (t.excitation, t.matched, seed);
            if !runs.iter().any(|r| r.0 == key) {
                let mut case = Case::science(t.excitation, cfg.tip.filter, t.matched);
                case.rate_hz = rate;
                case.noise_pct = noise_pct_at(5.0, rate);
                case.oversample = oversample_at(10, rate);
                case.seed = seed;
                case.input_hold = cfg.tip.input_hold;
                case.tuning = cfg.tip.tuning();
                let r = run(&case).unwrap();
                let row = MatrixRow {
                    preset: case.preset,
                    excitation: case.excitation,
                    variant,
                    matched: case.matched,
                    noise_pct: 5.0,
                    band: r.band,
                    raw: r.raw,
                    events: r.events,
                    coverage_pct: r.coverage_pct,
                    nis: r.nis,
                    step_ns: 0.0,
                };
                runs.push((key, row));
            }
            let row = &runs.iter().find(|r| r.0 == key).unwrap().1;
            judged.extend(t.judge(row));
        }
        let what = format!("{} / {} at {rate} Hz", t.label, variant.name());
        let &(_, k, short) = table
            .iter()
            .find(|a| a.0 == t.label)
            .unwrap_or_else(|| panic!("{what}: not in the table"));
        let met = judged.iter().filter(|j| j.1).count();
        let xs: Vec<f64> = judged.iter().map(|j| j.0).collect();
        let mean = SeedStat::of(&xs).unwrap().mean;
        assert_eq!(judged.len(), 8, "{what}");
        assert!(
            met >= k,
            "{what}: met in {met}/8, was {k}/8 (mean {mean:.2})"
        );
        let got = t.shortfall(mean);
        assert!(
            got <= short + 0.05,
            "{what}: off by {got:.3} points, was {short} (mean {mean:.2})"
        );
    }
}
