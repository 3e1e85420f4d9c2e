//! What a person sees: the live status block (redrawn in place on a terminal, appended as plain
//! lines in a log) and the final summary, as text and as JSON.

use std::fmt::Write as _;

use serde::Serialize;

use super::child::{State, Supervised, describe_exit};
use super::fresh::{Shown, fmt_reading_age};
use super::monitor::{BoltView, Monitor};
use crate::contract::STATS_FLAG_STALE;
use crate::latency::Percentiles;
use crate::latency::hist::fmt_ns;

/// One process in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct ProcSummary {
    /// Name in the configuration.
    pub name: String,
    /// Final state.
    pub state: &'static str,
    /// Restarts by the launcher.
    pub restarts: u64,
    /// Times it was found hung (no heartbeat for `supervisor.hung_after_s`) and killed.
    pub hangs: u64,
    /// Messages received, over all its runs.
    pub received: u64,
    /// Messages published, over all its runs.
    pub published: u64,
    /// Messages lost (seq gaps it saw), over all its runs.
    pub dropped: u64,
    /// Messages it rejected as invalid, over all its runs.
    pub invalid: u64,
    /// Whether the four counts are exact: every run ended with its final heartbeat. A run that
    /// was killed or crashed counts only up to its last periodic heartbeat.
    pub counts_exact: bool,
    /// Average received rate over the heartbeats seen, Hz.
    pub rx_rate_hz: f64,
    /// Average published rate over the heartbeats seen, Hz.
    pub tx_rate_hz: f64,
    /// How its last run ended, if it did.
    pub last_exit: Option<String>,
    /// The last line it wrote to stderr, when its last run failed.
    pub last_stderr: Option<String>,
}

/// One bolt in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct BoltSummary {
    /// Bolt id.
    pub bolt_id: u32,
    /// What the bolt shows at the end: `no data` (no reading), `stale` (the latest is older
    /// than its window, `stale_after_s`), or the latest status (`green`, `yellow`, `red`,
    /// `invalid`, `unknown`).
    pub status: &'static str,
    /// Age of the latest reading at the end, s (`None`: no reading).
    pub age_s: Option<f64>,
    /// The bolt's staleness window, s.
    pub stale_after_s: f64,
    /// Latest torque estimate and interval, ft·lbf.
    pub torque_ftlb: f64,
    /// Lower end of the interval, ft·lbf.
    pub torque_lo_ftlb: f64,
    /// Upper end of the interval, ft·lbf.
    pub torque_hi_ftlb: f64,
    /// Latest damping ratio (fraction).
    pub damping_ratio: f64,
    /// Latest true torque, when the simulator publishes truth.
    pub true_torque_ftlb: Option<f64>,
    /// Statuses in order of change.
    pub transitions: Vec<&'static str>,
    /// Readings received.
    pub readings: u64,
}

/// The final summary of `hubwatch up`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Run time, s.
    pub duration_s: f64,
    /// Why the set stopped.
    pub stopped_because: String,
    /// Whether it stopped because a process failed (then `hubwatch up` exits non-zero).
    pub failed: bool,
    /// The processes.
    pub processes: Vec<ProcSummary>,
    /// Tip estimates received by the launcher.
    pub tip_estimates: u64,
    /// Acquisition → estimate latency of those estimates, from their stamps.
    pub tip_latency: Percentiles,
    /// What the tip shows at the end: `no data`, `stale` (older than `tip_stale_after_s`) or
    /// `current`.
    pub tip_state: &'static str,
    /// Age of the latest tip estimate at the end, s (`None`: none).
    pub tip_age_s: Option<f64>,
    /// The tip's staleness window, s.
    pub tip_stale_after_s: f64,
    /// Live accuracy against the simulator's truth: filter, truth, band, and raw, causal
    /// band and zero-phase band scores, each saying which it is.
    pub tip_accuracy: super::accuracy::TipAccuracyReport,
    /// Sweep acquisition → bolt status latency.
    pub bolt_latency: Percentiles,
    /// The bolts.
    pub bolts: Vec<BoltSummary>,
    /// The run's log directory.
    pub log_dir: Option<String>,
}

fn rate(v: &super::monitor::ProcView) -> (f64, f64) {
    let (a, b) = (v.first, v.last);
    if b.t_ns <= a.t_ns {
        return (0.0, 0.0);
    }
    let dt = (b.t_ns - a.t_ns) as f64 * 1e-9;
    (
        b.received.saturating_sub(a.received) as f64 / dt,
        b.published.saturating_sub(a.published) as f64 / dt,
    )
}

fn age_s(seen_ns: Option<u64>, at_ns: u64) -> Option<f64> {
    seen_ns.map(|t| at_ns.saturating_sub(t) as f64 * 1e-9)
}

fn tip_name(s: Shown) -> &'static str {
    match s {
        Shown::Current(_) => "current",
        other => other.name(),
    }
}

/// Builds the summary; bolts and tip are judged as of `at_ns` (when the set was told to stop).
pub fn summary(
    procs: &[Supervised],
    mon: &Monitor,
    duration_s: f64,
    why: &str,
    at_ns: u64,
) -> Summary {
    let processes = procs
        .iter()
        .map(|p| {
            let v = mon.procs.get(&p.name).copied().unwrap_or_default();
            let (rx, tx) = rate(&v);
            let c = v.totals();
            ProcSummary {
                name: p.name.clone(),
                state: p.state.as_str(),
                restarts: p.restarts,
                hangs: p.hangs,
                received: c.received,
                published: c.published,
                dropped: c.dropped,
                invalid: c.invalid,
                counts_exact: v.exact(),
                rx_rate_hz: rx,
                tx_rate_hz: tx,
                last_exit: p.last_exit.as_ref().map(describe_exit),
                last_stderr: None,
            }
        })
        .collect();
    let bolts = mon
        .bolts_view
        .iter()
        .map(|(id, b): (&u32, &BoltView)| BoltSummary {
            bolt_id: *id,
            status: b.shown(at_ns, &mon.fresh).name(),
            age_s: age_s(b.seen_ns, at_ns),
            stale_after_s: mon.fresh.bolt_stale_ns as f64 * 1e-9,
            torque_ftlb: b.last.torque_ftlb,
            torque_lo_ftlb: b.last.torque_lo_ftlb,
            torque_hi_ftlb: b.last.torque_hi_ftlb,
            damping_ratio: b.last.damping_ratio,
            true_torque_ftlb: b.true_torque_ftlb,
            transitions: b.transitions.clone(),
            readings: b.readings,
        })
        .collect();
    Summary {
        duration_s,
        stopped_because: why.to_string(),
        failed: !matches!(why, "duration" | "signal" | "quit"),
        processes,
        tip_estimates: mon.tip_estimates,
        tip_latency: mon.tip_latency(),
        tip_state: tip_name(mon.tip_shown(at_ns)),
        tip_age_s: age_s(mon.tip_seen_ns, at_ns),
        tip_stale_after_s: mon.fresh.tip_stale_ns as f64 * 1e-9,
        tip_accuracy: mon.live_score.as_ref().map_or_else(
            || super::accuracy::TipAccuracyReport::raw_only(&mon.tip_accuracy),
            |l| l.report(&mon.tip_accuracy),
        ),
        bolt_latency: mon.bolt_latency.percentiles(),
        bolts,
        log_dir: None,
    }
}

/// A running process whose heartbeat is older than this is shown as `silent` rather than
/// `running` (ten heartbeat periods), well before `supervisor.hung_after_s` restarts it.
pub const SILENT_AFTER_NS: u64 = 1_000_000_000;

/// A heartbeat age for the views: `0.1 s`, or `-` when there is none.
pub fn fmt_age(age_ns: Option<u64>) -> String {
    age_ns.map_or("-".into(), |a| format!("{:.1} s", a as f64 * 1e-9))
}

/// The live status block at `now_ns` (for the heartbeat ages).
pub fn status_text(
    procs: &[Supervised],
    mon: &Monitor,
    uptime_s: f64,
    prefix: &str,
    now_ns: u64,
) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "hubwatch up: prefix {prefix}, {uptime_s:.0} s");
    let _ = writeln!(
        o,
        "  {:<12} {:<10} {:>7} {:>4} {:>7} {:>9} {:>9} {:>7} {:>7} {:>9} {:>9} {:>9}",
        "process",
        "state",
        "pid",
        "rst",
        "beat",
        "rx Hz",
        "tx Hz",
        "drops",
        "invalid",
        "p50",
        "p99",
        "max"
    );
    for p in procs {
        let v = mon.procs.get(&p.name);
        let silent_ns = mon.silent_for_ns(&p.name, p.started_ns, now_ns);
        let state = match (p.state, v) {
            (State::Ready, _) if p.cfg.heartbeat && silent_ns > SILENT_AFTER_NS => "silent",
            (State::Ready, Some(v)) if v.last.flags & STATS_FLAG_STALE != 0 => "stale",
            (s, _) => s.as_str(),
        };
        let pid = p.pid().map_or("-".to_string(), |x| x.to_string());
        let age = fmt_age((p.cfg.heartbeat && p.child.is_some()).then_some(silent_ns));
        match v {
            Some(v) => {
                let s = v.last;
                let _ = writeln!(
                    o,
                    "  {:<12} {:<10} {:>7} {:>4} {:>7} {:>9.1} {:>9.1} {:>7} {:>7} {:>9} {:>9} {:>9}",
                    p.name,
                    state,
                    pid,
                    p.restarts,
                    age,
                    v.rx_hz,
                    v.tx_hz,
                    s.dropped,
                    s.invalid,
                    fmt_ns(s.latency_p50_ns),
                    fmt_ns(s.latency_p99_ns),
                    fmt_ns(s.latency_max_ns)
                );
            }
            None => {
                let _ = writeln!(
                    o,
                    "  {:<12} {:<10} {:>7} {:>4} {:>7}",
                    p.name, state, pid, p.restarts, age
                );
            }
        }
    }
    let l = mon.tip_latency();
    let a = mon.tip_accuracy;
    let _ = writeln!(
        o,
        "  tip: {}, {} estimates, acq→est p50 {} p99 {} max {}; vs truth NRMSE {:.2} %, peak {:+.2} %",
        tip_text(mon, now_ns),
        mon.tip_estimates,
        fmt_ns(l.p50_ns),
        fmt_ns(l.p99_ns),
        fmt_ns(l.max_ns),
        a.nrmse_pct,
        a.peak_error_pct
    );
    for (id, b) in &mon.bolts_view {
        let truth = b
            .true_torque_ftlb
            .map_or(String::new(), |t| format!(" (true {t:.1})"));
        let _ = writeln!(o, "  {}{truth}", bolt_text(*id, b, mon, now_ns));
    }
    o
}

/// The band scores of the summary's text: causal and zero-phase, with the filter and band.
fn band_text(a: &super::accuracy::TipAccuracyReport) -> String {
    let mut t = String::new();
    if let Some(c) = &a.causal_band {
        t += &format!(
            "; {} band (causal) NRMSE {:.2} % peak {:+.2} %",
            a.filter, c.nrmse_pct, c.peak_error_pct
        );
    }
    if let Some(z) = &a.zero_phase_band {
        t += &format!(
            "; band (zero-phase, record) NRMSE {:.2} % peak {:+.2} %",
            z.nrmse_pct, z.peak_error_pct
        );
        if let Some(e) = z.events {
            t += &format!(
                ", {} events median {:+.2} % p90 {:.2} %",
                e.n, e.median_pct, e.p90_abs_pct
            );
        }
    }
    if let Some(c) = &a.coverage_2sigma {
        t += &format!("; 2σ coverage {:.1} %", c.pct);
    }
    t
}

/// The tip for the live views: its deflection and age, or `no data` / `STALE` with the age.
fn tip_text(mon: &Monitor, now_ns: u64) -> String {
    let age = fmt_reading_age(mon.tip_seen_ns, now_ns);
    match (mon.tip_shown(now_ns), mon.last_tip) {
        (Shown::Current(_), Some(t)) => format!("{:+.3} mm (age {age})", t.deflection_m * 1e3),
        (Shown::Stale, _) => format!("STALE (last estimate {age} ago)"),
        _ => "NO DATA".into(),
    }
}

/// One bolt for the live views: its light (never the last one once it is stale), torque
/// interval, damping and the age of its latest reading.
fn bolt_text(id: u32, b: &BoltView, mon: &Monitor, now_ns: u64) -> String {
    let shown = b.shown(now_ns, &mon.fresh);
    let age = fmt_reading_age(b.seen_ns, now_ns);
    match shown {
        Shown::NoData => format!("bolt {id:>3}: {} (no status received)", shown.light()),
        Shown::Stale => format!(
            "bolt {id:>3}: {} last reading {age} ago (limit {:.1} s)",
            shown.light(),
            mon.fresh.bolt_stale_ns as f64 * 1e-9
        ),
        Shown::Current(_) => format!(
            "bolt {id:>3}: {} torque {:5.1} ft-lb [{:5.1}, {:5.1}], damping {:.3} %, age {age}",
            shown.light(),
            b.last.torque_ftlb,
            b.last.torque_lo_ftlb,
            b.last.torque_hi_ftlb,
            b.last.damping_ratio * 100.0
        ),
    }
}

/// The summary as text.
pub fn summary_text(s: &Summary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "hubwatch up: stopped after {:.1} s ({})",
        s.duration_s, s.stopped_because
    );
    for p in &s.processes {
        let _ = writeln!(
            o,
            "  {:<12} {:<9} restarts {}{} rx {:.1} Hz tx {:.1} Hz, received {} published {} dropped {} invalid {}{}{}",
            p.name,
            p.state,
            p.restarts,
            if p.hangs > 0 {
                format!(" (hung {})", p.hangs)
            } else {
                String::new()
            },
            p.rx_rate_hz,
            p.tx_rate_hz,
            p.received,
            p.published,
            p.dropped,
            p.invalid,
            if p.counts_exact {
                ""
            } else {
                " (counts up to the last heartbeat)"
            },
            p.last_exit
                .as_ref()
                .map_or(String::new(), |e| format!(", last {e}"))
        );
        if let Some(l) = &p.last_stderr {
            let _ = writeln!(o, "    last stderr of {}: {l}", p.name);
        }
    }
    let l = s.tip_latency;
    let _ = writeln!(
        o,
        "  tip: {} (age {}), {} estimates; acquisition→estimate p50 {} p99 {} p99.9 {} max {}; vs truth NRMSE {:.2} % peak {:+.2} % (raw, {} matched){}",
        s.tip_state,
        s.tip_age_s.map_or("-".into(), |a| format!("{a:.1} s")),
        s.tip_estimates,
        fmt_ns(l.p50_ns),
        fmt_ns(l.p99_ns),
        fmt_ns(l.p999_ns),
        fmt_ns(l.max_ns),
        s.tip_accuracy.raw.nrmse_pct,
        s.tip_accuracy.raw.peak_error_pct,
        s.tip_accuracy.matched,
        band_text(&s.tip_accuracy)
    );
    let b = s.bolt_latency;
    let _ = writeln!(
        o,
        "  bolts: sweep→status p50 {} p99 {} max {}",
        fmt_ns(b.p50_ns),
        fmt_ns(b.p99_ns),
        fmt_ns(b.max_ns)
    );
    for b in &s.bolts {
        let truth = b
            .true_torque_ftlb
            .map_or(String::new(), |t| format!(" true {t:.1}"));
        let reading = match b.age_s {
            None => format!("no status received{truth}"),
            Some(a) => format!(
                "age {a:.1} s (limit {:.1} s), last {:.1} ft-lb [{:.1}, {:.1}]{truth}; history {}",
                b.stale_after_s,
                b.torque_ftlb,
                b.torque_lo_ftlb,
                b.torque_hi_ftlb,
                b.transitions.join(" → ")
            ),
        };
        let _ = writeln!(o, "  bolt {:>3}: {:<7} {reading}", b.bolt_id, b.status);
    }
    if let Some(d) = &s.log_dir {
        let _ = writeln!(o, "  logs: {d}");
    }
    o
}

/// What `hubwatch status` knows beside the heartbeats.
#[derive(Debug, Clone, Default)]
pub struct Listened {
    /// When the text is made, CLOCK_MONOTONIC ns (for the heartbeat ages).
    pub now_ns: u64,
    /// How long the tool listened, s.
    pub listened_s: f64,
    /// Processes of the configuration whose node is alive but that sent no heartbeat while
    /// the tool listened (stopped, hung, or one that sends none).
    pub silent: Vec<String>,
    /// Other live nodes of the prefix (the launcher, helper nodes, tools).
    pub other_nodes: Vec<String>,
}

/// `hubwatch status`: the processes as their heartbeats describe them (with each heartbeat's
/// age), the silent ones, and the tip and bolts.
pub fn heartbeat_text(mon: &Monitor, prefix: &str, l: &Listened) -> String {
    let mut o = String::new();
    if mon.procs.is_empty() && l.silent.is_empty() {
        let _ = writeln!(o, "prefix {prefix}: no heartbeats received");
    } else {
        let _ = writeln!(
            o,
            "prefix {prefix}:\n  {:<14} {:<11} {:>7} {:>4} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>9} {:>9}",
            "process",
            "role",
            "pid",
            "rst",
            "beat age",
            "rx Hz",
            "tx Hz",
            "dropped",
            "invalid",
            "p50",
            "p99",
            "max"
        );
    }
    for (name, v) in &mon.procs {
        let s = v.last;
        let _ = writeln!(
            o,
            "  {:<14} {:<11} {:>7} {:>4} {:>9} {:>9.1} {:>9.1} {:>9} {:>7} {:>9} {:>9} {:>9}{}",
            name,
            crate::contract::Role::from_u32(s.role).as_str(),
            s.pid,
            s.restarts,
            fmt_age(Some(v.age_ns(l.now_ns))),
            v.rx_hz,
            v.tx_hz,
            s.dropped,
            s.invalid,
            fmt_ns(s.latency_p50_ns),
            fmt_ns(s.latency_p99_ns),
            fmt_ns(s.latency_max_ns),
            if s.flags & STATS_FLAG_STALE != 0 {
                "  (input stale)"
            } else {
                ""
            }
        );
    }
    for name in &l.silent {
        let _ = writeln!(
            o,
            "  {:<14} {:<11} {:>7} {:>4} {:>9}  node alive, no heartbeat while listening: stopped or hung?",
            name,
            "?",
            "?",
            "?",
            format!(">{:.1} s", l.listened_s)
        );
    }
    if !l.other_nodes.is_empty() {
        let _ = writeln!(o, "  other live nodes: {}", l.other_nodes.join(", "));
    }
    if mon.has_tip() || mon.tip_seen_ns.is_some() {
        let _ = writeln!(o, "  tip: {}", tip_text(mon, l.now_ns));
    }
    for (id, b) in &mon.bolts_view {
        let _ = writeln!(o, "  {}", bolt_text(*id, b, mon, l.now_ns));
    }
    o
}
