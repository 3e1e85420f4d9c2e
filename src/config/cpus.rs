//! Where the set's processes run: `process.<name>.cpu` (a CPU number or `"last"`, the host's
//! highest-numbered CPU) and the rule that follows from it: a CPU a process is pinned to is
//! reserved for the pinned processes, so every other hubwatch process of the set, the
//! launcher, and the tools that attach to the set (`record`, `foxglove`, `top`, `echo`, …)
//! stay off it. Pure: which CPUs, never a syscall (that is `supervise::placement`).

use std::collections::BTreeSet;
use std::fmt;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::Config;

/// The CPU a process is pinned to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CpuChoice {
    /// This CPU number (checked against the host by validation).
    Index(usize),
    /// The host's highest-numbered CPU, whatever the host (0 on a single-CPU host).
    Last,
}

impl CpuChoice {
    /// The CPU number on a host with `n` CPUs (`n` ≥ 1).
    pub fn resolve(self, n: usize) -> usize {
        match self {
            CpuChoice::Index(i) => i,
            CpuChoice::Last => n.saturating_sub(1),
        }
    }
}

impl fmt::Display for CpuChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CpuChoice::Index(i) => write!(f, "{i}"),
            CpuChoice::Last => f.write_str("\"last\""),
        }
    }
}

impl Serialize for CpuChoice {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CpuChoice::Index(i) => s.serialize_u64(*i as u64),
            CpuChoice::Last => s.serialize_str("last"),
        }
    }
}

struct ChoiceVisitor;

impl Visitor<'_> for ChoiceVisitor {
    type Value = CpuChoice;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a CPU number (0, 1, …) or \"last\" (the host's highest-numbered CPU)")
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<CpuChoice, E> {
        usize::try_from(v)
            .map(CpuChoice::Index)
            .map_err(|_| E::custom(format!("CPU {v} is out of range")))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<CpuChoice, E> {
        match u64::try_from(v) {
            Ok(u) => self.visit_u64(u),
            Err(_) => Err(E::custom(format!(
                "CPU {v} is negative: give a CPU number (0, 1, …) or \"last\""
            ))),
        }
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<CpuChoice, E> {
        if v == "last" {
            Ok(CpuChoice::Last)
        } else {
            Err(E::custom(format!(
                "`{v}` is not a CPU: give a CPU number (0, 1, …) or \"last\""
            )))
        }
    }
}

impl<'de> Deserialize<'de> for CpuChoice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<CpuChoice, D::Error> {
        d.deserialize_any(ChoiceVisitor)
    }
}

/// CPUs the host has, never more than a `cpu_set_t` holds (at least 1).
pub fn host_cpu_count() -> usize {
    // SAFETY: sysconf reads a system value and has no preconditions.
    let conf = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) };
    let setsize = libc::CPU_SETSIZE as usize;
    usize::try_from(conf).map_or(1, |n| n.clamp(1, setsize))
}

impl Config {
    /// The CPUs the enabled processes are pinned to, on a host with `n` CPUs.
    pub fn pinned_cpus(&self, n: usize) -> BTreeSet<usize> {
        self.process
            .values()
            .filter(|p| p.enabled)
            .filter_map(|p| p.cpu.map(|c| c.resolve(n)))
            .collect()
    }

    /// The CPUs an unpinned hubwatch process of this set (or a tool attached to it) may use on
    /// a host with `n` CPUs: all but the pinned ones, or `None` (no restriction) when nothing
    /// is pinned or the pinned CPUs are all the host has.
    pub fn unpinned_cpus(&self, n: usize) -> Option<Vec<usize>> {
        let pinned = self.pinned_cpus(n);
        let rest: Vec<usize> = (0..n).filter(|c| !pinned.contains(c)).collect();
        (!pinned.is_empty() && !rest.is_empty()).then_some(rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_TOML;

    fn with_cpus(est: CpuChoice, sim: CpuChoice) -> Config {
        let mut c: Config = toml::from_str(DEFAULT_TOML).expect("the default parses");
        for (name, cpu) in [("estimator", est), ("sensor-sim", sim)] {
            if let Some(p) = c.process.get_mut(name) {
                p.cpu = Some(cpu);
            }
        }
        c
    }

    #[test]
    fn last_is_the_highest_cpu_and_the_rest_is_left_to_everything_else() {
        let c = with_cpus(CpuChoice::Last, CpuChoice::Last);
        assert_eq!(c.pinned_cpus(4), BTreeSet::from([3]));
        assert_eq!(c.unpinned_cpus(4), Some(vec![0, 1, 2]));
        assert_eq!(c.unpinned_cpus(2), Some(vec![0]));
        // A single CPU cannot be reserved: nothing is restricted.
        assert_eq!(c.pinned_cpus(1), BTreeSet::from([0]));
        assert_eq!(c.unpinned_cpus(1), None);
        let c = with_cpus(CpuChoice::Index(1), CpuChoice::Index(0));
        assert_eq!(c.unpinned_cpus(2), None);
        assert_eq!(c.unpinned_cpus(3), Some(vec![2]));
    }

    #[test]
    fn nothing_pinned_restricts_nothing() {
        let c: Config = toml::from_str(DEFAULT_TOML).expect("default parses");
        let none = Config {
            process: c
                .process
                .iter()
                .map(|(k, p)| {
                    let mut p = p.clone();
                    p.cpu = None;
                    (k.clone(), p)
                })
                .collect(),
            ..c
        };
        assert_eq!(none.unpinned_cpus(8), None);
    }

    #[test]
    fn a_cpu_is_a_number_or_last_and_anything_else_is_named() {
        #[derive(Deserialize, Serialize)]
        struct T {
            cpu: CpuChoice,
        }
        let t: T = toml::from_str("cpu = 3").expect("a number");
        assert_eq!(t.cpu, CpuChoice::Index(3));
        let t: T = toml::from_str("cpu = \"last\"").expect("last");
        assert_eq!(t.cpu, CpuChoice::Last);
        assert_eq!(
            toml::to_string(&t).expect("serialises").trim(),
            "cpu = \"last\""
        );
        let e = toml::from_str::<T>("cpu = \"first\"")
            .err()
            .map(|e| e.to_string());
        assert!(
            e.as_deref()
                .is_some_and(|e| e.contains("`first` is not a CPU")),
            "{e:?}"
        );
        let e = toml::from_str::<T>("cpu = -1").err().map(|e| e.to_string());
        assert!(
            e.as_deref()
                .is_some_and(|e| e.contains("CPU -1 is negative")),
            "{e:?}"
        );
        let e = toml::from_str::<T>("cpu = 1.5")
            .err()
            .map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("a CPU number")),
            "{e:?}"
        );
    }
}
