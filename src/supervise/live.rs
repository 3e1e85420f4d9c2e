//! What `hubwatch up` shows while the set runs, behind one trait: [`Live`]. The launcher hands
//! it every log line (its own and the children's) and, on each pass of its loop, the state of
//! the set. [`Plain`] appends the text status block and the lines (a log, the journal,
//! `--plain`); the terminal dashboard (`crate::dashboard`) is the other implementation, passed
//! in by the CLI.

use std::io::Write;

use super::child::Supervised;
use super::cpu::CpuMeter;
use super::logs::{LogLine, Stream};
use super::monitor::Monitor;
use super::view;

/// The state of the set at one pass of the launcher's loop.
pub struct Tick<'a> {
    /// The supervised processes.
    pub procs: &'a [Supervised],
    /// What the launcher's subscriptions saw.
    pub mon: &'a Monitor,
    /// CPU shares of the running children.
    pub cpu: &'a CpuMeter,
    /// Seconds since the set started.
    pub uptime_s: f64,
    /// The set's prefix.
    pub prefix: &'a str,
    /// Now, CLOCK_MONOTONIC ns.
    pub now_ns: u64,
}

/// What the view asks of the launcher after a pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// The person asked to stop the set (`q`).
    Quit,
}

/// A live view of the running set.
pub trait Live {
    /// One log line; `out` is the launcher's output stream.
    ///
    /// # Errors
    /// Writing failed.
    fn line(&mut self, line: &LogLine, out: &mut dyn Write) -> anyhow::Result<()>;

    /// One pass of the launcher's loop (about every 10 ms); the view decides when to draw.
    ///
    /// # Errors
    /// Writing or drawing failed.
    fn tick(&mut self, t: &Tick<'_>, out: &mut dyn Write) -> anyhow::Result<Control>;

    /// The set is stopping: give the terminal back before the summary is printed.
    fn finish(&mut self) {}
}

/// The text view: a status block every `period_s`, appended (or redrawn in place when `tty`),
/// the launcher's lines on `out` as they are, the children's on stderr as `[process] text`.
pub struct Plain {
    period_ns: u64,
    next_ns: Option<u64>,
    tty: bool,
    drawn_lines: usize,
}

impl Plain {
    /// A text view drawing every `period_s` seconds.
    pub fn new(period_s: f64, tty: bool) -> Self {
        Plain {
            period_ns: (period_s.max(0.01) * 1e9) as u64,
            next_ns: None,
            tty,
            drawn_lines: 0,
        }
    }
}

impl Live for Plain {
    fn line(&mut self, l: &LogLine, out: &mut dyn Write) -> anyhow::Result<()> {
        match l.stream {
            Stream::Launcher => {
                writeln!(out, "{}", l.text)?;
                self.drawn_lines = 0;
            }
            // Best effort: the children's lines are in their log files in any case.
            _ => {
                let _ = writeln!(std::io::stderr(), "[{}] {}", l.process, l.text);
            }
        }
        Ok(())
    }

    fn tick(&mut self, t: &Tick<'_>, out: &mut dyn Write) -> anyhow::Result<Control> {
        let next = *self.next_ns.get_or_insert(t.now_ns + self.period_ns);
        if t.now_ns < next {
            return Ok(Control::Continue);
        }
        self.next_ns = Some(next + self.period_ns);
        let text = view::status_text(t.procs, t.mon, t.uptime_s, t.prefix, t.now_ns);
        if self.tty && self.drawn_lines > 0 {
            write!(out, "\x1b[{}F\x1b[J", self.drawn_lines)?;
        }
        self.drawn_lines = text.lines().count();
        write!(out, "{text}")?;
        if !self.tty {
            writeln!(out)?;
        }
        out.flush()?;
        Ok(Control::Continue)
    }
}
