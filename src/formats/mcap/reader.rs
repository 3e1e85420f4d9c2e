//! Reading a recording back, round-1 (`hubwatch-raw-le`) or CDR (`cdr`/`ros2msg`): every
//! record must parse, chunk, data and summary CRCs must hold, every channel must be a
//! hubwatch service with the contract's schema and encoding, every payload must have the
//! contract's size. Allocation is bounded before it happens: no record may be longer than
//! [`record_limit`] of the file, string lengths are checked ([`super::bounds`]), and all
//! messages together may not decompress to more than [`MAX_EXPANSION`] × the file. What the
//! values mean (finite, increasing, ids) is checked by the caller before it publishes
//! (`tools::replay`); each message keeps its position for that.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use ::mcap::records::Record;
use ::mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::bounds::check_record;
use super::error::{McapError, SchemaMismatch};
use super::layout::{Decoded, Encoding, TYPE_KEY, decode, schema_data, type_of};
use crate::contract::{AccelSample, ImpedancePoint, ServiceKind, SweepHeader, service};

/// A message replay can publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// One acceleration sample.
    Accel(AccelSample),
    /// One sweep.
    Sweep(SweepHeader, Vec<ImpedancePoint>),
}

/// One input message read back from a recording (or built from a CSV), in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The service it goes to (iceoryx2 spelling, `hubwatch/accel/0`).
    pub service: String,
    /// Original acquisition time, ns: replay paces by the differences of these.
    pub t_orig_ns: u64,
    /// Where it came from, for error messages: `message 12` or `line 40`.
    pub position: String,
    /// The message.
    pub input: Input,
}

/// Where a recording stopped early, when partial files are accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct Truncation {
    /// Bytes read when the file ended.
    pub at_byte: u64,
    /// What the reader said.
    pub reason: String,
}

/// What a recording holds.
#[derive(Debug, Default)]
pub struct Recording {
    /// Input messages (accel and sweeps), in file order.
    pub inputs: Vec<Recorded>,
    /// Messages of output services (tip, bolts, truth, stats): checked, not replayed.
    pub outputs: u64,
    /// The encoding of its channels (the last channel's; a file mixes none).
    pub encoding: Option<Encoding>,
    /// Its metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Its attachments: name and size.
    pub attachments: Vec<(String, u64)>,
    /// Set when the file ended inside a record and partial files were accepted: everything
    /// before the last complete chunk was read.
    pub truncated: Option<Truncation>,
}

/// Messages may decompress to at most this many times the file's size in total.
pub const MAX_EXPANSION: u64 = 256;

/// The longest record (compressed or decompressed chunk included) a file of `file_len` bytes
/// may hold: its own size, and at least 16 MiB so a small file with one big chunk reads.
pub fn record_limit(file_len: usize) -> usize {
    file_len.max(16 << 20)
}

/// Reads and checks the recording at `path` (see [`Recording::from_bytes`]).
///
/// # Errors
/// An unreadable file, or the first problem, naming the file and the byte or message.
pub fn read_recording(path: &Path, partial: bool) -> Result<Recording, McapError> {
    let name = path.display().to_string();
    let buf = std::fs::read(path).map_err(|source| McapError::Io {
        path: name.clone(),
        source,
    })?;
    Recording::from_bytes(&name, &buf, partial)
}

struct ChannelInfo {
    topic: String,
    kind: ServiceKind,
    encoding: Encoding,
}

struct Reading<'a> {
    name: &'a str,
    file_bytes: u64,
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: HashMap<u16, ChannelInfo>,
    messages: u64,
    expanded: u64,
    rec: Recording,
}

impl Recording {
    /// Reads and checks the MCAP bytes `buf`; `name` is the file's name in errors. With
    /// `partial`, a file that ends inside a record (a killed recorder, a full disk) yields the
    /// messages of its complete chunks and says where it ended; a CRC mismatch or a bad
    /// length is an error all the same.
    ///
    /// # Errors
    /// Not MCAP, a corrupt or truncated record, a channel outside the contract, a payload of
    /// the wrong size: each naming `name` and the byte position or message number.
    pub fn from_bytes(name: &str, buf: &[u8], partial: bool) -> Result<Recording, McapError> {
        let opts = LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(record_limit(buf.len()));
        let mut reader = LinearReader::new_with_options(opts);
        let mut st = Reading {
            name,
            file_bytes: buf.len() as u64,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            messages: 0,
            expanded: 0,
            rec: Recording::default(),
        };
        let mut pos = 0usize;
        while let Some(ev) = reader.next_event() {
            match ev {
                Err(e) => {
                    let eof = matches!(e, ::mcap::McapError::UnexpectedEof) && pos == buf.len();
                    if eof && partial && st.messages > 0 {
                        st.rec.truncated = Some(Truncation {
                            at_byte: pos as u64,
                            reason: e.to_string(),
                        });
                        break;
                    }
                    return Err(st.corrupt(pos, e.to_string(), eof));
                }
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let take = n.min(buf.len() - pos);
                    reader.insert(take).copy_from_slice(&buf[pos..pos + take]);
                    reader.notify_read(take);
                    pos += take;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => st.record(opcode, data, pos)?,
            }
        }
        Ok(st.rec)
    }
}

impl Reading<'_> {
    fn corrupt(&self, pos: usize, reason: String, eof: bool) -> McapError {
        let reason = if eof && self.messages > 0 {
            format!(
                "{reason}; `--partial` replays the {} message(s) before it",
                self.messages
            )
        } else {
            reason
        };
        McapError::Corrupt {
            path: self.name.to_string(),
            message: self.messages + 1,
            read: self.messages,
            at_byte: pos as u64,
            file_bytes: self.file_bytes,
            reason,
        }
    }

    /// One record (read up to byte `pos`): schemas and channels are remembered, messages
    /// decoded, the rest skipped.
    fn record(&mut self, opcode: u8, data: &[u8], pos: usize) -> Result<(), McapError> {
        use ::mcap::records::op;
        if ![
            op::SCHEMA,
            op::CHANNEL,
            op::MESSAGE,
            op::METADATA,
            op::ATTACHMENT,
        ]
        .contains(&opcode)
        {
            return Ok(());
        }
        check_record(opcode, data).map_err(|why| self.corrupt(pos, why, false))?;
        let parsed = ::mcap::parse_record(opcode, data);
        match parsed.map_err(|e| self.corrupt(pos, e.to_string(), false))? {
            Record::Schema { header, data } => {
                let s = (header.name, header.encoding, data.into_owned());
                self.schemas.insert(header.id, s);
            }
            Record::Channel(c) => self.channel(c)?,
            Record::Message { header, data } => self.message(header.channel_id, &data, pos)?,
            Record::Metadata(m) => {
                self.rec.metadata.insert(m.name, m.metadata);
            }
            Record::Attachment { header, data, .. } => {
                self.rec.attachments.push((header.name, data.len() as u64));
            }
            _ => {}
        }
        Ok(())
    }

    fn channel(&mut self, c: ::mcap::records::Channel) -> Result<(), McapError> {
        let message = self.messages + 1;
        let kind = ServiceKind::from_name(&c.topic).ok_or_else(|| McapError::Topic {
            path: self.name.to_string(),
            message,
            topic: c.topic.clone(),
        })?;
        let (want, _) = type_of(kind);
        let schema = self.schemas.get(&c.schema_id);
        let encoding =
            schema.and_then(|(_, enc, _)| Encoding::of_channel(&c.message_encoding, enc));
        // The schema must be the contract's: by name, and for CDR (whose ROS 2 names carry no
        // version) by the contract type in the channel metadata or the schema text itself.
        let ok = |e: Encoding, (sname, _, sdata): &(String, String, Vec<u8>)| {
            *sname == e.schema_name(kind)
                && (e == Encoding::RawLe
                    || c.metadata.get(TYPE_KEY).map(String::as_str) == Some(want)
                    || *sdata == schema_data(e, kind))
        };
        match (encoding, schema) {
            (Some(e), Some(s)) if ok(e, s) => {
                self.rec.encoding = Some(e);
                let info = ChannelInfo {
                    topic: service::normalize(&c.topic).to_string(),
                    kind,
                    encoding: e,
                };
                self.channels.insert(c.id, info);
                Ok(())
            }
            _ => Err(McapError::Schema(Box::new(SchemaMismatch {
                path: self.name.to_string(),
                message,
                topic: c.topic.clone(),
                schema: schema.map_or("<none>".into(), |s| s.0.clone()),
                encoding: c.message_encoding.clone(),
                want,
                want_encoding: "cdr or hubwatch-raw-le",
            }))),
        }
    }

    fn message(&mut self, channel: u16, data: &[u8], pos: usize) -> Result<(), McapError> {
        self.expanded += data.len() as u64 + 64;
        if self.expanded > MAX_EXPANSION.saturating_mul(self.file_bytes.max(1 << 16)) {
            let why =
                format!("the messages decompress to more than {MAX_EXPANSION} times the file");
            return Err(self.corrupt(pos, why, false));
        }
        let Some(ch) = self.channels.get(&channel) else {
            let why = format!("channel {channel} was never declared");
            return Err(self.corrupt(pos, why, false));
        };
        self.messages += 1;
        let k = self.messages;
        let decoded = decode(ch.encoding, ch.kind, data).map_err(|what| McapError::Size {
            path: self.name.to_string(),
            message: k,
            topic: ch.topic.clone(),
            bytes: data.len(),
            what,
        })?;
        let (t_orig_ns, input) = match decoded {
            Decoded::Accel(s) => (s.t_acq_ns, Input::Accel(s)),
            Decoded::Sweep(h, pts) => (h.t_acq_ns, Input::Sweep(h, pts)),
            Decoded::Output => {
                self.rec.outputs += 1;
                return Ok(());
            }
        };
        self.rec.inputs.push(Recorded {
            service: ch.topic.clone(),
            t_orig_ns,
            position: format!("message {k}"),
            input,
        });
        Ok(())
    }
}
