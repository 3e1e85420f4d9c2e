//! How one hubwatch message becomes MCAP bytes and back: the channel's encodings (round-1 raw
//! bytes, or CDR with ros2msg schemas), its topic and schema (name and data), and the payload codec per [`ServiceKind`]. The writer and the reader both
//! go through here, so the two cannot disagree.

use crate::contract::{
    AccelSample, BoltStatus, BoltTruth, ImpedancePoint, ProcessStats, ServiceKind, SweepHeader,
    TipEstimate, TipTruth, schema, type_name_of,
};
use crate::formats::cdr;

/// Message encoding of every hubwatch channel in the round-1 layout.
pub const MESSAGE_ENCODING: &str = "hubwatch-raw-le";
/// Schema encoding of the round-1 layout: the contract layout of the type as JSON.
pub const SCHEMA_ENCODING: &str = "hubwatch-layout-json";
/// Message encoding of the standard layout (what `ros2 bag record -s mcap` writes).
pub const CDR_ENCODING: &str = "cdr";
/// Schema encoding of the standard layout.
pub const ROS2MSG_ENCODING: &str = "ros2msg";
/// MCAP profile written in the header of a round-1 recording.
pub const PROFILE: &str = "hubwatch";
/// MCAP profile written in the header of a CDR recording (readable by ROS 2 tools).
pub const ROS2_PROFILE: &str = "ros2";
/// Channel metadata key holding the contract type name (`hubwatch.BoltStatus.v1`): the ROS 2
/// schema name has no version, this does.
pub const TYPE_KEY: &str = "hubwatch.type";

/// Bytes of a sweep's header in a message.
pub const HEADER_SIZE: usize = size_of::<SweepHeader>();
/// Bytes of one sweep point in a message.
pub const POINT_SIZE: usize = size_of::<ImpedancePoint>();

/// How a channel's messages are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Encoding {
    /// The shared-memory bytes as they are (`hubwatch-raw-le` / `hubwatch-layout-json`), round 1.
    RawLe,
    /// Plain CDR with ROS 2 message schemas (`cdr` / `ros2msg`), [`crate::formats::cdr`].
    Cdr,
}

impl Encoding {
    /// The MCAP message encoding string.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::RawLe => MESSAGE_ENCODING,
            Encoding::Cdr => CDR_ENCODING,
        }
    }

    /// The MCAP schema encoding string.
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Encoding::RawLe => SCHEMA_ENCODING,
            Encoding::Cdr => ROS2MSG_ENCODING,
        }
    }

    /// The MCAP header profile.
    pub fn profile(self) -> &'static str {
        match self {
            Encoding::RawLe => PROFILE,
            Encoding::Cdr => ROS2_PROFILE,
        }
    }

    /// The encoding a channel declares, if hubwatch knows it.
    pub fn of_channel(message_encoding: &str, schema_encoding: &str) -> Option<Encoding> {
        [Encoding::RawLe, Encoding::Cdr].into_iter().find(|e| {
            e.message_encoding() == message_encoding && e.schema_encoding() == schema_encoding
        })
    }

    /// The topic of service `name` (`/hubwatch/tip` for CDR, as ROS 2 writes topics).
    pub fn topic(self, name: &str) -> String {
        match self {
            Encoding::RawLe => name.to_string(),
            Encoding::Cdr => format!("/{}", crate::contract::service::normalize(name)),
        }
    }

    /// The schema name of a service kind's channel in this encoding.
    pub fn schema_name(self, kind: ServiceKind) -> String {
        match self {
            Encoding::RawLe => type_of(kind).0.to_string(),
            Encoding::Cdr => match kind {
                ServiceKind::Impedance => schema::SWEEP_ROS_NAME.to_string(),
                _ => schema::ros_name(rust_name(type_of(kind).0)),
            },
        }
    }
}

/// `hubwatch.AccelSample.v1` → `AccelSample`.
fn rust_name(type_name: &str) -> &str {
    type_name
        .strip_prefix("hubwatch.")
        .and_then(|s| s.split('.').next())
        .unwrap_or("")
}

/// The contract type name and fixed payload size of a service kind; sweeps report the header.
pub fn type_of(kind: ServiceKind) -> (&'static str, usize) {
    match kind {
        ServiceKind::Accel => (type_name_of::<AccelSample>(), size_of::<AccelSample>()),
        ServiceKind::Impedance => (type_name_of::<ImpedancePoint>(), HEADER_SIZE),
        ServiceKind::Tip => (type_name_of::<TipEstimate>(), size_of::<TipEstimate>()),
        ServiceKind::Bolts => (type_name_of::<BoltStatus>(), size_of::<BoltStatus>()),
        ServiceKind::TruthTip => (type_name_of::<TipTruth>(), size_of::<TipTruth>()),
        ServiceKind::TruthBolts => (type_name_of::<BoltTruth>(), size_of::<BoltTruth>()),
        ServiceKind::Stats => (type_name_of::<ProcessStats>(), size_of::<ProcessStats>()),
    }
}

/// The schema data of a service kind's channel in `encoding`: for [`Encoding::RawLe`] its
/// layout from the contract as JSON (a sweep's schema holds both the header and the point
/// layout), for [`Encoding::Cdr`] its ROS 2 message definition with dependencies.
pub fn schema_data(encoding: Encoding, kind: ServiceKind) -> Vec<u8> {
    let rust = rust_name(type_of(kind).0);
    match encoding {
        Encoding::RawLe => {
            let layouts: Vec<_> = crate::contract::layout::layouts()
                .into_iter()
                .filter(|l| {
                    l.rust_name == rust
                        || (rust == "ImpedancePoint" && l.rust_name == "SweepHeader")
                })
                .collect();
            // Serialising plain layout structs cannot fail; an empty schema would only make
            // the file less self-describing, never unreadable.
            serde_json::to_vec(&layouts).unwrap_or_default()
        }
        Encoding::Cdr => {
            let name = if kind == ServiceKind::Impedance {
                schema::SWEEP
            } else {
                rust
            };
            schema::ros2msg_schema(name)
                .unwrap_or_default()
                .into_bytes()
        }
    }
}

/// Encodes a fixed-size message into `out` (cleared first).
pub fn encode_fixed<T: bytemuck::Pod>(encoding: Encoding, m: &T, out: &mut Vec<u8>) {
    match encoding {
        Encoding::RawLe => {
            out.clear();
            out.extend_from_slice(bytemuck::bytes_of(m));
        }
        Encoding::Cdr => cdr::encode_fixed(m, out),
    }
}

/// Encodes one sweep into `out` (cleared first; reuse it, and no allocation happens once it
/// has grown to the largest sweep).
pub fn encode_sweep(
    encoding: Encoding,
    header: &SweepHeader,
    points: &[ImpedancePoint],
    out: &mut Vec<u8>,
) {
    match encoding {
        Encoding::RawLe => {
            out.clear();
            out.extend_from_slice(bytemuck::bytes_of(header));
            out.extend_from_slice(bytemuck::cast_slice(points));
        }
        Encoding::Cdr => cdr::encode_sweep(header, points, out),
    }
}

/// A message decoded from its bytes.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// One acceleration sample.
    Accel(AccelSample),
    /// One sweep: its header and points (the header's `n_points` is not checked here).
    Sweep(SweepHeader, Vec<ImpedancePoint>),
    /// A message of an output service (tip, bolts, truth, stats), of the right size.
    Output,
}

/// Decodes `data` as a message of `kind`; `Err` says what was wrong.
///
/// # Errors
/// A payload whose size (or CDR header, or sweep count) does not fit the type.
pub fn decode(encoding: Encoding, kind: ServiceKind, data: &[u8]) -> Result<Decoded, String> {
    match encoding {
        Encoding::RawLe => decode_raw(kind, data),
        Encoding::Cdr => decode_cdr(kind, data).map_err(|e| e.to_string()),
    }
}

fn decode_cdr(kind: ServiceKind, data: &[u8]) -> Result<Decoded, cdr::CdrError> {
    let (name, _) = type_of(kind);
    Ok(match kind {
        ServiceKind::Accel => Decoded::Accel(cdr::decode_fixed(name, data)?),
        ServiceKind::Impedance => {
            let (h, p) = cdr::decode_sweep(data)?;
            Decoded::Sweep(h, p)
        }
        ServiceKind::Tip => {
            cdr::decode_fixed::<TipEstimate>(name, data).map(|_| Decoded::Output)?
        }
        ServiceKind::Bolts => {
            cdr::decode_fixed::<BoltStatus>(name, data).map(|_| Decoded::Output)?
        }
        ServiceKind::TruthTip => {
            cdr::decode_fixed::<TipTruth>(name, data).map(|_| Decoded::Output)?
        }
        ServiceKind::TruthBolts => {
            cdr::decode_fixed::<BoltTruth>(name, data).map(|_| Decoded::Output)?
        }
        ServiceKind::Stats => {
            cdr::decode_fixed::<ProcessStats>(name, data).map(|_| Decoded::Output)?
        }
    })
}

fn decode_raw(kind: ServiceKind, data: &[u8]) -> Result<Decoded, String> {
    let (type_name, size) = type_of(kind);
    match kind {
        ServiceKind::Accel if data.len() == size => {
            Ok(Decoded::Accel(bytemuck::pod_read_unaligned(data)))
        }
        ServiceKind::Accel => Err(format!("an AccelSample has {size}")),
        ServiceKind::Impedance => {
            if data.len() < HEADER_SIZE || !(data.len() - HEADER_SIZE).is_multiple_of(POINT_SIZE) {
                return Err("not a SweepHeader plus whole points".into());
            }
            let h: SweepHeader = bytemuck::pod_read_unaligned(&data[..HEADER_SIZE]);
            // Bounded by the message, which is bounded by the file already read.
            let pts = data[HEADER_SIZE..]
                .chunks_exact(POINT_SIZE)
                .map(bytemuck::pod_read_unaligned)
                .collect();
            Ok(Decoded::Sweep(h, pts))
        }
        _ if data.len() == size => Ok(Decoded::Output),
        _ => Err(format!("{type_name} has {size}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_encodes_to_header_then_points_and_decodes_back() {
        let h = SweepHeader {
            seq: 7,
            t_acq_ns: 11,
            bolt_id: 4,
            n_points: 2,
            f_start_hz: 1.0,
            f_stop_hz: 2.0,
            excitation_v: 1.0,
            ..Default::default()
        };
        let pts = [
            ImpedancePoint {
                freq_hz: 1.0,
                z_re_ohm: -0.0,
                z_im_ohm: f64::MIN_POSITIVE,
            },
            ImpedancePoint {
                freq_hz: 2.0,
                z_re_ohm: 3.5,
                z_im_ohm: -1e300,
            },
        ];
        let mut buf = Vec::new();
        encode_sweep(Encoding::RawLe, &h, &pts, &mut buf);
        assert_eq!(buf.len(), 56 + 2 * 24);
        assert_eq!(&buf[..8], &7u64.to_le_bytes());
        assert_eq!(&buf[56..64], &1.0f64.to_le_bytes());
        let d = decode(Encoding::RawLe, ServiceKind::Impedance, &buf).unwrap();
        assert_eq!(d, Decoded::Sweep(h, pts.to_vec()));
        // Bit for bit, signed zero included.
        let Decoded::Sweep(_, back) = d else { panic!() };
        assert_eq!(back[0].z_re_ohm.to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn sizes_that_do_not_fit_the_type_are_refused() {
        assert!(decode(Encoding::RawLe, ServiceKind::Accel, &[0; 31]).is_err());
        assert!(decode(Encoding::RawLe, ServiceKind::Impedance, &[0; 55]).is_err());
        assert!(decode(Encoding::RawLe, ServiceKind::Impedance, &[0; 56 + 23]).is_err());
        assert_eq!(
            decode(Encoding::RawLe, ServiceKind::Impedance, &[0; 56]),
            Ok(Decoded::Sweep(SweepHeader::default(), Vec::new()))
        );
        let e = decode(Encoding::RawLe, ServiceKind::Tip, &[0; 3]).unwrap_err();
        assert!(e.contains("hubwatch.TipEstimate"), "{e}");
    }
}
