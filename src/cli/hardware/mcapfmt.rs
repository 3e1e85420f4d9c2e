//! How hubwatch messages sit in an MCAP file, and reading a recording back with every check
//! replay needs before it publishes anything.
//!
//! - One channel per service; topic = service name (`hubwatch/accel/0`).
//! - Schema name = the contract type name (`hubwatch.AccelSample.v1`), schema encoding
//!   [`SCHEMA_ENCODING`], schema data = the type's field layout as JSON (`hubwatch contract`).
//! - Message encoding [`MESSAGE_ENCODING`]: the `#[repr(C)]` bytes, little-endian, exactly as in
//!   shared memory. A sweep is its 56-byte `SweepHeader` followed by `n_points` × 24-byte
//!   `ImpedancePoint`s.
//! - `log_time` = when the recorder received the message, `publish_time` = its `t_acq_ns` (both
//!   CLOCK_MONOTONIC ns of the recording host); MCAP `sequence` = the low 32 bits of `seq`
//!   (the full `seq` is in the payload).

use std::path::Path;

use anyhow::{Context, bail};

use crate::contract::{
    AccelSample, BoltStatus, BoltTruth, ImpedancePoint, ProcessStats, ServiceKind, SweepHeader,
    TipEstimate, TipTruth, service, type_name_of,
};

/// Message encoding of every hubwatch channel.
pub const MESSAGE_ENCODING: &str = "hubwatch-raw-le";
/// Schema encoding: the contract layout of the type as JSON.
pub const SCHEMA_ENCODING: &str = "hubwatch-layout-json";
/// MCAP profile written in the header.
pub const PROFILE: &str = "hubwatch";

const HEADER_SIZE: usize = size_of::<SweepHeader>();
const POINT_SIZE: usize = size_of::<ImpedancePoint>();

/// The schema (type) name and fixed payload size of a service kind; sweeps report the header.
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

/// The schema data of a type: its layout from the contract as JSON.
pub fn schema_data(type_name: &str) -> Vec<u8> {
    let rust = type_name
        .strip_prefix("hubwatch.")
        .and_then(|s| s.split('.').next())
        .unwrap_or("");
    let layouts: Vec<_> = crate::contract::layout::layouts()
        .into_iter()
        .filter(|l| {
            l.rust_name == rust || (rust == "ImpedancePoint" && l.rust_name == "SweepHeader")
        })
        .collect();
    serde_json::to_vec(&layouts).unwrap_or_default()
}

/// The bytes of one sweep message.
pub fn sweep_bytes(header: &SweepHeader, points: &[ImpedancePoint], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(bytemuck::bytes_of(header));
    out.extend_from_slice(bytemuck::cast_slice(points));
}

/// A message replay can publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// One acceleration sample.
    Accel(AccelSample),
    /// One sweep.
    Sweep(SweepHeader, Vec<ImpedancePoint>),
}

/// One message read back from a recording (or a CSV), in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The service it goes to.
    pub service: String,
    /// Original acquisition time, ns: replay paces by the differences of these.
    pub t_orig_ns: u64,
    /// The message.
    pub input: Input,
}

/// What a recording holds.
#[derive(Debug, Default)]
pub struct Recording {
    /// Input messages (accel and sweeps), in file order.
    pub inputs: Vec<Recorded>,
    /// Messages of output services (tip, bolts, truth, stats): checked, not replayed.
    pub outputs: u64,
}

/// Checks one sweep: `n_points` = the slice length, 1..=1601 points, `f_start`/`f_stop` = the
/// first/last frequency, strictly increasing, every value finite.
///
/// # Errors
/// The first violation, as text.
pub fn check_sweep(h: &SweepHeader, pts: &[ImpedancePoint]) -> Result<(), String> {
    let n = pts.len();
    if n == 0 || n > service::MAX_SWEEP_POINTS {
        return Err(format!(
            "{n} points, allowed 1..={}",
            service::MAX_SWEEP_POINTS
        ));
    }
    if h.n_points as usize != n {
        return Err(format!("header says {} points, slice has {n}", h.n_points));
    }
    for (i, p) in pts.iter().enumerate() {
        if !(p.freq_hz.is_finite() && p.z_re_ohm.is_finite() && p.z_im_ohm.is_finite()) {
            return Err(format!("point {i} is not finite"));
        }
        if i > 0 && p.freq_hz <= pts[i - 1].freq_hz {
            return Err(format!("freq_hz does not increase at point {i}"));
        }
    }
    if h.f_start_hz != pts[0].freq_hz || h.f_stop_hz != pts[n - 1].freq_hz {
        return Err(format!(
            "f_start/f_stop {}/{} Hz differ from the points {}/{} Hz",
            h.f_start_hz,
            h.f_stop_hz,
            pts[0].freq_hz,
            pts[n - 1].freq_hz
        ));
    }
    Ok(())
}

/// Reads and checks a whole recording: every record must parse (CRCs included), every channel
/// must be a hubwatch service with the contract's schema and encoding, every payload must have
/// the contract's size, and sweeps must pass [`check_sweep`].
///
/// # Errors
/// An unreadable file, or the first problem, naming the file and the message number (1-based,
/// in file order) or the byte position where reading stopped.
pub fn read_recording(path: &Path) -> anyhow::Result<Recording> {
    let name = path.display().to_string();
    let buf = std::fs::read(path).with_context(|| format!("reading {name}"))?;
    // Chunk CRCs are off by default in the mcap crate; a flipped bit must not reach replay.
    let stream =
        mcap::MessageStream::new_with_options(&buf, mcap::read::Options::ValidateChunkCrcs.into())
            .map_err(|e| anyhow::anyhow!("{name}: not an MCAP file: {e}"))?;
    let mut rec = Recording::default();
    for (i, m) in stream.enumerate() {
        let k = i + 1;
        let m = m.map_err(|e| {
            anyhow::anyhow!(
                "{name}: corrupt or truncated MCAP at message {k} ({} messages read, file {} bytes): {e}",
                k - 1,
                buf.len()
            )
        })?;
        let topic = &m.channel.topic;
        let kind = ServiceKind::from_name(topic).with_context(|| {
            format!("{name}: message {k}: topic {topic:?} is not a hubwatch service")
        })?;
        let (want, size) = type_of(kind);
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| (s.name.as_str(), s.encoding.as_str()));
        if schema != Some((want, SCHEMA_ENCODING)) || m.channel.message_encoding != MESSAGE_ENCODING
        {
            bail!(
                "{name}: message {k} on {topic}: unknown schema {:?} / encoding {:?} (expected {want} in {MESSAGE_ENCODING})",
                schema.map(|s| s.0).unwrap_or("<none>"),
                m.channel.message_encoding
            );
        }
        let data: &[u8] = &m.data;
        match kind {
            ServiceKind::Accel => {
                if data.len() != size {
                    bail!(
                        "{name}: message {k} on {topic}: {} bytes, an AccelSample has {size}",
                        data.len()
                    );
                }
                let s: AccelSample = bytemuck::pod_read_unaligned(data);
                rec.inputs.push(Recorded {
                    service: topic.clone(),
                    t_orig_ns: s.t_acq_ns,
                    input: Input::Accel(s),
                });
            }
            ServiceKind::Impedance => {
                if data.len() < HEADER_SIZE
                    || !(data.len() - HEADER_SIZE).is_multiple_of(POINT_SIZE)
                {
                    bail!(
                        "{name}: message {k} on {topic}: {} bytes is not a SweepHeader plus whole points",
                        data.len()
                    );
                }
                let h: SweepHeader = bytemuck::pod_read_unaligned(&data[..HEADER_SIZE]);
                let pts: Vec<ImpedancePoint> = data[HEADER_SIZE..]
                    .chunks_exact(POINT_SIZE)
                    .map(bytemuck::pod_read_unaligned)
                    .collect();
                check_sweep(&h, &pts).map_err(|e| {
                    anyhow::anyhow!("{name}: message {k} on {topic}: bad sweep: {e}")
                })?;
                rec.inputs.push(Recorded {
                    service: topic.clone(),
                    t_orig_ns: h.t_acq_ns,
                    input: Input::Sweep(h, pts),
                });
            }
            _ => {
                if data.len() != size {
                    bail!(
                        "{name}: message {k} on {topic}: {} bytes, {want} has {size}",
                        data.len()
                    );
                }
                rec.outputs += 1;
            }
        }
    }
    Ok(rec)
}
