//! Cleanup of one prefix: stale resources of dead nodes, and, once no node of the prefix is
//! alive, every file the prefix left in `/dev/shm` and under iceoryx2's root path. Never touches
//! the files of a set that is still running, nor those of another prefix, even one that starts
//! with this one. Also owns the rule for what a valid prefix is ([`check_prefix`]).
//!
//! # Which files belong to a prefix
//!
//! iceoryx2 0.10 names every file `<prefix><name><suffix>` with nothing between the parts
//! (`iceoryx2-cal` `NamedConceptConfiguration::path_for`), so `starts_with(prefix)` also
//! matches every longer prefix. The names it puts after the prefix have a fixed shape per
//! directory (read in `iceoryx2` `service/naming_scheme.rs` and `config_scheme.rs`, and
//! `iceoryx2-cal` `dynamic_storage_configuration.rs`; seen in `/dev/shm` of a running set):
//!
//! | where | after the prefix | what |
//! |---|---|---|
//! | `/dev/shm` | `H_…` | data segments (`H_<port>.data`), dynamic service configs (`.dynamic`), event state (`.event_mgmt`), connections (`H_<port>_<port>.connection`), the global management segment (`H_node.0_10_0.global_mgmt`) |
//! | root path | `D.…` | event sockets (`<listener>.event`) |
//! | `services/` | `H.…` | static service configs (`<service hash>.service`) |
//! | `nodes/` | `D.node_monitor…` | liveness locks and their context |
//! | `nodes/<node id>/` | `H.service_tag`, `D.port_tag`, `node.details` | a node's tags and details |
//!
//! `H` is a SHA-1 as exactly 40 lowercase hex digits (a type hash or a service hash), `D` a
//! decimal `u128` id. A name belongs to a prefix when it is the prefix followed by one of these
//! shapes. This is unambiguous as long as no prefix ends with a digit: for prefixes `X` and
//! `X + s`, the part after `X` of a file of `X + s` starts with `s`, which either breaks the
//! 40-hex-digit hash (a hash cannot be followed by another hex digit) or, since `s` does not
//! end with a digit, is not a run of digits ending before the `.`. [`check_prefix`] enforces
//! that rule; iceoryx2's own node listing (`Node::list`, which parses the part after the prefix
//! as a `u128`) is isolated by the same rule.

use std::path::{Path, PathBuf};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::node::{Svc, TransportError, iox_config};
pub use super::prefix::{PREFIX_MAX_LEN, PrefixError, check_prefix};

/// What a cleanup did.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct CleanReport {
    /// Dead nodes whose resources were removed.
    pub dead_nodes_removed: usize,
    /// Nodes of the prefix still alive (then no files are removed).
    pub alive_nodes: usize,
    /// Names of the live nodes (empty where iceoryx2 could not read them).
    pub alive_names: Vec<String>,
    /// Files and directories removed.
    pub files_removed: Vec<String>,
}

/// Where iceoryx2 keeps shared-memory segments on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// The directories iceoryx2 writes to, each with its own name shapes (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    Shm,
    Root,
    Services,
    Nodes,
    NodeDir,
}

/// The rest of `s` after exactly 40 lowercase hex digits (a SHA-1), if it starts with them.
fn after_hash(s: &str) -> Option<&str> {
    let b = s.as_bytes();
    if b.len() >= 40
        && b[..40]
            .iter()
            .all(|c| matches!(c, b'0'..=b'9' | b'a'..=b'f'))
    {
        Some(&s[40..])
    } else {
        None
    }
}

/// The rest of `s` after a decimal id (1–39 digits), if it starts with one.
fn after_id(s: &str) -> Option<&str> {
    let n = s.bytes().take_while(u8::is_ascii_digit).count();
    (1..=39).contains(&n).then(|| &s[n..])
}

/// Whether the file `name` in `place` is one iceoryx2 made for `prefix`.
fn belongs(place: Place, prefix: &str, name: &str) -> bool {
    let Some(r) = name.strip_prefix(prefix) else {
        return false;
    };
    match place {
        Place::Shm => after_hash(r).is_some_and(|t| t.starts_with('_')),
        Place::Services => after_hash(r).is_some_and(|t| t.starts_with('.')),
        Place::Root => after_id(r).is_some_and(|t| t.starts_with('.')),
        Place::Nodes => after_id(r).is_some_and(|t| t.starts_with(".node_monitor")),
        Place::NodeDir => {
            r == "node.details"
                || after_hash(r) == Some(".service_tag")
                || after_id(r) == Some(".port_tag")
        }
    }
}

/// Removes dead nodes of `prefix`, then, if none is alive, every remaining file of the prefix.
///
/// # Errors
/// An invalid prefix, or iceoryx2 failing to list nodes.
pub fn clean_prefix(prefix: &str) -> Result<CleanReport, TransportError> {
    let cfg = iox_config(prefix)?;
    let mut report = CleanReport::default();
    let mut dead = Vec::new();
    Node::<Svc>::list(&cfg, |state| {
        match state {
            NodeState::Alive(view) => {
                report.alive_nodes += 1;
                if let Some(d) = view.details() {
                    report.alive_names.push(d.name().as_str().to_string());
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.alive_nodes += 1,
            NodeState::Dead(view) => dead.push(view),
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Service {
        service: "<node list>".into(),
        cause: format!("{e:?}"),
    })?;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            report.dead_nodes_removed += 1;
        }
    }
    if report.alive_nodes == 0 {
        let root = String::from_utf8_lossy(cfg.global.root_path().as_bytes()).into_owned();
        report.files_removed = remove_prefix_files(prefix, &root);
    }
    Ok(report)
}

/// Counts the nodes of `prefix`: (alive, dead). Inaccessible or undefined nodes count as alive,
/// since they cannot be proven dead.
///
/// # Errors
/// An invalid prefix, or iceoryx2 failing to list nodes.
pub fn node_counts(prefix: &str) -> Result<(usize, usize), TransportError> {
    let cfg = iox_config(prefix)?;
    let (mut alive, mut dead) = (0, 0);
    Node::<Svc>::list(&cfg, |state| {
        match state {
            NodeState::Dead(_) => dead += 1,
            _ => alive += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Service {
        service: "<node list>".into(),
        cause: format!("{e:?}"),
    })?;
    Ok((alive, dead))
}

/// Names of the live nodes of `prefix` (those whose details iceoryx2 can read), sorted.
///
/// # Errors
/// An invalid prefix, or iceoryx2 failing to list nodes.
pub fn alive_node_names(prefix: &str) -> Result<Vec<String>, TransportError> {
    let cfg = iox_config(prefix)?;
    let mut names = Vec::new();
    Node::<Svc>::list(&cfg, |state| {
        if let NodeState::Alive(view) = state
            && let Some(d) = view.details()
        {
            names.push(d.name().as_str().to_string());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Service {
        service: "<node list>".into(),
        cause: format!("{e:?}"),
    })?;
    names.sort();
    Ok(names)
}

/// Files of `prefix` left in `/dev/shm` and under `root`, without removing them. A node
/// directory under `root/nodes/` whose files all belong to the prefix is listed as a whole.
pub fn leftover_files(prefix: &str, root: &str) -> Vec<String> {
    let mut out = Vec::new();
    let root = Path::new(root);
    collect(Path::new(SHM_DIR), Place::Shm, prefix, &mut out);
    collect(root, Place::Root, prefix, &mut out);
    collect(&root.join("services"), Place::Services, prefix, &mut out);
    let nodes = root.join("nodes");
    collect(&nodes, Place::Nodes, prefix, &mut out);
    for dir in node_dirs(&nodes) {
        let mut ours = Vec::new();
        collect(&dir, Place::NodeDir, prefix, &mut ours);
        let total = std::fs::read_dir(&dir).map_or(0, |d| d.count());
        if !ours.is_empty() && ours.len() == total {
            out.push(dir.display().to_string());
        } else {
            out.extend(ours);
        }
    }
    out.sort();
    out
}

/// The per-node directories under `nodes/` (named by the node id, without prefix).
fn node_dirs(nodes: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(nodes) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter(|e| e.file_name().to_str().and_then(after_id) == Some(""))
        .map(|e| e.path())
        .collect()
}

fn remove_prefix_files(prefix: &str, root: &str) -> Vec<String> {
    let mut removed = Vec::new();
    for f in leftover_files(prefix, root) {
        let p = Path::new(&f);
        // Never follow a link: remove the link itself.
        let is_dir = std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir());
        let ok = if is_dir {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        };
        if ok.is_ok() {
            removed.push(f);
        }
    }
    removed
}

fn collect(dir: &Path, place: Place, prefix: &str, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let is_file = e.file_type().is_ok_and(|t| !t.is_dir());
        if is_file
            && e.file_name()
                .to_str()
                .is_some_and(|n| belongs(place, prefix, n))
        {
            out.push(e.path().display().to_string());
        }
    }
}

/// The iceoryx2 root path of a configuration, as text.
///
/// # Errors
/// An invalid prefix.
pub fn root_path(prefix: &str) -> Result<String, TransportError> {
    let cfg = iox_config(prefix)?;
    Ok(String::from_utf8_lossy(cfg.global.root_path().as_bytes()).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    const HASH: &str = "0354a209029e7d094a819e2d4030ea331e6caaf0";
    const HASH2: &str = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";
    const ID: &str = "1267650802239659737287430767523";
    const ID2: &str = "79228364525186453907045352355";

    /// Every name shape iceoryx2 0.10 writes for `p`, per place (copied from a running set's
    /// `/dev/shm` and `/tmp/iceoryx2`, with the prefix swapped).
    fn names(p: &str) -> Vec<(Place, String)> {
        vec![
            (Place::Shm, format!("{p}{HASH}_{ID}.data")),
            (Place::Shm, format!("{p}{HASH}_{ID2}.dynamic")),
            (Place::Shm, format!("{p}{HASH}_{ID}.event_mgmt")),
            (Place::Shm, format!("{p}{HASH2}_{ID}_{ID2}.connection")),
            (Place::Shm, format!("{p}{HASH2}_node.0_10_0.global_mgmt")),
            (Place::Shm, format!("{p}{HASH}_{ID}__mgmt.data")),
            (Place::Root, format!("{p}{ID}.event")),
            (Place::Root, format!("{p}7.event")),
            (Place::Services, format!("{p}{HASH}.service")),
            (Place::Nodes, format!("{p}{ID}.node_monitor")),
            (Place::Nodes, format!("{p}{ID2}.node_monitor_owner_lock")),
            (Place::Nodes, format!("{p}2019764646.node_monitor_context")),
            (Place::NodeDir, format!("{p}{HASH2}.service_tag")),
            (Place::NodeDir, format!("{p}{ID}.port_tag")),
            (Place::NodeDir, format!("{p}node.details")),
        ]
    }

    /// Prefixes that are prefixes of one another, with and without digits before the end, and
    /// ending in hex letters (which a hash could continue).
    const PREFIXES: &[&str] = &[
        "s",
        "si",
        "site",
        "site_",
        "site1x",
        "site1_",
        "site12_",
        "site_1_",
        "site_12_",
        "sitea",
        "siteab",
        "sitef0a",
        "a",
        "ab",
        "abcdef",
        "n",
        "no",
        "node",
        "hubwatch_",
        "hubwatch_a",
        "t4242_0_17_",
        "t4242_0_1_",
        "t4242_10_17_",
    ];

    #[test]
    fn every_name_belongs_to_its_own_prefix_and_to_no_other() {
        for p in PREFIXES {
            check_prefix(p).unwrap_or_else(|e| panic!("{p}: {e}"));
            for (place, name) in names(p) {
                for q in PREFIXES {
                    assert_eq!(
                        belongs(place, q, &name),
                        p == q,
                        "{name} in {place:?}: prefix {q}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_prefix_ending_in_a_digit_would_be_ambiguous_and_is_refused() {
        // The reason for the rule: `site1` + id `2…` and `site12` + id `…` give the same name.
        let name = format!("site12{ID}.event");
        assert!(belongs(Place::Root, "site1", &name));
        assert!(belongs(Place::Root, "site12", &name));
        assert_eq!(check_prefix("site1"), Err(PrefixError::EndsWithDigit));
        assert_eq!(check_prefix("site12"), Err(PrefixError::EndsWithDigit));
    }

    #[test]
    fn other_files_are_never_taken() {
        for name in [
            "site_",
            "site_.lock",
            "site_hubwatch.toml",
            &format!("site_{}_{ID}.data", &HASH[..39]),
            &format!("site_{}_{ID}.data", HASH.to_uppercase()),
            &format!("site_{HASH}{ID}.data"),
            "site_.event",
            "site_x1.event",
            "site_node.detailsx",
        ] {
            for place in [
                Place::Shm,
                Place::Root,
                Place::Services,
                Place::NodeDir,
                Place::Nodes,
            ] {
                assert!(!belongs(place, "site_", name), "{name} in {place:?}");
            }
        }
    }

    #[test]
    fn prefixes_are_checked_with_the_reason() {
        assert_eq!(check_prefix(""), Err(PrefixError::Empty));
        assert_eq!(
            check_prefix("a/b"),
            Err(PrefixError::BadChar { ch: '/', at: 1 })
        );
        assert_eq!(
            check_prefix("ab.c"),
            Err(PrefixError::BadChar { ch: '.', at: 2 })
        );
        assert_eq!(
            check_prefix(&"a".repeat(33)),
            Err(PrefixError::TooLong { len: 33 })
        );
        assert_eq!(check_prefix(&"a".repeat(32)), Ok(()));
        assert_eq!(check_prefix("hubwatch_"), Ok(()));
        assert_eq!(check_prefix("Site_3b"), Ok(()));
    }
}
