//! The live process set under `hubwatch up`, with the real binaries: nominal run, crashes,
//! stalls, bad publishers, repeated crashes and Ctrl-C. These tests run one at a time (a set
//! with a spinning estimator wants a core of its own).

mod common;

use std::sync::Mutex;
use std::time::Duration;

use common::{ChildGuard, Scratch, TestPrefix, run_hubwatch, spawn_hubwatch, wait_until};
use hubwatch::contract::STATS_FLAG_STALE;
use hubwatch::supervise::monitor::Monitor;
use hubwatch::transport::create_node;
use serde_json::Value;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A scratch directory holding the set's `cfg.toml` (and, after the run, its summary).
fn scratch(p: &TestPrefix, config: &str) -> Scratch {
    let s = Scratch::new(p);
    s.write("cfg.toml", config);
    s
}

/// The summary `up --summary-json` wrote.
fn read_summary(s: &Scratch) -> Value {
    let text = std::fs::read_to_string(s.path("summary.json"))
        .unwrap_or_else(|e| panic!("no summary: {e}"));
    serde_json::from_str(&text).unwrap()
}

/// A compressed hub scenario: bolt 4 loosened at 2 s, retightened at 5.5 s; sweeps every 0.3 s.
const FAST_SCENARIO: &str = r#"
[stream]
sweep_period_s = 0.3
[sim.bolts]
duration_s = 30.0
[[sim.bolts.events]]
bolt_id = 4
t_start_s = 2.0
ramp_s = 0.5
torque_ftlb = 0.0
[[sim.bolts.events]]
bolt_id = 4
t_start_s = 5.5
ramp_s = 0.5
torque_ftlb = 25.0
"#;

/// `hubwatch up` with the scratch config and summary, under the test's prefix, always stopped.
fn up(p: &TestPrefix, s: &Scratch, args: &[&str]) -> ChildGuard {
    let (cfg, sum) = (s.path("cfg.toml"), s.path("summary.json"));
    let (cfg, sum) = (cfg.to_str().unwrap(), sum.to_str().unwrap());
    let base = ["up", "--config", cfg, "--summary-json", sum];
    spawn_hubwatch("up", &p.prefix, &[&base[..], args].concat())
}

fn proc<'a>(summary: &'a Value, name: &str) -> &'a Value {
    summary["processes"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["name"] == name))
        .unwrap_or_else(|| panic!("no process {name} in {summary}"))
}

fn bolt(summary: &Value, id: u64) -> &Value {
    summary["bolts"]
        .as_array()
        .and_then(|a| a.iter().find(|b| b["bolt_id"] == id))
        .unwrap_or_else(|| panic!("no bolt {id} in {summary}"))
}

/// Asserts `cond`; on failure stops the set and shows what it printed.
fn ensure(set: &mut Option<ChildGuard>, cond: bool, what: &str) {
    if !cond {
        let (st, out, err) = set
            .take()
            .map(|s| s.finish(Duration::from_secs(10)))
            .unwrap_or_default();
        panic!("{what} (up exit {st:?}):\n--- stdout\n{out}\n--- stderr\n{err}");
    }
}

/// Watches the set's heartbeats from the test process.
fn watcher(p: &TestPrefix) -> (hubwatch::transport::IoxNode, Option<Monitor>) {
    let node = create_node(&p.prefix, "watcher").unwrap();
    (node, None)
}

fn attach(node: &hubwatch::transport::IoxNode, mon: &mut Option<Monitor>) -> bool {
    // The launcher creates stats, then tip, then bolts: attach once all three exist, or the
    // monitor would miss the ones created after it looked.
    let ready = ["hubwatch/stats", "hubwatch/tip", "hubwatch/bolts"]
        .iter()
        .all(|n| hubwatch::transport::service_exists(node, n));
    if mon.is_none() && ready {
        let cfg = hubwatch::config::Config::embedded().expect("the embedded config parses");
        *mon = Monitor::attach(node, &cfg).ok();
    }
    if let Some(m) = mon.as_mut() {
        let _ = m.poll();
    }
    mon.is_some()
}

#[test]
fn nominal_run_at_10_khz_loosens_and_retightens_bolt_4() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = scratch(&p, FAST_SCENARIO);
    let (status, out, err) = up(&p, &s, &["--duration", "10"]).finish(Duration::from_secs(60));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
    let sum = read_summary(&s);
    assert_eq!(sum["stopped_because"], "duration");
    for name in ["sensor-sim", "estimator", "classifier"] {
        let q = proc(&sum, name);
        assert_eq!(q["restarts"], 0, "{name} restarted: {q}");
        assert!(
            q["tx_rate_hz"].as_f64().unwrap() > 0.0,
            "{name} published nothing: {q}"
        );
    }
    let est = proc(&sum, "estimator");
    assert_eq!(est["dropped"], 0, "estimator saw seq gaps: {est}");
    assert_eq!(est["invalid"], 0);
    // Every sample the estimator saw became an estimate, and samples kept coming all run long
    // (the exact rate depends on how much CPU the machine gives the pacer; zero gaps does not).
    assert_eq!(est["received"], est["published"]);
    assert!(est["rx_rate_hz"].as_f64().unwrap() > 0.0);
    let b4 = bolt(&sum, 4);
    let hist: Vec<&str> = b4["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let red = hist
        .iter()
        .position(|h| *h == "red")
        .unwrap_or_else(|| panic!("bolt 4 never red: {hist:?}"));
    assert_eq!(hist[0], "green", "{hist:?}");
    assert!(
        hist[red..].contains(&"green"),
        "bolt 4 not green again: {hist:?}"
    );
    assert_eq!(b4["status"], "green");
    for id in [1, 6, 9, 12, 14] {
        assert_eq!(
            bolt(&sum, id)["transitions"],
            serde_json::json!(["green"]),
            "bolt {id}"
        );
    }
    assert!(sum["tip_estimates"].as_u64().unwrap() > 50_000);
    drop(s);
    assert!(
        p.leftovers().is_empty(),
        "shared memory left: {:?}",
        p.leftovers()
    );
}

#[test]
fn a_killed_estimator_is_restarted_and_nothing_leaks() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = scratch(
        &p,
        "[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n",
    );
    let mut set = Some(up(&p, &s, &["--duration", "8"]));
    let (node, mut mon) = watcher(&p);
    let first_pid = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("estimator"))
            .map(|v| (v.last.pid, v.last.restarts, v.last.published))
    };
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            attach(&node, &mut mon) && first_pid(&mon).is_some_and(|(_, _, n)| n > 1000)
        }),
        "estimator never published",
    );
    let (pid, _, _) = first_pid(&mon).unwrap();
    // SAFETY: kill(2) on the estimator's pid taken from its own heartbeat.
    unsafe {
        libc::kill(pid as i32, libc::SIGKILL);
    }
    // The event, not its speed: a new estimator, counted as restart 1, publishing again
    // (how fast it comes back is a benchmark's business, not a test's).
    let back = wait_until(Duration::from_secs(20), || {
        attach(&node, &mut mon);
        first_pid(&mon).is_some_and(|(q, r, n)| q != pid && r == 1 && n > 0)
    });
    ensure(&mut set, back, "estimator not back publishing as restart 1");
    drop(mon);
    drop(node);
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(60));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
    let sum = read_summary(&s);
    assert_eq!(proc(&sum, "estimator")["restarts"], 1);
    assert!(
        out.contains("process estimator ended (killed by signal 9); restart 1"),
        "{out}"
    );
    assert!(
        p.leftovers().is_empty(),
        "shared memory left: {:?}",
        p.leftovers()
    );
}

#[test]
fn a_killed_publisher_makes_consumers_report_stale_then_recover() {
    let _g = serial();
    let p = TestPrefix::new();
    // A slow restart (5 s) so the gap is long enough to be seen whatever the machine's load;
    // block mode to spare the CPU.
    let cfg = "[supervisor]\nbackoff_initial_s = 5.0\n[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n";
    let s = scratch(&p, cfg);
    // The test stops the set itself once it has seen the recovery.
    let mut set = Some(up(&p, &s, &["--duration", "120"]));
    let (node, mut mon) = watcher(&p);
    let est = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("estimator"))
            .map(|v| v.last)
    };
    let sim = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("sensor-sim"))
            .map(|v| v.last)
    };
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            attach(&node, &mut mon) && est(&mon).is_some_and(|e| e.received > 1000)
        }),
        "condition not met in time",
    );
    let est_pid = est(&mon).unwrap().pid;
    let sim_pid = sim(&mon).unwrap().pid;
    // SAFETY: kill(2) on the simulator's pid from its own heartbeat.
    unsafe {
        libc::kill(sim_pid as i32, libc::SIGKILL);
    }
    ensure(
        &mut set,
        // Stale is due 0.5 s (stream.stale_after_s) after the last sample; the restart comes
        // 5 s later, so up to 4.5 s can be waited for it without racing the recovery.
        wait_until(Duration::from_millis(4_500), || {
            attach(&node, &mut mon);
            est(&mon).is_some_and(|e| e.flags & STATS_FLAG_STALE != 0)
        }),
        "estimator never reported its input stale",
    );
    let rx_at_stale = est(&mon).unwrap().received;
    ensure(
        &mut set,
        wait_until(Duration::from_secs(30), || {
            attach(&node, &mut mon);
            est(&mon)
                .is_some_and(|e| e.flags & STATS_FLAG_STALE == 0 && e.received > rx_at_stale + 1000)
        }),
        "estimator did not recover after the simulator came back",
    );
    assert_eq!(
        est(&mon).unwrap().pid,
        est_pid,
        "the estimator itself must not have crashed"
    );
    assert_ne!(sim(&mon).unwrap().pid, sim_pid);
    drop(mon);
    drop(node);
    set.as_ref().unwrap().signal(libc::SIGINT);
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(60));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
    let sum = read_summary(&s);
    assert_eq!(proc(&sum, "estimator")["restarts"], 0);
    assert_eq!(proc(&sum, "sensor-sim")["restarts"], 1);
}

#[test]
fn a_stalled_classifier_never_blocks_the_publisher_and_counts_its_drops_exactly() {
    let _g = serial();
    let p = TestPrefix::new();
    // Sweeps every 0.1 s per bolt: a 2 s stop overruns the 8-sweep buffer of every bolt. The
    // stop may last longer on a loaded machine; the hang limit is raised so that the launcher
    // does not restart the stopped classifier (that is tested in launcher_faults.rs).
    let cfg = format!(
        "{}\n[supervisor]\nhung_after_s = 600.0\n[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n",
        FAST_SCENARIO.replace("sweep_period_s = 0.3", "sweep_period_s = 0.1")
    );
    let s = scratch(&p, &cfg);
    // Long enough for any machine; the test stops the set itself once it has seen what it needs.
    let mut set = Some(up(&p, &s, &["--duration", "120"]));
    let (node, mut mon) = watcher(&p);
    // The test's own view of every status: for each bolt, the source seqs it answered.
    let statuses = hubwatch::transport::Subscriber::<hubwatch::contract::BoltStatus>::attach;
    let mut sub = None;
    let mut seen: std::collections::BTreeMap<u32, Vec<u64>> = Default::default();
    let pump =
        |sub: &mut Option<hubwatch::transport::Subscriber<hubwatch::contract::BoltStatus>>,
         seen: &mut std::collections::BTreeMap<u32, Vec<u64>>| {
            if sub.is_none() {
                *sub = statuses(&node, "hubwatch/bolts", false).ok();
            }
            if let Some(s) = sub.as_ref() {
                while let Ok(Some(b)) = s.receive() {
                    seen.entry(b.bolt_id).or_default().push(b.source_seq);
                }
            }
        };
    let cls = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("classifier"))
            .map(|v| v.last)
    };
    let sim = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("sensor-sim"))
            .map(|v| v.last)
    };
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            pump(&mut sub, &mut seen);
            attach(&node, &mut mon) && cls(&mon).is_some_and(|c| c.received > 6)
        }),
        "condition not met in time",
    );
    let pid = cls(&mon).unwrap().pid;
    let sim_before = sim(&mon).unwrap();
    // The test's own subscriber on bolt 4's sweeps counts what is published meanwhile.
    let probe = hubwatch::transport::SliceSubscriber::<
        hubwatch::contract::ImpedancePoint,
        hubwatch::contract::SweepHeader,
    >::attach(&node, "hubwatch/impedance/4", false)
    .unwrap();
    while let Ok(Some(_)) = probe.receive_with(|_, _| ()) {}
    let mut sweeps_while_stopped = 0u64;
    // SAFETY: kill(2) on the classifier's pid from its own heartbeat.
    unsafe {
        libc::kill(pid as i32, libc::SIGSTOP);
    }
    // While the classifier is stopped the simulator goes on publishing: more sweeps of bolt 4
    // than the classifier's buffer of 8 holds, and accel samples. That is the event (a blocked
    // publisher would send nothing); how fast it goes is not tested.
    ensure(
        &mut set,
        wait_until(Duration::from_secs(30), || {
            pump(&mut sub, &mut seen);
            attach(&node, &mut mon);
            while let Ok(Some(_)) = probe.receive_with(|_, _| ()) {
                sweeps_while_stopped += 1;
            }
            sweeps_while_stopped > 10
                && sim(&mon).is_some_and(|s| s.published > sim_before.published + 1_000)
        }),
        "the simulator stopped publishing while a subscriber was stopped",
    );
    drop(probe);
    // SAFETY: as above.
    unsafe {
        libc::kill(pid as i32, libc::SIGCONT);
    }
    // Missing source seqs in what the classifier answered = the drops it counted itself, once
    // its heartbeat and its answers have caught up with each other.
    let missing = |seen: &std::collections::BTreeMap<u32, Vec<u64>>| -> u64 {
        seen.values()
            .map(|v| {
                v.windows(2)
                    .map(|w| w[1].saturating_sub(w[0] + 1))
                    .sum::<u64>()
            })
            .sum()
    };
    let agreed = wait_until(Duration::from_secs(20), || {
        pump(&mut sub, &mut seen);
        attach(&node, &mut mon);
        cls(&mon).is_some_and(|c| c.dropped > 0 && c.dropped == missing(&seen))
    });
    let c = cls(&mon).unwrap();
    ensure(
        &mut set,
        agreed,
        &format!(
            "classifier counted {} drops, its answers miss {}",
            c.dropped,
            missing(&seen)
        ),
    );
    assert_eq!(c.pid, pid, "classifier restarted instead of recovering");
    drop(sub);
    drop(mon);
    drop(node);
    set.as_ref().unwrap().signal(libc::SIGINT);
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(60));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
}

#[test]
fn bad_publishers_are_counted_as_invalid_and_nothing_breaks() {
    let _g = serial();
    let p = TestPrefix::new();
    let cfg = "[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n";
    let s = scratch(&p, cfg);
    let mut set = Some(up(&p, &s, &["--duration", "30", "--without", "sensor-sim"]));
    let (node, mut mon) = watcher(&p);
    let ready = wait_until(Duration::from_secs(20), || {
        attach(&node, &mut mon)
            && ["estimator", "classifier"]
                .iter()
                .all(|n| mon.as_ref().is_some_and(|m| m.procs.contains_key(*n)))
    });
    if !ready {
        ensure(&mut set, false, "consumers not ready");
    }
    let publish = |args: &[&str]| {
        let (ok, _, err) = run_hubwatch(
            &p.prefix,
            &[&["pub"], args, &["--wait-subscribers", "1"]].concat(),
        );
        assert!(ok, "pub {args:?}: {err}");
    };
    // 1000 samples each; every 10th is bad: 100 invalid per run.
    for fault in ["nan", "seq-backwards", "wrong-id", "future-stamp"] {
        publish(&[
            "accel",
            "--count",
            "1000",
            "--rate-hz",
            "5000",
            "--fault",
            fault,
        ]);
    }
    // 30 sweeps each on bolt 4; every 10th is bad: 3 invalid per run; plus oversized sweeps.
    for fault in ["nan", "non-monotonic", "wrong-id", "empty", "seq-backwards"] {
        publish(&[
            "sweep",
            "--bolt",
            "4",
            "--count",
            "30",
            "--rate-hz",
            "50",
            "--fault",
            fault,
        ]);
    }
    publish(&[
        "sweep",
        "--bolt",
        "4",
        "--count",
        "3",
        "--rate-hz",
        "50",
        "--points",
        "2000",
    ]);
    let want_est = 400;
    let want_cls = 5 * 3 + 3;
    let counts =
        |m: &Option<Monitor>, n: &str| m.as_ref().and_then(|m| m.procs.get(n)).map(|v| v.last);
    let settled = wait_until(Duration::from_secs(5), || {
        attach(&node, &mut mon);
        counts(&mon, "estimator").is_some_and(|e| e.received == 4000)
            && counts(&mon, "classifier").is_some_and(|c| c.received == 5 * 30 + 3)
    });
    let e = counts(&mon, "estimator").unwrap();
    let c = counts(&mon, "classifier").unwrap();
    assert!(
        settled,
        "estimator received {}, classifier {}",
        e.received, c.received
    );
    assert_eq!(e.invalid, want_est, "estimator invalid");
    assert_eq!(c.invalid, want_cls, "classifier invalid");
    let last = mon.as_ref().and_then(|m| m.last_tip).expect("estimates");
    assert!(last.deflection_m.is_finite() && last.sigma_m.is_finite());
    // SAFETY: kill(2) on our own child.
    set.as_ref().unwrap().signal(libc::SIGINT);
    drop(mon);
    drop(node);
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(30));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
    let sum = read_summary(&s);
    assert_eq!(proc(&sum, "estimator")["restarts"], 0);
    assert_eq!(proc(&sum, "classifier")["restarts"], 0);
}

#[test]
fn a_process_that_keeps_crashing_stops_the_set_with_its_name() {
    let _g = serial();
    let p = TestPrefix::new();
    let cfg = "[supervisor]\nbackoff_initial_s = 0.05\nmax_restarts = 3\n[process.crasher]\ncommand = \"false\"\nheartbeat = false\n";
    let s = scratch(&p, cfg);
    let (status, out, err) = up(&p, &s, &["--duration", "60"]).finish(Duration::from_secs(60));
    assert!(
        status.is_some_and(|st| !st.success()),
        "up should fail:\n{out}\n{err}"
    );
    assert!(err.contains("process crasher crashed 4 times"), "{err}");
    assert!(out.contains("restart 3"), "{out}");
    let sum = read_summary(&s);
    assert_eq!(sum["failed"], true);
    assert!(
        p.leftovers().is_empty(),
        "shared memory left: {:?}",
        p.leftovers()
    );
}

#[test]
fn ctrl_c_stops_everything_with_a_summary() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = scratch(&p, "");
    let mut set = Some(up(&p, &s, &[]));
    let (node, mut mon) = watcher(&p);
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            attach(&node, &mut mon) && mon.as_ref().is_some_and(|m| m.procs.len() >= 3)
        }),
        "condition not met in time",
    );
    drop(mon);
    drop(node);
    set.as_ref().unwrap().signal(libc::SIGINT);
    // The event: a clean exit with the summary, within a generous bound (a hang fails).
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(30));
    assert!(
        status.is_some_and(|st| st.success()),
        "exit {status:?}\n{out}\n{err}"
    );
    assert!(
        out.contains("stopped after") && out.contains("(signal)"),
        "{out}"
    );
    assert_eq!(read_summary(&s)["stopped_because"], "signal");
    assert!(
        p.leftovers().is_empty(),
        "shared memory left: {:?}",
        p.leftovers()
    );
}

#[test]
fn record_and_hz_on_bolts_see_one_gap_free_stream_for_all_bolts() {
    let _g = serial();
    let p = TestPrefix::new();
    let cfg = format!(
        "{FAST_SCENARIO}\n[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\n"
    );
    let s = scratch(&p, &cfg);
    let mut set = Some(up(&p, &s, &["--duration", "120"]));
    let (node, mut mon) = watcher(&p);
    let cls = |m: &Option<Monitor>| {
        m.as_ref()
            .and_then(|m| m.procs.get("classifier"))
            .map(|v| v.last)
    };
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            attach(&node, &mut mon) && cls(&mon).is_some_and(|c| c.published > 0)
        }),
        "the classifier never published",
    );
    let mcap = s.path("bolts.mcap");
    let rec_args = [
        "record",
        "--json",
        "--out",
        mcap.to_str().unwrap(),
        "hubwatch/bolts",
    ];
    let rec = spawn_hubwatch("record", &p.prefix, &rec_args);
    let hz_args = ["hz", "hubwatch/bolts", "--seconds", "3", "--json"];
    let (hz_ok, hz_out, hz_err) = run_hubwatch(&p.prefix, &hz_args);
    rec.signal(libc::SIGINT);
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(30));
    drop(mon);
    drop(node);
    set.as_ref().unwrap().signal(libc::SIGINT);
    let (status, out, err) = set.take().unwrap().finish(Duration::from_secs(60));
    assert!(status.is_some_and(|st| st.success()), "up:\n{out}\n{err}");

    // hz: the classifier is one publisher with one seq for every bolt: one source, no loss.
    assert!(hz_ok, "{hz_out} {hz_err}");
    let hz: Value = serde_json::from_str(&hz_out).unwrap();
    let sources = hz["sources"].as_array().unwrap();
    assert_eq!(sources.len(), 1, "{hz}");
    assert!(sources[0]["received"].as_u64().unwrap() >= 2, "{hz}");
    assert_eq!(sources[0]["lost"], 0, "{hz}");
    // Judged by the classifier's own t_est_ns, its answers never go back in time, though the
    // sweeps they answer (t_acq_ns of six bolts) interleave.
    assert_eq!(
        (&sources[0]["bad_stamps"], &sources[0]["seq_backwards"]),
        (&Value::from(0), &Value::from(0)),
        "{hz}"
    );

    // record: lossless, and the file says why keying by bolt was wrong: consecutive seqs
    // across several bolt ids.
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    let r: Value = serde_json::from_str(&rout).unwrap();
    assert_eq!(
        (&r[0]["lost"], &r[0]["publishers"], &r[0]["out_of_order"]),
        (&Value::from(0), &Value::from(1), &Value::from(0)),
        "{r}"
    );
    let bytes = std::fs::read(&mcap).unwrap();
    let msgs: Vec<(u64, u32)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            // A CDR message: the little-endian encapsulation header, then the wire bytes.
            assert_eq!(m.data[..4], [0, 1, 0, 0], "CDR header");
            let b: hubwatch::contract::BoltStatus = bytemuck::pod_read_unaligned(&m.data[4..]);
            (b.seq, b.bolt_id)
        })
        .collect();
    assert_eq!(r[0]["written"], msgs.len(), "{r}");
    assert!(msgs.windows(2).all(|w| w[1].0 == w[0].0 + 1), "{msgs:?}");
    let mut bolts: Vec<u32> = msgs.iter().map(|m| m.1).collect();
    bolts.sort_unstable();
    bolts.dedup();
    assert!(bolts.len() >= 2, "one bolt only: {msgs:?}");
}

/// Issue 15.5: `tip_accuracy` in the summary names the filter, the truth and the band, and says
/// of every number whether it is raw or band (causal while running, zero-phase at the end).
#[test]
fn the_summary_names_the_tip_accuracy_filter_truth_band_and_scale() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = scratch(&p, FAST_SCENARIO);
    let (status, out, err) = up(&p, &s, &["--duration", "15"]).finish(Duration::from_secs(90));
    assert!(
        status.is_some_and(|st| st.success()),
        "up failed:\n{out}\n{err}"
    );
    let sum = read_summary(&s);
    let a = &sum["tip_accuracy"];
    let embedded = hubwatch::config::Config::load(None).unwrap();
    assert_eq!(a["filter"], embedded.tip.filter.to_string(), "{a}");
    assert_eq!(a["preset"], embedded.tip.preset.to_string(), "{a}");
    assert_eq!(a["rate_hz"].as_f64(), Some(embedded.stream.accel_rate_hz));
    assert!(a["truth"].as_str().unwrap().starts_with("simulator"), "{a}");
    assert!(a["band"].as_str().unwrap().contains("high-pass"), "{a}");
    // f1/3 of blade-1m-tip (f1 ≈ 5.96 Hz, SCIENCE §5).
    let cutoff = a["band_cutoff_hz"].as_f64().unwrap();
    assert!((cutoff - 5.957 / 3.0).abs() < 0.02, "{cutoff}");
    let matched = a["matched"].as_u64().unwrap();
    assert!(matched > 0, "{a}");
    assert_eq!(a["raw"]["scale"], "raw");
    assert!(a["raw"]["nrmse_pct"].as_f64().unwrap().is_finite());
    // The causal band score starts after 3/f_c (15 230 samples at 10 kHz).
    let warm = (3.0 * 10_000.0 / cutoff).ceil() as u64;
    if matched > warm {
        assert_eq!(a["causal_band"]["scale"], "band", "{a}");
        assert!(a["causal_band"]["how"].as_str().unwrap().contains("causal"));
        assert!(a["causal_band"]["nrmse_pct"].as_f64().unwrap().is_finite());
        // The 2σ coverage counts every matched sample after the same warm-up.
        let c = &a["coverage_2sigma"];
        assert_eq!(c["scored"].as_u64(), Some(matched - warm), "{a}");
        let pct = c["pct"].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&pct), "{a}");
        assert!(c["how"].as_str().unwrap().contains("2σ"), "{a}");
    }
    // The zero-phase score needs 4·3/f_c of record; the impulse chain gives per-event errors.
    if matched >= 4 * warm {
        let z = &a["zero_phase_band"];
        assert_eq!(z["scale"], "band", "{a}");
        assert!(z["how"].as_str().unwrap().contains("zero-phase"));
        assert!(z["peak_error_pct"].as_f64().unwrap().is_finite());
        assert!(z["events"]["n"].as_u64().unwrap() >= 1, "{a}");
    } else {
        assert!(a["zero_phase_band"].is_null(), "{a}");
    }
    drop(s);
    assert!(p.leftovers().is_empty(), "{:?}", p.leftovers());
}

/// The CPUs in `/proc/<pid>/task/<tid>/status` `Cpus_allowed_list` (e.g. `0-2,5`) of every
/// thread of `pid`.
fn allowed_cpus(pid: i32) -> Vec<Vec<usize>> {
    let parse = |list: &str| -> Vec<usize> {
        list.split(',')
            .filter(|r| !r.is_empty())
            .flat_map(|r| {
                let (a, b) = r.split_once('-').unwrap_or((r, r));
                let (a, b): (usize, usize) = (a.trim().parse().unwrap(), b.trim().parse().unwrap());
                a..=b
            })
            .collect()
    };
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).unwrap();
    tasks
        .filter_map(Result::ok)
        .filter_map(|t| std::fs::read_to_string(t.path().join("status")).ok())
        .filter_map(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
                .map(|l| parse(l.trim()))
        })
        .collect()
}

#[test]
fn a_pinned_cpu_is_left_to_the_pinned_process_by_the_set_and_its_tools() {
    let _g = serial();
    let n = hubwatch::config::host_cpu_count();
    let all: Vec<usize> = (0..n).collect();
    let mine = allowed_cpus(std::process::id() as i32);
    if n < 2 || mine.iter().any(|c| *c != all) {
        eprintln!("skipped: {n} CPU(s), or this test already runs restricted ({mine:?})");
        return;
    }
    let p = TestPrefix::new();
    let s = scratch(
        &p,
        "[process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/tip\"]\nwait = \"block\"\ncpu = \"last\"\n",
    );
    let mut set = Some(up(&p, &s, &["--duration", "60"]));
    let (node, mut mon) = watcher(&p);
    let pid = |m: &Option<Monitor>, name: &str| {
        m.as_ref()
            .and_then(|m| m.procs.get(name))
            .map(|v| v.last.pid as i32)
    };
    ensure(
        &mut set,
        wait_until(Duration::from_secs(20), || {
            attach(&node, &mut mon)
                && ["estimator", "sensor-sim", "classifier"]
                    .iter()
                    .all(|n| pid(&mon, n).is_some())
        }),
        "the set never reported all three processes",
    );
    let last = vec![n - 1];
    let rest: Vec<usize> = (0..n - 1).collect();
    let est = allowed_cpus(pid(&mon, "estimator").unwrap());
    let sim = allowed_cpus(pid(&mon, "sensor-sim").unwrap());
    let cls = allowed_cpus(pid(&mon, "classifier").unwrap());
    let launcher = allowed_cpus(set.as_ref().unwrap().pid());
    // A tool attached to the set reads the same configuration and keeps off the CPU too.
    let cfg = s.path("cfg.toml");
    let echo_args = ["echo", "--config", cfg.to_str().unwrap(), "hubwatch/tip"];
    let echo = spawn_hubwatch("echo", &p.prefix, &echo_args);
    let mut echo_cpus = Vec::new();
    wait_until(Duration::from_secs(20), || {
        echo_cpus = allowed_cpus(echo.pid());
        !echo_cpus.is_empty() && echo_cpus.iter().all(|c| *c == rest)
    });
    drop(echo);
    drop(mon);
    drop(node);
    set.take().unwrap().signal(libc::SIGINT);
    assert!(
        est.iter().all(|c| *c == last),
        "estimator on {est:?}, not {last:?}"
    );
    for (what, got) in [
        ("sensor-sim", &sim),
        ("classifier", &cls),
        ("launcher", &launcher),
    ] {
        assert!(
            !got.is_empty() && got.iter().all(|c| *c == rest),
            "{what} on {got:?}, not {rest:?}"
        );
    }
    assert!(
        echo_cpus.iter().all(|c| *c == rest),
        "echo on {echo_cpus:?}, not {rest:?}"
    );
}
