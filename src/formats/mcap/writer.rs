//! Writing a recording: one channel per service ([`McapWriter::add_service`]), metadata and
//! attachments, each message with its receipt time, its acquisition stamp and the low bits of its `seq` (layout in
//! [`super`]). Payload bytes go through [`super::layout`]; a reused buffer keeps the
//! per-message path free of allocation once it has grown to the largest message.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};

use ::mcap::records::MessageHeader;

use super::error::McapError;
use super::layout::{Encoding, TYPE_KEY, encode_fixed, encode_sweep, schema_data, type_of};
use crate::contract::{ImpedancePoint, ServiceKind, SweepHeader};

/// Uncompressed bytes per chunk: a killed recorder loses at most the chunk being written
/// (and [`McapWriter::flush`] closes one early).
pub const CHUNK_BYTES: u64 = 256 << 10;

/// A channel of the file: one service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    id: u16,
    kind: ServiceKind,
}

impl Channel {
    /// The kind of service the channel records.
    pub fn kind(self) -> ServiceKind {
        self.kind
    }
}

/// When a message was received and what it says about itself, for its MCAP record header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamps {
    /// The message's `seq` (the record keeps its low 32 bits).
    pub seq: u64,
    /// When the recorder received it: CLOCK_REALTIME ns in a CDR recording (what viewers put
    /// on their timeline), CLOCK_MONOTONIC ns in a round-1 one.
    pub log_time_ns: u64,
    /// Its own acquisition stamp, CLOCK_MONOTONIC ns.
    pub publish_time_ns: u64,
}

/// An MCAP file being written (zstd-compressed chunks).
pub struct McapWriter<W: Write + Seek = BufWriter<File>> {
    inner: ::mcap::Writer<W>,
    encoding: Encoding,
    path: String,
    buf: Vec<u8>,
}

impl McapWriter<BufWriter<File>> {
    /// Creates (truncates) `path` and writes the MCAP header: for tests and tools that make
    /// scratch files; `record` writes through [`super::output`] instead.
    ///
    /// # Errors
    /// The file cannot be created, or the header cannot be written.
    pub fn create(path: &std::path::Path, encoding: Encoding) -> Result<Self, McapError> {
        let name = path.display().to_string();
        let file = File::create(path).map_err(|source| McapError::Io {
            path: name.clone(),
            source,
        })?;
        Self::new(BufWriter::new(file), &name, encoding)
    }
}

impl<W: Write + Seek> McapWriter<W> {
    /// Starts an MCAP stream on `w`; `name` names it in errors.
    ///
    /// # Errors
    /// The header cannot be written.
    pub fn new(w: W, name: &str, encoding: Encoding) -> Result<Self, McapError> {
        let inner = ::mcap::WriteOptions::new()
            .compression(Some(::mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_BYTES))
            .profile(encoding.profile())
            .library(concat!("hubwatch ", env!("CARGO_PKG_VERSION")))
            .create(w)
            .map_err(|source| McapError::Write {
                path: name.to_string(),
                source,
            })?;
        Ok(McapWriter {
            inner,
            encoding,
            path: name.to_string(),
            buf: Vec::with_capacity(1 << 16),
        })
    }

    fn err(&self) -> impl Fn(::mcap::McapError) -> McapError + '_ {
        |source| McapError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// Adds the channel of service `name` (of `kind`) with its schema; its topic is
    /// `/hubwatch/...` in a CDR recording.
    ///
    /// # Errors
    /// The writer fails.
    pub fn add_service(&mut self, name: &str, kind: ServiceKind) -> Result<Channel, McapError> {
        let e = self.encoding;
        let data = schema_data(e, kind);
        let r = self
            .inner
            .add_schema(&e.schema_name(kind), e.schema_encoding(), &data);
        let schema = r.map_err(self.err())?;
        let mut meta = BTreeMap::new();
        if e == Encoding::Cdr {
            meta.insert(TYPE_KEY.to_string(), type_of(kind).0.to_string());
        }
        let r = self
            .inner
            .add_channel(schema, &e.topic(name), e.message_encoding(), &meta);
        let id = r.map_err(self.err())?;
        Ok(Channel { id, kind })
    }

    /// Writes a metadata record `name` with `entries`.
    ///
    /// # Errors
    /// The writer fails.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), McapError> {
        let m = ::mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        let r = self.inner.write_metadata(&m);
        r.map_err(self.err())
    }

    /// Attaches a file's bytes (the calibration in use) as `name`, stamped `time_ns`.
    ///
    /// # Errors
    /// The writer fails.
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        data: &[u8],
        time_ns: u64,
    ) -> Result<(), McapError> {
        let a = ::mcap::Attachment {
            log_time: time_ns,
            create_time: time_ns,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        };
        let r = self.inner.attach(&a);
        r.map_err(self.err())
    }

    fn header(channel: Channel, s: Stamps) -> MessageHeader {
        MessageHeader {
            channel_id: channel.id,
            // The record's sequence is 32 bits; the full seq is in the payload.
            sequence: s.seq as u32,
            log_time: s.log_time_ns,
            publish_time: s.publish_time_ns,
        }
    }

    /// Writes one fixed-size message on `channel`.
    ///
    /// # Errors
    /// The writer fails.
    pub fn write_fixed<T: bytemuck::Pod>(
        &mut self,
        channel: Channel,
        stamps: Stamps,
        m: &T,
    ) -> Result<(), McapError> {
        encode_fixed(self.encoding, m, &mut self.buf);
        let r = self
            .inner
            .write_to_known_channel(&Self::header(channel, stamps), &self.buf);
        r.map_err(self.err())
    }

    /// Writes one fixed-size message given as its wire bytes (as [`Self::write_fixed`] would
    /// encode the value they are).
    ///
    /// # Errors
    /// The writer fails.
    pub fn write_bytes(
        &mut self,
        channel: Channel,
        stamps: Stamps,
        bytes: &[u8],
    ) -> Result<(), McapError> {
        self.buf.clear();
        if self.encoding == Encoding::Cdr {
            self.buf
                .extend_from_slice(&crate::formats::cdr::ENCAPSULATION);
        }
        self.buf.extend_from_slice(bytes);
        let r = self
            .inner
            .write_to_known_channel(&Self::header(channel, stamps), &self.buf);
        r.map_err(self.err())
    }

    /// Writes one sweep on `channel`.
    ///
    /// # Errors
    /// The writer fails.
    pub fn write_sweep(
        &mut self,
        channel: Channel,
        stamps: Stamps,
        header: &SweepHeader,
        points: &[ImpedancePoint],
    ) -> Result<(), McapError> {
        encode_sweep(self.encoding, header, points, &mut self.buf);
        let r = self
            .inner
            .write_to_known_channel(&Self::header(channel, stamps), &self.buf);
        r.map_err(self.err())
    }

    /// Closes the chunk in progress and flushes it to the file: everything written so far is
    /// then readable from a partial file (`replay --partial`).
    ///
    /// # Errors
    /// The writer fails.
    pub fn flush(&mut self) -> Result<(), McapError> {
        let r = self.inner.flush();
        r.map_err(self.err())
    }

    /// Writes the summary and footer; the stream is complete after this. Returns the stream.
    ///
    /// # Errors
    /// The writer fails.
    pub fn finish(mut self) -> Result<W, McapError> {
        let r = self.inner.finish();
        r.map_err(self.err())?;
        Ok(self.inner.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::super::reader::{Input, Recording};
    use super::*;
    use crate::contract::{AccelSample, TipEstimate};

    #[test]
    fn what_is_written_reads_back_bit_for_bit_in_order() {
        for e in [Encoding::RawLe, Encoding::Cdr] {
            round_trip(e);
        }
    }

    fn round_trip(e: Encoding) {
        let mut cur = std::io::Cursor::new(Vec::new());
        {
            let mut w = McapWriter::new(&mut cur, "mem", e).unwrap();
            let a = w
                .add_service("hubwatch/accel/0", ServiceKind::Accel)
                .unwrap();
            let z = w
                .add_service("hubwatch/impedance/4", ServiceKind::Impedance)
                .unwrap();
            let t = w.add_service("hubwatch/tip", ServiceKind::Tip).unwrap();
            for seq in 0..100u64 {
                let s = AccelSample {
                    seq,
                    t_acq_ns: 1_000 + seq,
                    accel_mps2: (seq as f64).sin() * 1e-300,
                    sensor_id: 0,
                    flags: 0,
                };
                let st = Stamps {
                    seq,
                    log_time_ns: 2_000 + seq,
                    publish_time_ns: s.t_acq_ns,
                };
                w.write_fixed(a, st, &s).unwrap();
                w.write_fixed(t, st, &TipEstimate::default()).unwrap();
            }
            let h = SweepHeader {
                seq: 3,
                bolt_id: 4,
                n_points: 1,
                ..Default::default()
            };
            let p = [ImpedancePoint {
                freq_hz: 5.0,
                z_re_ohm: 6.0,
                z_im_ohm: 7.0,
            }];
            let st = Stamps {
                seq: 3,
                log_time_ns: 0,
                publish_time_ns: 0,
            };
            w.write_sweep(z, st, &h, &p).unwrap();
            w.finish().unwrap();
        }
        let rec = Recording::from_bytes("mem", cur.get_ref(), false).unwrap();
        assert_eq!(rec.encoding, Some(e));
        assert_eq!(rec.outputs, 100);
        assert_eq!(rec.inputs.len(), 101);
        for (k, r) in rec.inputs.iter().take(100).enumerate() {
            let Input::Accel(s) = &r.input else {
                panic!("{r:?}")
            };
            assert_eq!(s.seq, k as u64);
            let want = (k as f64).sin() * 1e-300;
            assert_eq!(s.accel_mps2.to_bits(), want.to_bits());
            assert_eq!(r.position, format!("message {}", 2 * k + 1));
        }
        let Input::Sweep(h, p) = &rec.inputs[100].input else {
            panic!()
        };
        assert_eq!((h.seq, h.bolt_id, p.len(), p[0].z_im_ohm), (3, 4, 1, 7.0));
        assert_eq!(rec.inputs[100].service, "hubwatch/impedance/4");
    }

    #[test]
    fn truncation_and_garbage_name_the_file_and_the_message() {
        let mut cur = std::io::Cursor::new(Vec::new());
        {
            let mut w = McapWriter::new(&mut cur, "mem", Encoding::RawLe).unwrap();
            let a = w
                .add_service("hubwatch/accel/0", ServiceKind::Accel)
                .unwrap();
            let st = Stamps {
                seq: 0,
                log_time_ns: 0,
                publish_time_ns: 0,
            };
            for _ in 0..10 {
                w.write_fixed(a, st, &AccelSample::default()).unwrap();
            }
            w.finish().unwrap();
        }
        let bytes = cur.into_inner();
        // Cut inside the first chunk: nothing can be read.
        let e = Recording::from_bytes("x.mcap", &bytes[..60], false).unwrap_err();
        assert!(
            e.to_string().starts_with(
                "x.mcap: corrupt or truncated MCAP at message 1 (byte 60 of 60, 0 messages read"
            ),
            "{e}"
        );
        // Cut after the chunk (in the summary): every message was read, then the file ends.
        let n = bytes.len() - 10;
        let e = Recording::from_bytes("x.mcap", &bytes[..n], false).unwrap_err();
        let want = format!(
            "x.mcap: corrupt or truncated MCAP at message 11 (byte {n} of {n}, 10 messages read): \
             MCAP file ended in the middle of a record; `--partial` replays the 10 message(s) before it"
        );
        assert!(e.to_string().starts_with(&want), "{e}");
        let rec = Recording::from_bytes("x.mcap", &bytes[..n], true).unwrap();
        assert_eq!(rec.inputs.len(), 10);
        assert_eq!(rec.truncated.unwrap().at_byte, n as u64);
        let e = Recording::from_bytes("y.mcap", b"not mcap at all", false).unwrap_err();
        assert!(e.to_string().starts_with("y.mcap: "), "{e}");
    }
}
