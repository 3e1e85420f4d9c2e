//! `fleet watch` on a terminal: a ratatui screen of the [`FleetView`] — the hubs table (state,
//! worst light, open alarms, tip window peak, processes), the selected hub's bolts, and the
//! alarms as they arrive. ↑/↓ (or k/j) select a hub, q / Esc / Ctrl-C quit and give the
//! terminal back (also on a panic, through ratatui's hook). [`WatchScreen`] is the pure model;
//! [`draw`] draws it; [`render_text`] draws it into text for tests.

use std::collections::VecDeque;

use ratatui::Frame;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table};

use super::text::{event_line, state, worst_light};
use super::view::{Event, FleetView};

/// Alarm lines kept for the alarm pane.
pub const ALARM_LINES: usize = 200;

/// What the screen shows besides the view: the selection and the alarm log.
#[derive(Debug, Clone, Default)]
pub struct WatchScreen {
    /// The selected hub's row.
    pub selected: usize,
    /// Alarm lines, newest last.
    pub alarms: VecDeque<String>,
    /// The router(s) watched, for the title.
    pub title: String,
}

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchKey {
    /// Leave.
    Quit,
    /// The hub above.
    Up,
    /// The hub below.
    Down,
}

/// Maps a terminal key.
pub fn key_of(code: KeyCode, mods: KeyModifiers) -> Option<WatchKey> {
    Some(match code {
        KeyCode::Char('c') if mods.contains(KeyModifiers::CONTROL) => WatchKey::Quit,
        KeyCode::Char('q') | KeyCode::Esc => WatchKey::Quit,
        KeyCode::Up | KeyCode::Char('k') => WatchKey::Up,
        KeyCode::Down | KeyCode::Char('j') => WatchKey::Down,
        _ => return None,
    })
}

impl WatchScreen {
    /// A screen titled after `title`.
    pub fn new(title: &str) -> Self {
        WatchScreen {
            title: title.to_string(),
            ..Default::default()
        }
    }

    /// Notes an event (alarms go to the alarm pane).
    pub fn on_event(&mut self, v: &FleetView, ev: &Event) {
        if let Some(l) = event_line(v, ev, false) {
            if self.alarms.len() == ALARM_LINES {
                self.alarms.pop_front();
            }
            self.alarms.push_back(l);
        }
    }

    /// Applies a key; returns whether to quit.
    pub fn on_key(&mut self, k: WatchKey, hubs: usize) -> bool {
        match k {
            WatchKey::Quit => return true,
            WatchKey::Up => self.selected = self.selected.saturating_sub(1),
            WatchKey::Down => self.selected = (self.selected + 1).min(hubs.saturating_sub(1)),
        }
        false
    }
}

fn light_style(light: &str) -> Style {
    match light {
        "red" => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
        "yellow" => Style::default().fg(Color::Yellow),
        "green" => Style::default().fg(Color::Green),
        "invalid" => Style::default().fg(Color::Magenta),
        _ => Style::default(),
    }
}

fn state_style(s: &str) -> Style {
    match s {
        "gone" => Style::default().fg(Color::Red),
        "stale" => Style::default().fg(Color::Yellow),
        _ => Style::default().fg(Color::Green),
    }
}

/// Draws the screen for `v` at the receiver's `now_ns`.
pub fn draw(f: &mut Frame, s: &WatchScreen, v: &FleetView, now_ns: u64) {
    let area = f.area();
    let hubs_h = (v.hubs.len() as u16 + 3).min(area.height.saturating_sub(8).max(3));
    let [head, hubs_r, mid, foot] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(hubs_h),
        Constraint::Fill(1),
        Constraint::Length(1),
    ])
    .areas(area);
    let [bolts_r, alarms_r] =
        Layout::horizontal([Constraint::Length(40), Constraint::Fill(1)]).areas(mid);
    let alive = v.hubs.values().filter(|h| h.alive).count();
    f.render_widget(
        Paragraph::new(format!(
            "hubwatch fleet watch · {} · {} hubs, {alive} alive",
            s.title,
            v.hubs.len()
        )),
        head,
    );
    let sel = s.selected.min(v.hubs.len().saturating_sub(1));
    let rows = v.hubs.iter().enumerate().map(|(i, (name, h))| {
        let st = state(h, now_ns);
        let worst = worst_light(h);
        let peak = h.tip.map_or("-".into(), |t| format!("{:.3}", t.peak_m));
        let stale = h.processes.values().filter(|p| p.stale).count();
        let row = Row::new(vec![
            Cell::from(name.clone()),
            Cell::from(st).style(state_style(st)),
            Cell::from(worst).style(light_style(worst)),
            Cell::from(h.open_alarms.len().to_string()),
            Cell::from(peak),
            Cell::from(format!("{}/{stale}", h.processes.len())),
        ]);
        if i == sel {
            row.style(Style::default().add_modifier(Modifier::REVERSED))
        } else {
            row
        }
    });
    let widths = [
        Constraint::Fill(1),
        Constraint::Length(6),
        Constraint::Length(8),
        Constraint::Length(7),
        Constraint::Length(9),
        Constraint::Length(11),
    ];
    let header = Row::new(["hub", "state", "worst", "alarms", "peak m", "procs/stale"])
        .style(Style::default().add_modifier(Modifier::BOLD));
    f.render_widget(
        Table::new(rows, widths)
            .header(header)
            .block(Block::bordered().title(" hubs ")),
        hubs_r,
    );
    let chosen = v.hubs.iter().nth(sel);
    let bolt_rows: Vec<Row> = chosen
        .map(|(_, h)| {
            h.lights
                .iter()
                .map(|(b, l)| {
                    Row::new(vec![
                        Cell::from(format!("bolt {b}")),
                        Cell::from(l.light).style(light_style(l.light)),
                        Cell::from(format!("{:.0} ft·lbf", l.torque_ftlb)),
                    ])
                })
                .collect()
        })
        .unwrap_or_default();
    let title = chosen.map_or(" bolts ".to_string(), |(n, _)| format!(" bolts of {n} "));
    f.render_widget(
        Table::new(
            bolt_rows,
            [
                Constraint::Length(8),
                Constraint::Length(8),
                Constraint::Fill(1),
            ],
        )
        .block(Block::bordered().title(title)),
        bolts_r,
    );
    let room = alarms_r.height.saturating_sub(2) as usize;
    let lines: Vec<Line> = s
        .alarms
        .iter()
        .rev()
        .take(room)
        .map(|l| Line::from(l.as_str()))
        .collect();
    f.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" alarms (newest first) ")),
        alarms_r,
    );
    f.render_widget(Paragraph::new("q quit · ↑/↓ select a hub"), foot);
}

/// Draws into a `w`×`h` text screen (no colours).
pub fn render_text(s: &WatchScreen, v: &FleetView, now_ns: u64, w: u16, h: u16) -> String {
    let Ok(mut t) = Terminal::new(TestBackend::new(w, h));
    if t.draw(|f| draw(f, s, v, now_ns)).is_err() {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{Alarm, BoltStatus, alarm_kind, bolt_status};
    use crate::fleet::wire::to_vec;

    #[test]
    fn the_screen_shows_hubs_the_selected_bolts_and_alarms() {
        let mut v = FleetView::new();
        let mut s = WatchScreen::new("tcp/x:1");
        for (hub, light) in [("a", bolt_status::GREEN), ("b", bolt_status::RED)] {
            v.on_alive(&format!("hubwatch/s/{hub}"), true, 10);
            let b = BoltStatus {
                bolt_id: 7,
                status: light,
                torque_ftlb: 123.0,
                ..Default::default()
            };
            v.on_sample(&format!("hubwatch/s/{hub}/bolts/7"), &to_vec(&b), 10)
                .expect("bolt");
        }
        let a = Alarm {
            seq: 3,
            kind: alarm_kind::LIGHT,
            subject: 7,
            value: bolt_status::RED,
            ..Default::default()
        };
        let ev = v
            .on_sample("hubwatch/s/b/alarms", &to_vec(&a), 11)
            .expect("alarm");
        s.on_event(&v, &ev);
        assert!(!s.on_key(WatchKey::Down, v.hubs.len()));
        assert!(!s.on_key(WatchKey::Down, v.hubs.len()));
        assert_eq!(s.selected, 1, "the selection stops at the last hub");
        let t = render_text(&s, &v, 11, 100, 20);
        assert!(t.contains("2 hubs, 2 alive"), "{t}");
        let b_row = t.lines().find(|l| l.contains("s/b")).expect("row of s/b");
        assert!(b_row.contains("alive") && b_row.contains("red"), "{b_row}");
        assert!(t.contains("bolts of s/b"), "{t}");
        assert!(t.contains("bolt 7") && t.contains("123 ft·lbf"), "{t}");
        assert!(t.contains("alarm s/b #3 light subject 7 value 3"), "{t}");
        assert!(s.on_key(WatchKey::Quit, 2));
    }
}
