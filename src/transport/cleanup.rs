//! Cleanup of one prefix: stale resources of dead nodes, and, once no node of the prefix is
//! alive, every file the prefix left in `/dev/shm` and under iceoryx2's root path. Never touches
//! the files of a set that is still running.

use std::path::Path;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::node::{Svc, TransportError, iox_config};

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

/// Files of `prefix` left in `/dev/shm` and under `root` (recursively), without removing them.
pub fn leftover_files(prefix: &str, root: &str) -> Vec<String> {
    let mut out = Vec::new();
    collect(Path::new(SHM_DIR), prefix, false, &mut out);
    collect(Path::new(root), prefix, true, &mut out);
    out.sort();
    out
}

fn remove_prefix_files(prefix: &str, root: &str) -> Vec<String> {
    let files = leftover_files(prefix, root);
    let mut removed = Vec::new();
    for f in files {
        let p = Path::new(&f);
        let ok = if p.is_dir() {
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

fn collect(dir: &Path, prefix: &str, recurse: bool, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name();
        if name.to_string_lossy().starts_with(prefix) {
            out.push(path.display().to_string());
        } else if recurse && path.is_dir() {
            collect(&path, prefix, true, out);
        }
    }
}

/// The iceoryx2 root path of a configuration, as text.
pub fn root_path(prefix: &str) -> Result<String, TransportError> {
    let cfg = iox_config(prefix)?;
    Ok(String::from_utf8_lossy(cfg.global.root_path().as_bytes()).into_owned())
}
