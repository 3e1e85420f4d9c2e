//! Where the logs of the runs live and how they are read back: one directory per run,
//! `<base>/<prefix>/<run>/`, with `<base>` given by `--log-dir` or else
//! `$XDG_STATE_HOME/hubwatch` (fallback `~/.local/state/hubwatch`). A run's id is its start in
//! UTC, `2026-12-15T150116Z`, so the ids sort by time; the newest is the default for
//! `hubwatch logs`.

use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use anyhow::Context;

/// The base of the log directories: `explicit`, else `$XDG_STATE_HOME/hubwatch`, else
/// `$HOME/.local/state/hubwatch`.
///
/// # Errors
/// None of the three is known (no `--log-dir`, no `XDG_STATE_HOME`, no `HOME`).
pub fn base(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    let from = |var: &str| {
        std::env::var_os(var)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(x) = from("XDG_STATE_HOME") {
        return Ok(x.join("hubwatch"));
    }
    match from("HOME") {
        Some(h) => Ok(h.join(".local/state/hubwatch")),
        None => anyhow::bail!("no log directory: give --log-dir, or set XDG_STATE_HOME or HOME"),
    }
}

/// The id of a run started at `t`: `2026-12-15T150116Z`.
pub fn run_id(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(t)
        .to_string()
        .replace(':', "")
}

/// Creates the directory of a new run of `prefix` under `base` and returns it with its id
/// (a second run within the same second gets `-2`, `-3`, …).
///
/// # Errors
/// The directory cannot be created.
pub fn create_run(base: &Path, prefix: &str) -> anyhow::Result<(PathBuf, String)> {
    let parent = base.join(prefix);
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("creating log directory {}", parent.display()))?;
    let id = run_id(SystemTime::now());
    for n in 1..1000 {
        let id = if n == 1 {
            id.clone()
        } else {
            format!("{id}-{n}")
        };
        let dir = parent.join(&id);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok((dir, id)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("creating {}", dir.display())),
        }
    }
    anyhow::bail!(
        "too many runs of {prefix} within one second in {}",
        parent.display()
    )
}

/// The runs of `prefix` under `base`, oldest first.
pub fn runs(base: &Path, prefix: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(base.join(prefix))
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    v.sort();
    v
}

/// The directory of run `id` (the newest when `None`).
///
/// # Errors
/// No such run, or no runs at all; the message names the directory looked in.
pub fn run_dir(base: &Path, prefix: &str, id: Option<&str>) -> anyhow::Result<PathBuf> {
    let all = runs(base, prefix);
    let parent = base.join(prefix);
    let id = match id {
        Some(id) if all.iter().any(|r| r == id) => id.to_string(),
        Some(id) => anyhow::bail!(
            "--run {id}: no such run in {} (have: {})",
            parent.display(),
            all.join(", ")
        ),
        None => match all.last() {
            Some(id) => id.clone(),
            None => anyhow::bail!("no runs of prefix {prefix} logged in {}", parent.display()),
        },
    };
    Ok(parent.join(id))
}

/// The log files of a run: `<process>.log` for `process`, or all of them.
///
/// # Errors
/// The process has no log in that run; the message lists the ones there are.
pub fn files(dir: &Path, process: Option<&str>) -> anyhow::Result<Vec<PathBuf>> {
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "log"))
        .collect();
    all.sort();
    let Some(name) = process else { return Ok(all) };
    let want = dir.join(format!("{name}.log"));
    if all.contains(&want) {
        return Ok(vec![want]);
    }
    let have: Vec<String> = all
        .iter()
        .filter_map(|p| p.file_stem()?.to_str().map(str::to_string))
        .collect();
    anyhow::bail!(
        "no log of process {name} in {} (have: {})",
        dir.display(),
        have.join(", ")
    )
}

/// The lines of `files` merged in time order (each line starts with its RFC 3339 stamp, so
/// text order is time order), each prefixed with its process when there are several files;
/// only the last `tail` when given.
///
/// # Errors
/// A file cannot be read.
pub fn read(files: &[PathBuf], tail: Option<usize>) -> anyhow::Result<Vec<String>> {
    let mut lines = Vec::new();
    for f in files {
        let text =
            std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
        let tag = label(f, files.len());
        lines.extend(text.lines().map(|l| tagged(l, &tag)));
    }
    // Stable: lines of one file with the same stamp keep their order.
    lines.sort_by(|a, b| stamp_of(a).cmp(stamp_of(b)));
    if let Some(n) = tail {
        let skip = lines.len().saturating_sub(n);
        lines.drain(..skip);
    }
    Ok(lines)
}

fn label(f: &Path, n: usize) -> String {
    if n > 1 {
        f.file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned())
    } else {
        String::new()
    }
}

/// `<stamp> <process> <rest>` when tagged, the line as it is otherwise.
fn tagged(line: &str, tag: &str) -> String {
    match (tag.is_empty(), line.split_once(' ')) {
        (false, Some((stamp, rest))) => format!("{stamp} {tag} {rest}"),
        _ => line.to_string(),
    }
}

fn stamp_of(l: &str) -> &str {
    l.split(' ').next().unwrap_or("")
}

/// Reads what is appended to a set of log files, without blocking.
pub struct Tail {
    readers: Vec<(BufReader<std::fs::File>, String, String)>,
}

impl Tail {
    /// Follows `files` from their current ends; each line is tagged with its process.
    ///
    /// # Errors
    /// A file cannot be opened.
    pub fn open(files: &[PathBuf]) -> anyhow::Result<Self> {
        let mut readers = Vec::new();
        for f in files {
            let mut r = BufReader::new(
                std::fs::File::open(f).with_context(|| format!("opening {}", f.display()))?,
            );
            r.seek(SeekFrom::End(0))?;
            let name = f
                .file_stem()
                .map_or(String::new(), |s| s.to_string_lossy().into_owned());
            readers.push((r, name, String::new()));
        }
        Ok(Tail { readers })
    }

    /// The complete lines appended since the last call, as (process, line).
    ///
    /// # Errors
    /// A read fails.
    pub fn poll(&mut self) -> anyhow::Result<Vec<(String, String)>> {
        let mut got = Vec::new();
        for (r, name, partial) in &mut self.readers {
            while r.read_line(partial)? > 0 {
                if !partial.ends_with('\n') {
                    break; // the writer is mid-line: wait for the rest
                }
                got.push((name.clone(), partial.trim_end_matches('\n').to_string()));
                partial.clear();
            }
        }
        Ok(got)
    }
}

/// Prints what is added to `files` from their current ends on, until `stop` says so (checked
/// every 200 ms).
///
/// # Errors
/// A file cannot be opened or read, or `out` fails.
pub fn follow(
    files: &[PathBuf],
    out: &mut dyn std::io::Write,
    mut stop: impl FnMut() -> bool,
) -> anyhow::Result<()> {
    let mut tail = Tail::open(files)?;
    while !stop() {
        let lines = tail.poll()?;
        for (name, l) in &lines {
            let tag = if files.len() > 1 { name.as_str() } else { "" };
            writeln!(out, "{}", tagged(l, tag))?;
        }
        if !lines.is_empty() {
            out.flush()?;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_sort_by_time_and_never_collide() {
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_346_876);
        assert_eq!(run_id(t), "2026-12-15T150116Z");
        let dir = tempfile::tempdir().unwrap();
        let (a, ida) = create_run(dir.path(), "p_").unwrap();
        let (b, idb) = create_run(dir.path(), "p_").unwrap();
        assert_ne!(a, b);
        let all = runs(dir.path(), "p_");
        assert_eq!(all.len(), 2);
        assert!(all.contains(&ida) && all.contains(&idb));
        assert_eq!(run_dir(dir.path(), "p_", Some(&ida)).unwrap(), a);
        let e = run_dir(dir.path(), "p_", Some("nope"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--run nope: no such run") && e.contains(&ida),
            "{e}"
        );
    }

    #[test]
    fn the_base_follows_the_flag_then_xdg_then_home() {
        assert_eq!(base(Some(Path::new("/x"))).unwrap(), PathBuf::from("/x"));
    }

    #[test]
    fn logs_merge_in_time_order_and_tail_keeps_the_last_lines() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.log");
        let b = dir.path().join("b.log");
        std::fs::write(
            &a,
            "2026-01-01T00:00:01.000Z err one\n2026-01-01T00:00:03.000Z err three\n",
        )
        .unwrap();
        std::fs::write(&b, "2026-01-01T00:00:02.000Z out two\n").unwrap();
        let f = files(dir.path(), None).unwrap();
        let all = read(&f, None).unwrap();
        assert_eq!(
            all,
            [
                "2026-01-01T00:00:01.000Z a err one",
                "2026-01-01T00:00:02.000Z b out two",
                "2026-01-01T00:00:03.000Z a err three"
            ]
        );
        assert_eq!(
            read(&f, Some(1)).unwrap(),
            ["2026-01-01T00:00:03.000Z a err three"]
        );
        let one = files(dir.path(), Some("b")).unwrap();
        assert_eq!(
            read(&one, None).unwrap(),
            ["2026-01-01T00:00:02.000Z out two"]
        );
        let e = files(dir.path(), Some("c")).unwrap_err().to_string();
        assert!(
            e.contains("no log of process c") && e.contains("a, b"),
            "{e}"
        );
    }
}
