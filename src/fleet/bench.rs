//! `fleet bench`: the scale table, measured on this machine. For each hub count N it starts a
//! router and `fleet simulate --hubs N --flap 2` as child processes, connects a fleet client
//! here, and measures: the time until every hub is listed alive, then over a fixed window the
//! bytes per second per hub the router received on its TCP connections (`ss -tin`), the
//! CPU of the router and of the simulator per hub (`/proc/<pid>/stat`), hub → fleet latency
//! p50/p99 of summaries and alarms (gateway stamp to client callback, one host's
//! CLOCK_MONOTONIC), and the alarms that never arrived.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde::Serialize;

use super::client::Fleet;
use super::session::Endpoints;

/// One row of the table.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct BenchRow {
    /// Hubs simulated.
    pub hubs: usize,
    /// Seconds until `status` listed every hub alive.
    pub time_to_all_s: f64,
    /// TCP payload bytes per second per hub received by the router.
    pub bytes_per_s_per_hub: f64,
    /// Tip summary latency, ms.
    pub tip_p50_ms: f64,
    /// Tip summary latency, ms.
    pub tip_p99_ms: f64,
    /// Alarm latency, ms.
    pub alarm_p50_ms: f64,
    /// Alarm latency, ms.
    pub alarm_p99_ms: f64,
    /// Alarms received.
    pub alarms: u64,
    /// Alarms that never arrived (gaps in `seq`).
    pub alarms_lost: u64,
    /// Router CPU, % of one core.
    pub router_cpu_pct: f64,
    /// Simulator CPU per hub, % of one core.
    pub sim_cpu_pct_per_hub: f64,
}

struct Kid(Child);

impl Drop for Kid {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child.
        unsafe {
            libc::kill(self.0.id() as i32, libc::SIGINT);
        }
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(exe: &Path, args: &[&str]) -> anyhow::Result<Kid> {
    let c = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    Ok(Kid(c))
}

/// TCP payload bytes the router's sockets on `port` have received (`ss -tin`: the kernel's
/// `tcp_info.bytes_received` of every established connection).
fn rx_bytes(port: u16) -> u64 {
    let filter = format!("( sport = :{port} )");
    let out = Command::new("ss")
        .args(["-tinH", "state", "established", &filter])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    out.split_whitespace()
        .filter_map(|w| w.strip_prefix("bytes_received:"))
        .filter_map(|v| v.parse::<u64>().ok())
        .sum()
}

/// utime + stime of `pid`, seconds.
fn cpu_s(pid: u32) -> f64 {
    let t = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let f: Vec<&str> = t
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    (ticks(11) + ticks(12)) / hz
}

fn ms(h: &crate::latency::LatencyHistogram, q: f64) -> f64 {
    h.quantile_ns(q) as f64 / 1e6
}

/// Measures every count of `counts` in turn, calling `done` after each.
///
/// # Errors
/// A count of 0, or one that could not be measured.
pub fn measure_all(
    exe: &Path,
    counts: &[usize],
    seconds: f64,
    mut done: impl FnMut(&BenchRow),
) -> anyhow::Result<Vec<BenchRow>> {
    let mut rows = Vec::with_capacity(counts.len());
    for &n in counts {
        anyhow::ensure!(n > 0, "--hubs: counts must be positive, got {n}");
        let r = measure(exe, n, seconds)?;
        done(&r);
        rows.push(r);
    }
    Ok(rows)
}

/// Measures one hub count.
///
/// # Errors
/// A child that cannot start, a router that never listens, hubs that never all appear.
pub fn measure(exe: &Path, hubs: usize, seconds: f64) -> anyhow::Result<BenchRow> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let router = spawn(exe, &["fleet", "router", "--listen", &ep])?;
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        anyhow::ensure!(
            t0.elapsed() < Duration::from_secs(30),
            "the router never listened"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut fleet = Fleet::connect(&Endpoints::connect_to(&ep))?;
    let n = hubs.to_string();
    let dur = format!("{}", seconds + 120.0);
    let args = [
        "fleet",
        "simulate",
        "--hubs",
        &n,
        "--flap",
        "2",
        "--duration",
        &dur,
        "--connect",
        &ep,
    ];
    let start = Instant::now();
    let sim = spawn(exe, &args)?;
    while fleet.view.alive() < hubs {
        anyhow::ensure!(
            start.elapsed() < Duration::from_secs(120),
            "only {} of {hubs} hubs appeared",
            fleet.view.alive()
        );
        fleet.pump(Instant::now() + Duration::from_millis(20), |_, _| {});
    }
    let time_to_all_s = start.elapsed().as_secs_f64();
    fleet.pump(Instant::now() + Duration::from_secs(2), |_, _| {});
    fleet.latency = Default::default();
    let (rp, sp) = (router.0.id(), sim.0.id());
    let (r0, rc0, sc0, w0) = (rx_bytes(port), cpu_s(rp), cpu_s(sp), Instant::now());
    fleet.pump(w0 + Duration::from_secs_f64(seconds), |_, _| {});
    let el = w0.elapsed().as_secs_f64();
    let (r1, rc1, sc1) = (rx_bytes(port), cpu_s(rp), cpu_s(sp));
    let (mut alarms, mut lost) = (0, 0);
    for h in fleet.view.hubs.values() {
        alarms += h.alarms_received;
        lost += h
            .alarm_max_seq
            .map_or(0, |m| (m + 1).saturating_sub(h.alarms_received));
    }
    let l = &fleet.latency;
    let row = BenchRow {
        hubs,
        time_to_all_s,
        bytes_per_s_per_hub: r1.saturating_sub(r0) as f64 / el / hubs as f64,
        tip_p50_ms: ms(&l.tip, 0.5),
        tip_p99_ms: ms(&l.tip, 0.99),
        alarm_p50_ms: ms(&l.alarms, 0.5),
        alarm_p99_ms: ms(&l.alarms, 0.99),
        alarms,
        alarms_lost: lost,
        router_cpu_pct: 100.0 * (rc1 - rc0) / el,
        sim_cpu_pct_per_hub: 100.0 * (sc1 - sc0) / el / hubs as f64,
    };
    drop(fleet);
    drop(sim);
    drop(router);
    Ok(row)
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[BenchRow]) -> String {
    let mut o = String::from(
        "| hubs | time to list all, s | bytes/s per hub (router rx) | tip p50 / p99, ms | alarm p50 / p99, ms | alarms (lost) | router CPU, % core | simulator CPU per hub, % core |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        o.push_str(&format!(
            "| {} | {:.2} | {:.0} | {:.2} / {:.2} | {:.2} / {:.2} | {} ({}) | {:.1} | {:.2} |\n",
            r.hubs,
            r.time_to_all_s,
            r.bytes_per_s_per_hub,
            r.tip_p50_ms,
            r.tip_p99_ms,
            r.alarm_p50_ms,
            r.alarm_p99_ms,
            r.alarms,
            r.alarms_lost,
            r.router_cpu_pct,
            r.sim_cpu_pct_per_hub
        ));
    }
    o
}
