//! The Python the interop tests run (`HUBWATCH_PYTHON`, else the repo's `.venv`): found only if
//! it passes the test's own check (its modules import, a version holds); else the test prints
//! SKIPPED, or fails when `HUBWATCH_REQUIRE_PYTHON=1` (as `.ci/run` sets).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A Python for which `python -c CHECK` succeeds, or None (with the reason printed);
/// `what` names the requirement in that reason.
pub fn python_passing(check: &str, what: &str) -> Option<PathBuf> {
    let py = std::env::var_os("HUBWATCH_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let ok = Command::new(&py)
        .args(["-c", check])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(py);
    }
    let why = format!(
        "no Python with {what} at {} (set HUBWATCH_PYTHON, or create .venv as the README says)",
        py.display()
    );
    if std::env::var("HUBWATCH_REQUIRE_PYTHON").is_ok_and(|v| v == "1") {
        panic!("{why}");
    }
    eprintln!("SKIPPED: {why}");
    None
}

/// A Python that imports `modules` (comma-separated, as in an `import` statement).
pub fn python_with(modules: &str) -> Option<PathBuf> {
    python_passing(&format!("import {modules}"), modules)
}
