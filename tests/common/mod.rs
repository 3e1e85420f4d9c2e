//! Shared helpers for the integration tests: unique iceoryx2 prefixes that clean up after
//! themselves, the `hubwatch` binaries run under a prefix and always stopped, scratch
//! directories, and waiting for an event with a deadline (never a bare sleep).
#![allow(dead_code)]

pub mod tmux;

use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

static N: AtomicU32 = AtomicU32::new(0);

/// A short prefix unique to this test; on drop, everything it left is removed.
pub struct TestPrefix {
    pub prefix: String,
}

impl TestPrefix {
    pub fn new() -> Self {
        let nanos = hubwatch::latency::now_ns() % 1_000_000;
        let prefix = format!(
            "t{}_{}_{}_",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed),
            nanos
        );
        TestPrefix { prefix }
    }

    /// Files of this prefix still in /dev/shm or under the iceoryx2 root.
    pub fn leftovers(&self) -> Vec<String> {
        let root = hubwatch::transport::cleanup::root_path(&self.prefix).unwrap();
        hubwatch::transport::cleanup::leftover_files(&self.prefix, &root)
    }
}

impl Drop for TestPrefix {
    fn drop(&mut self) {
        let _ = hubwatch::transport::cleanup::clean_prefix(&self.prefix);
        let root = hubwatch::transport::cleanup::root_path(&self.prefix).unwrap_or_default();
        for f in hubwatch::transport::cleanup::leftover_files(&self.prefix, &root) {
            let _ = std::fs::remove_file(&f).or_else(|_| std::fs::remove_dir_all(&f));
        }
    }
}

/// A child process that is killed and reaped when dropped, even if the test panics.
pub struct ChildGuard {
    pub child: Option<Child>,
    pub name: String,
    readers: Vec<std::thread::JoinHandle<String>>,
}

/// Reads a pipe to its end on a thread, so a chatty child never blocks on a full pipe.
fn drain<R: Read + Send + 'static>(r: Option<R>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(mut r) = r {
            let _ = r.read_to_string(&mut s);
        }
        s
    })
}

impl ChildGuard {
    pub fn spawn(name: &str, cmd: &mut Command) -> Self {
        let mut child = cmd
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        let readers = vec![drain(child.stdout.take()), drain(child.stderr.take())];
        ChildGuard {
            child: Some(child),
            name: name.to_string(),
            readers,
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().map(|c| c.id() as i32).unwrap_or(0)
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child's pid; the worst outcome is ESRCH.
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// Waits up to `limit` for the exit; returns the status or None on time-out.
    pub fn wait_timeout(&mut self, limit: Duration) -> Option<std::process::ExitStatus> {
        let t0 = Instant::now();
        let child = self.child.as_mut()?;
        loop {
            if let Ok(Some(s)) = child.try_wait() {
                return Some(s);
            }
            if t0.elapsed() > limit {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits for the exit and returns (status, stdout, stderr) where they were piped.
    pub fn finish(mut self, limit: Duration) -> (Option<std::process::ExitStatus>, String, String) {
        let status = self.wait_timeout(limit);
        if status.is_none() {
            self.signal(libc::SIGKILL);
            let _ = self.wait_timeout(Duration::from_secs(5));
        }
        self.child = None;
        let mut texts = std::mem::take(&mut self.readers)
            .into_iter()
            .map(|h| h.join().unwrap_or_default());
        let out = texts.next().unwrap_or_default();
        let err = texts.next().unwrap_or_default();
        (status, out, err)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Polls `cond` every 5 ms until it holds or `limit` passes.
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    cond()
}

/// The `hubwatch` binary with `args`, the test's prefix in `HUBWATCH_PREFIX` and no inherited
/// `HUBWATCH_CONFIG`.
pub fn hubwatch(prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hubwatch"));
    c.args(args)
        .env("HUBWATCH_PREFIX", prefix)
        .env("XDG_STATE_HOME", test_state_home())
        .env_remove("HUBWATCH_CONFIG")
        .env_remove("HUBWATCH_LOG_DIR");
    c
}

/// Where the `hubwatch up` runs of the tests keep their logs (`$XDG_STATE_HOME` of the tests),
/// so a test run leaves nothing in the user's state directory; each test's prefix is its own.
pub fn test_state_home() -> PathBuf {
    std::env::temp_dir().join("hubwatch-test-state")
}

/// `hubwatch ARGS` under `prefix` as a child that is always stopped, its output captured.
pub fn spawn_hubwatch(name: &str, prefix: &str, args: &[&str]) -> ChildGuard {
    ChildGuard::spawn(
        name,
        hubwatch(prefix, args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
}

/// `hubwatch-estimator` alone under `prefix` with `config`, blocking, always stopped.
pub fn spawn_estimator(prefix: &str, config: &std::path::Path) -> ChildGuard {
    ChildGuard::spawn(
        "estimator",
        Command::new(env!("CARGO_BIN_EXE_hubwatch-estimator"))
            .args([
                "--config",
                &config.display().to_string(),
                "--prefix",
                prefix,
            ])
            .args(["--wait", "block"])
            .env_remove("HUBWATCH_CONFIG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
}

/// Runs `hubwatch ARGS` under `prefix` to its end: (success, stdout, stderr).
pub fn run_hubwatch(prefix: &str, args: &[&str]) -> (bool, String, String) {
    let o = hubwatch(prefix, args)
        .output()
        .unwrap_or_else(|e| panic!("running hubwatch {args:?}: {e}"));
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A scratch directory of one test (named after its prefix), removed on drop.
pub struct Scratch {
    pub dir: PathBuf,
}

impl Scratch {
    pub fn new(p: &TestPrefix) -> Self {
        let dir = std::env::temp_dir().join(format!("hubwatch-test-{}", p.prefix));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch { dir }
    }

    /// The path of `name` inside the directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `text` to `name` and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// One JSON value per line of `out`.
pub fn json_lines(out: &str) -> Vec<serde_json::Value> {
    out.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad line {l}: {e}")))
        .collect()
}

/// Collects what `next` yields until there are `n` items or `limit` passes; returns them all.
pub fn collect<T>(limit: Duration, n: usize, mut next: impl FnMut() -> Option<T>) -> Vec<T> {
    let mut got = Vec::with_capacity(n);
    wait_until(limit, || {
        while got.len() < n {
            match next() {
                Some(v) => got.push(v),
                None => break,
            }
        }
        got.len() >= n
    });
    got
}

/// Whether process `pid` sleeps in `epoll_wait` (an iceoryx2 WaitSet): the observable sign that
/// a blocking tool has settled into its wait loop. Where the kernel hides `wchan`, a sleeping
/// process is taken as settled.
pub fn sleeps_in_epoll(pid: i32) -> bool {
    let wchan = std::fs::read_to_string(format!("/proc/{pid}/wchan")).unwrap_or_default();
    if wchan == "do_epoll_wait" {
        return true;
    }
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let state = stat
        .rsplit(')')
        .next()
        .and_then(|r| r.split_whitespace().next());
    (wchan.is_empty() || wchan == "0") && state == Some("S")
}

/// A TCP port on 127.0.0.1 that was free a moment ago (for a server the test starts).
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}
