//! Progress bars with an ETA for the commands that run for more than ~10 s (the full `bench`,
//! `bench --live`, `eval tip --seeds`, `eval bolts`, long `simulate tip`, `fleet simulate
//! --duration`), drawn on stderr only when stderr is a terminal, never in CI (`CI` set), never
//! when the command writes JSON to stdout. The report lines a command prints while a bar is up
//! go through [`Bar::writer`], which hides the bar while a whole line is written.

use std::io::{IsTerminal, Write};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Whether a bar may be drawn: stderr is a terminal and this is not a CI run.
pub fn wanted() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("CI").is_none()
}

/// A progress bar, or nothing when [`wanted`] says no (every method is then a no-op).
pub struct Bar {
    bar: Option<ProgressBar>,
}

impl Bar {
    /// A bar of `total` steps (any unit: cases, samples, weighted seconds) titled `what`,
    /// shown only when `enabled` and [`wanted`].
    pub fn new(total: u64, what: &str, enabled: bool) -> Bar {
        if !(enabled && wanted()) || total == 0 {
            return Bar { bar: None };
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template(
            "{prefix} [{bar:30}] {percent:>3}% {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
        )
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        bar.set_prefix(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(500));
        Bar { bar: Some(bar) }
    }

    /// A bar that is never shown.
    pub fn hidden() -> Bar {
        Bar { bar: None }
    }

    /// Whether the bar is drawn.
    pub fn shown(&self) -> bool {
        self.bar.is_some()
    }

    /// Moves to step `pos` of the total, saying what runs now.
    pub fn set(&self, pos: u64, msg: &str) {
        if let Some(b) = &self.bar {
            b.set_position(pos);
            b.set_message(msg.to_string());
        }
    }

    /// Moves to step `pos`, keeping the message.
    pub fn set_position(&self, pos: u64) {
        if let Some(b) = &self.bar {
            b.set_position(pos);
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    /// `out` wrapped so that each complete line is written with the bar hidden.
    pub fn writer<'a>(&'a self, out: &'a mut dyn Write) -> LineWriter<'a> {
        LineWriter {
            bar: self.bar.as_ref(),
            out,
            pending: Vec::new(),
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.finish();
    }
}

/// A bar that follows the wall clock through a run of known length (`--duration`), moved by
/// its own thread; stopped and cleared on drop.
pub struct TimedBar {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl TimedBar {
    /// A bar over `total_s` seconds titled `what` (hidden as [`Bar::new`] decides).
    pub fn new(total_s: f64, what: &str, enabled: bool) -> TimedBar {
        use std::sync::atomic::{AtomicBool, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let bar = Bar::new((total_s * 10.0).ceil() as u64, what, enabled);
        if !bar.shown() {
            return TimedBar { stop, thread: None };
        }
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let t0 = std::time::Instant::now();
            while !flag.load(Ordering::Relaxed) {
                bar.set_position((t0.elapsed().as_secs_f64() * 10.0) as u64);
                std::thread::sleep(Duration::from_millis(200));
            }
            bar.finish();
        });
        TimedBar {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for TimedBar {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A writer that passes whole lines to its inner writer while the bar is hidden.
pub struct LineWriter<'a> {
    bar: Option<&'a ProgressBar>,
    out: &'a mut dyn Write,
    pending: Vec<u8>,
}

impl LineWriter<'_> {
    fn emit(&mut self, upto: usize) -> std::io::Result<()> {
        let line: Vec<u8> = self.pending.drain(..upto).collect();
        let out = &mut *self.out;
        match self.bar {
            Some(b) => b.suspend(|| out.write_all(&line).and_then(|()| out.flush())),
            None => out.write_all(&line),
        }
    }
}

impl Write for LineWriter<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.bar.is_none() {
            return self.out.write(buf);
        }
        self.pending.extend_from_slice(buf);
        if let Some(i) = self.pending.iter().rposition(|&c| c == b'\n') {
            self.emit(i + 1)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if !self.pending.is_empty() {
            let n = self.pending.len();
            self.emit(n)?;
        }
        self.out.flush()
    }
}

impl Drop for LineWriter<'_> {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hidden_bar_passes_output_through_unchanged() {
        let bar = Bar::hidden();
        assert!(!bar.shown());
        let mut buf = Vec::new();
        {
            let mut w = bar.writer(&mut buf);
            write!(w, "a").unwrap();
            writeln!(w, "b").unwrap();
            write!(w, "tail").unwrap();
        }
        bar.set(3, "x");
        bar.finish();
        assert_eq!(String::from_utf8(buf).unwrap(), "ab\ntail");
    }

    #[test]
    fn no_bar_when_stderr_is_not_a_terminal() {
        // The test harness captures stderr (a pipe or file), like CI logs.
        if !std::io::stderr().is_terminal() {
            assert!(!Bar::new(10, "t", true).shown());
        }
        assert!(!Bar::new(10, "t", false).shown());
    }
}
