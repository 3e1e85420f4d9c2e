//! PNG plots of a report (filled in below).

use std::path::Path;

use super::report::Report;

/// Writes every plot of `r` into `dir`.
///
/// # Errors
/// Unwritable directory or plotting failures.
pub fn write_all(_r: &Report, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    Ok(())
}
