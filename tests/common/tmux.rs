//! A tmux server of one test (its own socket), one session running a command in a pane of a
//! given size; the screen read with `capture-pane`, keys sent with `send-keys`; killed on drop.

use std::process::Command;
use std::time::Duration;

use super::wait_until;

/// A tmux server of one test, with one session running a command; killed on drop.
pub struct Tmux {
    /// The tmux server's socket name (`tmux -L SOCK`).
    pub sock: String,
}

impl Tmux {
    pub fn new(sock: &str, w: u16, h: u16, cmd: &str) -> Self {
        let t = Tmux {
            sock: sock.to_string(),
        };
        let (w, h) = (w.to_string(), h.to_string());
        // The pane stays after the command ends, so the screen after `q` can be read.
        let script = format!("{cmd}; echo HUBWATCH-EXIT=$?; sleep 120");
        assert!(t.run(&["new-session", "-d", "-s", "t", "-x", &w, "-y", &h, &script]));
        t
    }

    pub fn run(&self, args: &[&str]) -> bool {
        Command::new("tmux")
            .args(["-L", &self.sock])
            .args(args)
            .status()
            .is_ok_and(|s| s.success())
    }

    pub fn screen(&self) -> String {
        let o = Command::new("tmux")
            .args(["-L", &self.sock, "capture-pane", "-p", "-t", "t"])
            .output()
            .expect("tmux capture-pane");
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// Waits up to `limit` for the screen to satisfy `cond`; returns the last screen.
    pub fn wait(&self, limit: Duration, cond: impl Fn(&str) -> bool) -> (bool, String) {
        let mut last = String::new();
        let ok = wait_until(limit, || {
            last = self.screen();
            cond(&last)
        });
        (ok, last)
    }

    pub fn keys(&self, k: &str) {
        assert!(self.run(&["send-keys", "-t", "t", k]));
    }

    pub fn resize(&self, w: u16, h: u16) {
        let (w, h) = (w.to_string(), h.to_string());
        assert!(self.run(&["resize-window", "-t", "t", "-x", &w, "-y", &h]));
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        // Ends the session's shell and so `hubwatch up`'s terminal: it stops on SIGHUP.
        self.run(&["kill-server"]);
    }
}
