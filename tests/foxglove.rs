//! The live Foxglove bridge, seen by a client that is not ours: a Python program speaking the
//! Foxglove WebSocket protocol with the `websockets` package connects to `hubwatch foxglove`
//! on a running set, checks the advertisements (encoding `cdr`, `ros2msg` schemas), subscribes,
//! and decodes every message with the ROS 2 CDR decoder of `mcap-ros2-support` from the
//! advertised schema. The decoded tip estimates must equal, field for field, what `hubwatch echo
//! --json` printed for the same `seq`. The second test runs the bridge as the set's optional
//! process (`foxglove.enabled = true`); the others: a port in use does not stop the set, and
//! what the SDK drops for a stalled client (a raw `tungstenite` client that never reads) is
//! reported.
//!
//! Needs a Python with `websockets`, `mcap` and `mcap-ros2-support` (`.venv`, installed by
//! `.ci/run`); without one the tests say why and pass, unless `HUBWATCH_REQUIRE_PYTHON=1` (CI).

mod launcher_support;
mod python_support;
use python_support::python_with;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{SystemTime, UNIX_EPOCH};

use hubwatch::transport::{create_node, service_exists};
use launcher_support::*;
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

const MODULES: &str = "websockets, mcap, mcap_ros2";

fn realtime_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// The port in the first `ws://127.0.0.1:PORT` of `text`.
fn port_in(text: &str) -> Option<u16> {
    let at = text.find("ws://127.0.0.1:")? + "ws://127.0.0.1:".len();
    let digits: String = text[at..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// The Python client on `port` for `seconds`, subscribing to `topics`, always stopped.
fn client(py: &Path, port: u16, seconds: &str, topics: &[&str]) -> Launcher {
    let mut c = Command::new(py);
    c.arg(Path::new(ROOT).join("tests/data/foxglove_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg(seconds)
        .args(topics)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    Launcher::spawn(c)
}

fn lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad line {l}: {e}")))
        .collect()
}

/// What the client decoded on `topic`, by `seq`.
fn decoded_by_seq(got: &[Value], topic: &str) -> BTreeMap<u64, Value> {
    got.iter()
        .filter(|v| v["topic"] == topic)
        .filter_map(|v| Some((v["fields"]["seq"].as_u64()?, v.clone())))
        .collect()
}

fn wait_for_set(p: &TestPrefix, set: &mut Launcher) {
    let node = create_node(&p.prefix, "probe").expect("probe node");
    let up = wait_until(EVENT, || {
        ["hubwatch/tip", "hubwatch/bolts", "hubwatch/truth/tip"]
            .iter()
            .all(|n| service_exists(&node, n))
    });
    assert!(up, "the set did not come up:\n{}", set.dump());
}

fn assert_advertised(got: &[Value], topics: &[&str]) {
    let adv = got
        .iter()
        .find(|v| v["event"] == "advertised")
        .expect("no advertisement");
    let chans = adv["channels"].as_array().expect("channels");
    for t in topics {
        let c = chans
            .iter()
            .find(|c| c["topic"] == *t)
            .unwrap_or_else(|| panic!("{t} not advertised: {adv}"));
        assert_eq!(c["encoding"], "cdr", "{c}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{c}");
        assert!(
            c["schemaName"]
                .as_str()
                .is_some_and(|n| n.starts_with("hubwatch/msg/")),
            "{c}"
        );
    }
    let tip = chans
        .iter()
        .find(|c| c["topic"] == "/hubwatch/tip")
        .unwrap();
    assert_eq!(tip["schemaName"], "hubwatch/msg/TipEstimate");
    // The advertised schema is the contract's generated ros2msg text, byte for byte.
    assert_eq!(
        tip["schema"].as_str(),
        hubwatch::contract::schema::ros2msg_schema("TipEstimate").as_deref()
    );
}

#[test]
fn a_websockets_client_decodes_the_bridges_cdr_and_its_deflection_equals_echo_json() {
    let _one = serial();
    let Some(py) = python_with(MODULES) else {
        return;
    };
    let p = TestPrefix::new();
    let s = Scratch::new();
    let (mut set, _) = up_on(&p, &s, LIGHT, &["--duration", "120"]);
    wait_for_set(&p, &mut set);
    let args = [
        "foxglove",
        "--listen",
        "127.0.0.1:0",
        "--accel-decimate",
        "5",
        "--json",
    ];
    let mut bridge = Launcher::spawn(hubwatch(&p, &s, &args));
    let port = listening_port(&bridge, "the bridge");
    let topics = [
        "/hubwatch/tip",
        "/hubwatch/bolts",
        "/hubwatch/stats",
        "/hubwatch/accel/0",
    ];
    let t0 = realtime_ns();
    let mut py_client = client(&py, port, "6", &topics);
    assert!(
        py_client.wait_for_output("\"event\": \"subscribed\"", EVENT),
        "the client did not subscribe:\n{}\n--- bridge\n{}",
        py_client.dump(),
        bridge.dump()
    );
    // The bridge subscribes to the set once the server has the client's subscription.
    assert!(
        wait_until(EVENT, || bridge
            .stderr()
            .contains("subscribed to /hubwatch/tip")),
        "{}",
        bridge.dump()
    );
    let echo = |svc: &str, n: &str| {
        let o = hubwatch(&p, &s, &["echo", "--json", "--count", n, svc])
            .output()
            .expect("echo");
        assert!(o.status.success(), "echo {svc}: {o:?}");
        lines(&String::from_utf8_lossy(&o.stdout))
    };
    let tips = echo("/hubwatch/tip", "300");
    let status = py_client.wait(EVENT);
    assert!(
        status.is_some_and(|s| s.success()),
        "client: {}",
        py_client.dump()
    );
    let t1 = realtime_ns();
    bridge.signal(libc::SIGINT);
    assert!(
        bridge.wait(EVENT).is_some_and(|s| s.success()),
        "{}",
        bridge.dump()
    );
    set.signal(libc::SIGINT);
    let _ = set.wait(EVENT);

    let got = lines(&py_client.stdout());
    assert_advertised(&got, &topics);
    // Tip: every field of every echoed estimate the client also got equals the echo, and
    // the client got the echoed ones from its first message on.
    let decoded = decoded_by_seq(&got, "/hubwatch/tip");
    let first = *decoded.keys().next().expect("no tip decoded");
    let mut compared = 0;
    for e in &tips {
        let seq = e["seq"].as_u64().expect("seq");
        if seq < first {
            continue;
        }
        let d = decoded
            .get(&seq)
            .unwrap_or_else(|| panic!("tip seq {seq} echoed but not received by the client"));
        for (k, v) in e.as_object().expect("object") {
            assert_eq!(&d["fields"][k], v, "tip seq {seq}: field {k}");
        }
        assert!(e["deflection_m"].is_f64(), "{e}");
        let lt = d["log_time"].as_u64().expect("log_time");
        assert!(
            (t0 - 5_000_000_000..=t1).contains(&lt),
            "log_time {lt} is not wall-clock"
        );
        compared += 1;
    }
    assert!(
        compared >= 100,
        "only {compared} echoed estimates to compare"
    );
    // Bolts and stats decode too; acceleration comes one in five.
    let bolts = decoded_by_seq(&got, "/hubwatch/bolts");
    assert!(
        bolts
            .values()
            .all(|b| b["fields"]["bolt_id"].as_u64().is_some()),
        "{bolts:?}"
    );
    assert!(!bolts.is_empty(), "no bolt status decoded");
    let stats: Vec<&Value> = got
        .iter()
        .filter(|v| v["topic"] == "/hubwatch/stats")
        .collect();
    assert!(
        stats.iter().any(|v| v["fields"]["name"]
            .as_array()
            .is_some_and(|n| n.len() == 32)),
        "no heartbeat decoded"
    );
    let report: Value = serde_json::from_str(&bridge.stdout()).expect("bridge report JSON");
    let line = |t: &str| {
        report["topics"]
            .as_array()
            .and_then(|a| a.iter().find(|x| x["topic"] == t))
            .cloned()
            .unwrap_or_else(|| panic!("{t} not in {report}"))
    };
    let accel: Vec<u64> = decoded_by_seq(&got, "/hubwatch/accel/0")
        .into_keys()
        .collect();
    assert!(accel.len() > 10, "{} accel samples", accel.len());
    if line("/hubwatch/accel/0")["lost"] == 0 {
        assert!(
            accel.windows(2).all(|w| w[1] - w[0] == 5),
            "not 1 in 5: {accel:?}"
        );
    }
    let tip = line("/hubwatch/tip");
    let counts = got.iter().find(|v| v["event"] == "done").expect("done")["counts"].clone();
    assert!(
        tip["sent"].as_u64() >= counts["/hubwatch/tip"].as_u64(),
        "{tip} {counts}"
    );
    assert_eq!(tip["subscriptions"], 1, "{tip}");
    // Truth is advertised but nobody subscribed: the bridge never subscribed to it.
    assert_eq!(line("/hubwatch/truth/tip")["subscriptions"], 0);
}

#[test]
fn the_bridge_runs_as_the_sets_optional_process_with_a_heartbeat() {
    let _one = serial();
    let Some(py) = python_with(MODULES) else {
        return;
    };
    let p = TestPrefix::new();
    let s = Scratch::new();
    let cfg = format!("{LIGHT}\n[foxglove]\nenabled = true\nlisten = \"127.0.0.1:0\"\n");
    let (mut set, sum) = up_on(&p, &s, &cfg, &["--duration", "120"]);
    let port = listening_port(&set, "the set's foxglove process");
    let mut py_client = client(&py, port, "2", &["/hubwatch/tip"]);
    let status = py_client.wait(EVENT);
    assert!(
        status.is_some_and(|s| s.success()),
        "client: {}",
        py_client.dump()
    );
    set.signal(libc::SIGINT);
    assert!(set.wait(EVENT).is_some(), "{}", set.dump());
    let got = lines(&py_client.stdout());
    assert_advertised(&got, &["/hubwatch/tip"]);
    let tips = decoded_by_seq(&got, "/hubwatch/tip");
    assert!(!tips.is_empty(), "no estimate through the set's bridge");
    assert!(tips.values().all(|t| t["fields"]["deflection_m"].is_f64()));
    let summary = summary(&sum);
    let fox = proc(&summary, "foxglove");
    assert_eq!(fox["restarts"], 0, "{fox}");
    assert!(
        fox["published"]
            .as_u64()
            .is_some_and(|n| n >= tips.len() as u64),
        "the heartbeat counts what it sent: {fox}"
    );
}

#[test]
fn a_port_in_use_does_not_stop_the_set_and_the_bridge_serves_once_it_is_free() {
    let _one = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    // Somebody else holds the port when the set starts.
    let holder = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
    let port = holder.local_addr().expect("its address").port();
    let cfg = format!("{LIGHT}\n[foxglove]\nenabled = true\nlisten = \"127.0.0.1:{port}\"\n");
    let (mut set, sum) = up_on(&p, &s, &cfg, &["--duration", "120"]);
    assert!(
        wait_until(EVENT, || set.stderr().contains("trying again every 5 s")),
        "the bridge did not say its port is taken:\n{}",
        set.dump()
    );
    drop(holder);
    let served = listening_port(&set, "the bridge, once its port was freed,");
    assert_eq!(served, port);
    assert!(
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok(),
        "nothing listens on {port}"
    );
    set.signal(libc::SIGINT);
    let status = set.wait(EVENT);
    assert!(status.is_some_and(|s| s.success()), "{}", set.dump());
    let summary = summary(&sum);
    let fox = proc(&summary, "foxglove");
    assert_eq!(fox["restarts"], 0, "the port in use cost restarts: {fox}");
    assert_eq!(proc(&summary, "estimator")["restarts"], 0);
}

/// A viewer that subscribes to every advertised channel and then never reads (a stalled
/// network), with a 4 KiB receive buffer so the kernel stops absorbing for it quickly.
fn stalled_viewer(port: u16) -> tungstenite::WebSocket<std::net::TcpStream> {
    use std::os::fd::AsRawFd;
    let tcp = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    let small: libc::c_int = 4096;
    // SAFETY: setsockopt on our own socket with a c_int option value of the size given.
    let r = unsafe {
        libc::setsockopt(
            tcp.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&small as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    assert_eq!(r, 0, "SO_RCVBUF");
    hubwatch::bench::viewer::subscribed(tcp, port).unwrap().0
}

/// Waits until `l` prints where it listens (`ws://127.0.0.1:PORT`); the port.
fn listening_port(l: &Launcher, who: &str) -> u16 {
    let mut port = None;
    assert!(
        wait_until(EVENT, || {
            port = port_in(&l.stderr());
            port.is_some()
        }),
        "{who} did not say where it listens:\n{}",
        l.dump()
    );
    port.unwrap()
}

#[test]
fn what_the_sdk_drops_for_a_stalled_client_is_reported() {
    let _one = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    // 10 kHz so the stalled client's buffers fill within seconds; a small outbox.
    let fast = LIGHT.replace("accel_rate_hz = 1000.0", "accel_rate_hz = 10000.0");
    let (mut set, _) = up_on(&p, &s, &fast, &["--duration", "120"]);
    wait_for_set(&p, &mut set);
    let cfg = s.file("bridge.toml", "[foxglove]\nclient_backlog = 64\n");
    let cfg = cfg.to_str().unwrap();
    let args = [
        "foxglove",
        "--config",
        cfg,
        "--listen",
        "127.0.0.1:0",
        "--accel-decimate",
        "1",
        "--json",
    ];
    let mut bridge = Launcher::spawn(hubwatch(&p, &s, &args));
    let ws = stalled_viewer(listening_port(&bridge, "the bridge"));
    assert!(
        wait_until(EVENT, || bridge.stderr().contains("falls behind")),
        "the bridge never said the SDK dropped messages for the stalled client:\n{}",
        bridge.dump()
    );
    drop(ws);
    bridge.signal(libc::SIGINT);
    assert!(
        bridge.wait(EVENT).is_some_and(|s| s.success()),
        "{}",
        bridge.dump()
    );
    let report: Value = serde_json::from_str(&bridge.stdout()).expect("the --json report");
    assert!(
        report["client_overflows"].as_u64().is_some_and(|n| n >= 1),
        "{report}"
    );
    // The bridge itself kept up: what it lost before the SDK is counted apart, and is 0.
    assert_eq!(report["total"]["lost"], 0, "{report}");
    set.signal(libc::SIGINT);
    assert!(set.wait(EVENT).is_some(), "{}", set.dump());
}
