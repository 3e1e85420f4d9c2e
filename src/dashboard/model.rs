//! The dashboard's view model: what every pane shows, built from the launcher's state (or a
//! running set's heartbeats, for `hubwatch top`) at one instant, with no terminal in sight, so
//! it is tested as plain data. Light rules: a bolt is green only with a valid green status
//! younger than its staleness window; no status at all is "no data", an old one "stale".

use std::collections::VecDeque;

use crate::contract::{Role, STATS_FLAG_STALE, bolt_status};
use crate::supervise::child::{State, Supervised};
use crate::supervise::cpu::CpuMeter;
use crate::supervise::fresh::Shown;
use crate::supervise::monitor::{BoltView, Monitor, ProcView};
use crate::supervise::view::SILENT_AFTER_NS;

/// A bolt's light as the dashboard shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Light {
    /// A valid green status within the staleness window.
    Green,
    /// A valid yellow status within the window.
    Yellow,
    /// A valid red status within the window.
    Red,
    /// The latest sweep could not be used.
    Invalid,
    /// No status received yet.
    NoData,
    /// The latest status is older than the window.
    Stale,
}

impl Light {
    /// The light of a status code (unknown codes: no data).
    pub fn of_status(status: u32) -> Light {
        match status {
            bolt_status::GREEN => Light::Green,
            bolt_status::YELLOW => Light::Yellow,
            bolt_status::RED => Light::Red,
            bolt_status::INVALID => Light::Invalid,
            _ => Light::NoData,
        }
    }

    /// The text cue beside the colour (readable without colour).
    pub fn cue(self) -> &'static str {
        match self {
            Light::Green => "GREEN  tight",
            Light::Yellow => "YELLOW check",
            Light::Red => "RED    loose",
            Light::Invalid => "INVALID sweep",
            Light::NoData => "no data",
            Light::Stale => "STALE",
        }
    }

    /// The cue in at most 7 characters, for narrow panes.
    pub fn short(self) -> &'static str {
        match self {
            Light::Green => "GREEN",
            Light::Yellow => "YELLOW",
            Light::Red => "RED",
            Light::Invalid => "INVALID",
            Light::NoData => "no data",
            Light::Stale => "STALE",
        }
    }

    /// One word for histories: `green`, `red`, …
    pub fn word(self) -> &'static str {
        match self {
            Light::Green => "green",
            Light::Yellow => "yellow",
            Light::Red => "red",
            Light::Invalid => "invalid",
            Light::NoData => "no data",
            Light::Stale => "stale",
        }
    }
}

/// What a process's latency column measures, by its role (pacing lateness is not latency).
pub fn latency_kind(role: Role) -> &'static str {
    match role {
        Role::SensorSim | Role::Replay => "pace late",
        Role::Estimator => "acq→est",
        Role::Classifier => "sweep→st",
        _ => "latency",
    }
}

/// One row of the process pane.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcRow {
    /// Name in the configuration (or in its heartbeat).
    pub name: String,
    /// starting, running, hung, stale input, restarting, failed, exited, pending.
    pub state: &'static str,
    /// Its pid, when running.
    pub pid: Option<u32>,
    /// Restarts so far.
    pub restarts: u64,
    /// Received / published per second, from the last two heartbeats.
    pub rx_hz: f64,
    /// Published per second.
    pub tx_hz: f64,
    /// Received messages, over all its runs.
    pub received: u64,
    /// Published messages, over all its runs.
    pub published: u64,
    /// Lost messages (seq gaps), over all its runs.
    pub drops: u64,
    /// Rejected messages, over all its runs.
    pub invalid: u64,
    /// What the latency columns measure.
    pub lat_kind: &'static str,
    /// p50 and p99 of the last heartbeat window (0.1 s), ns.
    pub p50_ns: Option<u64>,
    /// p99 of the last heartbeat window, ns.
    pub p99_ns: Option<u64>,
    /// p99 since start, where the launcher measures it from the messages' stamps, ns.
    pub p99_total_ns: Option<u64>,
    /// Share of one core over the last second, %.
    pub cpu_pct: Option<f64>,
}

/// The state word of a supervised process, refined by its heartbeat.
pub fn proc_state(p: &Supervised, v: Option<&ProcView>, silent_ns: u64) -> &'static str {
    match (p.state, v) {
        (State::Ready, _) if p.cfg.heartbeat && silent_ns > SILENT_AFTER_NS => "hung",
        (State::Ready, Some(v)) if v.last.flags & STATS_FLAG_STALE != 0 => "stale input",
        (State::Exited, _) if p.last_exit.is_some_and(|e| !e.success()) => "failed",
        (s, _) => s.as_str(),
    }
}

fn row_from_view(name: &str, v: Option<&ProcView>, mon: &Monitor) -> ProcRow {
    let role = v.map_or(Role::Other, |v| Role::from_u32(v.last.role));
    let beat = |f: fn(&ProcView) -> u64| v.filter(|v| v.last.latency_count > 0).map(f);
    let total = match role {
        Role::Estimator if mon.tip_estimates > 0 => Some(mon.tip_latency().p99_ns),
        Role::Classifier if !mon.bolt_latency.is_empty() => {
            Some(mon.bolt_latency.percentiles().p99_ns)
        }
        _ => None,
    };
    let totals = v.map(ProcView::totals).unwrap_or_default();
    ProcRow {
        name: name.to_string(),
        state: "running",
        pid: v.map(|v| v.last.pid),
        restarts: v.map_or(0, |v| v.last.restarts),
        rx_hz: v.map_or(0.0, |v| v.rx_hz),
        tx_hz: v.map_or(0.0, |v| v.tx_hz),
        received: totals.received,
        published: totals.published,
        drops: totals.dropped,
        invalid: totals.invalid,
        lat_kind: latency_kind(role),
        p50_ns: beat(|v| v.last.latency_p50_ns),
        p99_ns: beat(|v| v.last.latency_p99_ns),
        p99_total_ns: total,
        cpu_pct: None,
    }
}

/// The process rows of the launcher's set.
pub fn rows_from_launcher(
    procs: &[Supervised],
    mon: &Monitor,
    cpu: &CpuMeter,
    now_ns: u64,
) -> Vec<ProcRow> {
    procs
        .iter()
        .map(|p| {
            let v = mon.procs.get(&p.name);
            let mut r = row_from_view(&p.name, v, mon);
            r.state = proc_state(p, v, mon.silent_for_ns(&p.name, p.started_ns, now_ns));
            r.pid = p.pid();
            r.restarts = p.restarts;
            r.cpu_pct = p.pid().and_then(|pid| cpu.percent(pid));
            r
        })
        .collect()
}

/// The process rows of a set seen from outside (`hubwatch top`): one per heartbeat source.
pub fn rows_from_heartbeats(mon: &Monitor, cpu: &CpuMeter, now_ns: u64) -> Vec<ProcRow> {
    mon.procs
        .iter()
        .map(|(name, v)| {
            let mut r = row_from_view(name, Some(v), mon);
            r.state = if v.age_ns(now_ns) > SILENT_AFTER_NS {
                "hung"
            } else if v.last.flags & STATS_FLAG_STALE != 0 {
                "stale input"
            } else {
                "running"
            };
            r.cpu_pct = cpu.percent(v.last.pid);
            r
        })
        .collect()
}

/// One bolt of the bolt pane.
#[derive(Debug, Clone, PartialEq)]
pub struct BoltRow {
    /// Bolt id.
    pub id: u32,
    /// Its light now.
    pub light: Light,
    /// Torque estimate and interval, ft·lbf (NaN without data).
    pub torque: (f64, f64, f64),
    /// Age of the latest status, s.
    pub age_s: Option<f64>,
    /// Light changes, oldest first: (seconds ago, light).
    pub history: Vec<(f64, Light)>,
}

/// The light of what a view shows (`supervise::fresh`): an unknown code reads as no data.
pub fn light_of_shown(s: Shown) -> Light {
    match s {
        Shown::NoData => Light::NoData,
        Shown::Stale => Light::Stale,
        Shown::Current(c) => Light::of_status(c),
    }
}

/// The bolt rows: every configured bolt (and any other that reports), in id order, judged
/// with the monitor's staleness window.
pub fn bolt_rows(mon: &Monitor, ids: &[u32], now_ns: u64) -> Vec<BoltRow> {
    let mut all: Vec<u32> = ids.to_vec();
    all.extend(mon.bolts_view.keys().filter(|k| !ids.contains(k)));
    all.sort_unstable();
    all.dedup();
    let none = BoltView::default();
    all.into_iter()
        .map(|id| {
            let v = mon.bolts_view.get(&id).unwrap_or(&none);
            let last = v.seen_ns.map(|_| &v.last);
            let age = v.seen_ns.map(|t| now_ns.saturating_sub(t));
            let ago = |t: u64| now_ns.saturating_sub(t) as f64 * 1e-9;
            BoltRow {
                id,
                light: light_of_shown(v.shown(now_ns, &mon.fresh)),
                torque: last.map_or((f64::NAN, f64::NAN, f64::NAN), |b| {
                    (b.torque_ftlb, b.torque_lo_ftlb, b.torque_hi_ftlb)
                }),
                age_s: age.map(|a| a as f64 * 1e-9),
                history: v
                    .changes
                    .iter()
                    .map(|&(t, s)| (ago(t), Light::of_status(s)))
                    .collect(),
            }
        })
        .collect()
}

/// The tip pane.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TipPane {
    /// Chart window, s.
    pub window_s: f64,
    /// Estimate points (seconds relative to now, negative; deflection in mm).
    pub est: Vec<(f64, f64)>,
    /// Truth points, when the simulator publishes them.
    pub truth: Vec<(f64, f64)>,
    /// Latest estimate, mm.
    pub last_mm: Option<f64>,
    /// Latest σ, mm.
    pub sigma_mm: Option<f64>,
    /// Peak |estimate| over the window, mm.
    pub peak_mm: f64,
    /// RMS of the estimates over the window, mm.
    pub rms_mm: f64,
    /// Estimates received since start.
    pub estimates: u64,
    /// Acquisition → estimate p50 and p99 since start, ns.
    pub lat_p50_ns: u64,
    /// p99 since start.
    pub lat_p99_ns: u64,
    /// Live NRMSE against truth since start, % (when truth is matched).
    pub nrmse_pct: Option<f64>,
}

/// The tip pane over the last `window_s` seconds at `now_ns`.
pub fn tip_pane(mon: &Monitor, window_s: f64, now_ns: u64) -> TipPane {
    let since = now_ns.saturating_sub((window_s * 1e9) as u64);
    let rel = |t: u64| (t as f64 - now_ns as f64) * 1e-9;
    let tr = &mon.tip_trace;
    let est = tr
        .since(since)
        .map(|b| (rel(b.t_ns), b.est_m * 1e3))
        .collect();
    let truth = tr
        .since(since)
        .filter(|b| b.truth_m.is_finite())
        .map(|b| (rel(b.t_ns), b.truth_m * 1e3))
        .collect();
    let w = tr.window(since);
    let l = mon.tip_latency();
    TipPane {
        window_s,
        est,
        truth,
        last_mm: tr.last().map(|b| b.est_m * 1e3),
        sigma_mm: tr.last().map(|b| b.sigma_m * 1e3),
        peak_mm: w.peak_m * 1e3,
        rms_mm: w.rms_m * 1e3,
        estimates: mon.tip_estimates,
        lat_p50_ns: l.p50_ns,
        lat_p99_ns: l.p99_ns,
        nrmse_pct: (mon.tip_accuracy.matched > 0).then_some(mon.tip_accuracy.nrmse_pct),
    }
}

/// The panes the focus moves between.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pane {
    /// Processes.
    Procs,
    /// Tip chart.
    Tip,
    /// Bolts.
    Bolts,
    /// Log lines.
    Log,
}

impl Pane {
    fn next(self) -> Pane {
        match self {
            Pane::Procs => Pane::Tip,
            Pane::Tip => Pane::Bolts,
            Pane::Bolts => Pane::Log,
            Pane::Log => Pane::Procs,
        }
    }
    fn prev(self) -> Pane {
        self.next().next().next()
    }
}

/// Log lines kept in the pane.
pub const LOG_KEPT: usize = 2000;

/// The log pane: the newest lines and how far the person scrolled back (0: follow the end).
#[derive(Debug, Clone, Default)]
pub struct LogPane {
    /// Lines, oldest first: (display text, is an error-ish launcher or stderr line).
    pub lines: VecDeque<(String, bool)>,
    /// Lines scrolled back from the end.
    pub scroll: usize,
}

impl LogPane {
    /// Appends a line, dropping the oldest past [`LOG_KEPT`]; a scrolled view stays on its
    /// lines.
    pub fn push(&mut self, text: String, loud: bool) {
        if self.lines.len() == LOG_KEPT {
            self.lines.pop_front();
        }
        self.lines.push_back((text, loud));
        if self.scroll > 0 {
            self.scroll = (self.scroll + 1).min(self.lines.len().saturating_sub(1));
        }
    }

    /// The `rows` lines to show, oldest first.
    pub fn visible(&self, rows: usize) -> impl Iterator<Item = &(String, bool)> + '_ {
        let end = self.lines.len().saturating_sub(self.scroll);
        let start = end.saturating_sub(rows);
        self.lines.range(start..end)
    }

    fn scroll_by(&mut self, d: isize) {
        let max = self.lines.len().saturating_sub(1) as isize;
        self.scroll = (self.scroll as isize + d).clamp(0, max) as usize;
    }
}

/// A key the dashboard understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// q, Esc, Ctrl-C.
    Quit,
    /// p.
    Pause,
    /// Tab.
    Next,
    /// Shift-Tab.
    Prev,
    /// Up arrow: scrolls the log back a line when it has the focus, else moves the focus.
    Up,
    /// Down arrow.
    Down,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// End (follow the log again).
    End,
}

/// Everything the dashboard draws.
#[derive(Debug, Clone)]
pub struct Model {
    /// `hubwatch up` or `hubwatch top`, and the prefix.
    pub title: String,
    /// Seconds since the set started (as far as the viewer knows).
    pub uptime_s: f64,
    /// Processes.
    pub procs: Vec<ProcRow>,
    /// Tip.
    pub tip: TipPane,
    /// Bolts.
    pub bolts: Vec<BoltRow>,
    /// Log.
    pub log: LogPane,
    /// The pane with the focus.
    pub focus: Pane,
    /// Frozen: the panes keep their data until `p` again (the log still collects).
    pub paused: bool,
}

impl Model {
    /// An empty model.
    pub fn new(title: &str) -> Self {
        Model {
            title: title.to_string(),
            uptime_s: 0.0,
            procs: Vec::new(),
            tip: TipPane::default(),
            bolts: Vec::new(),
            log: LogPane::default(),
            focus: Pane::Procs,
            paused: false,
        }
    }

    /// Takes a key; returns whether the person asked to quit.
    pub fn on_key(&mut self, k: Key, page: usize) -> bool {
        match k {
            Key::Quit => return true,
            Key::Pause => self.paused = !self.paused,
            Key::Next => self.focus = self.focus.next(),
            Key::Prev => self.focus = self.focus.prev(),
            Key::Up if self.focus == Pane::Log => self.log.scroll_by(1),
            Key::Down if self.focus == Pane::Log => self.log.scroll_by(-1),
            Key::Up => self.focus = self.focus.prev(),
            Key::Down => self.focus = self.focus.next(),
            Key::PageUp => self.log.scroll_by(page.max(1) as isize),
            Key::PageDown => self.log.scroll_by(-(page.max(1) as isize)),
            Key::End => self.log.scroll = 0,
        }
        false
    }
}

#[cfg(test)]
#[path = "model_tests.rs"]
mod tests;
