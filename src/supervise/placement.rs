//! Puts hubwatch's processes on the CPUs the configuration gives them
//! ([`crate::config::cpus`]): a pinned process on its CPU, everything else of the set (the
//! launcher, unpinned processes, and the tools that attach to the set: `record`, `foxglove`,
//! `top`, `echo`, `hz`, `status`) off the pinned CPUs, so a per-sample path pinned to a core
//! keeps it when observers attach (`hubwatch bench --observers`, docs/performance.md).

use crate::config::{Config, ProcessConfig, host_cpu_count};

/// The CPUs the process `pc` of the set `cfg` may run on, on a host with `n` CPUs: its own
/// when pinned, else all but the pinned ones; empty means "any" (nothing to restrict).
pub fn cpus_for(cfg: &Config, pc: &ProcessConfig, n: usize) -> Vec<usize> {
    match pc.cpu {
        Some(c) => vec![c.resolve(n)],
        None => cfg.unpinned_cpus(n).unwrap_or_default(),
    }
}

/// The affinity mask of `cpus`, or `None` for an empty list (no restriction). CPUs past what a
/// `cpu_set_t` holds are left out (validation refuses them earlier).
pub fn mask(cpus: &[usize]) -> Option<libc::cpu_set_t> {
    if cpus.is_empty() {
        return None;
    }
    // SAFETY: cpu_set_t is a plain bit array; all zeroes is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus.iter().filter(|&&c| c < libc::CPU_SETSIZE as usize) {
        // SAFETY: `c` is below CPU_SETSIZE, inside the set.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    Some(set)
}

/// Sets the affinity of thread `tid` (0: the calling thread) to `set`.
///
/// # Errors
/// The kernel refused it (the OS error).
pub fn apply(tid: libc::pid_t, set: &libc::cpu_set_t) -> std::io::Result<()> {
    // SAFETY: `set` is a valid cpu_set_t for the size given.
    let r = unsafe { libc::sched_setaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), set) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Moves every thread of this process off the CPUs `cfg` pins processes to (threads created
/// later inherit it). Returns the CPUs left to it, or `None` when nothing is pinned (or the
/// pinned CPUs are all the host has) and nothing changed.
///
/// # Errors
/// The kernel refused the affinity (e.g. a cpuset that excludes every CPU left).
pub fn stay_off_pinned(cfg: &Config) -> anyhow::Result<Option<Vec<usize>>> {
    let Some(cpus) = cfg.unpinned_cpus(host_cpu_count()) else {
        return Ok(None);
    };
    let Some(set) = mask(&cpus) else {
        return Ok(None);
    };
    let tids: Vec<libc::pid_t> = std::fs::read_dir("/proc/self/task")
        .map(|d| {
            d.filter_map(Result::ok)
                .filter_map(|e| e.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    for tid in tids.iter().copied().chain(std::iter::once(0)) {
        apply(tid, &set).map_err(|e| {
            anyhow::anyhow!(
                "keeping off the CPUs the set pins processes to (running on CPUs {cpus:?}): {e}"
            )
        })?;
    }
    Ok(Some(cpus))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CpuChoice, DEFAULT_TOML};

    #[test]
    fn a_pinned_process_gets_its_cpu_and_the_others_the_rest() {
        let mut c: Config = toml::from_str(DEFAULT_TOML).expect("the default parses");
        if let Some(p) = c.process.get_mut("estimator") {
            p.cpu = Some(CpuChoice::Last);
        }
        assert_eq!(cpus_for(&c, &c.process["estimator"], 4), vec![3]);
        assert_eq!(cpus_for(&c, &c.process["classifier"], 4), vec![0, 1, 2]);
        assert_eq!(
            cpus_for(&c, &c.process["classifier"], 1),
            Vec::<usize>::new()
        );
        assert!(mask(&[]).is_none());
        let m = mask(&[0, 2]).expect("a mask");
        // SAFETY: reading bits of a valid cpu_set_t.
        let bits: Vec<bool> = (0..4).map(|i| unsafe { libc::CPU_ISSET(i, &m) }).collect();
        assert_eq!(bits, vec![true, false, true, false]);
    }

    #[test]
    fn the_calling_thread_can_be_moved_off_a_pinned_cpu() {
        let n = host_cpu_count();
        // SAFETY: sched_getaffinity fills a valid cpu_set_t of the size given.
        let mut now: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let size = std::mem::size_of::<libc::cpu_set_t>();
        let all = unsafe { libc::sched_getaffinity(0, size, &mut now) } == 0
            && unsafe { libc::CPU_COUNT(&now) } as usize == n;
        if n < 2 || !all {
            return; // one CPU, or a cpuset that already restricts this test: nothing to show
        }
        let mut c: Config = toml::from_str(DEFAULT_TOML).expect("the default parses");
        if let Some(p) = c.process.get_mut("estimator") {
            p.cpu = Some(CpuChoice::Last);
        }
        // On a thread of its own, so the test harness's threads keep their affinity.
        let got = std::thread::spawn(move || {
            let set = mask(&c.unpinned_cpus(n).unwrap_or_default()).expect("some CPUs");
            apply(0, &set).expect("the kernel accepts the mask");
            // SAFETY: sched_getcpu has no preconditions.
            (0..200)
                .map(|_| {
                    std::thread::yield_now();
                    unsafe { libc::sched_getcpu() }
                })
                .collect::<Vec<i32>>()
        })
        .join()
        .expect("the thread ran");
        assert!(
            got.iter().all(|&c| c >= 0 && (c as usize) < n - 1),
            "{got:?}"
        );
    }
}
