//! Data others can read, checked by decoders that are not ours: a recording of the live set
//! decoded by the Python `mcap` + `mcap-ros2-support` packages (which know nothing of
//! hubwatch) must give, field for field, what `hubwatch echo --json` printed for the same
//! messages.
//!
//! Needs a Python with `mcap` and `mcap-ros2-support` (`.venv/bin/pip install mcap
//! mcap-ros2-support`, done by `.ci/run`); without one the test says why and passes, unless
//! `HUBWATCH_REQUIRE_PYTHON=1` (CI).

mod common;
mod python_support;
use python_support::python_with;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use common::{Scratch, TestPrefix, json_lines, run_hubwatch, spawn_hubwatch, wait_until};
use hubwatch::transport::{create_node, service_exists};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn realtime_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

const SERVICES: [&str; 7] = [
    "hubwatch/tip",
    // Both spellings name a service (ROS 2 and Foxglove write topics with a leading `/`).
    "/hubwatch/bolts",
    "hubwatch/stats",
    "hubwatch/truth/tip",
    "hubwatch/truth/bolts",
    "hubwatch/accel/0",
    "hubwatch/impedance/4",
];

/// Decoded messages of one topic, by `seq` (sweeps: by their header's).
fn by_seq(decoded: &[Value], topic: &str) -> BTreeMap<u64, Value> {
    decoded
        .iter()
        .filter(|d| d["topic"] == topic)
        .map(|d| {
            let f = &d["fields"];
            let seq = f["seq"].as_u64().or_else(|| f["header"]["seq"].as_u64());
            (seq.unwrap(), d.clone())
        })
        .collect()
}

/// Every field `echo --json` printed equals the independently decoded one (JSON numbers as
/// f64 or u64, so bit-exact for floats printed in shortest form by both sides).
fn assert_same_fields(echoed: &[Value], decoded: &BTreeMap<u64, Value>, what: &str) {
    assert!(!echoed.is_empty(), "echo printed no {what}");
    for e in echoed {
        let seq = e["seq"].as_u64().unwrap();
        let d = decoded
            .get(&seq)
            .unwrap_or_else(|| panic!("{what} seq {seq} echoed but not in the recording"));
        let f = &d["fields"];
        for (k, v) in e.as_object().unwrap() {
            if k == "status_name" {
                // Not a wire field: echo's name of the status code.
                let st = f["status"].as_u64().unwrap() as u32;
                assert_eq!(
                    v,
                    hubwatch::contract::bolt_status::name(st),
                    "{what} seq {seq}"
                );
                continue;
            }
            assert_eq!(&f[k], v, "{what} seq {seq}: field {k}");
        }
        assert_eq!(
            d["publish_time"], e["t_acq_ns"],
            "{what} seq {seq}: publish_time"
        );
    }
}

#[test]
fn every_channel_of_a_live_recording_decodes_with_mcap_ros2_and_equals_echo_json() {
    let Some(py) = python_with("mcap, mcap_ros2") else {
        return;
    };
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", "[stream]\naccel_rate_hz = 1000.0\n");
    let cfg = cfg.to_str().unwrap();
    let out = s.path("live.mcap");
    let set = spawn_hubwatch(
        "up",
        &p.prefix,
        &["up", "--config", cfg, "--duration", "30"],
    );
    let node = create_node(&p.prefix, "probe").unwrap();
    let up = wait_until(Duration::from_secs(20), || {
        ["hubwatch/tip", "hubwatch/bolts", "hubwatch/impedance/4"]
            .iter()
            .all(|n| service_exists(&node, n))
    });
    assert!(up, "the set did not come up");
    let t0 = realtime_ns();
    let mut args = vec!["record", "--config", cfg, "--json", "--duration", "5"];
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(SERVICES);
    let rec = spawn_hubwatch("record", &p.prefix, &args);
    // Echo once the recorder has surely subscribed (its partial file appears first).
    let started = wait_until(Duration::from_secs(10), || {
        std::fs::read_dir(&s.dir).unwrap().any(|e| {
            e.unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".partial")
        })
    });
    assert!(started, "record did not start");
    std::thread::sleep(Duration::from_millis(1500));
    let echo = |svc: &str, n: &str| {
        let (ok, o, e) = run_hubwatch(
            &p.prefix,
            &["echo", "--json", "--timeout-s", "20", "--count", n, svc],
        );
        assert!(ok, "echo {svc}: {e}");
        json_lines(&o)
    };
    let tips = echo("/hubwatch/tip", "200");
    let bolts = echo("hubwatch/bolts", "3");
    let (rs, rout, rerr) = rec.finish(Duration::from_secs(30));
    assert!(rs.is_some_and(|s| s.success()), "record: {rout} {rerr}");
    let t1 = realtime_ns();
    set.signal(libc::SIGINT);
    let _ = set.finish(Duration::from_secs(20));
    drop(node);

    let o = Command::new(&py)
        .arg(Path::new(ROOT).join("tests/data/decode_mcap.py"))
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "decoder: {stderr}");
    let decoded = json_lines(&String::from_utf8_lossy(&o.stdout));
    let reports: Value = serde_json::from_str(&rout).unwrap();
    // Every channel decodes, every message of it.
    for r in reports.as_array().unwrap() {
        let topic = format!("/{}", r["service"].as_str().unwrap());
        let n = decoded
            .iter()
            .filter(|d| d["topic"] == topic.as_str())
            .count();
        assert_eq!(Some(n as u64), r["written"].as_u64(), "{topic}: {r}");
        assert!(n > 0, "{topic}: nothing recorded");
    }
    assert_eq!(reports.as_array().unwrap().len(), SERVICES.len());
    for d in &decoded {
        assert_eq!(
            (&d["message_encoding"], &d["schema_encoding"]),
            (&Value::from("cdr"), &Value::from("ros2msg")),
            "{d}"
        );
        let lt = d["log_time"].as_u64().unwrap();
        assert!(
            (t0..=t1).contains(&lt),
            "log_time {lt} is not CLOCK_REALTIME of receipt"
        );
    }
    assert_same_fields(&tips, &by_seq(&decoded, "/hubwatch/tip"), "tip");
    assert_same_fields(&bolts, &by_seq(&decoded, "/hubwatch/bolts"), "bolts");
    // A sweep: header fields, then every point, as the sequence the schema declares.
    let sweeps = by_seq(&decoded, "/hubwatch/impedance/4");
    let (_, sw) = sweeps.iter().next().unwrap();
    let h = &sw["fields"]["header"];
    let pts = sw["fields"]["points"].as_array().unwrap();
    assert_eq!(h["n_points"].as_u64(), Some(pts.len() as u64));
    assert_eq!(h["f_start_hz"], pts[0]["freq_hz"]);
    assert_eq!(h["bolt_id"], 4);
}

fn generated(args: &[&str]) -> String {
    let o = common::hubwatch("x", args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn checked_in_bindings_are_the_generated_ones() {
    for (flag, file) in [
        ("--python", "examples/python/hubwatch_contract.py"),
        ("--c-header", "examples/c/hubwatch_contract.h"),
    ] {
        let want = std::fs::read_to_string(Path::new(ROOT).join(file)).unwrap();
        assert!(
            generated(&["contract", flag]) == want,
            "{file} is stale: regenerate with `hubwatch contract {flag} > {file}`"
        );
    }
}

#[test]
fn the_c_header_compiles_with_wall_werror_and_its_static_asserts_hold() {
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    s.write(
        "hubwatch_contract.h",
        &generated(&["contract", "--c-header"]),
    );
    let c = s.write(
        "main.c",
        "#include \"hubwatch_contract.h\"\n#include <stdio.h>\nint main(void) {\n  \
         hubwatch_BoltStatus b = {0};\n  b.status = HUBWATCH_BOLT_STATUS_RED;\n  \
         printf(\"%zu %zu %u\\n\", sizeof(hubwatch_ProcessStats), offsetof(hubwatch_BoltStatus, \
         reason), b.status);\n  return 0;\n}\n",
    );
    let exe = s.path("main");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let o = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o"])
        .arg(&exe)
        .arg(&c)
        .output()
        .unwrap_or_else(|e| panic!("{cc}: {e}"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = Command::new(&exe).output().unwrap();
    // Sizes and offsets as the Rust compiler lays them out (`offset_of!`).
    let want = format!(
        "{} {} {}\n",
        size_of::<hubwatch::contract::ProcessStats>(),
        std::mem::offset_of!(hubwatch::contract::BoltStatus, reason),
        hubwatch::contract::bolt_status::RED
    );
    assert_eq!(String::from_utf8_lossy(&run.stdout), want);
    // A header whose assert is wrong does not compile: the asserts are live.
    let bad = generated(&["contract", "--c-header"]).replace(
        "sizeof(hubwatch_AccelSample) == 32",
        "sizeof(hubwatch_AccelSample) == 33",
    );
    s.write("hubwatch_contract.h", &bad);
    let o = Command::new(&cc)
        .args(["-std=c11", "-fsyntax-only"])
        .arg(&c)
        .output()
        .unwrap();
    assert!(!o.status.success(), "a false static assert compiled");
}

#[test]
fn a_python_subscriber_on_the_generated_module_receives_tip_and_bolts_as_echo_shows() {
    let Some(py) = python_with("iceoryx2") else {
        return;
    };
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", "[stream]\naccel_rate_hz = 1000.0\n");
    let cfg = cfg.to_str().unwrap();
    let set = spawn_hubwatch(
        "up",
        &p.prefix,
        &["up", "--config", cfg, "--duration", "30"],
    );
    let node = create_node(&p.prefix, "probe").unwrap();
    let up = wait_until(Duration::from_secs(20), || {
        ["hubwatch/tip", "hubwatch/bolts"]
            .iter()
            .all(|n| service_exists(&node, n))
    });
    assert!(up, "the set did not come up");
    let sub = common::ChildGuard::spawn(
        "python-subscriber",
        Command::new(&py)
            .arg(Path::new(ROOT).join("tests/data/subscribe_generated.py"))
            .args([p.prefix.as_str(), "1000", "1.0", "3000", "12"])
            .env("PYTHONPATH", Path::new(ROOT).join("examples/python"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    std::thread::sleep(Duration::from_millis(1500));
    let (ok, o, e) = run_hubwatch(
        &p.prefix,
        &[
            "echo",
            "--json",
            "--timeout-s",
            "20",
            "--count",
            "100",
            "hubwatch/tip",
        ],
    );
    assert!(ok, "echo: {e}");
    let echoed = json_lines(&o);
    let (st, out, err) = sub.finish(Duration::from_secs(30));
    set.signal(libc::SIGINT);
    let _ = set.finish(Duration::from_secs(20));
    drop(node);
    assert!(st.is_some_and(|s| s.success()), "python subscriber: {err}");
    let got = json_lines(&out);
    let tips: BTreeMap<u64, &Value> = got
        .iter()
        .filter(|g| g["service"] == "hubwatch/tip")
        .map(|g| (g["fields"]["seq"].as_u64().unwrap(), &g["fields"]))
        .collect();
    let bolts: Vec<&Value> = got
        .iter()
        .filter(|g| g["service"] == "hubwatch/bolts")
        .collect();
    assert!(
        tips.len() >= 3000 && bolts.len() >= 12,
        "{} tips, {} bolts",
        tips.len(),
        bolts.len()
    );
    for e in &echoed {
        let seq = e["seq"].as_u64().unwrap();
        let f = tips
            .get(&seq)
            .unwrap_or_else(|| panic!("tip seq {seq} echoed, not received"));
        for (k, v) in e.as_object().unwrap() {
            assert_eq!(&f[k], v, "tip seq {seq}: {k}");
        }
    }
    for b in bolts {
        let st = b["fields"]["status"].as_u64().unwrap() as u32;
        let known = hubwatch::contract::bolt_status::TABLE
            .iter()
            .any(|t| t.0 == st);
        assert!(known, "status {st} is not a contract status: {b}");
    }
}
