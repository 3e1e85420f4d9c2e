//! Where a recording is written: a new file beside the target (`.<name>.<random>.partial`,
//! created exclusively, so no symlink is followed), renamed onto the target only when the
//! recording is complete. The target is checked before anything is created: a symlink is
//! refused, an existing file is kept unless `force`. A killed recorder (or a full disk) leaves
//! the partial file, readable with `replay --partial` up to its last complete chunk.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::error::McapError;

/// The recording's file while it is written.
#[derive(Debug)]
pub struct Output {
    target: PathBuf,
    partial: tempfile::NamedTempFile,
    force: bool,
}

fn io(path: &Path, source: std::io::Error) -> McapError {
    McapError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn refuse(path: &Path, why: &str) -> McapError {
    io(path, std::io::Error::other(why.to_string()))
}

/// Checks `target` (not a symlink, not a directory, absent unless `force`) and creates the
/// partial file beside it.
///
/// # Errors
/// A refused target, or the partial file cannot be created.
pub fn create(target: &Path, force: bool) -> Result<(Output, BufWriter<File>), McapError> {
    check_target(target, force)?;
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file_name = target
        .file_name()
        .ok_or_else(|| refuse(target, "names no file"))?;
    let partial = tempfile::Builder::new()
        .prefix(&format!(".{}.", file_name.to_string_lossy()))
        .suffix(".partial")
        .tempfile_in(dir)
        .map_err(|e| io(target, e))?;
    let file = partial.as_file().try_clone().map_err(|e| io(target, e))?;
    Ok((
        Output {
            target: target.to_path_buf(),
            partial,
            force,
        },
        BufWriter::with_capacity(1 << 20, file),
    ))
}

fn check_target(target: &Path, force: bool) -> Result<(), McapError> {
    match std::fs::symlink_metadata(target) {
        Ok(m) if m.file_type().is_symlink() => Err(refuse(
            target,
            "is a symbolic link; refusing to write through it (give the real path)",
        )),
        Ok(m) if m.is_dir() => Err(refuse(target, "is a directory")),
        Ok(_) if !force => Err(refuse(
            target,
            "exists; refusing to overwrite it (pass --force to replace it)",
        )),
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io(target, e)),
    }
}

impl Output {
    /// The partial file being written.
    pub fn partial_path(&self) -> &Path {
        self.partial.path()
    }

    /// The file the recording becomes.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Syncs the complete recording and renames it onto the target (checked again: a symlink
    /// or, without `force`, a file that appeared meanwhile is not replaced).
    ///
    /// # Errors
    /// The target is refused, or the sync or rename fails (the partial file is then kept and
    /// its path is in the error).
    pub fn commit(self, file: BufWriter<File>) -> Result<PathBuf, McapError> {
        let file = file
            .into_inner()
            .map_err(|e| io(self.partial.path(), e.into_error()))?;
        file.sync_all().map_err(|e| io(self.partial.path(), e))?;
        let kept = |e: McapError, partial: &Path| McapError::Io {
            path: partial.display().to_string(),
            source: std::io::Error::other(format!("kept: {e}")),
        };
        if let Err(e) = check_target(&self.target, self.force) {
            let p = self.keep();
            return Err(kept(e, &p));
        }
        let r = if self.force {
            self.partial.persist(&self.target).map(|_| ())
        } else {
            self.partial.persist_noclobber(&self.target).map(|_| ())
        };
        r.map_err(|e| {
            let p = e.file.path().to_path_buf();
            let err = io(&self.target, e.error);
            // Keep what was recorded: the caller reports where it is.
            let _ = e.file.keep();
            kept(err, &p)
        })?;
        Ok(self.target)
    }

    /// Leaves the partial file where it is (after a write error) and returns its path.
    pub fn keep(self) -> PathBuf {
        let path = self.partial.path().to_path_buf();
        match self.partial.keep() {
            Ok((_, p)) => p,
            Err(_) => path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn existing_files_and_symlinks_are_refused_before_anything_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join("old.txt");
        std::fs::write(&old, "keep me").unwrap();
        let e = create(&old, false).unwrap_err().to_string();
        assert!(
            e.ends_with("old.txt: exists; refusing to overwrite it (pass --force to replace it)"),
            "{e}"
        );
        let link = dir.path().join("link.mcap");
        std::os::unix::fs::symlink(&old, &link).unwrap();
        let e = create(&link, true).unwrap_err().to_string();
        assert!(e.contains("link.mcap: is a symbolic link"), "{e}");
        assert_eq!(std::fs::read_to_string(&old).unwrap(), "keep me");
        // Nothing was left in the directory by the refusals.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn the_target_appears_only_at_commit_and_force_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let t = dir.path().join("rec.mcap");
        let (out, mut f) = create(&t, false).unwrap();
        let partial = out.partial_path().to_path_buf();
        assert!(
            partial
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".rec.mcap.")
        );
        f.write_all(b"one").unwrap();
        assert!(!t.exists());
        out.commit(f).unwrap();
        assert_eq!(std::fs::read(&t).unwrap(), b"one");
        assert!(!partial.exists());
        assert!(create(&t, false).is_err());
        let (out, mut f) = create(&t, true).unwrap();
        f.write_all(b"two").unwrap();
        out.commit(f).unwrap();
        assert_eq!(std::fs::read(&t).unwrap(), b"two");
        // A kept partial file stays for `replay --partial`.
        let (out, mut f) = create(&dir.path().join("x.mcap"), false).unwrap();
        f.write_all(b"part").unwrap();
        f.flush().unwrap();
        let p = out.keep();
        assert_eq!(std::fs::read(&p).unwrap(), b"part");
    }
}
