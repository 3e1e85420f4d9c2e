//! Shared helpers for the integration tests: unique iceoryx2 prefixes that clean up after
//! themselves, child processes that are always stopped, and waiting with a deadline.
#![allow(dead_code)]

use std::io::Read;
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
