//! One supervised process: how it is started (command resolution, environment, CPU pinning,
//! its own process group), its restart budget with exponential backoff, and the signals of the
//! shutdown ladder.
//!
//! Each child runs in a process group of its own, so signals a terminal sends to the launcher's
//! job (SIGHUP when it closes, SIGINT on Ctrl-C, SIGQUIT on Ctrl-\) reach only the launcher,
//! which then stops the children with its ladder instead of having them die unsupervised.

use std::collections::VecDeque;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

use crate::config::{ProcessConfig, RestartPolicy, SupervisorConfig};

/// Environment variables every child gets: the launch contract of [`crate::formats::launch`].
pub use crate::formats::launch::env;

/// Where a process is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Not started yet (waiting for its dependencies).
    Pending,
    /// Started, not yet ready.
    Starting,
    /// Ready: heartbeat seen and its services exist.
    Ready,
    /// No heartbeat for longer than `supervisor.hung_after_s`: killed, its exit not yet seen.
    Hung,
    /// Exited; restart due at the given time (ns).
    Backoff(u64),
    /// Exited and not to be restarted.
    Exited,
}

impl State {
    /// Short name for the status view.
    pub fn as_str(self) -> &'static str {
        match self {
            State::Pending => "pending",
            State::Starting => "starting",
            State::Ready => "running",
            State::Hung => "hung",
            State::Backoff(_) => "restarting",
            State::Exited => "exited",
        }
    }
}

/// A process of the set and its supervision state.
pub struct Supervised {
    /// Name in the configuration.
    pub name: String,
    /// Its configuration.
    pub cfg: ProcessConfig,
    /// The running child, if any.
    pub child: Option<Child>,
    /// Life-cycle state.
    pub state: State,
    /// Restarts so far.
    pub restarts: u64,
    /// Times it was found hung and killed.
    pub hangs: u64,
    /// Crash times (ns) inside the restart window.
    crashes: VecDeque<u64>,
    /// When the current child was started, ns.
    pub started_ns: u64,
    /// The last exit, for the summary.
    pub last_exit: Option<ExitStatus>,
    /// The CPUs it runs on (`supervise::placement`); empty: any.
    pub cpus: Vec<usize>,
}

/// Resolves a bare program name beside the running executable first, then on `PATH`.
pub fn resolve_program(command: &str) -> PathBuf {
    let p = Path::new(command);
    if p.components().count() > 1 {
        return p.to_path_buf();
    }
    if let Ok(exe) = std::env::current_exe()
        && let Some(dir) = exe.parent()
    {
        let beside = dir.join(command);
        if beside.is_file() {
            return beside;
        }
    }
    p.to_path_buf()
}

/// Human text for an exit status: `exit 3`, `killed by signal 9`.
pub fn describe_exit(s: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit {c}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        _ => "ended".into(),
    }
}

impl Supervised {
    /// A process that has not started yet.
    pub fn new(name: &str, cfg: ProcessConfig) -> Self {
        Supervised {
            name: name.to_string(),
            cfg,
            child: None,
            state: State::Pending,
            restarts: 0,
            hangs: 0,
            crashes: VecDeque::new(),
            started_ns: 0,
            last_exit: None,
            cpus: Vec::new(),
        }
    }

    /// Starts the process with the set's environment, its stdout and stderr captured by `logs`.
    ///
    /// # Errors
    /// The program cannot be started (not found, not executable); the message names it.
    pub fn spawn(
        &mut self,
        config_path: &Path,
        prefix: &str,
        now_ns: u64,
        logs: &super::logs::LogSink,
    ) -> anyhow::Result<()> {
        let program = resolve_program(&self.cfg.command);
        let mut cmd = Command::new(&program);
        cmd.args(&self.cfg.args)
            .env(env::CONFIG, config_path)
            .env(env::PREFIX, prefix)
            .env(env::NAME, &self.name)
            .env(env::WAIT, self.cfg.wait.as_str())
            .env(env::RESTARTS, self.restarts.to_string())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        // Only the launcher speaks to systemd for the set.
        for v in super::systemd::ENV_VARS {
            cmd.env_remove(v);
        }
        let cpus = super::placement::mask(&self.cpus);
        // SAFETY: between fork and exec only async-signal-safe calls are allowed; prctl and
        // sched_setaffinity on a cpu_set_t copied into the closure are plain syscalls.
        unsafe {
            cmd.pre_exec(move || {
                // If the launcher dies (even by SIGKILL), its children get SIGTERM and stop
                // cleanly instead of running on as orphans.
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                if let Some(set) = cpus.as_ref() {
                    super::placement::apply(0, set)?;
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().map_err(|e| {
            anyhow::anyhow!(
                "starting process {} ({}): {e}",
                self.name,
                program.display()
            )
        })?;
        logs.capture(&self.name, &mut child);
        logs.say(
            &self.name,
            &format!(
                "started {} (pid {}, run {})",
                program.display(),
                child.id(),
                self.restarts + 1
            ),
        );
        self.child = Some(child);
        self.state = State::Starting;
        self.started_ns = now_ns;
        Ok(())
    }

    /// The child's pid, if running.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Reaps the child if it exited; returns its status.
    pub fn poll_exit(&mut self) -> Option<ExitStatus> {
        let child = self.child.as_mut()?;
        match child.try_wait() {
            Ok(Some(status)) => {
                self.child = None;
                self.last_exit = Some(status);
                Some(status)
            }
            _ => None,
        }
    }

    /// Decides what follows an exit at `now_ns`: `Ok(Some(delay_ns))` to restart after the
    /// backoff, `Ok(None)` when the policy says not to restart, `Err(count)` when the process
    /// crashed more than the budget allows within the window.
    pub fn after_exit(
        &mut self,
        status: &ExitStatus,
        sup: &SupervisorConfig,
        now_ns: u64,
    ) -> Result<Option<u64>, usize> {
        let restart = match self.cfg.restart {
            RestartPolicy::Never => false,
            RestartPolicy::Always => true,
            RestartPolicy::OnFailure => !status.success(),
        };
        if !restart {
            self.state = State::Exited;
            return Ok(None);
        }
        let window_ns = (sup.restart_window_s * 1e9) as u64;
        self.crashes.push_back(now_ns);
        while self
            .crashes
            .front()
            .is_some_and(|&t| now_ns.saturating_sub(t) > window_ns)
        {
            self.crashes.pop_front();
        }
        if self.crashes.len() > sup.max_restarts as usize {
            self.state = State::Exited;
            return Err(self.crashes.len());
        }
        let n = self.crashes.len().saturating_sub(1).min(30) as i32;
        let delay_s = (sup.backoff_initial_s * 2f64.powi(n)).min(sup.backoff_max_s);
        let delay_ns = (delay_s * 1e9) as u64;
        self.state = State::Backoff(now_ns + delay_ns);
        Ok(Some(delay_ns))
    }

    /// Sends `sig` to the child, if it runs.
    pub fn signal(&self, sig: i32) {
        if let Some(pid) = self.pid() {
            // SAFETY: kill(2) on our own unreaped child; the pid cannot have been reused
            // because we have not waited for it yet.
            unsafe {
                libc::kill(pid as i32, sig);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::process::ExitStatusExt;

    fn proc(restart: RestartPolicy) -> Supervised {
        let mut cfg: ProcessConfig =
            toml::from_str("command = \"x\"").expect("minimal process config");
        cfg.restart = restart;
        Supervised::new("p", cfg)
    }

    #[test]
    fn backoff_doubles_up_to_the_cap_then_the_budget_stops_it() {
        let sup = SupervisorConfig {
            backoff_initial_s: 0.1,
            backoff_max_s: 0.5,
            max_restarts: 4,
            restart_window_s: 60.0,
            ..SupervisorConfig::default()
        };
        let mut p = proc(RestartPolicy::OnFailure);
        let crash = ExitStatus::from_raw(9); // killed by SIGKILL
        let delays: Vec<_> = (0..4)
            .map(|i| p.after_exit(&crash, &sup, i * 1_000_000))
            .collect();
        assert_eq!(
            delays,
            vec![
                Ok(Some(100_000_000)),
                Ok(Some(200_000_000)),
                Ok(Some(400_000_000)),
                Ok(Some(500_000_000))
            ]
        );
        assert_eq!(p.after_exit(&crash, &sup, 5_000_000), Err(5));
        assert_eq!(p.state, State::Exited);
    }

    #[test]
    fn crashes_outside_the_window_are_forgotten() {
        let sup = SupervisorConfig {
            max_restarts: 1,
            restart_window_s: 1.0,
            ..SupervisorConfig::default()
        };
        let mut p = proc(RestartPolicy::OnFailure);
        let crash = ExitStatus::from_raw(256); // exit 1
        assert!(p.after_exit(&crash, &sup, 0).is_ok());
        assert!(p.after_exit(&crash, &sup, 2_000_000_000).is_ok());
        assert_eq!(p.after_exit(&crash, &sup, 2_100_000_000), Err(2));
    }

    #[test]
    fn a_clean_exit_is_not_restarted_on_failure_policy() {
        let sup = SupervisorConfig::default();
        let mut p = proc(RestartPolicy::OnFailure);
        assert_eq!(p.after_exit(&ExitStatus::from_raw(0), &sup, 0), Ok(None));
        let mut p = proc(RestartPolicy::Always);
        assert!(matches!(
            p.after_exit(&ExitStatus::from_raw(0), &sup, 0),
            Ok(Some(_))
        ));
    }

    #[test]
    fn exits_are_described() {
        assert_eq!(
            describe_exit(&ExitStatus::from_raw(9)),
            "killed by signal 9"
        );
        assert_eq!(describe_exit(&ExitStatus::from_raw(3 << 8)), "exit 3");
    }
}
