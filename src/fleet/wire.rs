//! The payloads on Zenoh, in the one CDR encoding of [`crate::formats::cdr`] (recordings and
//! the Foxglove bridge use the same): a contract type is the encapsulation header `00 01 00 00`
//! followed by its `#[repr(C)]` bytes; a raw-data reply is a CDR `sequence<AccelSample>` (a
//! `u32` count, padding to 8, the samples' bytes exactly as in shared memory). This module only
//! gives the fleet's names to those calls; decoding checks the header and the length before it
//! copies anything.

use crate::contract::AccelSample;
use crate::formats::cdr;

/// The CDR encapsulation header for little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = cdr::ENCAPSULATION;

/// Why a payload could not be decoded (the CDR error, positions from the header's first byte).
pub type WireError = cdr::CdrError;

/// The CDR encoding of `m` as a new buffer.
pub fn to_vec<T: bytemuck::Pod>(m: &T) -> Vec<u8> {
    let mut v = Vec::with_capacity(4 + size_of::<T>());
    cdr::encode_fixed(m, &mut v);
    v
}

/// Decodes one `T` (named `type_name` in errors).
///
/// # Errors
/// A short buffer, a wrong header or a body of the wrong length.
pub fn decode<T: bytemuck::Pod>(data: &[u8], type_name: &'static str) -> Result<T, WireError> {
    cdr::decode_fixed(type_name, data)
}

/// The CDR encoding of `samples` as a `sequence<AccelSample>`.
pub fn encode_samples(samples: &[AccelSample]) -> Vec<u8> {
    let mut v = Vec::new();
    cdr::encode_sequence(samples, &mut v);
    v
}

/// Decodes a `sequence<AccelSample>`; the count must match the body exactly.
///
/// # Errors
/// A short buffer, a wrong header, or a count that does not match the bytes.
pub fn decode_samples(data: &[u8]) -> Result<Vec<AccelSample>, WireError> {
    cdr::decode_sequence("AccelSample", data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{Alarm, BoltStatus, ProcessStats, TipSummary};

    /// The fleet's own framing before it moved onto `formats::cdr`, kept verbatim as the
    /// reference the bytes on the wire must still equal.
    mod before {
        use crate::contract::AccelSample;
        pub fn to_vec<T: bytemuck::Pod>(m: &T) -> Vec<u8> {
            let mut v = vec![0x00, 0x01, 0x00, 0x00];
            v.extend_from_slice(bytemuck::bytes_of(m));
            v
        }
        pub fn encode_samples(samples: &[AccelSample]) -> Vec<u8> {
            let n = u32::try_from(samples.len()).unwrap_or(u32::MAX);
            let mut v = vec![0x00, 0x01, 0x00, 0x00];
            v.extend_from_slice(&n.to_le_bytes());
            v.extend_from_slice(&[0; 4]);
            v.extend_from_slice(bytemuck::cast_slice(&samples[..n as usize]));
            v
        }
    }

    #[test]
    fn the_bytes_on_the_wire_are_unchanged() {
        let s = TipSummary {
            seq: 0x0102_0304_0506_0708,
            samples: 7,
            peak_m: 1.5,
            latency_p99_ns: 9,
            ..Default::default()
        };
        assert_eq!(to_vec(&s), before::to_vec(&s));
        let b = BoltStatus {
            bolt_id: 4,
            status: 3,
            torque_ftlb: 80.5,
            ..Default::default()
        };
        assert_eq!(to_vec(&b), before::to_vec(&b));
        let mut p = ProcessStats {
            pid: 42,
            ..Default::default()
        };
        p.set_name("estimator");
        assert_eq!(to_vec(&p), before::to_vec(&p));
        let mut a = Alarm {
            seq: 5,
            kind: 1,
            ..Default::default()
        };
        a.set_name("classifier");
        assert_eq!(to_vec(&a), before::to_vec(&a));
        let v = to_vec(&s);
        assert_eq!(&v[4..12], &[8, 7, 6, 5, 4, 3, 2, 1]);
        // samples sits at offset 32 of the struct (after four u64).
        assert_eq!(&v[36..40], &7u32.to_le_bytes());
        assert_eq!(decode::<TipSummary>(&v, "TipSummary"), Ok(s));
        for n in [1u64, 2, 5, 1000] {
            let raw: Vec<AccelSample> = (0..n)
                .map(|i| AccelSample {
                    seq: i,
                    t_acq_ns: 100 * i,
                    accel_mps2: f64::from_bits(0x7ff8_0000_0000_0001 + i),
                    sensor_id: 3,
                    flags: 0,
                })
                .collect();
            let w = encode_samples(&raw);
            assert_eq!(w, before::encode_samples(&raw), "{n} samples");
            let back = decode_samples(&w).expect("decode");
            assert_eq!(
                bytemuck::cast_slice::<_, u8>(&back),
                bytemuck::cast_slice::<_, u8>(&raw)
            );
        }
        // The empty reply is now canonical CDR (no padding without an element); the old
        // padded form still decodes.
        assert_eq!(encode_samples(&[]), [0, 1, 0, 0, 0, 0, 0, 0]);
        assert_eq!(decode_samples(&before::encode_samples(&[])), Ok(Vec::new()));
    }

    #[test]
    fn bad_headers_and_lengths_are_named() {
        let v = to_vec(&TipSummary::default());
        assert!(matches!(
            decode::<TipSummary>(&v[..3], "TipSummary"),
            Err(WireError::Encapsulation(_))
        ));
        let mut be = v.clone();
        be[1] = 0;
        assert!(matches!(
            decode::<TipSummary>(&be, "TipSummary"),
            Err(WireError::Encapsulation(_))
        ));
        let e = decode::<TipSummary>(&v[..50], "TipSummary").unwrap_err();
        assert_eq!(
            e.to_string(),
            "TipSummary: 50 bytes of CDR, expected 92 (4 + 88)"
        );
        let s = encode_samples(&[AccelSample::default(); 5]);
        let e = decode_samples(&s[..s.len() - 1]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sequence<AccelSample>: 171 bytes of CDR, but the count at byte 4 says 5 element(s) \
             (172 bytes)"
        );
    }
}
