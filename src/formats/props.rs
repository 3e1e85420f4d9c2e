//! Closing the classes of bad input for the readers of recordings and CSV files: property
//! tests (arbitrary truncations, bit flips, overwritten lengths, arbitrary text never panic,
//! and give a value or an error naming the position) and the checked-in corpus under
//! `tests/data/corpus/{mcap,csv}/`, each file with the error it must give (`expected.tsv`;
//! the CSV corpus runs in `tools::replay`, whose checks it needs).
//! `HUBWATCH_BLESS=1` rewrites the MCAP corpus files from [`base_recording`] (never the
//! expected errors: those are written by hand).

use std::path::{Path, PathBuf};

use proptest::prelude::*;

use super::mcap::{Encoding, McapWriter, Recording, Stamps};
use super::sweep_csv::parse_sweep_csv;
use super::tip_csv::parse_accel_csv;
use crate::contract::{AccelSample, ImpedancePoint, ServiceKind, SweepHeader, TipEstimate};

/// A small CDR recording: 300 accel samples, 300 tip estimates and 3 sweeps, in 3+ chunks.
fn base_recording() -> Vec<u8> {
    let mut cur = std::io::Cursor::new(Vec::new());
    let mut w = McapWriter::new(&mut cur, "mem", Encoding::Cdr).unwrap();
    let a = w
        .add_service("hubwatch/accel/0", ServiceKind::Accel)
        .unwrap();
    let t = w.add_service("hubwatch/tip", ServiceKind::Tip).unwrap();
    let z = w
        .add_service("hubwatch/impedance/4", ServiceKind::Impedance)
        .unwrap();
    for seq in 0..300u64 {
        let s = AccelSample {
            seq,
            t_acq_ns: 1_000_000 * seq,
            accel_mps2: (seq as f64 * 0.1).sin(),
            sensor_id: 0,
            flags: 0,
        };
        let st = Stamps {
            seq,
            log_time_ns: 1_700_000_000_000_000_000 + s.t_acq_ns,
            publish_time_ns: s.t_acq_ns,
        };
        w.write_fixed(a, st, &s).unwrap();
        w.write_fixed(t, st, &TipEstimate::default()).unwrap();
        if seq % 100 == 0 {
            let pts: Vec<ImpedancePoint> = (0..50)
                .map(|i| ImpedancePoint {
                    freq_hz: 1000.0 + f64::from(i),
                    z_re_ohm: 1.0,
                    z_im_ohm: -1.0,
                })
                .collect();
            let h = SweepHeader {
                seq: seq / 100,
                t_acq_ns: s.t_acq_ns,
                bolt_id: 4,
                n_points: 50,
                f_start_hz: 1000.0,
                f_stop_hz: 1049.0,
                excitation_v: 1.0,
                ..Default::default()
            };
            w.write_sweep(z, st, &h, &pts).unwrap();
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
    cur.into_inner()
}

fn read(bytes: &[u8], partial: bool) -> Result<Recording, String> {
    Recording::from_bytes("p.mcap", bytes, partial).map_err(|e| e.to_string())
}

/// An error must name the file and a position (a byte or a message number).
fn names_a_position(e: &str) -> bool {
    e.starts_with("p.mcap: ") && (e.contains("byte ") || e.contains("message "))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn truncated_recordings_fail_with_a_position_or_read_a_prefix(cut in 0usize..1_000_000) {
        let base = base_recording();
        let cut = cut % base.len();
        match read(&base[..cut], false) {
            Ok(r) => prop_assert!(false, "a cut file read whole: {} inputs", r.inputs.len()),
            Err(e) => prop_assert!(names_a_position(&e), "{e}"),
        }
        // With --partial, whatever is read is a prefix of the whole.
        if let Ok(r) = read(&base[..cut], true) {
            let whole = read(&base, false).unwrap();
            prop_assert!(r.inputs.len() <= whole.inputs.len());
            prop_assert_eq!(&r.inputs[..], &whole.inputs[..r.inputs.len()]);
        }
    }

    #[test]
    fn bit_flips_never_panic_and_errors_name_a_position(at in any::<usize>(), bit in 0u8..8) {
        let mut b = base_recording();
        let at = at % b.len();
        b[at] ^= 1 << bit;
        if let Err(e) = read(&b, false) {
            prop_assert!(names_a_position(&e), "{e}");
        }
    }

    #[test]
    fn overwritten_lengths_never_allocate_past_the_bound(at in any::<usize>(), v in any::<u64>()) {
        // Eight bytes overwritten anywhere: a record, chunk or string length among them.
        let mut b = base_recording();
        let at = at % (b.len() - 8);
        b[at..at + 8].copy_from_slice(&v.to_le_bytes());
        if let Err(e) = read(&b, false) {
            prop_assert!(names_a_position(&e), "{e}");
        }
    }

    #[test]
    fn arbitrary_tip_csv_text_gives_values_or_a_line(text in "[0-9a-z_,.#\\-\\n eE]{0,300}") {
        match parse_accel_csv(Path::new("t.csv"), &format!("t_s,accel_mps2\n{text}")) {
            Ok(c) => {
                prop_assert_eq!(c.accel.len(), c.lines.len());
                prop_assert!(c.lines.windows(2).all(|w| w[0] < w[1]));
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("t.csv:"), "{e}");
            }
        }
    }

    #[test]
    fn arbitrary_sweep_csv_text_gives_points_or_a_line(text in "[0-9a-z_,.#=\\-\\n eE]{0,300}") {
        let head = crate::formats::sweep_csv::SWEEP_CSV_HEADER;
        match parse_sweep_csv("s.csv", &format!("{head}\n{text}")) {
            Ok(f) => prop_assert!(f.sweep.freq_hz().len() <= crate::contract::service::MAX_SWEEP_POINTS),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("s.csv:"), "{e}");
            }
        }
    }
}

/// The directory of one corpus (`mcap`, `csv`).
pub fn corpus(kind: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/corpus")
        .join(kind)
}

/// The crafted MCAP cases: name and bytes.
fn corpus_bytes() -> Vec<(&'static str, Vec<u8>)> {
    let b = base_recording();
    let n = b.len();
    let mut flip = b.clone();
    flip[n / 3] ^= 0x10;
    // The first chunk record: opcode at 8 + header record; find it by opcode scan.
    let chunk = b
        .iter()
        .skip(8)
        .position(|&x| x == 0x06)
        .map_or(0, |p| p + 8);
    let mut big_len = b.clone();
    big_len[chunk + 1..chunk + 9].copy_from_slice(&(1u64 << 48).to_le_bytes());
    let mut big_chunk = b.clone();
    // uncompressed_size sits after opcode (1), length (8), start (8), end (8).
    big_chunk[chunk + 25..chunk + 33].copy_from_slice(&(1u64 << 48).to_le_bytes());
    let mut flip_chunk = b.clone();
    flip_chunk[chunk + 80] ^= 0x01;
    vec![
        ("truncated_in_magic.mcap", b[..5].to_vec()),
        ("bit_flip_in_first_chunk.mcap", flip_chunk),
        (
            "cdr_big_endian_payload.mcap",
            one_message(ServiceKind::Accel, &[0, 0, 0, 0]),
        ),
        (
            "sweep_count_mismatch.mcap",
            one_message(ServiceKind::Impedance, &sweep_bad_count()),
        ),
        ("truncated_in_first_chunk.mcap", b[..chunk + 40].to_vec()),
        ("truncated_in_summary.mcap", b[..n - 20].to_vec()),
        ("bit_flip_in_chunk.mcap", flip),
        ("crafted_record_length.mcap", big_len),
        ("crafted_uncompressed_size.mcap", big_chunk),
        ("not_mcap.mcap", b"hubwatch is not an MCAP file\n".to_vec()),
    ]
}

/// A CDR sweep whose point count says 1000 while one point follows.
fn sweep_bad_count() -> Vec<u8> {
    let mut v = Vec::new();
    crate::formats::cdr::encode_sweep(
        &SweepHeader::default(),
        &[ImpedancePoint::default()],
        &mut v,
    );
    v[60..64].copy_from_slice(&1000u32.to_le_bytes());
    v
}

/// A well-formed CDR recording of one message of `kind` with `payload` as its bytes.
fn one_message(kind: ServiceKind, payload: &[u8]) -> Vec<u8> {
    use super::mcap::layout::{TYPE_KEY, schema_data, type_of};
    let e = Encoding::Cdr;
    let mut cur = std::io::Cursor::new(Vec::new());
    let mut w = ::mcap::Writer::new(&mut cur).unwrap();
    let s = w
        .add_schema(
            &e.schema_name(kind),
            e.schema_encoding(),
            &schema_data(e, kind),
        )
        .unwrap();
    let meta = [(TYPE_KEY.to_string(), type_of(kind).0.to_string())].into();
    let topic = if kind == ServiceKind::Accel {
        "/hubwatch/accel/0"
    } else {
        "/hubwatch/impedance/4"
    };
    let ch = w.add_channel(s, topic, "cdr", &meta).unwrap();
    let h = ::mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 1,
        publish_time: 1,
    };
    w.write_to_known_channel(&h, payload).unwrap();
    w.finish().unwrap();
    drop(w);
    cur.into_inner()
}

/// Reads `expected.tsv` of a corpus: file name, tab, the start of the error it must give.
pub fn expected(kind: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(corpus(kind).join("expected.tsv")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (f, e) = l.split_once('\t').unwrap();
            (f.to_string(), e.to_string())
        })
        .collect()
}

#[test]
fn every_mcap_corpus_file_gives_its_error() {
    if std::env::var_os("HUBWATCH_BLESS").is_some() {
        for (name, bytes) in corpus_bytes() {
            std::fs::write(corpus("mcap").join(name), bytes).unwrap();
        }
    }
    let cases = expected("mcap");
    assert_eq!(
        cases.len(),
        corpus_bytes().len(),
        "a case without its expected error"
    );
    for (file, want) in cases {
        let bytes = std::fs::read(corpus("mcap").join(&file)).unwrap();
        let e = Recording::from_bytes(&file, &bytes, false)
            .map(|r| format!("read {} inputs", r.inputs.len()))
            .unwrap_or_else(|e| e.to_string());
        assert!(e.starts_with(&want), "{file}: got\n{e}\nwant\n{want}");
    }
}
