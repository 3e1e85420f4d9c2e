//! What kind of file a path holds, from its first bytes: an MCAP recording (the magic), a tip
//! CSV (a header with `accel_mps2` or `deflection_m`), a sweep CSV (`# hubwatch sweep` or a
//! `freq_hz` header). Commands use it to turn an obvious mix-up (a CSV given where a recording
//! is expected, a recording given as a CSV) into an error that names the right flag, before
//! the format's own parser reports something less helpful.

use std::io::Read;
use std::path::Path;

/// The MCAP magic, the first 8 bytes of every MCAP file.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// What a file looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// An MCAP recording.
    Mcap,
    /// A tip CSV (docs/csv.md).
    TipCsv,
    /// A sweep CSV (docs/csv.md).
    SweepCsv,
    /// Something else, or a file that cannot be read (the real reader reports why).
    Other,
}

impl FileKind {
    /// What it is, for a message.
    pub fn describe(self) -> &'static str {
        match self {
            FileKind::Mcap => "an MCAP recording",
            FileKind::TipCsv => "a tip CSV",
            FileKind::SweepCsv => "a sweep CSV",
            FileKind::Other => "not a hubwatch file",
        }
    }
}

/// The kind of the file at `path`, read from its first 4 KiB.
pub fn sniff(path: &Path) -> FileKind {
    let mut buf = [0u8; 4096];
    let n = match std::fs::File::open(path).and_then(|mut f| f.read(&mut buf)) {
        Ok(n) => n,
        Err(_) => return FileKind::Other,
    };
    sniff_bytes(&buf[..n])
}

/// [`sniff`] on the first bytes of a file.
pub fn sniff_bytes(head: &[u8]) -> FileKind {
    if head.starts_with(MCAP_MAGIC) {
        return FileKind::Mcap;
    }
    let Ok(text) =
        std::str::from_utf8(head).or_else(|e| std::str::from_utf8(&head[..e.valid_up_to()]))
    else {
        return FileKind::Other;
    };
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if line.starts_with("# hubwatch sweep") {
            return FileKind::SweepCsv;
        }
        if line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let has = |c: &str| cols.contains(&c);
        return if has("freq_hz") {
            FileKind::SweepCsv
        } else if has("accel_mps2") || has("deflection_m") {
            FileKind::TipCsv
        } else {
            FileKind::Other
        };
    }
    FileKind::Other
}

/// How `hubwatch replay` takes a file of this kind.
fn replay_usage(kind: FileKind, path: &str) -> Option<String> {
    match kind {
        FileKind::Mcap => Some(format!("`hubwatch replay {path}`")),
        FileKind::TipCsv => Some(format!("`hubwatch replay --tip-csv {path}`")),
        FileKind::SweepCsv => Some(format!("`hubwatch replay --sweep-csv {path}`")),
        FileKind::Other => None,
    }
}

/// `Err` with a message naming the right flag when `path` is plainly another kind of
/// hubwatch file than `want` (as `hubwatch replay`'s inputs see it); `Ok` when it is `want` or
/// unknown (the format's reader then says what is wrong).
///
/// # Errors
/// The mix-up, e.g. `x.csv is a tip CSV, not an MCAP recording: use `hubwatch replay --tip-csv x.csv``.
pub fn expect_for_replay(path: &Path, want: FileKind) -> Result<(), String> {
    let got = sniff(path);
    let p = path.display().to_string();
    if got == want {
        return Ok(());
    }
    match replay_usage(got, &p) {
        Some(usage) => Err(format!(
            "{p} is {}, not {}: use {usage}",
            got.describe(),
            want.describe()
        )),
        None if want == FileKind::Mcap
            && path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("csv")) =>
        {
            Err(format!(
                "{p} is a CSV file, not an MCAP recording: give accelerations with \
                 `--tip-csv {p}` and impedance sweeps with `--sweep-csv {p}` (docs/csv.md)"
            ))
        }
        None => Ok(()),
    }
}

/// For commands that read one CSV kind (`estimate`, `classify`, `calibrate`): `Err` when the
/// file is an MCAP recording or the other CSV kind.
///
/// # Errors
/// The mix-up, naming what the file is and what to do with it.
pub fn expect_csv(path: &Path, want: FileKind) -> Result<(), String> {
    let got = sniff(path);
    let p = path.display().to_string();
    match got {
        FileKind::Mcap => Err(format!(
            "{p} is an MCAP recording, not {}: publish it with `hubwatch replay {p}`",
            want.describe()
        )),
        FileKind::TipCsv | FileKind::SweepCsv if got != want => Err(format!(
            "{p} is {}, not {} (docs/csv.md)",
            got.describe(),
            want.describe()
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_is_told_from_its_first_bytes() {
        assert_eq!(sniff_bytes(b"\x89MCAP0\r\n\x01rest"), FileKind::Mcap);
        assert_eq!(
            sniff_bytes(b"# sigma_v_mps2=0.1\nt_s,force_n,deflection_m,accel_mps2\n0,0,0,0\n"),
            FileKind::TipCsv
        );
        assert_eq!(sniff_bytes(b"accel_mps2\n1.0\n"), FileKind::TipCsv);
        assert_eq!(
            sniff_bytes(b"# hubwatch sweep v1\n# bolt_id = 4\nfreq_hz,z_re_ohm,z_im_ohm\n"),
            FileKind::SweepCsv
        );
        assert_eq!(
            sniff_bytes(b"freq_hz, z_re_ohm, z_im_ohm\n"),
            FileKind::SweepCsv
        );
        assert_eq!(sniff_bytes(b"a,b,c\n1,2,3\n"), FileKind::Other);
        assert_eq!(sniff_bytes(b""), FileKind::Other);
        assert_eq!(sniff_bytes(&[0xff, 0xfe, 0x00]), FileKind::Other);
    }

    #[test]
    fn a_mix_up_names_the_right_flag() {
        let dir = tempfile::tempdir().unwrap();
        let tip = dir.path().join("tip.csv");
        std::fs::write(&tip, "t_s,accel_mps2\n0,1\n").unwrap();
        let sweep = dir.path().join("s.csv");
        std::fs::write(&sweep, "# hubwatch sweep v1\nfreq_hz,z_re_ohm,z_im_ohm\n").unwrap();
        let rec = dir.path().join("r.mcap");
        std::fs::write(&rec, b"\x89MCAP0\r\nxx").unwrap();
        let odd = dir.path().join("odd.csv");
        std::fs::write(&odd, "a,b\n").unwrap();
        let e = expect_for_replay(&tip, FileKind::Mcap).unwrap_err();
        assert!(
            e.contains("is a tip CSV, not an MCAP recording") && e.contains("--tip-csv"),
            "{e}"
        );
        let e = expect_for_replay(&sweep, FileKind::Mcap).unwrap_err();
        assert!(e.contains("--sweep-csv"), "{e}");
        let e = expect_for_replay(&odd, FileKind::Mcap).unwrap_err();
        assert!(e.contains("--tip-csv") && e.contains("--sweep-csv"), "{e}");
        let e = expect_for_replay(&rec, FileKind::TipCsv).unwrap_err();
        assert!(
            e.contains(&format!("`hubwatch replay {}`", rec.display())),
            "{e}"
        );
        let e = expect_for_replay(&tip, FileKind::SweepCsv).unwrap_err();
        assert!(e.contains("--tip-csv"), "{e}");
        assert!(expect_for_replay(&rec, FileKind::Mcap).is_ok());
        assert!(expect_for_replay(&dir.path().join("missing.mcap"), FileKind::Mcap).is_ok());
        assert!(
            expect_csv(&rec, FileKind::TipCsv)
                .unwrap_err()
                .contains("MCAP recording")
        );
        assert!(
            expect_csv(&sweep, FileKind::TipCsv)
                .unwrap_err()
                .contains("a sweep CSV")
        );
        assert!(expect_csv(&tip, FileKind::TipCsv).is_ok());
    }
}
