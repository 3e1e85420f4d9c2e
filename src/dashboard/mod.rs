//! The terminal dashboard of `hubwatch up` (on a terminal) and `hubwatch top` (attached to a
//! running set): a pure view model ([`model`]) drawn with ratatui ([`render`]), redrawn at
//! most 10 times a second and whenever the terminal is resized, with keys q (quit), p (pause),
//! tab and arrows (focus, log scrolling). [`Dashboard`] is the launcher's
//! [`Live`](crate::supervise::live::Live) view; [`top`] runs the same view from outside.
//!
//! Floor: above `supervise` (it reads the launcher's state and the monitor), below `cli`.

pub mod model;
pub mod render;
pub mod top;

use std::io::{Stdout, Write};
use std::time::{Duration, Instant};

use ratatui::Terminal;
use ratatui::backend::{CrosstermBackend, TestBackend};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};

use crate::config::Config;
use crate::supervise::live::{Control, Live, Tick};
use crate::supervise::logs::{LogLine, Stream};
use model::{Key, Model};

/// The shortest time between two redraws (≤ 10 Hz).
pub const REDRAW: Duration = Duration::from_millis(100);

/// The tip chart's window, s.
pub const TIP_WINDOW_S: f64 = 10.0;

/// What the panes need from the configuration.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The bolts to show (shown as "no data" until they report).
    pub bolt_ids: Vec<u32>,
}

impl Setup {
    /// From the configuration: the hub's bolts (their staleness window is the monitor's,
    /// `supervise::fresh`).
    pub fn from_config(cfg: &Config) -> Self {
        Setup {
            bolt_ids: cfg.hub.bolt_ids.clone(),
        }
    }
}

/// The text of a log line in the pane: `15:01:16.123 process text`.
pub fn log_text(l: &LogLine) -> String {
    let clock = l.stamp.get(11..23).unwrap_or(&l.stamp);
    format!("{clock} {:<11} {}", l.process, l.text)
}

/// Maps a terminal key to the dashboard's.
pub fn key_of(code: KeyCode, mods: KeyModifiers) -> Option<Key> {
    Some(match code {
        KeyCode::Char('c') if mods.contains(KeyModifiers::CONTROL) => Key::Quit,
        KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
        KeyCode::Char('p') | KeyCode::Char(' ') => Key::Pause,
        KeyCode::Tab | KeyCode::Right => Key::Next,
        KeyCode::BackTab | KeyCode::Left => Key::Prev,
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::End => Key::End,
        _ => return None,
    })
}

/// The terminal in raw mode on the alternate screen; given back on drop (also on a panic,
/// through ratatui's hook).
pub struct Screen {
    term: Option<Terminal<CrosstermBackend<Stdout>>>,
    last: Option<Instant>,
    dirty: bool,
}

impl Screen {
    /// Takes the terminal.
    ///
    /// # Errors
    /// Standard output is not a terminal that raw mode works on.
    pub fn open() -> std::io::Result<Self> {
        Ok(Screen {
            term: Some(ratatui::try_init()?),
            last: None,
            dirty: true,
        })
    }

    /// Reads the keys that are waiting (never blocks); passes them to `m`. Returns whether
    /// the person asked to quit.
    pub fn keys(&mut self, m: &mut Model) -> bool {
        let page = self
            .term
            .as_ref()
            .and_then(|t| t.size().ok())
            .map_or(10, |s| s.height as usize / 3);
        while event::poll(Duration::ZERO).unwrap_or(false) {
            match event::read() {
                Ok(Event::Key(k)) if k.kind != KeyEventKind::Release => {
                    if let Some(key) = key_of(k.code, k.modifiers) {
                        self.dirty = true;
                        if m.on_key(key, page) {
                            return true;
                        }
                    }
                }
                Ok(Event::Resize(..)) => self.dirty = true,
                Ok(_) => {}
                Err(_) => return false,
            }
        }
        false
    }

    /// Whether a redraw is due: after a key or a resize, or [`REDRAW`] after the last one.
    pub fn due(&self) -> bool {
        self.dirty || self.last.is_none_or(|t| t.elapsed() >= REDRAW)
    }

    /// Draws `m`.
    ///
    /// # Errors
    /// The terminal went away.
    pub fn draw(&mut self, m: &Model) -> std::io::Result<()> {
        if let Some(t) = self.term.as_mut() {
            t.draw(|f| render::draw(f, m))?;
        }
        self.last = Some(Instant::now());
        self.dirty = false;
        Ok(())
    }

    /// Gives the terminal back.
    pub fn close(&mut self) {
        if self.term.take().is_some() {
            ratatui::restore();
        }
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        self.close();
    }
}

/// Renders `m` into a text screen of `w`×`h` cells (no colours): `top --once` and the
/// README's capture.
pub fn render_text(m: &Model, w: u16, h: u16) -> String {
    let mut t = match Terminal::new(TestBackend::new(w, h)) {
        Ok(t) => t,
        Err(_) => return String::new(),
    };
    if t.draw(|f| render::draw(f, m)).is_err() {
        return String::new();
    }
    let buf = t.backend().buffer();
    let mut o = String::new();
    for y in 0..h {
        let mut line = String::new();
        for x in 0..w {
            line.push_str(buf[(x, y)].symbol());
        }
        o.push_str(line.trim_end());
        o.push('\n');
    }
    o
}

/// The launcher's terminal view.
pub struct Dashboard {
    screen: Screen,
    model: Model,
    setup: Setup,
}

impl Dashboard {
    /// Takes the terminal for the set on `prefix`.
    ///
    /// # Errors
    /// As [`Screen::open`].
    pub fn open(prefix: &str, setup: Setup) -> std::io::Result<Self> {
        Ok(Dashboard {
            screen: Screen::open()?,
            model: Model::new(&format!("hubwatch up · prefix {prefix}")),
            setup,
        })
    }
}

impl Live for Dashboard {
    fn line(&mut self, l: &LogLine, _out: &mut dyn Write) -> anyhow::Result<()> {
        self.model
            .log
            .push(log_text(l), l.stream == Stream::Launcher);
        Ok(())
    }

    fn tick(&mut self, t: &Tick<'_>, _out: &mut dyn Write) -> anyhow::Result<Control> {
        if self.screen.keys(&mut self.model) {
            return Ok(Control::Quit);
        }
        if !self.screen.due() {
            return Ok(Control::Continue);
        }
        if !self.model.paused {
            let m = &mut self.model;
            m.uptime_s = t.uptime_s;
            m.procs = model::rows_from_launcher(t.procs, t.mon, t.cpu, t.now_ns);
            m.tip = model::tip_pane(t.mon, TIP_WINDOW_S, t.now_ns);
            m.bolts = model::bolt_rows(t.mon, &self.setup.bolt_ids, t.now_ns);
        }
        self.screen.draw(&self.model)?;
        Ok(Control::Continue)
    }

    fn finish(&mut self) {
        self.screen.close();
    }
}

#[cfg(test)]
mod tests {
    use super::model::*;
    use super::*;
    use crate::contract::bolt_status;
    use crate::supervise::monitor::{BoltView, Monitor};

    fn sample_model() -> Model {
        let mut mon = Monitor::empty();
        let now = 50_000_000_000u64;
        let v = BoltView {
            last: crate::contract::BoltStatus {
                bolt_id: 4,
                status: bolt_status::RED,
                t_est_ns: now - 200_000_000,
                torque_ftlb: 2.5,
                ..Default::default()
            },
            readings: 9,
            seen_ns: Some(now - 200_000_000),
            ..Default::default()
        };
        mon.fresh.bolt_stale_ns = 1_000_000_000;
        mon.bolts_view.insert(4, v);
        for k in 0..1000u64 {
            mon.tip_trace.push(
                now - 10_000_000_000 + k * 10_000_000,
                (k as f64 * 0.1).sin() * 1e-3,
                f64::NAN,
                1e-5,
            );
        }
        let mut m = Model::new("hubwatch up · prefix x_");
        m.bolts = bolt_rows(&mon, &[1, 4], now);
        m.tip = tip_pane(&mon, 10.0, now);
        m.procs = vec![ProcRow {
            name: "classifier".into(),
            state: "failed",
            pid: None,
            restarts: 5,
            rx_hz: 0.0,
            tx_hz: 0.0,
            received: 0,
            published: 0,
            drops: 0,
            invalid: 0,
            lat_kind: "sweep→st",
            p50_ns: None,
            p99_ns: None,
            p99_total_ns: None,
            cpu_pct: None,
        }];
        m.log.push(
            "15:01:16.123 classifier  classifier: bolt 4 yellow → red".into(),
            false,
        );
        m
    }

    /// Both sizes show every pane's key facts: bolt 4 red with its cue, bolt 1 "no data",
    /// the failed process, the log line, the keys.
    #[test]
    fn the_dashboard_renders_at_160x50_and_80x24() {
        let m = sample_model();
        for (w, h) in [(160u16, 50u16), (80, 24)] {
            let text = render_text(&m, w, h);
            assert_eq!(text.lines().count(), h as usize);
            assert!(text.lines().all(|l| l.chars().count() <= w as usize));
            for want in [
                "classifier",
                "failed",
                "RED",
                "no data",
                "bolt 4 yellow → red",
                "q quit",
            ] {
                assert!(text.contains(want), "{w}x{h} lacks {want}:\n{text}");
            }
            assert!(!text.contains("GREEN"), "{text}");
        }
    }
}
