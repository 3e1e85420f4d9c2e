//! The wind farm on Zenoh, end to end with the real binaries: a router on a free port, one
//! real process set with its gateway and two synthetic hubs. `fleet status --json` lists all
//! three with their lights; a raw query equals a `hubwatch record` of the same seconds byte for
//! byte; after a router restart the gateways reconnect and every alarm raised during the
//! outage arrives, none twice; a killed gateway's hub is reported gone (liveliness). Every
//! process is stopped by a guard; the assertions are on events and counts, never on durations.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::*;
use hubwatch::formats::mcap::{Input, read_recording};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(90);

fn router(prefix: &str, ep: &str, port: u16) -> ChildGuard {
    let r = spawn_hubwatch("router", prefix, &["fleet", "router", "--listen", ep]);
    assert!(
        wait_until(LONG, || std::net::TcpStream::connect(("127.0.0.1", port))
            .is_ok()),
        "the router never listened on {ep}"
    );
    r
}

/// A child whose stdout lines are collected as they come; killed and reaped on drop.
struct LiveLines {
    child: std::process::Child,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Drop for LiveLines {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl LiveLines {
    fn spawn(name: &str, prefix: &str, args: &[&str]) -> Self {
        let mut c = hubwatch(prefix, args);
        c.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null());
        let mut child = c.spawn().unwrap_or_else(|e| panic!("starting {name}: {e}"));
        let out = child.stdout.take().unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let l2 = lines.clone();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                l2.lock().unwrap().push(l);
            }
        });
        LiveLines { child, lines }
    }

    fn json(&self) -> Vec<Value> {
        let l = self.lines.lock().unwrap();
        l.iter()
            .filter_map(|s| serde_json::from_str(s).ok())
            .collect()
    }
}

fn status(prefix: &str, ep: &str) -> Option<Value> {
    let (ok, out, _) = run_hubwatch(
        prefix,
        &[
            "fleet",
            "status",
            "--json",
            "--wait",
            "1.5",
            "--connect",
            ep,
        ],
    );
    if !ok {
        return None;
    }
    serde_json::from_str(&out).ok()
}

/// The status once every hub of `hubs` is alive with `bolts` lights and a tip window.
fn status_with(prefix: &str, ep: &str, hubs: &[&str], bolts: usize) -> Value {
    let mut last = Value::Null;
    let ok = wait_until(LONG, || {
        let Some(s) = status(prefix, ep) else {
            return false;
        };
        last = s;
        hubs.iter().all(|h| {
            let v = &last["hubs"][*h];
            // Health comes once a second per process: the real set has four, a synthetic hub three.
            let procs = if *h == "t/real" { 4 } else { 3 };
            v["alive"] == true
                && v["processes"].as_object().is_some_and(|p| p.len() >= procs)
                && v["lights"].as_object().is_some_and(|l| l.len() == bolts)
                && v["tip"]["samples"].as_u64().is_some()
        })
    });
    assert!(ok, "not every hub of {hubs:?} showed up: {last:#}");
    last
}

fn accel_by_seq(path: &std::path::Path) -> BTreeMap<u64, [u8; 32]> {
    let r = read_recording(path, false).unwrap_or_else(|e| panic!("{e}"));
    r.inputs
        .iter()
        .filter_map(|m| match &m.input {
            Input::Accel(a) => Some((a.seq, bytemuck::cast(*a))),
            Input::Sweep(..) => None,
        })
        .collect()
}

fn set_config(sc: &Scratch, ep: &str) -> std::path::PathBuf {
    sc.write(
        "set.toml",
        &format!(
            "[fleet]\nsite = \"t\"\nhub = \"real\"\nconnect = [\"{ep}\"]\n\n\
             [process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\n\
             provides = [\"hubwatch/tip\"]\nwait = \"block\"\n"
        ),
    )
}

/// Alarms per hub from `watch --json` lines: (seq set, duplicates, t_ns by seq).
fn alarms(lines: &[Value], hub: &str) -> (BTreeSet<u64>, usize, BTreeMap<u64, u64>) {
    let mut seqs = BTreeSet::new();
    let mut dups = 0;
    let mut t = BTreeMap::new();
    for l in lines
        .iter()
        .filter(|l| l["event"] == "alarm" && l["hub"] == hub)
    {
        let s = l["seq"].as_u64().unwrap();
        if l["duplicate"] == true || !seqs.insert(s) {
            dups += 1;
        }
        t.insert(s, l["t_ns"].as_u64().unwrap());
    }
    (seqs, dups, t)
}

#[test]
fn a_router_three_hubs_raw_on_demand_restart_and_liveliness() {
    let p = TestPrefix::new();
    let sc = Scratch::new(&p);
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut rt = Some(router(&p.prefix, &ep, port));
    let cfg = set_config(&sc, &ep);
    let cfg_s = cfg.to_str().unwrap();
    let _set = spawn_hubwatch("set", &p.prefix, &["up", "--plain", "--config", cfg_s]);
    // Two synthetic hubs whose bolt 1 flaps every 1.5 s: a steady stream of alarms.
    let _sim = spawn_hubwatch(
        "simulate",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "2",
            "--site",
            "t",
            "--flap",
            "1.5",
            "--connect",
            &ep,
        ],
    );
    let watch = LiveLines::spawn(
        "watch",
        &p.prefix,
        &[
            "fleet",
            "watch",
            "--json",
            "--every",
            "0.5",
            "--connect",
            &ep,
        ],
    );

    // 1. Every hub with its six lights and a tip window.
    let st = status_with(&p.prefix, &ep, &["t/real", "t/syn-000", "t/syn-001"], 6);
    assert_eq!(
        st["hubs"]["t/real"]["lights"]["4"]["light"], "green",
        "{st:#}"
    );
    assert!(
        st["hubs"]["t/real"]["tip"]["samples"].as_u64().unwrap() > 0,
        "{st:#}"
    );
    let procs = st["hubs"]["t/real"]["processes"].as_object().unwrap();
    for name in ["sensor-sim", "estimator", "classifier", "gateway"] {
        assert!(procs.contains_key(name), "no health of {name}: {st:#}");
    }

    // 2. Raw on demand equals a recording of the same seconds, byte for byte.
    let rec = sc.path("rec.mcap");
    let (ok, o, e) = run_hubwatch(
        &p.prefix,
        &[
            "record",
            "--config",
            cfg_s,
            "--duration",
            "2",
            "--out",
            rec.to_str().unwrap(),
            "hubwatch/accel/0",
        ],
    );
    assert!(ok, "record: {o} {e}");
    let q = sc.path("query.mcap");
    let (ok, o, e) = run_hubwatch(
        &p.prefix,
        &[
            "fleet",
            "query",
            "t/real",
            "--seconds",
            "20",
            "--out",
            q.to_str().unwrap(),
            "--connect",
            &ep,
        ],
    );
    assert!(ok, "query: {o} {e}");
    let (recorded, queried) = (accel_by_seq(&rec), accel_by_seq(&q));
    assert!(recorded.len() > 1000, "recorded {}", recorded.len());
    let missing: Vec<u64> = recorded
        .keys()
        .filter(|s| !queried.contains_key(s))
        .copied()
        .collect();
    assert!(
        missing.is_empty(),
        "{} recorded samples not in the query, first {:?}",
        missing.len(),
        missing.first()
    );
    let differ = recorded.iter().filter(|(s, b)| queried[*s] != **b).count();
    assert_eq!(differ, 0, "samples whose bytes differ");
    // The reply is a recording `replay` accepts (read back above with its checks) of a
    // contiguous run of seq.
    let (lo, hi) = (
        *queried.keys().next().unwrap(),
        *queried.keys().last().unwrap(),
    );
    assert_eq!(queried.len() as u64, hi - lo + 1, "the ring has holes");

    // 3. Router outage: alarms raised meanwhile all arrive afterwards, none twice.
    let before = hubwatch::latency::now_ns();
    drop(rt.take());
    let down_ns = hubwatch::latency::now_ns();
    std::thread::sleep(Duration::from_secs(4)); // the outage itself (not an assertion)
    let up_ns = hubwatch::latency::now_ns();
    rt = Some(router(&p.prefix, &ep, port));
    // Wait for an alarm raised after the restart from each synthetic hub: by then recovery of
    // the outage's alarms has had its heartbeat.
    let ok = wait_until(LONG, || {
        let l = watch.json();
        ["t/syn-000", "t/syn-001"].iter().all(|h| {
            let (seqs, _, t) = alarms(&l, h);
            let max = seqs.iter().next_back().copied().unwrap_or(0);
            t.values().any(|&t| t > up_ns + 2_000_000_000) && seqs.len() as u64 == max + 1
        })
    });
    let lines = watch.json();
    for h in ["t/syn-000", "t/syn-001"] {
        let (seqs, dups, t) = alarms(&lines, h);
        let max = seqs.iter().next_back().copied().unwrap_or(0);
        let missing: Vec<u64> = (0..=max).filter(|s| !seqs.contains(s)).collect();
        assert!(
            ok && missing.is_empty(),
            "{h}: alarms {missing:?} never arrived (of 0..={max})"
        );
        assert_eq!(dups, 0, "{h}: duplicated alarms");
        let during = t.values().filter(|&&t| t > down_ns && t < up_ns).count();
        assert!(
            during > 0,
            "{h}: no alarm was raised during the outage: {t:?}"
        );
    }
    assert!(before < down_ns);
    // The real hub reconnected.
    status_with(&p.prefix, &ep, &["t/real"], 6);

    // 4. A killed gateway: its hub is reported gone.
    let st = status_with(&p.prefix, &ep, &["t/real"], 6);
    let pid = st["hubs"]["t/real"]["processes"]["gateway"]["stats"]["pid"]
        .as_i64()
        .unwrap();
    let n_before = watch.json().len();
    // SAFETY: kill(2) on the gateway of our own set (its pid from its own heartbeat).
    unsafe {
        libc::kill(pid as i32, libc::SIGKILL);
    }
    let gone = wait_until(LONG, || {
        watch.json()[n_before..]
            .iter()
            .any(|l| l["event"] == "alive" && l["hub"] == "t/real" && l["alive"] == false)
    });
    assert!(gone, "the killed hub was never reported gone");
    drop(rt);
}
