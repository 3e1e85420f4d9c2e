//! The control-room page in a real browser: Debian's Chromium driven by `playwright-core`
//! (tests/browser/web.mjs) against a router, simulated hubs and two `fleet serve` servers. The
//! farm shows 20 tiles; a scripted loosening turns its hub's tile red; the alarm appears in
//! the alarms view; acknowledging it on one server's page shows it acknowledged on the other's
//! (through Zenoh); a raw download is an MCAP that `hubwatch replay` accepts; killing a hub
//! turns its tile gone; nothing is fetched from outside 127.0.0.1. Screenshots of the three
//! views go to target/web-artefacts/. Without Chromium, Node or `npm install` in tests/browser
//! the tests print SKIPPED, and fail under HUBWATCH_REQUIRE_BROWSER=1 (as in .ci/run).
//! `perf_100_hubs_5_pages` (ignored: a measurement) prints the render times and the server's
//! CPU for docs/scale-out.md.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use common::*;
use hubwatch::formats::mcap::{Input, read_recording};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(180);

fn chromium() -> String {
    std::env::var("HUBWATCH_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into())
}

fn browser_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser")
}

/// Why the browser tests cannot run here, if they cannot.
fn missing() -> Option<String> {
    if !Path::new(&chromium()).exists() {
        return Some(format!(
            "{} not found (apt-get install chromium)",
            chromium()
        ));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("node not found".into());
    }
    if !browser_dir().join("node_modules/playwright-core").exists() {
        return Some("playwright-core missing (cd tests/browser && npm ci)".into());
    }
    None
}

/// `true` to go on; prints SKIPPED or panics (HUBWATCH_REQUIRE_BROWSER=1) otherwise.
fn browser_or_skip(test: &str) -> bool {
    let Some(why) = missing() else { return true };
    if std::env::var("HUBWATCH_REQUIRE_BROWSER").as_deref() == Ok("1") {
        panic!("{test}: HUBWATCH_REQUIRE_BROWSER=1 but {why}");
    }
    eprintln!("SKIPPED {test}: {why}");
    false
}

fn listening(port: u16) -> bool {
    std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
}

fn router(prefix: &str) -> (ChildGuard, String) {
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let r = spawn_hubwatch("router", prefix, &["fleet", "router", "--listen", &ep]);
    assert!(
        wait_until(LONG, || listening(port)),
        "the router never listened on {ep}"
    );
    (r, ep)
}

fn server(prefix: &str, ep: &str) -> (ChildGuard, String) {
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    let s = spawn_hubwatch(
        "serve",
        prefix,
        &["fleet", "serve", "--connect", ep, "--http", &http],
    );
    assert!(
        wait_until(LONG, || listening(port)),
        "fleet serve never listened on {http}"
    );
    (s, format!("http://{http}/"))
}

fn artefacts() -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-artefacts");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Node script, its stdout lines on a channel; killed on drop.
struct Driver {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Driver {
    fn start(mode: &str, a: &str, b: &str, out: &Path) -> Self {
        let mut child = Command::new("node")
            .arg(browser_dir().join("web.mjs"))
            .env("HW_MODE", mode)
            .env("HW_URL_A", a)
            .env("HW_URL_B", b)
            .env("HW_OUT", out)
            .env("HW_CHROMIUM", chromium())
            .current_dir(browser_dir())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("starting node tests/browser/web.mjs");
        let stdout = child.stdout.take().unwrap();
        let stdin = child.stdin.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Driver {
            child,
            stdin,
            lines,
        }
    }

    /// Waits for `STEP name`, returns its JSON (Null without); panics on `FAIL` or the end.
    fn step(&mut self, name: &str) -> Value {
        let end = Instant::now() + LONG * 2;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let l = match self.lines.recv_timeout(left) {
                Ok(l) => l,
                Err(_) => panic!("the browser script never reached step {name}"),
            };
            eprintln!("browser: {l}");
            if let Some(why) = l.strip_prefix("FAIL ") {
                panic!("browser: {why}");
            }
            if let Some(rest) = l.strip_prefix("STEP ") {
                let (n, j) = rest.split_once(' ').unwrap_or((rest, ""));
                if n == name {
                    return serde_json::from_str(j).unwrap_or(Value::Null);
                }
            }
        }
    }

    fn send(&mut self, line: &str) {
        writeln!(self.stdin, "{line}").expect("writing to the browser script");
        self.stdin.flush().unwrap();
    }

    fn exit_ok(mut self) {
        let ok = wait_until(LONG, || matches!(self.child.try_wait(), Ok(Some(_))));
        assert!(ok, "the browser script did not exit");
        let st = self.child.wait().unwrap();
        assert!(st.success(), "the browser script failed: {st}");
    }
}

#[test]
fn control_room_in_a_real_browser() {
    if !browser_or_skip("control_room_in_a_real_browser") {
        return;
    }
    let p = TestPrefix::new();
    let (_router, ep) = router(&p.prefix);
    // 19 hubs of site `sim`; the 20th (`west/syn-000`, its bolt 4 loosened 6 s after it starts,
    // red 2 s later) is its own process so it can be killed alone.
    let _sim = spawn_hubwatch(
        "simulate",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "19",
            "--site",
            "sim",
            "--connect",
            &ep,
        ],
    );
    let (_a, url_a) = server(&p.prefix, &ep);
    let (_b, url_b) = server(&p.prefix, &ep);
    let out = artefacts();
    let _ = std::fs::remove_file(out.join("raw.mcap"));
    let mut d = Driver::start("e2e", &url_a, &url_b, &out);
    d.step("base-ready");
    let west = spawn_hubwatch(
        "simulate west",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "1",
            "--site",
            "west",
            "--loosen",
            "0:4:6",
            "--connect",
            &ep,
        ],
    );
    d.send("go");
    d.step("west-green");
    let red = d.step("west-red");
    assert_eq!(red["red"], serde_json::json!(["west/syn-000"]), "{red}");
    let acked = d.step("acked");
    assert!(
        acked["page_b"]
            .as_str()
            .is_some_and(|s| s.contains("acknowledged by")),
        "{acked}"
    );
    let dl = d.step("downloaded");
    let file = PathBuf::from(dl["file"].as_str().expect("file"));
    assert!(
        dl["name"]
            .as_str()
            .is_some_and(|n| n.starts_with("west-syn-000-sensor0-3")),
        "{dl}"
    );
    d.step("kill");
    drop(west); // SIGKILL: the hub's session ends, its liveliness token with it
    d.send("killed");
    let gone = d.step("gone");
    assert_eq!(gone["alive"], 19, "{gone}");
    assert!(
        gone["title"]
            .as_str()
            .is_some_and(|t| t.contains("open alarm")),
        "{gone}"
    );
    let ext = d.step("external");
    assert_eq!(
        ext["requests"],
        serde_json::json!([]),
        "requests not to 127.0.0.1"
    );
    d.exit_ok();

    // The download: 3 s of consecutive samples of sensor 0, and `replay` accepts it.
    let rec = read_recording(&file, false).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let seqs: Vec<u64> = rec
        .inputs
        .iter()
        .filter_map(|m| match &m.input {
            Input::Accel(a) => Some(a.seq),
            Input::Sweep(..) => None,
        })
        .collect();
    let rate = hubwatch::config::StreamConfig::default().accel_rate_hz;
    assert!(
        seqs.len() as f64 >= 2.9 * rate && seqs.len() as f64 <= 3.1 * rate + 1.0,
        "{} samples for 3 s at {rate} Hz",
        seqs.len()
    );
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "the samples are not consecutive"
    );
    let f = file.display().to_string();
    let (ok, o, e) = run_hubwatch(
        &p.prefix,
        &[
            "replay",
            &f,
            "--speed",
            "max",
            "--wait-subscribers-s",
            "0",
            "--linger-s",
            "0",
        ],
    );
    assert!(ok, "replay refused the download: {o} {e}");
    assert!(
        o.contains(&seqs.len().to_string()) || e.contains(&seqs.len().to_string()),
        "{o} {e}"
    );
    for v in ["farm", "alarms", "hub"] {
        assert!(
            out.join(format!("{v}.png")).exists(),
            "no screenshot of the {v} view"
        );
    }
}

fn cpu_ticks(pid: i32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("stat");
    // Fields after the command name (which may hold spaces): utime is 14th, stime 15th.
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()
}

fn cpu_percent(pid: i32, window: Duration) -> f64 {
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    let t0 = cpu_ticks(pid);
    let w0 = Instant::now();
    std::thread::sleep(window); // the measurement window, not an assertion
    let t1 = cpu_ticks(pid);
    (t1 - t0) as f64 / hz / w0.elapsed().as_secs_f64() * 100.0
}

/// `cargo test --release --test web perf -- --ignored --nocapture`: 100 hubs, one server, 5
/// pages; prints the server's CPU (% of one core) without and with the pages, and the render
/// time of a full farm update in the browser (Performance API). The numbers are in
/// docs/scale-out.md; nothing here asserts a duration.
#[test]
#[ignore]
fn perf_100_hubs_5_pages() {
    if !browser_or_skip("perf_100_hubs_5_pages") {
        return;
    }
    let p = TestPrefix::new();
    let (_router, ep) = router(&p.prefix);
    let _sim = spawn_hubwatch(
        "simulate",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "100",
            "--site",
            "farm",
            "--connect",
            &ep,
        ],
    );
    let (s, url) = server(&p.prefix, &ep);
    let window = Duration::from_secs(30);
    let ok = wait_until(LONG, || {
        let (_, o, _) = run_hubwatch(&p.prefix, &["fleet", "status", "--json", "--connect", &ep]);
        serde_json::from_str::<Value>(&o)
            .ok()
            .and_then(|v| v["hubs"].as_object().map(|h| h.len()))
            == Some(100)
    });
    assert!(ok, "100 hubs never showed up");
    let idle = cpu_percent(s.pid(), window);
    let out = artefacts();
    let mut d = Driver::start("perf", &url, &url, &out);
    d.step("pages-ready");
    let five = cpu_percent(s.pid(), window);
    d.send("done");
    d.step("solo-ready");
    let one = cpu_percent(s.pid(), window / 2);
    d.send("done");
    let r = d.step("renders");
    d.step("external");
    d.exit_ok();
    let ms = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "fleet serve, 100 hubs: server CPU {idle:.1} % of a core with no page, {five:.1} % with 5 \
         pages, {one:.1} % with 1 page"
    );
    for (name, k) in [("5 pages", "five"), ("1 page", "one")] {
        for part in ["total", "script"] {
            let x = &r[k][part];
            println!(
                "farm render of a full update (100 tiles), {name}, {part}: {} renders, p50 {:.2} \
                 ms, p95 {:.2} ms, max {:.2} ms",
                x["count"],
                ms(&x["p50_ms"]),
                ms(&x["p95_ms"]),
                ms(&x["max_ms"])
            );
        }
    }
    assert!(
        r["five"]["total"]["count"].as_u64().is_some_and(|n| n > 0),
        "no render measured: {r}"
    );
}
