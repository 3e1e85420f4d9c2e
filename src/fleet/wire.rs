//! The payload framing on Zenoh: CDR, little-endian (the 4-byte encapsulation header
//! `00 01 00 00`) followed by the struct's bytes. The contract types are `#[repr(C)]` with
//! every field at its natural alignment and no padding, so their bytes *are* their CDR
//! encoding. A raw-data reply is a CDR `sequence<AccelSample>`: a `u32` count, 4 bytes of
//! alignment padding, then the samples' bytes exactly as in shared memory. Decoding checks the
//! header and the length before it copies anything. (To be unified with `formats::cdr`.)

use crate::contract::AccelSample;

/// The CDR encapsulation header for little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// Shorter than the 4-byte header.
    #[error("{len} bytes: too short for the CDR header")]
    Short {
        /// Bytes received.
        len: usize,
    },
    /// Not `00 01 00 00`.
    #[error("CDR header {got:02x?} is not little-endian plain CDR (00 01 00 00)")]
    Header {
        /// The header found.
        got: [u8; 4],
    },
    /// The body is not the type's size.
    #[error("{type_name}: body is {got} bytes at byte 4, the type is {want}")]
    Length {
        /// The type expected.
        type_name: &'static str,
        /// Body bytes found.
        got: usize,
        /// Bytes the type needs.
        want: usize,
    },
    /// A sequence whose count does not match its body.
    #[error("sequence of {count} × {elem} bytes needs {want} body bytes, got {got}")]
    Sequence {
        /// The declared count.
        count: u32,
        /// Element size.
        elem: usize,
        /// Body bytes needed.
        want: usize,
        /// Body bytes found.
        got: usize,
    },
}

/// Appends the CDR encoding of `m` to `out`.
pub fn encode<T: bytemuck::Pod>(m: &T, out: &mut Vec<u8>) {
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(bytemuck::bytes_of(m));
}

/// The CDR encoding of `m` as a new buffer.
pub fn to_vec<T: bytemuck::Pod>(m: &T) -> Vec<u8> {
    let mut v = Vec::with_capacity(4 + size_of::<T>());
    encode(m, &mut v);
    v
}

fn body(data: &[u8]) -> Result<&[u8], WireError> {
    let Some((head, body)) = data.split_first_chunk::<4>() else {
        return Err(WireError::Short { len: data.len() });
    };
    if *head != CDR_LE_HEADER {
        return Err(WireError::Header { got: *head });
    }
    Ok(body)
}

/// Decodes one `T` (named `type_name` in errors).
///
/// # Errors
/// A short buffer, a wrong header or a body of the wrong length.
pub fn decode<T: bytemuck::Pod>(data: &[u8], type_name: &'static str) -> Result<T, WireError> {
    let b = body(data)?;
    if b.len() != size_of::<T>() {
        return Err(WireError::Length {
            type_name,
            got: b.len(),
            want: size_of::<T>(),
        });
    }
    Ok(bytemuck::pod_read_unaligned(b))
}

/// The CDR encoding of `samples` as a `sequence<AccelSample>`.
pub fn encode_samples(samples: &[AccelSample]) -> Vec<u8> {
    let n = u32::try_from(samples.len()).unwrap_or(u32::MAX);
    let mut v = Vec::with_capacity(12 + size_of_val(samples));
    v.extend_from_slice(&CDR_LE_HEADER);
    v.extend_from_slice(&n.to_le_bytes());
    v.extend_from_slice(&[0; 4]);
    v.extend_from_slice(bytemuck::cast_slice(&samples[..n as usize]));
    v
}

/// Decodes a `sequence<AccelSample>`; the count must match the body exactly.
///
/// # Errors
/// A short buffer, a wrong header, or a count that does not match the bytes.
pub fn decode_samples(data: &[u8]) -> Result<Vec<AccelSample>, WireError> {
    let b = body(data)?;
    let Some((count, rest)) = b.split_first_chunk::<8>() else {
        return Err(WireError::Short { len: data.len() });
    };
    let n = u32::from_le_bytes([count[0], count[1], count[2], count[3]]);
    let elem = size_of::<AccelSample>();
    let want = (n as usize).saturating_mul(elem);
    if rest.len() != want {
        return Err(WireError::Sequence {
            count: n,
            elem,
            want,
            got: rest.len(),
        });
    }
    Ok(rest
        .chunks_exact(elem)
        .map(bytemuck::pod_read_unaligned)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::TipSummary;

    #[test]
    fn a_summary_is_header_plus_its_le_fields() {
        let s = TipSummary {
            seq: 0x0102_0304_0506_0708,
            samples: 7,
            peak_m: 1.5,
            ..Default::default()
        };
        let v = to_vec(&s);
        assert_eq!(v.len(), 4 + 88);
        assert_eq!(&v[..4], &[0, 1, 0, 0]);
        assert_eq!(&v[4..12], &[8, 7, 6, 5, 4, 3, 2, 1]);
        // samples sits at offset 32 of the struct (after four u64).
        assert_eq!(&v[36..40], &7u32.to_le_bytes());
        assert_eq!(&v[52..60], &1.5f64.to_le_bytes());
        assert_eq!(decode::<TipSummary>(&v, "TipSummary"), Ok(s));
    }

    #[test]
    fn bad_headers_and_lengths_are_named() {
        let v = to_vec(&TipSummary::default());
        assert_eq!(
            decode::<TipSummary>(&v[..3], "TipSummary"),
            Err(WireError::Short { len: 3 })
        );
        let mut be = v.clone();
        be[1] = 0;
        assert!(matches!(
            decode::<TipSummary>(&be, "TipSummary"),
            Err(WireError::Header { .. })
        ));
        let e = decode::<TipSummary>(&v[..50], "TipSummary").unwrap_err();
        assert_eq!(
            e.to_string(),
            "TipSummary: body is 46 bytes at byte 4, the type is 88"
        );
    }

    #[test]
    fn samples_round_trip_bit_for_bit_and_counts_are_checked() {
        let s: Vec<AccelSample> = (0..5)
            .map(|i| AccelSample {
                seq: i,
                t_acq_ns: 100 * i,
                accel_mps2: f64::from_bits(0x7ff8_0000_0000_0001 + i),
                sensor_id: 3,
                flags: 0,
            })
            .collect();
        let v = encode_samples(&s);
        assert_eq!(v.len(), 12 + 5 * 32);
        assert_eq!(&v[4..8], &5u32.to_le_bytes());
        let back = decode_samples(&v).expect("decode");
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&back),
            bytemuck::cast_slice::<_, u8>(&s)
        );
        let e = decode_samples(&v[..v.len() - 1]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sequence of 5 × 32 bytes needs 160 body bytes, got 159"
        );
    }
}
