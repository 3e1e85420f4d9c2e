//! What a run prints and writes: the machine it ran on, one line per case, the JSON and
//! Markdown reports, and the ratio guard that fails only on gross regressions against the
//! baseline measured in the same run (never on absolute times).

use serde::Serialize;

use super::paced::PacedResult;
use super::{CaseResult, Pinning, Transport};
use crate::latency::hist::fmt_ns;
use crate::transport::WaitMode;

/// The machine a run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// `/proc/cpuinfo` model name.
    pub cpu_model: String,
    /// CPUs online.
    pub cpus: usize,
    /// `uname -r`.
    pub kernel: String,
    /// `git rev-parse --short HEAD` of the working directory, when available.
    pub commit: String,
    /// UTC date and time of the run.
    pub date_utc: String,
    /// Pinning of the ping-pong sides.
    pub pinning: Pinning,
    /// Whether pinger and peer share a core.
    pub same_core: bool,
}

fn command_out(cmd: &str, args: &[&str]) -> String {
    std::process::Command::new(cmd)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string())
}

impl Machine {
    /// Describes this machine.
    pub fn describe(pinning: Pinning) -> Self {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|m| m.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".to_string());
        Machine {
            cpu_model,
            cpus: super::peer::online_cpus(),
            kernel: command_out("uname", &["-r"]),
            commit: command_out("git", &["rev-parse", "--short", "HEAD"]),
            date_utc: command_out("date", &["-u", "+%Y-%m-%d %H:%M UTC"]),
            pinning,
            same_core: pinning.ping_cpu.is_some() && pinning.ping_cpu == pinning.pong_cpu,
        }
    }
}

/// One ratio against the in-run baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Ratio {
    /// What is compared.
    pub what: String,
    /// Measured ratio.
    pub ratio: f64,
    /// The issue-6 target (met when `ratio ≤ target`).
    pub target: f64,
    /// The guard's failure threshold (a gross regression), if the guard checks this ratio.
    pub guard: Option<f64>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The command line that produced it.
    pub command: String,
    /// Where it ran.
    pub machine: Machine,
    /// Ping-pong cases.
    pub pingpong: Vec<CaseResult>,
    /// Paced runs.
    pub paced: Vec<PacedResult>,
    /// Ratios against the baselines.
    pub ratios: Vec<Ratio>,
    /// Cases that failed, with the reason.
    pub failures: Vec<String>,
}

/// One human line for a case.
pub fn case_line(r: &CaseResult) -> String {
    format!(
        "{:<13} {:<6} {:>8} B  n={:<8} p50 {:>9}  p99 {:>9}  p99.9 {:>9}  max {:>9}  cpu {:.0}%/{}",
        r.case.transport.as_str(),
        r.case.mode.as_str(),
        r.case.payload_bytes,
        r.rtt.count,
        fmt_ns(r.rtt.p50_ns),
        fmt_ns(r.rtt.p99_ns),
        fmt_ns(r.rtt.p999_ns),
        fmt_ns(r.rtt.max_ns),
        r.ping_cpu_pct,
        r.pong_cpu_pct
            .map_or("?".to_string(), |c| format!("{c:.0}%"))
    )
}

fn find(rs: &[CaseResult], t: Transport, m: WaitMode, bytes: usize) -> Option<&CaseResult> {
    rs.iter()
        .find(|r| r.case.transport == t && r.case.mode == m && r.case.payload_bytes == bytes)
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

/// The issue-6 ratios: hubwatch vs raw iceoryx2 (p50 ≤ 1.5×, p99 ≤ 2×; the guard fails at
/// 3× and 5×), 64 KiB vs 64 B for each transport, and the paced end-to-end ratio.
pub fn ratios(rs: &[CaseResult], paced: &[PacedResult]) -> Vec<Ratio> {
    let mut out = Vec::new();
    let small = rs.iter().map(|r| r.case.payload_bytes).min().unwrap_or(64);
    for m in [WaitMode::Spin, WaitMode::Block, WaitMode::Hybrid] {
        let (Some(h), Some(r)) = (
            find(rs, Transport::Hubwatch, m, small),
            find(rs, Transport::RawIceoryx2, m, small),
        ) else {
            continue;
        };
        out.push(Ratio {
            what: format!("hubwatch / raw iceoryx2 p50, {m}, {small} B"),
            ratio: ratio(h.rtt.p50_ns, r.rtt.p50_ns),
            target: 1.5,
            guard: Some(3.0),
        });
        out.push(Ratio {
            what: format!("hubwatch / raw iceoryx2 p99, {m}, {small} B"),
            ratio: ratio(h.rtt.p99_ns, r.rtt.p99_ns),
            target: 2.0,
            guard: Some(5.0),
        });
    }
    for t in Transport::ALL {
        for m in [WaitMode::Spin, WaitMode::Block] {
            let (Some(a), Some(b)) = (find(rs, t, m, 65536), find(rs, t, m, small)) else {
                continue;
            };
            out.push(Ratio {
                what: format!("{} {m} p50, 64 KiB / {small} B", t.as_str()),
                ratio: ratio(a.rtt.p50_ns, b.rtt.p50_ns),
                target: 1.3,
                guard: None,
            });
        }
    }
    out.extend(super::paced::ratios(paced));
    out
}

/// The guard's verdict: the ratios over their guard threshold (empty: pass).
pub fn guard_failures(ratios: &[Ratio]) -> Vec<String> {
    ratios
        .iter()
        .filter_map(|r| {
            let g = r.guard?;
            (r.ratio.is_nan() || r.ratio > g).then(|| format!("{}: {:.2} > {g}", r.what, r.ratio))
        })
        .collect()
}

fn us(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1e3)
}

/// The report as Markdown tables (µs).
pub fn markdown(r: &Report) -> String {
    let m = &r.machine;
    let mut s = String::new();
    s.push_str(&format!(
        "Command: `{}`  \nDate: {}  \nCommit: {}  \nMachine: {} × {} CPUs, kernel {}  \n\
         Pinning: pinger CPU {:?}, peer CPU {:?} (same core: {})\n\n",
        r.command,
        m.date_utc,
        m.commit,
        m.cpu_model,
        m.cpus,
        m.kernel,
        m.pinning.ping_cpu,
        m.pinning.pong_cpu,
        m.same_core
    ));
    s.push_str("### Ratios against the in-run baselines\n\n");
    s.push_str("| ratio | measured | target | met | guard fails at |\n|---|---:|---:|---|---:|\n");
    for x in &r.ratios {
        s.push_str(&format!(
            "| {} | {:.2} | ≤ {} | {} | {} |\n",
            x.what,
            x.ratio,
            x.target,
            if x.ratio <= x.target { "yes" } else { "**no**" },
            x.guard.map_or("–".to_string(), |g| format!("> {g}"))
        ));
    }
    s.push_str("\n### Ping-pong round trip (µs; one way ≈ half)\n\n");
    s.push_str(
        "| transport | mode | payload B | samples | p50 | p90 | p99 | p99.9 | p99.99 | max | CPU ping/peer % |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for c in &r.pingpong {
        s.push_str(&format!(
            "| {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0}/{} |\n",
            c.case.transport.as_str(),
            c.topology,
            c.case.mode,
            c.case.payload_bytes,
            c.rtt.count,
            us(c.rtt.p50_ns),
            us(c.rtt.p90_ns),
            us(c.rtt.p99_ns),
            us(c.rtt.p999_ns),
            us(c.rtt.p9999_ns),
            us(c.rtt.max_ns),
            c.ping_cpu_pct,
            c.pong_cpu_pct
                .map_or("?".to_string(), |p| format!("{p:.0}")),
        ));
    }
    s.push_str(&super::paced::markdown(&r.paced));
    if !r.failures.is_empty() {
        s.push_str("\n### Failed cases\n\n");
        for f in &r.failures {
            s.push_str(&format!("- {f}\n"));
        }
    }
    s
}

/// Prints the ratios, writes the requested files and applies the guard.
///
/// # Errors
/// Unwritable files; with `guard`, any ratio over its guard threshold or a failed case of the
/// guarded transports.
pub fn finish(
    r: &Report,
    json: Option<&std::path::Path>,
    md: Option<&std::path::Path>,
    plot_dir: Option<&std::path::Path>,
    guard: bool,
    out: &mut dyn std::io::Write,
) -> anyhow::Result<()> {
    use anyhow::Context;
    writeln!(
        out,
        "\nratios against the in-run baselines (target met when ≤ target):"
    )?;
    for x in &r.ratios {
        writeln!(
            out,
            "  {:<64} {:>6.2}  target ≤ {:<4} {}",
            x.what,
            x.ratio,
            x.target,
            if x.ratio <= x.target { "met" } else { "MISSED" }
        )?;
    }
    if let Some(p) = json {
        std::fs::write(p, serde_json::to_string_pretty(r)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = md {
        std::fs::write(p, markdown(r)).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(d) = plot_dir {
        super::plot::write_all(r, d).with_context(|| format!("plotting into {}", d.display()))?;
    }
    if guard {
        let mut bad = guard_failures(&r.ratios);
        if !r.ratios.iter().any(|x| x.guard.is_some()) {
            bad.push(
                "no guarded ratio was measured (raw iceoryx2 or hubwatch cases failed)".into(),
            );
        }
        bad.extend(
            r.failures
                .iter()
                .filter(|f| f.starts_with("raw-iceoryx2") || f.starts_with("hubwatch"))
                .cloned(),
        );
        if !bad.is_empty() {
            anyhow::bail!("bench guard failed:\n  {}", bad.join("\n  "));
        }
        writeln!(out, "bench guard: pass")?;
    }
    Ok(())
}
