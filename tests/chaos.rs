//! The chaos run, with the real binaries: a running set whose children are killed with
//! SIGKILL, stopped and continued, and joined by bad publishers, at random (seeded), while
//! `hubwatch record` records its inputs and outputs. Checked afterwards from the recording and
//! the summary: no green without a valid sweep inside its window, every estimate finite and in
//! range, every kill counted as a restart, the exact counts equal to what the launcher itself
//! received, and nothing left in shared memory or the runtime directory. Short by default;
//! `HUBWATCH_CHAOS_S` and `HUBWATCH_CHAOS_SEED` make it longer or different (docs/faults.md).

mod launcher_support;

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::{Duration, Instant};

use hubwatch::contract::{BoltStatus, ImpedancePoint, ServiceKind, SweepHeader, TipEstimate};
use hubwatch::formats::cdr;
use hubwatch::formats::mcap::layout::type_of;
use launcher_support::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Sweeps every 0.25 s: a bolt's window is 4 periods, 1 s.
const STALE_S: f64 = 1.0;
/// `[tip] guard_deflection_m` (the default): no published estimate may lie beyond it.
const GUARD_M: f64 = 10.0;
/// The simulated hub's bolts (`[sim.bolts] bolt_ids`, the default).
const BOLTS: [u32; 6] = [1, 4, 6, 9, 12, 14];

const CONFIG: &str = r#"
[stream]
accel_rate_hz = 1000.0
sweep_period_s = 0.25
[process.estimator]
command = "hubwatch-estimator"
after = ["sensor-sim"]
provides = ["hubwatch/tip"]
wait = "block"
[supervisor]
hung_after_s = 2.0
max_restarts = 100
backoff_max_s = 0.2
status_period_s = 1.0
"#;

/// The children the chaos may hit, by their name in the set and their `comm` (15 bytes).
const VICTIMS: [(&str, &str); 3] = [
    ("sensor-sim", "hubwatch-sensor"),
    ("estimator", "hubwatch-estima"),
    ("classifier", "hubwatch-classi"),
];

fn env_or<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn child_named(up: &Launcher, comm_name: &str) -> Option<i32> {
    children_of(up.pid())
        .into_iter()
        .find(|k| comm(*k).as_deref() == Some(comm_name))
}

/// What the chaos did, for the checks and for failure messages.
#[derive(Debug, Default)]
struct Done {
    kills: BTreeMap<&'static str, u64>,
    stops: u64,
    bad_pubs: Vec<String>,
    /// `seq` values a bad publisher never sent, per recorded service: with `seq-backwards`,
    /// message `i` with `i % 10 == 9` repeats `seq` `i − 5`, so `seq` `i` is missing; the last
    /// message's own `seq` is not counted as missing (nothing follows it).
    skipped: BTreeMap<String, u64>,
    /// Bad publishers that joined each recorded service.
    joined: BTreeMap<String, u64>,
}

/// One random action on the running set.
fn act(rng: &mut ChaCha8Rng, p: &TestPrefix, s: &Scratch, up: &Launcher, done: &mut Done) {
    let cfg = s.path().join("chaos.toml").display().to_string();
    let (name, comm_name) = VICTIMS[rng.gen_range(0..VICTIMS.len())];
    match rng.gen_range(0..3u32) {
        0 => {
            let Some(pid) = child_named(up, comm_name) else {
                return; // between a death and its restart: nothing to kill
            };
            // SAFETY: kill(2) on a child of our launcher.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            *done.kills.entry(name).or_default() += 1;
            // One kill per run: wait for the restarted one before the next action.
            assert!(
                wait_until(EVENT, || child_named(up, comm_name)
                    .is_some_and(|k| k != pid)),
                "{name} never restarted after kill -9\n{}",
                up.dump()
            );
        }
        1 => {
            let Some(pid) = child_named(up, comm_name) else {
                return;
            };
            // SAFETY: kill(2) on a child of our launcher; SIGCONT follows below.
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            std::thread::sleep(Duration::from_millis(rng.gen_range(50..400)));
            // SAFETY: as above (a pid the ladder killed meanwhile gets ESRCH at worst).
            unsafe { libc::kill(pid, libc::SIGCONT) };
            done.stops += 1;
        }
        _ => {
            let mut args = bad_publisher(rng);
            args.extend(["--config".into(), cfg]);
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let mut bad = Launcher::spawn(hubwatch(p, s, &a));
            // It joins, publishes its count and leaves; the set must survive it.
            let st = bad.wait(EVENT);
            assert!(
                st.is_some_and(|s| s.success()),
                "{args:?}: {st:?}\n{}",
                bad.dump()
            );
            if args[1] == "sweep" {
                let service = format!("hubwatch/impedance/{}", args[5]);
                *done.joined.entry(service.clone()).or_default() += 1;
                if args[3] == "seq-backwards" {
                    let n: u64 = args[9].parse().expect("--count");
                    *done.skipped.entry(service).or_default() += (n - 1) / 10;
                }
            }
            done.bad_pubs.push(args[1..args.len() - 2].join(" "));
        }
    }
}

/// Arguments of a `hubwatch pub` with a random fault on a random input of the set.
fn bad_publisher(rng: &mut ChaCha8Rng) -> Vec<String> {
    let count = rng.gen_range(10..40u32).to_string();
    let mut a: Vec<String> = vec!["pub".into()];
    if rng.gen_bool(0.5) {
        let f = ["nan", "seq-backwards", "wrong-id", "future-stamp"];
        a.extend([
            "accel".into(),
            "--fault".into(),
            f[rng.gen_range(0..4)].into(),
        ]);
        a.extend(["--count".into(), count, "--rate-hz".into(), "200".into()]);
    } else {
        let f = [
            "nan",
            "seq-backwards",
            "non-monotonic",
            "wrong-id",
            "empty",
            "future-stamp",
        ];
        let bolt = BOLTS[rng.gen_range(0..BOLTS.len())].to_string();
        // Fixed positions: act() reads the fault (3), bolt (5) and count (9) back.
        a.extend([
            "sweep".into(),
            "--fault".into(),
            f[rng.gen_range(0..6)].into(),
        ]);
        a.extend(["--bolt".into(), bolt, "--points".into(), "101".into()]);
        a.extend(["--count".into(), count, "--rate-hz".into(), "20".into()]);
    }
    a
}

/// What the recording holds, decoded: sweeps, tip estimates and bolt statuses.
#[derive(Default)]
struct Recorded {
    sweeps: Vec<(SweepHeader, Vec<ImpedancePoint>)>,
    tips: Vec<TipEstimate>,
    statuses: Vec<BoltStatus>,
    /// Messages per service (iceoryx2 spelling).
    per_service: BTreeMap<String, u64>,
}

fn read_recording(path: &Path) -> Recorded {
    let bytes = std::fs::read(path).expect("recording written");
    let mut r = Recorded::default();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("every message reads");
        let kind = ServiceKind::from_name(&m.channel.topic)
            .unwrap_or_else(|| panic!("topic {}", m.channel.topic));
        let name = type_of(kind).0;
        let service = m.channel.topic.trim_start_matches('/').to_string();
        *r.per_service.entry(service).or_default() += 1;
        match kind {
            ServiceKind::Impedance => r.sweeps.push(cdr::decode_sweep(&m.data).expect("sweep")),
            ServiceKind::Tip => r.tips.push(cdr::decode_fixed(name, &m.data).expect("tip")),
            ServiceKind::Bolts => r
                .statuses
                .push(cdr::decode_fixed(name, &m.data).expect("status")),
            _ => {}
        }
    }
    r
}

/// A sweep the classifier may call green from: points, finite, strictly increasing frequency.
fn valid_sweep(h: &SweepHeader, pts: &[ImpedancePoint]) -> bool {
    !pts.is_empty()
        && pts.len() == h.n_points as usize
        && pts
            .iter()
            .all(|q| q.freq_hz.is_finite() && q.z_re_ohm.is_finite() && q.z_im_ohm.is_finite())
        && pts.windows(2).all(|w| w[1].freq_hz > w[0].freq_hz)
}

fn check_recording(r: &Recorded) {
    assert!(!r.tips.is_empty() && !r.statuses.is_empty() && !r.sweeps.is_empty());
    for t in &r.tips {
        for v in [t.deflection_m, t.velocity_mps, t.sigma_m, t.innovation_mps2] {
            assert!(v.is_finite(), "non-finite estimate {t:?}");
        }
        assert!(t.deflection_m.abs() <= GUARD_M, "beyond the guard: {t:?}");
        assert!(t.sigma_m >= 0.0, "{t:?}");
        assert!(
            t.t_est_ns >= t.t_acq_ns,
            "estimate before its sample: {t:?}"
        );
    }
    // Every green answers a recorded, valid sweep of that bolt, inside the bolt's window.
    let sweeps: HashMap<(u32, u64, u64), bool> = r
        .sweeps
        .iter()
        .map(|(h, p)| ((h.bolt_id, h.seq, h.t_acq_ns), valid_sweep(h, p)))
        .collect();
    let green = hubwatch::contract::bolt_status::GREEN;
    let mut greens = 0;
    for st in r.statuses.iter().filter(|s| s.status == green) {
        greens += 1;
        let key = (st.bolt_id, st.source_seq, st.t_acq_ns);
        assert_eq!(
            sweeps.get(&key),
            Some(&true),
            "green without a valid sweep: {st:?}"
        );
        assert!(st.t_est_ns >= st.t_acq_ns, "{st:?}");
        let age = (st.t_est_ns - st.t_acq_ns) as f64 * 1e-9;
        assert!(age <= STALE_S, "green from a sweep {age} s old: {st:?}");
    }
    assert!(greens > 0, "no green at all: the check checked nothing");
}

/// The recorder's own report against the file and the chaos: what it says it wrote is in the
/// file, it lost only what bad publishers skipped, and every publisher it heard was real.
fn check_recorder(stdout: &str, r: &Recorded, done: &Done) {
    let reports: Vec<serde_json::Value> = serde_json::from_str(stdout).expect("record --json");
    assert_eq!(reports.len(), r.per_service.len(), "{stdout}");
    for rep in &reports {
        let service = rep["service"].as_str().expect("service");
        assert_eq!(
            rep["written"].as_u64(),
            r.per_service.get(service).copied(),
            "{rep}"
        );
        let skipped = done.skipped.get(service).copied().unwrap_or(0);
        assert_eq!(rep["lost"], skipped, "{rep}");
        assert_eq!(rep["dropped_by_recorder"], 0, "{rep}");
        let producer = match service {
            "hubwatch/tip" => "estimator",
            "hubwatch/bolts" => "classifier",
            _ => "sensor-sim",
        };
        // Every publisher it heard is a real one: the first producer, one per kill (a run
        // killed before it published on this service is not heard), one per bad publisher.
        let kills = done.kills.get(producer).copied().unwrap_or(0);
        let joined = done.joined.get(service).copied().unwrap_or(0);
        let heard = rep["publishers"].as_u64().unwrap_or(0);
        assert!(
            (1..=1 + kills + joined).contains(&heard),
            "{producer} killed {kills} times, {joined} bad publisher(s): {rep}"
        );
        assert_eq!(rep["restarts"].as_u64(), Some(heard - 1), "{rep}");
    }
}

fn check_summary(j: &serde_json::Value, done: &Done, recorded_tips: usize) {
    assert_eq!(j["stopped_because"], "signal", "{j}");
    for (name, kills) in &done.kills {
        let restarts = proc(j, name)["restarts"].as_u64().unwrap_or(0);
        assert!(
            restarts >= *kills,
            "{name}: {restarts} restarts < {kills} kills: {j}"
        );
    }
    // Where a producer's counts are exact, they equal what the launcher itself received.
    let est = proc(j, "estimator");
    if est["counts_exact"] == true {
        assert_eq!(est["published"], j["tip_estimates"], "{j}");
        assert!(recorded_tips as u64 <= est["published"].as_u64().unwrap_or(0));
    }
    let clf = proc(j, "classifier");
    if clf["counts_exact"] == true {
        let readings: u64 = j["bolts"]
            .as_array()
            .expect("bolts")
            .iter()
            .map(|b| b["readings"].as_u64().unwrap_or(0))
            .sum();
        assert_eq!(clf["published"].as_u64(), Some(readings), "{j}");
    }
    // The bolts shown green at the end have a reading inside their window.
    for b in j["bolts"].as_array().expect("bolts") {
        if b["status"] == "green" {
            assert!(b["age_s"].as_f64().is_some_and(|a| a <= STALE_S), "{b}");
        }
    }
}

#[test]
fn a_set_under_random_kills_stops_and_bad_publishers_stays_honest() {
    let _g = serial();
    let seconds: f64 = env_or("HUBWATCH_CHAOS_S", 12.0);
    let seed: u64 = env_or("HUBWATCH_CHAOS_SEED", 1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let p = TestPrefix::new();
    let s = Scratch::new();
    let cfg = s.file("chaos.toml", CONFIG);
    let cfg = cfg.display().to_string();
    let sum = s.path().join("summary.json");
    let sum_s = sum.display().to_string();
    let args = ["up", "--plain", "--config", &cfg, "--summary-json", &sum_s];
    let mut up = Launcher::spawn(hubwatch(&p, &s, &args));
    assert!(
        up.wait_for_output("hubwatch up: ready", EVENT),
        "{}",
        up.dump()
    );
    let rec = s.path().join("chaos.mcap");
    let rec_s = rec.display().to_string();
    let mut services: Vec<String> = BOLTS
        .iter()
        .map(|b| format!("hubwatch/impedance/{b}"))
        .collect();
    services.extend(["hubwatch/tip".into(), "hubwatch/bolts".into()]);
    let mut rargs = vec!["record", "--json", "--config", &cfg, "--out", &rec_s];
    rargs.extend(services.iter().map(String::as_str));
    let mut recorder = Launcher::spawn(hubwatch(&p, &s, &rargs));
    // Let the recorder connect and the bolts turn green once before the chaos starts.
    assert!(up.wait_for_output("GREEN", EVENT), "{}", up.dump());
    let mut done = Done::default();
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        act(&mut rng, &p, &s, &up, &mut done);
        std::thread::sleep(Duration::from_millis(rng.gen_range(100..600)));
    }
    recorder.signal(libc::SIGINT);
    let rst = recorder.wait(EVENT);
    // Lossless (it exits non-zero otherwise) unless a bad publisher skipped `seq` values.
    let lossless = done.skipped.values().all(|n| *n == 0);
    assert_eq!(
        rst.map(|s| s.success()),
        Some(lossless),
        "after {done:?}\n{}",
        recorder.dump()
    );
    up.signal(libc::SIGINT);
    let st = up.wait(EVENT);
    assert!(
        st.is_some_and(|s| s.success()),
        "exit {st:?} after {done:?}\n{}",
        up.dump()
    );
    let r = read_recording(&rec);
    check_recording(&r);
    check_recorder(&recorder.stdout(), &r, &done);
    check_summary(&summary(&sum), &done, r.tips.len());
    assert_eq!(p.leftovers(), Vec::<String>::new(), "{done:?}");
    assert_eq!(p.starts_with_anywhere(), Vec::<String>::new(), "{done:?}");
    assert_eq!(s.runtime_leftovers(), Vec::<String>::new(), "{done:?}");
    eprintln!(
        "chaos seed {seed}, {seconds} s: {done:?}\nrecorder: {}",
        recorder.dump()
    );
}
