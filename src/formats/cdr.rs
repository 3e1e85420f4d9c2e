//! Plain little-endian CDR (XCDR1, what ROS 2 and Foxglove call `cdr`) of the wire types: the
//! 4-byte encapsulation header `00 01 00 00`, then the `#[repr(C)]` bytes unchanged (natural
//! alignment, no padding: they are already CDR). A sweep is its header, a `uint32` point
//! count, the padding that aligns the first `float64` to 8 (when there are points), then the
//! points. A `sequence<T>` of a fixed-size type (the fleet's raw-data replies) is a `uint32`
//! count, the padding that aligns the first element to 8 (when there is one), then the
//! elements. The schemas are [`crate::contract::schema`]; MCAP recordings, the Foxglove bridge
//! and the fleet on Zenoh ([`crate::fleet::wire`]) all encode through here.

use crate::contract::{ImpedancePoint, SweepHeader};

/// The encapsulation header of little-endian plain CDR.
pub const ENCAPSULATION: [u8; 4] = [0, 1, 0, 0];

const HEADER: usize = size_of::<SweepHeader>();
const POINT: usize = size_of::<ImpedancePoint>();
/// Where a sweep's points start after the encapsulation: header, count, padding to 8.
const POINTS_AT: usize = (HEADER + 4).next_multiple_of(8);

/// Why bytes are not the CDR of a contract type. Positions count from the first byte of the
/// message (the encapsulation header).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// Fewer than 4 bytes, or an encapsulation other than little-endian plain CDR.
    #[error("CDR encapsulation at byte 0 is {0}, expected 00 01 00 00 (little-endian plain CDR)")]
    Encapsulation(String),
    /// A fixed-size type of the wrong length.
    #[error("{type_name}: {got} bytes of CDR, expected {want} (4 + {size})", size = want - 4)]
    Size {
        /// The contract type.
        type_name: &'static str,
        /// Bytes found.
        got: usize,
        /// Bytes expected.
        want: usize,
    },
    /// A sequence whose count does not match its length.
    #[error(
        "sequence<{type_name}>: {got} bytes of CDR, but the count at byte 4 says {count} \
         element(s) ({want} bytes)"
    )]
    Sequence {
        /// The element type.
        type_name: &'static str,
        /// Bytes found.
        got: usize,
        /// The count.
        count: u32,
        /// Bytes the count needs.
        want: u64,
    },
    /// A sweep whose point count does not match its length.
    #[error(
        "sweep: {got} bytes of CDR, but the point count at byte {at} says {count} point(s) ({want} bytes)"
    )]
    Sweep {
        /// Bytes found.
        got: usize,
        /// Where the count is.
        at: usize,
        /// The count.
        count: u32,
        /// Bytes the count needs.
        want: u64,
    },
}

fn check_encapsulation(data: &[u8]) -> Result<&[u8], CdrError> {
    match data {
        [0, 1, 0, 0, rest @ ..] => Ok(rest),
        _ => Err(CdrError::Encapsulation(
            data.iter()
                .take(4)
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" "),
        )),
    }
}

/// Encodes a fixed-size message into `out` (cleared first; no allocation once it has grown).
pub fn encode_fixed<T: bytemuck::Pod>(m: &T, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&ENCAPSULATION);
    out.extend_from_slice(bytemuck::bytes_of(m));
}

/// Encodes one sweep into `out` (cleared first).
pub fn encode_sweep(header: &SweepHeader, points: &[ImpedancePoint], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&ENCAPSULATION);
    out.extend_from_slice(bytemuck::bytes_of(header));
    // More points than u32 can count never reach here: a sweep is ≤ MAX_SWEEP_POINTS.
    out.extend_from_slice(&(points.len() as u32).to_le_bytes());
    if !points.is_empty() {
        out.resize(4 + POINTS_AT, 0);
        out.extend_from_slice(bytemuck::cast_slice(points));
    }
}

/// Where the elements of a `sequence<T>` start after the encapsulation: the count, padded to
/// 8 (every contract type holds a `u64` or `f64`, so it is 8-aligned).
const SEQ_AT: usize = 8;

/// Encodes a `sequence<T>` of a fixed-size type into `out` (cleared first). At most
/// `u32::MAX` elements are written.
pub fn encode_sequence<T: bytemuck::Pod>(items: &[T], out: &mut Vec<u8>) {
    out.clear();
    let n = u32::try_from(items.len()).unwrap_or(u32::MAX);
    out.reserve(4 + SEQ_AT + size_of_val(items));
    out.extend_from_slice(&ENCAPSULATION);
    out.extend_from_slice(&n.to_le_bytes());
    if n > 0 {
        out.resize(4 + SEQ_AT, 0);
        out.extend_from_slice(bytemuck::cast_slice(&items[..n as usize]));
    }
}

/// Decodes a `sequence<T>` of a fixed-size type named `type_name`, its count checked against
/// the length before anything is allocated. An empty sequence may carry the alignment
/// padding or not.
///
/// # Errors
/// A wrong encapsulation header, a message shorter than the count, or a count that does not
/// match the length.
pub fn decode_sequence<T: bytemuck::Pod>(
    type_name: &'static str,
    data: &[u8],
) -> Result<Vec<T>, CdrError> {
    let body = check_encapsulation(data)?;
    let Some(count) = body.first_chunk::<4>() else {
        return Err(CdrError::Size {
            type_name: "sequence (count)",
            got: data.len(),
            want: 8,
        });
    };
    let count = u32::from_le_bytes(*count);
    let elem = size_of::<T>();
    let want = SEQ_AT as u64 + u64::from(count) * elem as u64;
    let empty_ok = count == 0 && (body.len() == 4 || body.len() == SEQ_AT);
    if !empty_ok && body.len() as u64 != want {
        return Err(CdrError::Sequence {
            type_name,
            got: data.len(),
            count,
            want: 4 + want,
        });
    }
    Ok(body
        .get(SEQ_AT..)
        .unwrap_or_default()
        .chunks_exact(elem)
        .map(bytemuck::pod_read_unaligned)
        .collect())
}

/// Decodes the CDR of a fixed-size type `T` named `type_name`.
///
/// # Errors
/// A wrong encapsulation header or length.
pub fn decode_fixed<T: bytemuck::Pod>(type_name: &'static str, data: &[u8]) -> Result<T, CdrError> {
    let body = check_encapsulation(data)?;
    if body.len() != size_of::<T>() {
        return Err(CdrError::Size {
            type_name,
            got: data.len(),
            want: 4 + size_of::<T>(),
        });
    }
    Ok(bytemuck::pod_read_unaligned(body))
}

/// Decodes the CDR of one sweep: its header and its points' bytes (whole points, checked
/// against the count before anything is allocated).
///
/// # Errors
/// A wrong encapsulation header, a message shorter than a header and count, or a count that
/// does not match the length.
pub fn decode_sweep(data: &[u8]) -> Result<(SweepHeader, Vec<ImpedancePoint>), CdrError> {
    let body = check_encapsulation(data)?;
    let Some(count) = body.get(HEADER..HEADER + 4) else {
        return Err(CdrError::Size {
            type_name: "sweep (header and count)",
            got: data.len(),
            want: 4 + HEADER + 4,
        });
    };
    let count = u32::from_le_bytes([count[0], count[1], count[2], count[3]]);
    let want = if count == 0 {
        (HEADER + 4) as u64
    } else {
        POINTS_AT as u64 + u64::from(count) * POINT as u64
    };
    if body.len() as u64 != want {
        return Err(CdrError::Sweep {
            got: data.len(),
            at: 4 + HEADER,
            count,
            want: 4 + want,
        });
    }
    let h = bytemuck::pod_read_unaligned(&body[..HEADER]);
    let pts = body
        .get(POINTS_AT..)
        .unwrap_or_default()
        .chunks_exact(POINT)
        .map(bytemuck::pod_read_unaligned)
        .collect();
    Ok((h, pts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::*;

    // The `cdr` crate (serde, used by ROS 2 clients in Rust) is the independent reference: it
    // encodes field by field with CDR's alignment rules and knows nothing of our layouts.
    fn reference<T: serde::Serialize>(v: &T) -> Vec<u8> {
        cdr::serialize::<_, _, cdr::CdrLe>(v, cdr::Infinite).unwrap()
    }

    fn ours<T: bytemuck::Pod>(v: &T) -> Vec<u8> {
        let mut o = Vec::new();
        encode_fixed(v, &mut o);
        o
    }

    #[test]
    fn wire_bytes_are_cdr_byte_for_byte_for_every_type() {
        // Distinct, non-zero values in every field so a misplaced field cannot pass.
        let a = AccelSample {
            seq: 1,
            t_acq_ns: 2,
            accel_mps2: -3.5,
            sensor_id: 4,
            flags: 5,
        };
        let h = SweepHeader {
            seq: 6,
            t_acq_ns: 7,
            bolt_id: 8,
            n_points: 9,
            f_start_hz: 10.5,
            f_stop_hz: 11.5,
            excitation_v: 12.5,
            flags: 13,
            _reserved: 14,
        };
        let p = ImpedancePoint {
            freq_hz: 15.0,
            z_re_ohm: -16.0,
            z_im_ohm: 17.0,
        };
        let t = TipEstimate {
            seq: 18,
            source_seq: 19,
            t_acq_ns: 20,
            t_est_ns: 21,
            deflection_m: 0.22,
            velocity_mps: 0.23,
            sigma_m: 0.24,
            innovation_mps2: 0.25,
            flags: 26,
            _reserved: 27,
        };
        let b = BoltStatus {
            seq: 28,
            source_seq: 29,
            t_acq_ns: 30,
            t_est_ns: 31,
            bolt_id: 32,
            status: 33,
            torque_ftlb: 34.0,
            torque_lo_ftlb: 35.0,
            torque_hi_ftlb: 36.0,
            damping_ratio: 0.037,
            damage_index: 0.038,
            reason: 39,
            _reserved: 40,
        };
        let tt = TipTruth {
            seq: 41,
            t_acq_ns: 42,
            deflection_m: 0.43,
            force_n: 44.0,
        };
        let bt = BoltTruth {
            seq: 45,
            source_seq: 46,
            t_acq_ns: 47,
            bolt_id: 48,
            _reserved: 49,
            torque_ftlb: 50.0,
        };
        let mut s = ProcessStats {
            seq: 51,
            t_ns: 52,
            pid: 53,
            role: 54,
            received: 55,
            published: 56,
            dropped: 57,
            invalid: 58,
            restarts: 59,
            latency_p50_ns: 60,
            latency_p99_ns: 61,
            latency_p999_ns: 62,
            latency_max_ns: 63,
            latency_count: 64,
            flags: 65,
            _reserved: 66,
            ..Default::default()
        };
        s.set_name("estimator");
        assert_eq!(ours(&a), reference(&a));
        assert_eq!(ours(&h), reference(&h));
        assert_eq!(ours(&p), reference(&p));
        assert_eq!(ours(&t), reference(&t));
        assert_eq!(ours(&b), reference(&b));
        assert_eq!(ours(&tt), reference(&tt));
        assert_eq!(ours(&bt), reference(&bt));
        assert_eq!(ours(&s), reference(&s));
        let ts = crate::contract::fleet::TipSummary {
            seq: 70,
            t_start_ns: 71,
            t_end_ns: 72,
            t_pub_ns: 73,
            samples: 74,
            gaps: 75,
            last_m: 76.5,
            peak_m: -77.5,
            rms_m: 78.5,
            sigma_m: 79.5,
            latency_p99_ns: 80,
            flags: 81,
            _reserved: 82,
        };
        let mut al = crate::contract::fleet::Alarm {
            seq: 90,
            run_ns: 91,
            t_ns: 92,
            t_pub_ns: 93,
            kind: 94,
            severity: 95,
            subject: 96,
            value: 97,
            previous: 98,
            _reserved: 99,
            ..Default::default()
        };
        al.name[..10].copy_from_slice(b"classifier");
        assert_eq!(ours(&ts), reference(&ts));
        assert_eq!(ours(&al), reference(&al));
        // Every type with a layout is covered above.
        assert_eq!(layout::layouts().len(), 10);
        assert_eq!(decode_fixed::<BoltStatus>("b", &ours(&b)), Ok(b));
    }

    #[derive(serde::Serialize)]
    struct Sweep {
        header: SweepHeader,
        points: Vec<ImpedancePoint>,
    }

    #[test]
    fn a_sweep_is_header_count_padding_points_as_cdr_says() {
        let header = SweepHeader {
            seq: 3,
            bolt_id: 2,
            n_points: 2,
            ..Default::default()
        };
        for n in [0usize, 1, 2, 5] {
            let points: Vec<ImpedancePoint> = (0..n)
                .map(|i| ImpedancePoint {
                    freq_hz: i as f64,
                    z_re_ohm: -(i as f64),
                    z_im_ohm: 0.5,
                })
                .collect();
            let mut o = Vec::new();
            encode_sweep(&header, &points, &mut o);
            let r = reference(&Sweep {
                header,
                points: points.clone(),
            });
            assert_eq!(o, r, "{n} points");
            assert_eq!(o.len(), if n == 0 { 64 } else { 68 + 24 * n });
            assert_eq!(decode_sweep(&o), Ok((header, points)));
        }
    }

    #[test]
    fn a_sequence_is_count_padding_elements_as_cdr_says() {
        for n in [0u64, 1, 3] {
            let items: Vec<AccelSample> = (0..n)
                .map(|i| AccelSample {
                    seq: i + 1,
                    t_acq_ns: 10 * i,
                    accel_mps2: f64::from_bits(0x7ff8_0000_0000_0001 + i),
                    sensor_id: 2,
                    flags: 1,
                })
                .collect();
            let mut o = Vec::new();
            encode_sequence(&items, &mut o);
            assert_eq!(o, reference(&items), "{n} samples");
            let back: Vec<AccelSample> = decode_sequence("AccelSample", &o).expect("decodes");
            assert_eq!(
                bytemuck::cast_slice::<_, u8>(&back),
                bytemuck::cast_slice::<_, u8>(&items)
            );
        }
        let mut o = Vec::new();
        encode_sequence(&[AccelSample::default(); 2], &mut o);
        assert_eq!(
            decode_sequence::<AccelSample>("AccelSample", &o[..o.len() - 1])
                .unwrap_err()
                .to_string(),
            "sequence<AccelSample>: 75 bytes of CDR, but the count at byte 4 says 2 element(s) \
             (76 bytes)"
        );
        // An empty sequence with its padding (what gateways before this sent) still decodes.
        let padded = [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        assert_eq!(decode_sequence::<AccelSample>("a", &padded), Ok(Vec::new()));
        assert!(decode_sequence::<AccelSample>("a", &padded[..6]).is_err());
    }

    #[test]
    fn bad_cdr_names_the_byte() {
        assert_eq!(
            decode_fixed::<AccelSample>("a", &[0, 0, 0, 0])
                .unwrap_err()
                .to_string(),
            "CDR encapsulation at byte 0 is 00 00 00 00, expected 00 01 00 00 (little-endian plain CDR)"
        );
        let e = decode_fixed::<AccelSample>("hubwatch.AccelSample.v1", &[0, 1, 0, 0, 9]);
        assert_eq!(
            e.unwrap_err().to_string(),
            "hubwatch.AccelSample.v1: 5 bytes of CDR, expected 36 (4 + 32)"
        );
        let mut o = Vec::new();
        encode_sweep(
            &SweepHeader::default(),
            &[ImpedancePoint::default()],
            &mut o,
        );
        o[60..64].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            decode_sweep(&o).unwrap_err().to_string(),
            "sweep: 92 bytes of CDR, but the point count at byte 60 says 4294967295 point(s) \
             (103079215148 bytes)"
        );
        assert!(decode_sweep(&o[..63]).is_err());
    }
}
