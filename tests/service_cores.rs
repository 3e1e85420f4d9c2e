//! The service cores on recorded input, against expected output files checked in beside it
//! (`tests/data/cores/`), the way dora tests its nodes: input file → core → compare.
//!
//! The inputs are recorded from the seeded simulators with faults placed at known messages
//! (gaps, bad values, wrong ids, stamps in the future or backwards, `seq` backwards and
//! jumping, a restarted publisher, a publisher that rebases its `seq`). Besides the byte
//! comparison, each test checks what the fault list alone predicts (which message is invalid
//! and why, the flags, the exact counters) and compares clean stretches with the science
//! object driven directly, so the expected files are not their own reference.
//!
//! Regenerating is deliberate:
//! - `HUBWATCH_BLESS=1 cargo test --release --test service_cores` rewrites the expected
//!   outputs from the current cores (review the diff);
//! - `HUBWATCH_BLESS=inputs cargo test --release --test service_cores` records the inputs
//!   again from the simulators first, then the outputs.

use std::fmt::Write as _;
use std::path::PathBuf;

use hubwatch::bolts::{BoltClassifier, BoltStatusCode, Calibration};
use hubwatch::config::Config;
use hubwatch::contract::{
    AccelSample, BoltStatus, ImpedancePoint, SweepHeader, TIP_FLAG_GAP, TIP_FLAG_NEW_SOURCE,
    TIP_FLAG_RESET, bolt_status,
};
use hubwatch::impedance::SweepBuffer;
use hubwatch::kalman::{self, TipFilterConfig};
use hubwatch::services::classifier::{ClassifierCore, ClassifierSetup, reason};
use hubwatch::services::estimator::{EstimatorCore, EstimatorSetup, Invalid, Outcome};
use hubwatch::sim::bolts::hub::{HubScenario, HubScenarioConfig};
use hubwatch::sim::tip::{TipSimConfig, TipSimulator};
use hubwatch::stream::Reject;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/cores")
        .join(name)
}

fn bless() -> Option<String> {
    std::env::var("HUBWATCH_BLESS")
        .ok()
        .filter(|v| !v.is_empty())
}

fn read(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (record it with HUBWATCH_BLESS=inputs)",
            data(name).display()
        )
    })
}

/// Data lines (no comments), split at commas.
fn rows(text: &str) -> Vec<Vec<&str>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').collect())
        .collect()
}

/// Compares the produced output with the expected file field by field: integers and words
/// exactly; reals to 1e-12 relative. Both files are written by this same code with the
/// shortest round-trip decimals, so the build that blessed them reproduces them bit for bit;
/// 1e-12 only forgives a compiler reordering the filter's sums, while one skipped or extra
/// filter step moves an estimate by more than 1e-6.
fn compare(expected_name: &str, got: &str) {
    if bless().is_some() {
        std::fs::write(data(expected_name), got).unwrap();
        return;
    }
    let want = read(expected_name);
    let (w, g) = (rows(&want), rows(got));
    assert_eq!(w.len(), g.len(), "{expected_name}: line count");
    for (i, (wl, gl)) in w.iter().zip(&g).enumerate() {
        assert_eq!(
            wl.len(),
            gl.len(),
            "{expected_name} row {i}: {wl:?} vs {gl:?}"
        );
        for (a, b) in wl.iter().zip(gl) {
            let same = a == b
                || match (a.parse::<f64>(), b.parse::<f64>()) {
                    (Ok(x), Ok(y)) if a.contains(['.', 'e']) || b.contains(['.', 'e']) => {
                        (x - y).abs() <= 1e-12 * x.abs().max(y.abs()) || (x.is_nan() && y.is_nan())
                    }
                    _ => false,
                };
            assert!(same, "{expected_name} row {i}: expected {wl:?}, got {gl:?}");
        }
    }
}

// ---------------------------------------------------------------- estimator

const RATE_HZ: f64 = 10_000.0;
const PERIOD_NS: u64 = 100_000;
const LATENCY_NS: u64 = 20_000;
const T0_NS: u64 = 5_000_000_000;

/// Message numbers (positions in the input) of the faults placed in the estimator's input.
mod at {
    pub const GAP3: usize = 100; // seq jumps by 4: 3 lost
    pub const NAN: usize = 200;
    pub const WRONG_ID: usize = 250;
    pub const FUTURE: usize = 300;
    pub const DUP: usize = 350; // seq repeats the previous one
    pub const JUMP: usize = 400; // seq 1e12 once
    pub const TIME_BACK: usize = 450;
    pub const LONG_GAP: usize = 500; // 15 000 lost (1.5 s): a filter restart
    pub const RESTART: usize = 600; // new origin, seq from 0
    pub const REBASE: usize = 700; // seq + 1e9 from here on: one rejected, then a resync
    pub const N: usize = 800;
}

const LONG_GAP_LOST: u64 = 15_000;

fn setup() -> (Config, TipFilterConfig, EstimatorSetup) {
    let cfg = Config::embedded().unwrap();
    let fcfg = TipFilterConfig {
        rate_hz: RATE_HZ,
        ..cfg.tip.clone()
    };
    let setup = EstimatorSetup {
        sensor_id: 0,
        rate_hz: RATE_HZ,
        stale_after_ns: 500_000_000,
    };
    (cfg, fcfg, setup)
}

/// Records the estimator's input from the seeded tip simulator, faults included.
fn record_accel_input(cfg: &Config) -> String {
    let sim_cfg = TipSimConfig {
        rate_hz: RATE_HZ,
        ..cfg.sim.tip.clone()
    };
    let mut sim = TipSimulator::new(&sim_cfg).unwrap();
    let mut out = String::from(
        "# estimator core input, recorded from the seeded tip simulator (embedded hubwatch.toml,\n\
         # 10 kHz) with faults at the messages listed in tests/service_cores.rs (mod at).\n\
         # Rewrite: HUBWATCH_BLESS=inputs cargo test --release --test service_cores\n\
         # origin,seq,t_acq_ns,accel_mps2,sensor_id,now_ns\n",
    );
    let (mut origin, mut seq, mut slot) = (1u128, 0u64, 0u64);
    for k in 0..at::N {
        match k {
            at::GAP3 => {
                seq += 3;
                slot += 3;
            }
            at::LONG_GAP => {
                seq += LONG_GAP_LOST;
                slot += LONG_GAP_LOST;
            }
            at::RESTART => {
                origin = 2;
                seq = 0;
            }
            at::REBASE => seq += 1_000_000_000,
            _ => {}
        }
        let a = sim.next_sample().accel_mps2;
        let t = T0_NS + slot * PERIOD_NS;
        let (mut s_seq, mut s_t, mut s_a, mut s_id, now) = (seq, t, a, 0u32, t + LATENCY_NS);
        match k {
            at::NAN => s_a = f64::NAN,
            at::WRONG_ID => s_id = 7,
            at::FUTURE => s_t = now + 5_000_000,
            at::DUP => s_seq = seq - 1,
            at::JUMP => s_seq = 1_000_000_000_000,
            at::TIME_BACK => s_t = t - 10 * PERIOD_NS,
            _ => {}
        }
        writeln!(out, "{origin},{s_seq},{s_t},{s_a},{s_id},{now}").unwrap();
        // A repeated or jumping seq is an extra message, not the next slot's.
        if k != at::DUP && k != at::JUMP {
            seq += 1;
            slot += 1;
        }
    }
    out
}

fn parse_accel(text: &str) -> Vec<(AccelSample, u128, u64)> {
    rows(text)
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
        .collect()
}

fn describe(o: &Outcome) -> String {
    match o {
        Outcome::Estimate(e) => format!(
            "estimate,{},{},{},{},{},{},{},{}",
            e.seq,
            e.source_seq,
            e.t_acq_ns,
            e.deflection_m,
            e.velocity_mps,
            e.sigma_m,
            e.innovation_mps2,
            e.flags
        ),
        Outcome::Invalid(Invalid::WrongSensor { sensor_id }) => {
            format!("invalid,wrong-sensor {sensor_id}")
        }
        Outcome::Invalid(Invalid::Stream(r)) => format!("invalid,{r:?}"),
        Outcome::Invalid(Invalid::Filter(e)) => format!("invalid,filter {e}"),
    }
}

#[test]
fn estimator_core_on_recorded_input() {
    let (cfg, fcfg, setup) = setup();
    if bless().as_deref() == Some("inputs") {
        std::fs::create_dir_all(data("")).unwrap();
        std::fs::write(data("estimator_input.csv"), record_accel_input(&cfg)).unwrap();
    }
    let input = parse_accel(&read("estimator_input.csv"));
    assert_eq!(input.len(), at::N);
    let mut core = EstimatorCore::new(setup, kalman::build(&fcfg).unwrap(), T0_NS);
    let outs: Vec<Outcome> = input
        .iter()
        .map(|(s, origin, now)| core.on_sample(s, *origin, *now))
        .collect();

    let mut text = String::from(
        "# estimator core output for estimator_input.csv: one line per sample\n\
         # estimate,seq,source_seq,t_acq_ns,deflection_m,velocity_mps,sigma_m,innovation_mps2,flags\n\
         # or invalid,<why>; last line: counters,received,published,dropped,invalid\n",
    );
    for o in &outs {
        writeln!(text, "{}", describe(o)).unwrap();
    }
    let c = core.counters();
    writeln!(
        text,
        "counters,{},{},{},{}",
        c.received, c.published, c.dropped, c.invalid
    )
    .unwrap();
    compare("estimator_expected.csv", &text);

    // What the fault list alone predicts.
    let invalid = |k: usize| match &outs[k] {
        Outcome::Invalid(i) => *i,
        o => panic!("message {k}: expected invalid, got {o:?}"),
    };
    let est = |k: usize| match &outs[k] {
        Outcome::Estimate(e) => *e,
        o => panic!("message {k}: expected an estimate, got {o:?}"),
    };
    assert!(matches!(invalid(at::NAN), Invalid::Filter(_)));
    assert_eq!(invalid(at::WRONG_ID), Invalid::WrongSensor { sensor_id: 7 });
    assert_eq!(invalid(at::FUTURE), Invalid::Stream(Reject::Future));
    assert_eq!(invalid(at::DUP), Invalid::Stream(Reject::SeqBackwards));
    assert_eq!(invalid(at::JUMP), Invalid::Stream(Reject::Jump));
    assert_eq!(
        invalid(at::TIME_BACK),
        Invalid::Stream(Reject::TimeBackwards)
    );
    assert_eq!(invalid(at::REBASE), Invalid::Stream(Reject::Jump));
    let faults = [
        at::NAN,
        at::WRONG_ID,
        at::FUTURE,
        at::DUP,
        at::JUMP,
        at::TIME_BACK,
        at::REBASE,
    ];
    for (k, o) in outs.iter().enumerate() {
        if !faults.contains(&k) {
            assert!(matches!(o, Outcome::Estimate(_)), "message {k}: {o:?}");
        }
    }
    // Flags: a gap before the first estimate after each gap or unusable sample (which took
    // its slot), a restart after the long gap, a new source after the restart and the rebase.
    let flags = |k: usize| est(k).flags;
    assert_eq!(flags(at::GAP3), TIP_FLAG_GAP);
    for k in [at::NAN, at::WRONG_ID, at::FUTURE, at::TIME_BACK] {
        assert_eq!(flags(k + 1), TIP_FLAG_GAP, "after message {k}");
    }
    // A repeated or jumping seq takes no slot: the next sample follows without a gap.
    assert_eq!((flags(at::DUP + 1), flags(at::JUMP + 1)), (0, 0));
    assert_eq!(flags(at::LONG_GAP), TIP_FLAG_GAP | TIP_FLAG_RESET);
    assert_eq!(flags(at::RESTART), TIP_FLAG_NEW_SOURCE);
    assert_eq!(flags(at::REBASE + 1), TIP_FLAG_NEW_SOURCE);
    let n_flagged = outs
        .iter()
        .filter(|o| matches!(o, Outcome::Estimate(e) if e.flags != 0))
        .count();
    assert_eq!(n_flagged, 8);
    // Exact counters: each sample published or invalid once; lost = the gaps only.
    assert_eq!(c.received, at::N as u64);
    assert_eq!(c.invalid, faults.len() as u64);
    assert_eq!(c.published, (at::N - faults.len()) as u64);
    assert_eq!(c.dropped, 3 + LONG_GAP_LOST);
    // Output seq is one counter, +1 per estimate.
    let seqs: Vec<u64> = (0..at::N)
        .filter(|&k| matches!(outs[k], Outcome::Estimate(_)))
        .map(|k| est(k).seq)
        .collect();
    assert!(seqs.iter().enumerate().all(|(i, &s)| s == i as u64));

    // Second method: the filter driven directly over the first stretch and across the 3-gap
    // gives the same estimates bit for bit.
    let mut f = kalman::build(&fcfg).unwrap();
    for (k, (s, _, _)) in input.iter().enumerate().take(at::GAP3 + 20) {
        if k == at::GAP3 {
            for _ in 0..3 {
                f.skip();
            }
        }
        let e = f.step(s.accel_mps2).unwrap();
        let got = est(k);
        assert_eq!(
            (got.deflection_m, got.sigma_m, got.innovation_mps2),
            (e.deflection_m, e.sigma_m, e.innovation_mps2),
            "message {k}"
        );
    }
}

// ---------------------------------------------------------------- classifier

const BOLTS: [u32; 3] = [1, 4, 9];
/// Seconds into the default hub scenario: all tight, then bolt 4 loose (loosened from 60 s
/// over 10 s; bolt 9 follows only at 120 s).
const TIGHT_S: f64 = 0.0;
const LOOSE_S: f64 = 90.0;

struct SweepRec {
    bolt: usize,
    origin: u128,
    now_ns: u64,
    header: SweepHeader,
    points: Vec<ImpedancePoint>,
}

fn header(seq: u64, t_acq_ns: u64, bolt_id: u32, n: usize) -> SweepHeader {
    SweepHeader {
        seq,
        t_acq_ns,
        bolt_id,
        n_points: n as u32,
        f_start_hz: 40e3,
        f_stop_hz: 60e3,
        excitation_v: 1.0,
        flags: 0,
        _reserved: 0,
    }
}

/// The fault sweeps are short (3 points): each is rejected on its header before its points
/// are looked at, so full sweeps would only make the file larger.
fn record_sweep_input() -> String {
    let mut scen_cfg = HubScenarioConfig {
        bolt_ids: BOLTS.to_vec(),
        ..HubScenarioConfig::default()
    };
    scen_cfg.washer.sweep.n_points = 401;
    let mut hub = HubScenario::new(scen_cfg).unwrap();
    let mut buf = SweepBuffer::with_capacity(1601);
    let mut recs: Vec<SweepRec> = Vec::new();
    let period_ns = 500_000_000u64;
    let mut seqs = [0u64; 3];
    let mut t = T0_NS;
    let mut full = |hub: &mut HubScenario, b: usize, t_s: f64, seq: u64, t: u64, origin: u128| {
        hub.sweep_into(BOLTS[b], t_s, &mut buf).unwrap();
        let pts: Vec<ImpedancePoint> = buf
            .freq_hz()
            .iter()
            .zip(buf.z_ohm())
            .map(|(&f, z)| ImpedancePoint {
                freq_hz: f,
                z_re_ohm: z.re,
                z_im_ohm: z.im,
            })
            .collect();
        SweepRec {
            bolt: b,
            origin,
            now_ns: t + 2_000_000,
            header: header(seq, t, BOLTS[b], pts.len()),
            points: pts,
        }
    };
    let short = |b: usize, seq: u64, t: u64, id: u32, n_hdr: usize, now: u64| SweepRec {
        bolt: b,
        origin: 1,
        now_ns: now,
        header: header(seq, t, id, n_hdr),
        points: (0..3)
            .map(|i| ImpedancePoint {
                freq_hz: 40e3 + f64::from(i),
                z_re_ohm: 100.0,
                z_im_ohm: -1000.0,
            })
            .collect(),
    };
    // Round 1, all tight; round 2, bolt 4 loose.
    for t_s in [TIGHT_S, LOOSE_S] {
        for (b, seq) in seqs.iter_mut().enumerate() {
            t += period_ns / 3;
            recs.push(full(&mut hub, b, t_s, *seq, t, 1));
            *seq += 1;
        }
    }
    // Faults on bolt 9's service (index 2), each taking the next seq where it has one.
    let b = 2;
    t += period_ns;
    recs.push(short(b, seqs[b], t, 4, 3, t + 1_000)); // wrong bolt id
    seqs[b] += 1;
    t += period_ns;
    recs.push(short(b, seqs[b], t, BOLTS[b], 5, t + 1_000)); // n_points 5, 3 sent
    seqs[b] += 1;
    t += period_ns;
    recs.push(short(b, seqs[b], t + 3_000_000_000, BOLTS[b], 3, t)); // 3 s in the future
    seqs[b] += 1;
    t += period_ns;
    recs.push(short(b, seqs[b] - 1, t, BOLTS[b], 3, t + 1_000)); // seq repeats
    t += period_ns;
    recs.push(short(b, 1_000_000_000_000, t, BOLTS[b], 3, t + 1_000)); // seq jumps
    t += period_ns;
    // Stamped before the last sweep bolt 9's tracker accepted (the point-count one).
    recs.push(short(b, seqs[b], t - 5 * period_ns, BOLTS[b], 3, t + 1_000)); // stamp back
    seqs[b] += 1;
    // Two sweeps lost on bolt 1, then a valid one.
    t += period_ns;
    seqs[0] += 2;
    recs.push(full(&mut hub, 0, LOOSE_S, seqs[0], t, 1));
    seqs[0] += 1;
    // Bolt 4's analyser restarts (new origin, seq 0) and bolt 9 carries on after its faults.
    t += period_ns;
    recs.push(full(&mut hub, 1, LOOSE_S, 0, t, 2));
    t += period_ns;
    recs.push(full(&mut hub, 2, LOOSE_S, seqs[2], t, 1));
    let mut out = String::from(
        "# classifier core input, recorded from the seeded default hub scenario (bolts 1, 4, 9;\n\
         # 401-point sweeps) with faults; see tests/service_cores.rs (record_sweep_input).\n\
         # Rewrite: HUBWATCH_BLESS=inputs cargo test --release --test service_cores\n\
         # sweep,bolt_index,origin,now_ns,seq,t_acq_ns,bolt_id,n_points,f_start_hz,f_stop_hz,\n\
         #   excitation_v,points_that_follow; then one line per point: freq_hz,z_re_ohm,z_im_ohm\n",
    );
    for r in &recs {
        let h = &r.header;
        writeln!(
            out,
            "sweep,{},{},{},{},{},{},{},{},{},{},{}",
            r.bolt,
            r.origin,
            r.now_ns,
            h.seq,
            h.t_acq_ns,
            h.bolt_id,
            h.n_points,
            h.f_start_hz,
            h.f_stop_hz,
            h.excitation_v,
            r.points.len()
        )
        .unwrap();
        for p in &r.points {
            // 7 significant digits: far below the simulated measurement noise, and the file
            // is the input (what is read back is exactly what the core saw).
            writeln!(
                out,
                "{:.6e},{:.6e},{:.6e}",
                p.freq_hz, p.z_re_ohm, p.z_im_ohm
            )
            .unwrap();
        }
    }
    out
}

fn parse_sweeps(text: &str) -> Vec<SweepRec> {
    let rs = rows(text);
    let mut out = Vec::new();
    let mut i = 0;
    while i < rs.len() {
        let r = &rs[i];
        assert_eq!(r[0], "sweep", "line {i}");
        let n: usize = r[11].parse().unwrap();
        let mut h = header(
            r[4].parse().unwrap(),
            r[5].parse().unwrap(),
            r[6].parse().unwrap(),
            0,
        );
        h.n_points = r[7].parse().unwrap();
        h.f_start_hz = r[8].parse().unwrap();
        h.f_stop_hz = r[9].parse().unwrap();
        h.excitation_v = r[10].parse().unwrap();
        let points = rs[i + 1..i + 1 + n]
            .iter()
            .map(|p| ImpedancePoint {
                freq_hz: p[0].parse().unwrap(),
                z_re_ohm: p[1].parse().unwrap(),
                z_im_ohm: p[2].parse().unwrap(),
            })
            .collect();
        out.push(SweepRec {
            bolt: r[1].parse().unwrap(),
            origin: r[2].parse().unwrap(),
            now_ns: r[3].parse().unwrap(),
            header: h,
            points,
        });
        i += 1 + n;
    }
    out
}

fn classifier() -> BoltClassifier {
    let cfg = Config::embedded().unwrap();
    BoltClassifier::new(
        cfg.bolts.classifier,
        Calibration::default_shipped().unwrap(),
    )
    .unwrap()
}

fn status_line(s: &BoltStatus) -> String {
    format!(
        "status,{},{},{},{},{},{},{},{},{},{},{}",
        s.seq,
        s.source_seq,
        s.t_acq_ns,
        s.bolt_id,
        bolt_status::name(s.status),
        s.reason,
        s.torque_ftlb,
        s.torque_lo_ftlb,
        s.torque_hi_ftlb,
        s.damping_ratio,
        s.damage_index
    )
}

#[test]
fn classifier_core_on_recorded_input() {
    if bless().as_deref() == Some("inputs") {
        std::fs::create_dir_all(data("")).unwrap();
        std::fs::write(data("classifier_input.csv"), record_sweep_input()).unwrap();
    }
    let recs = parse_sweeps(&read("classifier_input.csv"));
    assert_eq!(recs.len(), 15);
    let setup = ClassifierSetup {
        sweep_period_s: 0.5,
        stale_after_ns: 2_000_000_000,
    };
    let mut core = ClassifierCore::new(setup, classifier(), &BOLTS, T0_NS);
    let mut changes = Vec::new();
    let outs: Vec<BoltStatus> = recs
        .iter()
        .map(|r| {
            let s = core.on_sweep(r.bolt, &r.header, &r.points, r.origin, r.now_ns);
            if let Some(c) = core.light_change() {
                changes.push(c.to_string());
            }
            s
        })
        .collect();
    let mut text = String::from(
        "# classifier core output for classifier_input.csv: one status per sweep\n\
         # status,seq,source_seq,t_acq_ns,bolt_id,status,reason,torque_ftlb,torque_lo_ftlb,\n\
         #   torque_hi_ftlb,damping_ratio,damage_index; then the light changes; then\n\
         # counters,received,published,dropped,invalid\n",
    );
    for s in &outs {
        writeln!(text, "{}", status_line(s)).unwrap();
    }
    for c in &changes {
        writeln!(text, "change,{c}").unwrap();
    }
    let c = core.counters();
    writeln!(
        text,
        "counters,{},{},{},{}",
        c.received, c.published, c.dropped, c.invalid
    )
    .unwrap();
    compare("classifier_expected.csv", &text);

    // What the input alone predicts. Rounds 1 and 2: lights from the scenario's truth.
    let green = BoltStatusCode::Green.code();
    let red = BoltStatusCode::Red.code();
    let st: Vec<u32> = outs.iter().map(|s| s.status).collect();
    assert_eq!(&st[..6], &[green, green, green, green, red, green]);
    let reasons: Vec<u32> = outs[6..12].iter().map(|s| s.reason).collect();
    assert_eq!(
        reasons,
        [
            reason::WRONG_BOLT,
            reason::POINT_COUNT,
            reason::FUTURE_STAMP,
            reason::SEQ_BACKWARDS,
            reason::SEQ_JUMP,
            reason::TIME_BACKWARDS
        ]
    );
    assert!(outs[6..12].iter().all(|s| s.status == bolt_status::INVALID));
    // After the faults: bolt 1 after a 2-sweep gap, bolt 4 restarted, bolt 9 carrying on.
    assert_eq!(&st[12..], &[green, red, green]);
    assert!(
        outs.iter()
            .all(|s| s.bolt_id == BOLTS[recs[s.seq as usize].bolt])
    );
    // One seq for all bolts on hubwatch/bolts, +1 per status.
    assert!(outs.iter().enumerate().all(|(i, s)| s.seq == i as u64));
    // Exact counts: the two lost sweeps of bolt 1 only; each fault invalid once (the wrong
    // id, bad point count, bad stamps took their seq, so bolt 9's last sweep shows no gap).
    assert_eq!(
        (c.received, c.published, c.dropped, c.invalid),
        (15, 15, 2, 6)
    );
    assert_eq!(core.stream(2).unwrap().counters().lost, 0);
    assert_eq!(core.stream(1).unwrap().counters().new_origins, 1);
    // Light changes: first sight of each bolt, bolt 4 to red.
    assert_eq!(changes.len(), 4, "{changes:?}");
    assert!(changes[3].starts_with("bolt 4 green → red"), "{changes:?}");

    // Second method: the classifier called directly on the same points gives the same
    // numbers for every valid sweep.
    let mut clf = classifier();
    for (r, s) in recs.iter().zip(&outs) {
        if s.status == bolt_status::INVALID {
            continue;
        }
        let f: Vec<f64> = r.points.iter().map(|p| p.freq_hz).collect();
        let z: Vec<_> = r
            .points
            .iter()
            .map(|p| nalgebra::Complex::new(p.z_re_ohm, p.z_im_ohm))
            .collect();
        let d = clf.classify(r.header.bolt_id, &f, &z);
        assert_eq!(
            (d.status.code(), d.torque_ftlb, d.damping_ratio),
            (s.status, s.torque_ftlb, s.damping_ratio)
        );
    }
}

#[test]
fn an_oversized_or_misrouted_sweep_is_invalid_with_its_reason() {
    let setup = ClassifierSetup {
        sweep_period_s: 0.5,
        stale_after_ns: 2_000_000_000,
    };
    let mut core = ClassifierCore::new(setup, classifier(), &BOLTS, T0_NS);
    let big = vec![
        ImpedancePoint {
            freq_hz: 1.0,
            z_re_ohm: 1.0,
            z_im_ohm: 1.0
        };
        1602
    ];
    let s = core.on_sweep(0, &header(0, T0_NS, 1, 1602), &big, 1, T0_NS);
    assert_eq!(s.status, bolt_status::INVALID);
    assert_eq!(
        s.reason,
        hubwatch::impedance::InvalidReason::OversizedSweep {
            n: 1602,
            capacity: 1601
        }
        .code()
    );
    // A bolt index beyond the configured services (a glue bug) is invalid, not a panic.
    let s = core.on_sweep(7, &header(0, T0_NS, 1, 0), &[], 1, T0_NS);
    assert_eq!(
        (s.status, s.reason),
        (bolt_status::INVALID, reason::WRONG_BOLT)
    );
    assert_eq!(core.counters().invalid, 2);
    // Stale only after the limit without any sweep.
    assert!(!core.stale(T0_NS + 2_000_000_000));
    assert!(core.stale(T0_NS + 2_000_000_001));
}

#[test]
fn a_header_that_contradicts_its_points_or_has_no_excitation_is_invalid_once() {
    let setup = ClassifierSetup {
        sweep_period_s: 0.5,
        stale_after_ns: 2_000_000_000,
    };
    let mut core = ClassifierCore::new(setup, classifier(), &BOLTS, T0_NS);
    let n = 801;
    // Points at 40–60 kHz, as `header` says; flat impedance (the classifier itself refuses it).
    let pts: Vec<ImpedancePoint> = (0..n)
        .map(|k| ImpedancePoint {
            freq_hz: 40e3 + 20e3 * k as f64 / (n - 1) as f64,
            z_re_ohm: 1.0,
            z_im_ohm: -1.0,
        })
        .collect();
    let step = 500_000_000;
    let mut h = header(0, T0_NS, BOLTS[0], n);
    h.excitation_v = f64::NAN;
    let s = core.on_sweep(0, &h, &pts, 1, T0_NS);
    assert_eq!(
        (s.status, s.reason),
        (bolt_status::INVALID, reason::EXCITATION)
    );
    let mut h = header(1, T0_NS + step, BOLTS[0], n);
    h.excitation_v = -1.0;
    let s = core.on_sweep(0, &h, &pts, 1, T0_NS + step);
    assert_eq!(s.reason, reason::EXCITATION);
    let mut h = header(2, T0_NS + 2 * step, BOLTS[0], n);
    h.f_stop_hz = 70e3;
    let s = core.on_sweep(0, &h, &pts, 1, T0_NS + 2 * step);
    assert_eq!(
        (s.status, s.reason),
        (bolt_status::INVALID, reason::HEADER_SPAN)
    );
    let mut h = header(3, T0_NS + 3 * step, BOLTS[0], n);
    h.f_start_hz = f64::NAN;
    let s = core.on_sweep(0, &h, &pts, 1, T0_NS + 3 * step);
    assert_eq!(s.reason, reason::HEADER_SPAN);
    // The same points under a header that agrees reach the classifier (its own reason).
    let h = header(4, T0_NS + 4 * step, BOLTS[0], n);
    let s = core.on_sweep(0, &h, &pts, 1, T0_NS + 4 * step);
    assert!(
        s.reason != reason::HEADER_SPAN && s.reason != reason::EXCITATION,
        "{s:?}"
    );
    // Each counted once, as invalid; the seqs are consecutive, so nothing is lost.
    let c = core.counters();
    assert_eq!((c.received, c.invalid, c.dropped), (5, 5, 0));
    assert_eq!(
        reason::text(reason::HEADER_SPAN),
        "header f_start/f_stop contradict the points"
    );
}
