//! Child output capture: each child's stdout and stderr are read line by line on a thread of
//! their own, stamped with the wall clock, appended to the run's log file of that process
//! (`<process>.log`, see [`super::logdir`]) and passed to the launcher's live view through a
//! bounded channel. The file gets every line; the view may miss lines when it falls behind
//! (the channel is full), never the reverse.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};

/// A line longer than this is cut into pieces of this many bytes (bounded memory per child).
pub const MAX_LINE: usize = 4096;

/// Lines the view can fall behind before it misses some.
const CHANNEL: usize = 4096;

/// Which stream a line came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The child's standard output.
    Stdout,
    /// The child's standard error.
    Stderr,
    /// The launcher's own messages about the set.
    Launcher,
}

impl Stream {
    /// The tag written in log files: `out`, `err`, `up`.
    pub fn tag(self) -> &'static str {
        match self {
            Stream::Stdout => "out",
            Stream::Stderr => "err",
            Stream::Launcher => "up",
        }
    }
}

/// One stamped line of output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// Wall-clock time it was read, RFC 3339 UTC with milliseconds.
    pub stamp: String,
    /// The process it came from (`launcher` for the launcher's own lines).
    pub process: String,
    /// Its stream.
    pub stream: Stream,
    /// The text, without the line end (invalid UTF-8 replaced).
    pub text: String,
}

impl LogLine {
    /// A line stamped now.
    pub fn now(process: &str, stream: Stream, text: &str) -> Self {
        LogLine {
            stamp: humantime::format_rfc3339_millis(SystemTime::now()).to_string(),
            process: process.to_string(),
            stream,
            text: text.to_string(),
        }
    }

    /// The line as written in a log file: `<stamp> <tag> <text>`.
    pub fn file_line(&self) -> String {
        format!("{} {} {}", self.stamp, self.stream.tag(), self.text)
    }
}

/// Reads `r` to its end in lines of at most [`MAX_LINE`] bytes, calling `each` on every line
/// (without its line end). Returns at end of file or on a read error.
pub fn read_lines<R: Read>(r: R, mut each: impl FnMut(&str)) {
    let mut r = BufReader::new(r);
    let mut buf = Vec::with_capacity(256);
    loop {
        buf.clear();
        match (&mut r).take(MAX_LINE as u64).read_until(b'\n', &mut buf) {
            Ok(0) | Err(_) => return,
            Ok(_) => {
                while matches!(buf.last(), Some(b'\n' | b'\r')) {
                    buf.pop();
                }
                each(&String::from_utf8_lossy(&buf));
            }
        }
    }
}

/// Where the lines of one run go: the run's log directory (if any) and the view's channel.
pub struct LogSink {
    dir: Option<PathBuf>,
    tx: Sender<LogLine>,
    rx: Receiver<LogLine>,
    files: Mutex<Vec<(String, Arc<Mutex<File>>)>>,
    /// The last stderr line of each process, for the summary.
    last_err: Arc<Mutex<Vec<(String, String)>>>,
}

impl LogSink {
    /// A sink writing files into `dir` (none: only the view gets the lines).
    pub fn new(dir: Option<&Path>) -> Self {
        let (tx, rx) = bounded(CHANNEL);
        LogSink {
            dir: dir.map(Path::to_path_buf),
            tx,
            rx,
            files: Mutex::new(Vec::new()),
            last_err: Arc::new(Mutex::new(Vec::new())),
        }
    }

    /// The log directory of the run, if files are written.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// The file of `process`, opened for appending on first use.
    fn file(&self, process: &str) -> Option<Arc<Mutex<File>>> {
        let dir = self.dir.as_ref()?;
        let mut files = self.files.lock().ok()?;
        if let Some((_, f)) = files.iter().find(|(n, _)| n == process) {
            return Some(f.clone());
        }
        let path = dir.join(format!("{process}.log"));
        let f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .ok()?;
        let f = Arc::new(Mutex::new(f));
        files.push((process.to_string(), f.clone()));
        Some(f)
    }

    /// Records one line: to its file, to the last-stderr table, and to the view.
    fn emit(
        line: LogLine,
        file: Option<&Mutex<File>>,
        tx: &Sender<LogLine>,
        last: &Mutex<Vec<(String, String)>>,
    ) {
        if let Some(f) = file
            && let Ok(mut f) = f.lock()
        {
            // A full disk must not stop the set; the view still shows the line.
            let _ = writeln!(f, "{}", line.file_line());
        }
        if line.stream == Stream::Stderr
            && let Ok(mut last) = last.lock()
        {
            match last.iter_mut().find(|(n, _)| *n == line.process) {
                Some((_, t)) => t.clone_from(&line.text),
                None => last.push((line.process.clone(), line.text.clone())),
            }
        }
        if let Err(TrySendError::Full(_)) = tx.try_send(line) {
            // The view is behind; the file has the line.
        }
    }

    /// Writes a launcher line (`process` is `launcher`, or the process it concerns).
    pub fn say(&self, process: &str, text: &str) {
        let f = self.file(process);
        Self::emit(
            LogLine::now(process, Stream::Launcher, text),
            f.as_deref(),
            &self.tx,
            &self.last_err,
        );
    }

    /// Starts the reader threads of a just-spawned child whose stdout and stderr are piped.
    pub fn capture(&self, process: &str, child: &mut std::process::Child) {
        let file = self.file(process);
        let streams: [(Option<Box<dyn Read + Send>>, Stream); 2] = [
            (
                child
                    .stdout
                    .take()
                    .map(|s| Box::new(s) as Box<dyn Read + Send>),
                Stream::Stdout,
            ),
            (
                child
                    .stderr
                    .take()
                    .map(|s| Box::new(s) as Box<dyn Read + Send>),
                Stream::Stderr,
            ),
        ];
        for (r, stream) in streams {
            let Some(r) = r else { continue };
            let (file, tx, last) = (file.clone(), self.tx.clone(), self.last_err.clone());
            let name = process.to_string();
            // Detached: the thread ends when the child's end of the pipe closes.
            let _ = std::thread::Builder::new()
                .name(format!("log-{name}"))
                .spawn(move || {
                    read_lines(r, |text| {
                        let line = LogLine::now(&name, stream, text);
                        Self::emit(line, file.as_deref(), &tx, &last);
                    });
                });
        }
    }

    /// The lines that arrived since the last call, oldest first.
    pub fn drain(&self) -> impl Iterator<Item = LogLine> + '_ {
        self.rx.try_iter()
    }

    /// The last stderr line `process` wrote, if any.
    pub fn last_stderr(&self, process: &str) -> Option<String> {
        let last = self.last_err.lock().ok()?;
        last.iter()
            .find(|(n, _)| n == process)
            .map(|(_, t)| t.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_split_at_line_ends_and_cut_at_the_limit() {
        let long = "x".repeat(MAX_LINE + 10);
        let input = format!("one\r\ntwo\n{long}\nlast");
        let mut got = Vec::new();
        read_lines(input.as_bytes(), |l| got.push(l.to_string()));
        assert_eq!(
            got.len(),
            5,
            "{:?}",
            got.iter().map(String::len).collect::<Vec<_>>()
        );
        assert_eq!((got[0].as_str(), got[1].as_str()), ("one", "two"));
        assert_eq!(got[2].len(), MAX_LINE);
        assert_eq!(got[3], "x".repeat(10));
        assert_eq!(got[4], "last");
    }

    #[test]
    fn a_child_s_output_reaches_its_file_the_view_and_the_last_stderr_line() {
        let dir = tempfile::tempdir().unwrap();
        let sink = LogSink::new(Some(dir.path()));
        let mut child = std::process::Command::new("sh")
            .args(["-c", "echo hello; echo oops >&2; echo fatal: gone >&2"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        sink.capture("p", &mut child);
        child.wait().unwrap();
        let mut seen = Vec::new();
        let t0 = std::time::Instant::now();
        while seen.len() < 3 && t0.elapsed().as_secs() < 10 {
            seen.extend(sink.drain());
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let texts: Vec<_> = seen.iter().map(|l| (l.stream, l.text.as_str())).collect();
        assert!(texts.contains(&(Stream::Stdout, "hello")), "{texts:?}");
        assert!(
            texts.contains(&(Stream::Stderr, "fatal: gone")),
            "{texts:?}"
        );
        assert_eq!(sink.last_stderr("p").as_deref(), Some("fatal: gone"));
        let file = std::fs::read_to_string(dir.path().join("p.log")).unwrap();
        assert_eq!(file.lines().count(), 3, "{file}");
        // `<stamp> <tag> <text>`, the stamp RFC 3339 UTC with milliseconds.
        let l = file.lines().find(|l| l.ends_with("err oops")).expect(&file);
        let stamp = l.split(' ').next().unwrap();
        assert!(
            humantime::parse_rfc3339(stamp).is_ok() && stamp.len() == 24,
            "{l}"
        );
    }
}
