//! CPU use of processes, from `/proc/<pid>/stat` (user + system time): the share of one core
//! each process used between two readings. Read by the launcher's view and by `hubwatch top`
//! about once a second, never by a service.

use std::collections::BTreeMap;

/// User + system CPU time in clock ticks from the text of `/proc/<pid>/stat`, or `None` when
/// it does not parse. The command name (field 2) may hold spaces and parentheses, so the
/// fields are counted after its last `)`.
pub fn parse_stat_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut f = rest.split_ascii_whitespace();
    // After the name: state (3) … utime is field 14, stime 15 (1-based over the whole line).
    let utime: u64 = f.nth(11)?.parse().ok()?;
    let stime: u64 = f.next()?.parse().ok()?;
    Some(utime + stime)
}

/// Clock ticks per second (`sysconf(_SC_CLK_TCK)`, 100 on Linux).
pub fn ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// CPU time used by `pid` so far, s (`None` when it is gone).
pub fn cpu_time_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    Some(parse_stat_ticks(&stat)? as f64 / ticks_per_s())
}

/// Per-process CPU share between readings.
#[derive(Debug, Default)]
pub struct CpuMeter {
    last: BTreeMap<u32, (f64, u64)>,
    pct: BTreeMap<u32, f64>,
}

impl CpuMeter {
    /// Reads the CPU time of `pids` at `now_ns` and updates their shares (% of one core) since
    /// the previous reading; forgets pids that are not listed any more.
    pub fn sample(&mut self, pids: &[u32], now_ns: u64) {
        self.last.retain(|p, _| pids.contains(p));
        self.pct.retain(|p, _| pids.contains(p));
        for &pid in pids {
            let Some(t) = cpu_time_s(pid) else { continue };
            if let Some(&(t0, n0)) = self.last.get(&pid)
                && now_ns > n0
            {
                let wall = (now_ns - n0) as f64 * 1e-9;
                self.pct.insert(pid, 100.0 * (t - t0).max(0.0) / wall);
            }
            self.last.insert(pid, (t, now_ns));
        }
    }

    /// The share of one core `pid` used between the last two readings, %.
    pub fn percent(&self, pid: u32) -> Option<f64> {
        self.pct.get(&pid).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_fields_are_counted_after_the_name() {
        // A name with spaces and a parenthesis; utime 1234, stime 56.
        let s = "42 (my (odd) name) S 1 42 42 0 -1 4194560 100 0 0 0 1234 56 0 0 20 0 1 0 5 0 0";
        assert_eq!(parse_stat_ticks(s), Some(1290));
        assert_eq!(parse_stat_ticks("42 (x) S 1"), None);
        assert_eq!(parse_stat_ticks("garbage"), None);
    }

    /// Our own process's CPU time from /proc agrees with the kernel's
    /// CLOCK_PROCESS_CPUTIME_ID (to the tick resolution of /proc).
    #[test]
    fn proc_cpu_time_agrees_with_the_process_cpu_clock() {
        let clock = || {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: a valid out pointer.
            unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
            ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
        };
        // Spin until the process has used 0.3 s of CPU (bounded: 20 s of wall time).
        let give_up = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let mut x = 0u64;
        while clock() < 0.3 && std::time::Instant::now() < give_up {
            for _ in 0..10_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
        }
        std::hint::black_box(x);
        let clock = clock();
        let proc = cpu_time_s(std::process::id()).unwrap();
        let tick = 1.0 / ticks_per_s();
        assert!(clock >= 0.3, "spun {clock} s of CPU");
        assert!(
            (proc - clock).abs() <= 2.0 * tick + 0.02,
            "{proc} vs {clock}"
        );
    }
}
