//! The peer process of a two-process measurement and the plumbing around it: how the bench
//! re-executes itself as the echo side ([`Launcher`], [`Role`]), a guard that always stops the
//! peer ([`PeerGuard`]), CPU pinning ([`pin_current_thread`]) and the peer's CPU time.
//!
//! The peer is the same executable: `hubwatch bench --role SPEC` or, under `cargo bench`, the
//! bench binary with `--role SPEC`. `SPEC` is `transport:mode:payload_bytes:cpu:prefix`.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};

use super::Transport;
use crate::transport::WaitMode;

/// How to start this executable again as a peer.
#[derive(Debug, Clone)]
pub struct Launcher {
    /// The executable.
    pub exe: PathBuf,
    /// Arguments before `--role SPEC` (`["bench"]` for the `hubwatch` binary).
    pub pre_args: Vec<String>,
}

impl Launcher {
    /// The running executable with `pre_args`.
    ///
    /// # Errors
    /// When the path of the running executable cannot be read.
    pub fn current(pre_args: &[&str]) -> anyhow::Result<Self> {
        Ok(Launcher {
            exe: std::env::current_exe().context("finding the bench executable")?,
            pre_args: pre_args.iter().map(|s| s.to_string()).collect(),
        })
    }
}

/// What a peer process does, parsed from `--role SPEC`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Role {
    /// Which transport to echo on.
    pub transport: Transport,
    /// How the echo side waits.
    pub mode: WaitMode,
    /// Message size, bytes.
    pub payload_bytes: usize,
    /// CPU to pin to (`None`: not pinned).
    pub cpu: Option<usize>,
    /// iceoryx2 prefix (also names the Unix socket).
    pub prefix: String,
}

impl Role {
    /// The `--role` argument for this role.
    pub fn spec(&self) -> String {
        let cpu = self.cpu.map_or("-".to_string(), |c| c.to_string());
        format!(
            "{}:{}:{}:{}:{}",
            self.transport.as_str(),
            self.mode.as_str(),
            self.payload_bytes,
            cpu,
            self.prefix
        )
    }

    /// Parses a `--role` argument.
    ///
    /// # Errors
    /// A malformed spec.
    pub fn parse(spec: &str) -> anyhow::Result<Self> {
        let parts: Vec<&str> = spec.split(':').collect();
        let [t, m, n, c, p] = parts.as_slice() else {
            bail!("--role {spec}: expected transport:mode:bytes:cpu:prefix");
        };
        let transport = Transport::parse(t)?;
        let mode: WaitMode = m.parse().map_err(anyhow::Error::msg)?;
        let payload_bytes = n.parse().with_context(|| format!("--role {spec}: bytes"))?;
        let cpu = match *c {
            "-" => None,
            c => Some(c.parse().with_context(|| format!("--role {spec}: cpu"))?),
        };
        Ok(Role {
            transport,
            mode,
            payload_bytes,
            cpu,
            prefix: p.to_string(),
        })
    }
}

/// Runs the peer side of a measurement until the pinger sends the stop message.
///
/// # Errors
/// Transport failures; the pinger sees them as a peer that stopped answering.
pub fn run_role(spec: &str) -> anyhow::Result<()> {
    if let Some(rest) = spec.strip_prefix("pace:") {
        return super::paced::pacer(rest);
    }
    let role = Role::parse(spec)?;
    if let Some(cpu) = role.cpu {
        pin_current_thread(cpu).with_context(|| format!("pinning the peer to CPU {cpu}"))?;
    }
    match role.transport {
        Transport::RawIceoryx2 => super::raw::echo(&role),
        Transport::Hubwatch => super::hub::echo(&role),
        Transport::UnixSocket => super::sock::echo(&role),
        Transport::Threads => bail!("the thread transport has no peer process"),
    }
}

/// A peer process that is killed and reaped when dropped, whatever happened before.
pub struct PeerGuard {
    child: Option<Child>,
}

impl PeerGuard {
    /// Starts `launcher` as `role`.
    ///
    /// # Errors
    /// When the process cannot be started.
    pub fn spawn(launcher: &Launcher, role: &Role) -> anyhow::Result<Self> {
        Self::spawn_spec(launcher, &role.spec())
    }

    /// Starts `launcher` with `--role spec`.
    ///
    /// # Errors
    /// When the process cannot be started.
    pub fn spawn_spec(launcher: &Launcher, spec: &str) -> anyhow::Result<Self> {
        let child = Command::new(&launcher.exe)
            .args(&launcher.pre_args)
            .arg("--role")
            .arg(spec)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("starting peer {}", launcher.exe.display()))?;
        Ok(PeerGuard { child: Some(child) })
    }

    /// Guards an already started child.
    pub fn from_child(child: Child) -> Self {
        PeerGuard { child: Some(child) }
    }

    /// The peer's process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, |c| c.id())
    }

    /// User + system CPU seconds the peer used so far (from `/proc/PID/stat`).
    pub fn cpu_s(&self) -> Option<f64> {
        proc_cpu_s(self.pid())
    }

    /// Waits up to `grace` for the peer to exit on its own, then kills it. Returns whether it
    /// exited by itself with success.
    pub fn finish(mut self, grace: Duration) -> bool {
        self.finish_ref(grace)
    }

    /// As [`PeerGuard::finish`], keeping the guard (then empty).
    pub fn finish_ref(&mut self, grace: Duration) -> bool {
        let Some(mut child) = self.child.take() else {
            return false;
        };
        let deadline = std::time::Instant::now() + grace;
        loop {
            match child.try_wait() {
                Ok(Some(status)) => return status.success(),
                Ok(None) if std::time::Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return false;
                }
            }
        }
    }
}

impl Drop for PeerGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Ticks per second of `/proc` CPU times.
fn clock_ticks() -> f64 {
    // SAFETY: sysconf has no memory-safety preconditions.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// User + system CPU seconds of process `pid` (`None` when `/proc` cannot tell).
pub fn proc_cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name may hold spaces; the fields after its closing parenthesis do not.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / clock_ticks())
}

/// User + system CPU seconds of the calling thread.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Pins the calling thread to `cpu`.
///
/// # Errors
/// When the CPU does not exist or the kernel refuses.
pub fn pin_current_thread(cpu: usize) -> anyhow::Result<()> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: CPU_SET writes one bit inside `set`; `cpu` is bounded below by the check.
    if cpu >= libc::CPU_SETSIZE as usize {
        bail!("CPU {cpu} out of range");
    }
    unsafe { libc::CPU_SET(cpu, &mut set) };
    // SAFETY: pid 0 is the calling thread; `set` is a valid cpu_set_t of the size passed.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc != 0 {
        bail!(
            "sched_setaffinity(CPU {cpu}): {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}

/// Allows the calling thread on every CPU again.
pub fn unpin_current_thread() {
    // SAFETY: as in `pin_current_thread`.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for cpu in 0..online_cpus().min(libc::CPU_SETSIZE as usize) {
        // SAFETY: `cpu` < CPU_SETSIZE.
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    // SAFETY: as in `pin_current_thread`.
    let _ = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
}

/// CPUs online (not the affinity mask of this thread, which pinning narrows).
pub fn online_cpus() -> usize {
    // SAFETY: sysconf has no memory-safety preconditions.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    if n > 0 { n as usize } else { 1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_role_survives_its_command_line() {
        let r = Role {
            transport: Transport::UnixSocket,
            mode: WaitMode::Hybrid,
            payload_bytes: 65536,
            cpu: Some(1),
            prefix: "hb1_2_3_".into(),
        };
        assert_eq!(Role::parse(&r.spec()).unwrap(), r);
        let unpinned = Role { cpu: None, ..r };
        assert_eq!(Role::parse(&unpinned.spec()).unwrap(), unpinned);
        assert!(Role::parse("hubwatch:spin:64").is_err());
        assert!(Role::parse("carrier-pigeon:spin:64:-:p_").is_err());
    }

    #[test]
    fn the_seq_travels_in_the_first_eight_bytes() {
        let mut m = vec![0xAAu8; 64];
        crate::bench::stamp(&mut m, 0x0102_0304_0506_0708);
        assert_eq!(crate::bench::seq_of(&m), 0x0102_0304_0506_0708);
        assert_eq!(m[8], 0xAA);
    }
}
