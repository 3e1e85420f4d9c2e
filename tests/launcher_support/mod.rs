//! Helpers for the launcher's own integration tests (`unattended.rs`, `launcher_faults.rs`):
//! a unique prefix whose shared memory is removed on drop, a private runtime directory per
//! test, a `hubwatch up` child that is always stopped (its whole process group), and checks
//! that nothing of a set is left. Kept apart from `tests/common` so either can change alone.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use std::os::unix::process::CommandExt;

use hubwatch::transport::cleanup;

static N: AtomicU32 = AtomicU32::new(0);

/// Generous limit for any one event in these tests (the machine is shared and slow).
pub const EVENT: Duration = Duration::from_secs(60);

/// A set config that spares the CPU: 1 kHz, every process blocking.
pub const LIGHT: &str = r#"
[stream]
accel_rate_hz = 1000.0
[process.estimator]
command = "hubwatch-estimator"
after = ["sensor-sim"]
provides = ["hubwatch/tip"]
wait = "block"
"#;

/// A short unique prefix (ending in `_`); on drop, everything it left is removed.
pub struct TestPrefix {
    pub prefix: String,
}

impl TestPrefix {
    pub fn new() -> Self {
        Self::with_tail("")
    }

    /// A unique prefix with `tail` appended (which must keep it valid).
    pub fn with_tail(tail: &str) -> Self {
        let prefix = format!(
            "u{}_{}_{}_{tail}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed),
            hubwatch::latency::now_ns() % 100_000
        );
        TestPrefix { prefix }
    }

    /// Files of this prefix left in /dev/shm or under the iceoryx2 root, by iceoryx2's exact
    /// naming (what `hubwatch clean` would remove).
    pub fn leftovers(&self) -> Vec<String> {
        let root = cleanup::root_path(&self.prefix).unwrap_or_default();
        cleanup::leftover_files(&self.prefix, &root)
    }

    /// Every path in /dev/shm and under the iceoryx2 root (recursively) whose name merely
    /// starts with the prefix: an independent, cruder check than [`TestPrefix::leftovers`].
    pub fn starts_with_anywhere(&self) -> Vec<String> {
        let root = cleanup::root_path(&self.prefix).unwrap_or_default();
        let mut out = Vec::new();
        scan(Path::new("/dev/shm"), &self.prefix, &mut out);
        scan(Path::new(&root), &self.prefix, &mut out);
        out.sort();
        out
    }
}

fn scan(dir: &Path, prefix: &str, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if e.file_name().to_string_lossy().starts_with(prefix) {
            out.push(p.display().to_string());
        }
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            scan(&p, prefix, out);
        }
    }
}

impl Drop for TestPrefix {
    fn drop(&mut self) {
        let _ = cleanup::clean_prefix(&self.prefix);
        for f in self.leftovers() {
            let _ = std::fs::remove_file(&f).or_else(|_| std::fs::remove_dir_all(&f));
        }
    }
}

/// A scratch directory for one test, used as `XDG_RUNTIME_DIR` (so the launcher's runtime
/// directory is `<dir>/hubwatch`) and for config files; removed on drop.
pub struct Scratch {
    pub dir: tempfile::TempDir,
}

impl Scratch {
    pub fn new() -> Self {
        Scratch {
            dir: tempfile::Builder::new()
                .prefix("hubwatch-launcher-test")
                .tempdir()
                .expect("scratch dir"),
        }
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// The launcher's runtime directory under this scratch directory.
    pub fn runtime(&self) -> PathBuf {
        self.path().join("hubwatch")
    }

    /// Entries left in the runtime directory.
    pub fn runtime_leftovers(&self) -> Vec<String> {
        std::fs::read_dir(self.runtime())
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Writes `text` to `name` here; returns the path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path().join(name);
        std::fs::write(&p, text).expect("write scratch file");
        p
    }
}

/// A `hubwatch up` (or other `hubwatch` command) in its own process group, as a shell starts a
/// job; its output is collected on threads. Killed with its group and reaped on drop.
pub struct Launcher {
    child: Option<Child>,
    out: Arc<Mutex<String>>,
    err: Arc<Mutex<String>>,
    readers: Vec<std::thread::JoinHandle<()>>,
    pub status: Option<ExitStatus>,
}

fn drain<R: Read + Send + 'static>(
    r: Option<R>,
    into: Arc<Mutex<String>>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let Some(mut r) = r else { return };
        let mut buf = [0u8; 4096];
        loop {
            match r.read(&mut buf) {
                Ok(0) | Err(_) => return,
                Ok(n) => {
                    if let Ok(mut s) = into.lock() {
                        s.push_str(&String::from_utf8_lossy(&buf[..n]));
                    }
                }
            }
        }
    })
}

/// `hubwatch <args>` with the test's prefix and runtime directory, and nothing else of the
/// caller's environment that could change what it does.
pub fn hubwatch(p: &TestPrefix, s: &Scratch, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch"));
    c.args(args)
        .env("HUBWATCH_PREFIX", &p.prefix)
        .env("XDG_RUNTIME_DIR", s.path())
        .env_remove("HUBWATCH_CONFIG")
        .env_remove("RUNTIME_DIRECTORY")
        .env_remove("NOTIFY_SOCKET")
        .env_remove("WATCHDOG_USEC")
        .env_remove("WATCHDOG_PID")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// `hubwatch up --plain` on `config` (written as `<prefix>.toml` in the scratch directory) with
/// a summary at `<prefix>.json`, plus `args`; returns the launcher and the summary's path.
pub fn up_on(
    p: &TestPrefix,
    s: &Scratch,
    config: &str,
    args: &[&str],
) -> (Launcher, std::path::PathBuf) {
    let cfg = s.file(&format!("{}.toml", p.prefix), config);
    let sum = s.path().join(format!("{}.json", p.prefix));
    let mut a = vec![
        "up".to_string(),
        "--plain".into(),
        "--config".into(),
        cfg.display().to_string(),
        "--summary-json".into(),
        sum.display().to_string(),
    ];
    a.extend(args.iter().map(|x| x.to_string()));
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    (Launcher::spawn(hubwatch(p, s, &a)), sum)
}

impl Launcher {
    /// Starts `cmd` in a new process group.
    pub fn spawn(mut cmd: Command) -> Self {
        let mut child = cmd
            .process_group(0)
            .spawn()
            .unwrap_or_else(|e| panic!("starting hubwatch: {e}"));
        let out = Arc::new(Mutex::new(String::new()));
        let err = Arc::new(Mutex::new(String::new()));
        let readers = vec![
            drain(child.stdout.take(), Arc::clone(&out)),
            drain(child.stderr.take(), Arc::clone(&err)),
        ];
        Launcher {
            child: Some(child),
            out,
            err,
            readers,
            status: None,
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().map_or(0, |c| c.id() as i32)
    }

    /// What it printed so far (stdout).
    pub fn stdout(&self) -> String {
        self.out.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// What it printed so far (stderr).
    pub fn stderr(&self) -> String {
        self.err.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Sends `sig` to its whole process group, as a terminal or shell does to a job.
    pub fn signal_group(&self, sig: i32) {
        // SAFETY: kill(2) on the process group of our own unreaped child.
        unsafe {
            libc::kill(-self.pid(), sig);
        }
    }

    /// Sends `sig` to the launcher alone.
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own unreaped child.
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// Waits up to `limit` for the exit.
    pub fn wait(&mut self, limit: Duration) -> Option<ExitStatus> {
        if self.status.is_some() {
            return self.status;
        }
        let child = self.child.as_mut()?;
        let t0 = Instant::now();
        loop {
            if let Ok(Some(s)) = child.try_wait() {
                self.status = Some(s);
                for r in std::mem::take(&mut self.readers) {
                    let _ = r.join();
                }
                return self.status;
            }
            if t0.elapsed() > limit {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Waits until its stdout contains `needle` (or it exits, or `limit` passes).
    pub fn wait_for_output(&mut self, needle: &str, limit: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < limit {
            if self.stdout().contains(needle) {
                return true;
            }
            if let Some(c) = self.child.as_mut()
                && let Ok(Some(s)) = c.try_wait()
            {
                self.status = Some(s);
                for r in std::mem::take(&mut self.readers) {
                    let _ = r.join();
                }
                return self.stdout().contains(needle);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        false
    }

    /// Both outputs, for failure messages.
    pub fn dump(&self) -> String {
        format!(
            "--- stdout\n{}\n--- stderr\n{}",
            self.stdout(),
            self.stderr()
        )
    }
}

impl Drop for Launcher {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            if self.status.is_none() {
                // SAFETY: kill(2) on our own child's group and on the child.
                unsafe {
                    libc::kill(-(c.id() as i32), libc::SIGKILL);
                }
                let _ = c.kill();
            }
            let _ = c.wait();
        }
    }
}

/// The pids of the running children of `parent` (from /proc).
pub fn children_of(parent: i32) -> Vec<i32> {
    let Ok(d) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    d.flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<i32>().ok())
        .filter(|pid| ppid(*pid) == Some(parent))
        .collect()
}

fn ppid(pid: i32) -> Option<i32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // pid (comm) state ppid ...; comm may hold spaces, so split after the last ')'.
    let rest = &stat[stat.rfind(')')? + 2..];
    rest.split(' ').nth(1)?.parse().ok()
}

/// Whether process `pid` still exists (a zombie counts: it is not reaped yet).
pub fn exists(pid: i32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// The command name of `pid` (`hubwatch-estimator`, …), if it runs.
pub fn comm(pid: i32) -> Option<String> {
    std::fs::read_to_string(format!("/proc/{pid}/comm"))
        .ok()
        .map(|s| s.trim().to_string())
}

/// The environment variable `key` of process `pid`.
pub fn environ(pid: i32, key: &str) -> Option<String> {
    let env = std::fs::read(format!("/proc/{pid}/environ")).ok()?;
    env.split(|b| *b == 0)
        .filter_map(|kv| std::str::from_utf8(kv).ok())
        .find_map(|kv| kv.strip_prefix(&format!("{key}=")).map(str::to_string))
}

/// Polls `cond` every 10 ms until it holds or `limit` passes.
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    cond()
}

/// Reads the summary JSON at `path`.
pub fn summary(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("no summary: {e}"));
    serde_json::from_str(&text).expect("summary is JSON")
}

/// The process named `name` in a summary.
pub fn proc<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["processes"]
        .as_array()
        .and_then(|a| a.iter().find(|p| p["name"] == name))
        .unwrap_or_else(|| panic!("no process {name} in {summary}"))
}

/// One test at a time per binary: a set wants most of the machine.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}
