//! `fleet watch`: the fleet live. On a terminal (and without `--json`), the ratatui screen of
//! [`super::tui`], redrawn at most 10 times a second; otherwise plain lines — alarms and
//! liveliness changes as they come, the hubs table (or the view as JSON) every `every_s`.
//! Both stop on q (screen), SIGINT/SIGTERM or after `duration_s`.

use std::collections::BTreeMap;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ratatui::crossterm::event::{self, Event as TermEvent, KeyEventKind};

use super::client::Fleet;
use super::text::{alive_line, event_line, hubs_table};
use super::tui::{WatchScreen, draw, key_of};
use crate::latency::now_ns;

/// How to watch.
#[derive(Debug, Clone)]
pub struct WatchOptions {
    /// JSON lines instead of text.
    pub json: bool,
    /// Print the hubs this often (plain lines), s.
    pub every_s: f64,
    /// Stop after this long, s.
    pub duration_s: Option<f64>,
    /// Use the terminal screen.
    pub screen: bool,
    /// The title (the router watched).
    pub title: String,
}

/// The screen's shortest time between redraws.
const REDRAW: Duration = Duration::from_millis(100);

/// Watches until `stop`, the duration, or (screen) q.
///
/// # Errors
/// The terminal or `out` failing.
pub fn watch(
    f: &mut Fleet,
    o: &WatchOptions,
    stop: &AtomicBool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let end = o
        .duration_s
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    let going = || !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e);
    if o.screen {
        screen(f, o, going)
    } else {
        plain(f, o, going, out)
    }
}

fn plain(
    f: &mut Fleet,
    o: &WatchOptions,
    going: impl Fn() -> bool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let mut alive: BTreeMap<String, bool> = BTreeMap::new();
    while going() {
        let until = Instant::now() + Duration::from_secs_f64(o.every_s);
        let mut lines = Vec::new();
        f.pump(until, |v, ev| {
            lines.extend(event_line(v, ev, o.json));
            for (k, h) in &v.hubs {
                if alive.insert(k.clone(), h.alive) != Some(h.alive) {
                    lines.push(alive_line(k, h.alive, o.json));
                }
            }
        });
        for l in lines {
            writeln!(out, "{l}")?;
        }
        if o.json {
            let j = serde_json::json!({"event": "view", "view": &f.view});
            writeln!(out, "{j}")?;
        } else {
            write!(out, "{}", hubs_table(&f.view, now_ns()))?;
        }
        out.flush()?;
    }
    Ok(())
}

fn screen(f: &mut Fleet, o: &WatchOptions, going: impl Fn() -> bool) -> anyhow::Result<()> {
    let mut term = ratatui::try_init()
        .map_err(|e| anyhow::anyhow!("fleet watch: the terminal refused raw mode: {e}"))?;
    let mut s = WatchScreen::new(&o.title);
    let r = (|| -> anyhow::Result<()> {
        while going() {
            f.pump(Instant::now() + REDRAW, |v, ev| s.on_event(v, ev));
            while event::poll(Duration::ZERO)? {
                if let TermEvent::Key(k) = event::read()?
                    && k.kind != KeyEventKind::Release
                    && let Some(key) = key_of(k.code, k.modifiers)
                    && s.on_key(key, f.view.hubs.len())
                {
                    return Ok(());
                }
            }
            let now = now_ns();
            term.draw(|fr| draw(fr, &s, &f.view, now))?;
        }
        Ok(())
    })();
    ratatui::restore();
    r
}
