//! The recorder's writer thread: messages copied out of shared memory go through a bounded
//! queue to a thread that encodes, compresses and writes them, so a slow disk or a zstd chunk
//! never stalls the subscribers. A full queue drops the message (the caller counts it per
//! service) instead of blocking; the thread closes a chunk after a second without messages so
//! a killed recorder loses little.

use std::fs::File;
use std::io::BufWriter;
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};

use crate::contract::{ImpedancePoint, SweepHeader};
use crate::formats::mcap::{Channel, McapError, McapWriter, Stamps};

/// Messages the queue holds: 1.3 s at 50 kHz.
pub const QUEUE: usize = 1 << 16;
/// The largest fixed-size wire type, bytes (`ProcessStats`).
pub const MAX_FIXED: usize = 144;

/// One message on its way to the file.
pub enum Item {
    /// A fixed-size message as its wire bytes (`len` of them).
    Fixed {
        /// Its channel.
        ch: Channel,
        /// Its record stamps.
        st: Stamps,
        /// Bytes used.
        len: u8,
        /// The bytes.
        bytes: [u8; MAX_FIXED],
    },
    /// A sweep (copied: sweeps come a few per second).
    Sweep {
        /// Its channel.
        ch: Channel,
        /// Its record stamps.
        st: Stamps,
        /// The header.
        header: SweepHeader,
        /// The points.
        points: Vec<ImpedancePoint>,
    },
}

impl Item {
    /// A fixed-size message from its wire bytes (`None` if longer than [`MAX_FIXED`]).
    pub fn fixed(ch: Channel, st: Stamps, b: &[u8]) -> Option<Item> {
        let mut bytes = [0u8; MAX_FIXED];
        bytes.get_mut(..b.len())?.copy_from_slice(b);
        Some(Item::Fixed {
            ch,
            st,
            len: b.len() as u8,
            bytes,
        })
    }
}

type Writer = McapWriter<BufWriter<File>>;

/// The queue and the thread behind it.
pub struct Sink {
    tx: Option<Sender<Item>>,
    thread: Option<JoinHandle<Result<Writer, McapError>>>,
}

/// What became of one pushed message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Queued for the file.
    Queued,
    /// The queue was full: the message is lost (count it).
    Dropped,
    /// The writer thread stopped (a write failed): [`Sink::finish`] says why.
    Failed,
}

fn run(mut w: Writer, rx: Receiver<Item>) -> Result<Writer, McapError> {
    loop {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(Item::Fixed { ch, st, len, bytes }) => {
                w.write_bytes(ch, st, &bytes[..usize::from(len)])?;
            }
            Ok(Item::Sweep {
                ch,
                st,
                header,
                points,
            }) => w.write_sweep(ch, st, &header, &points)?,
            Err(RecvTimeoutError::Timeout) => w.flush()?,
            Err(RecvTimeoutError::Disconnected) => return Ok(w),
        }
    }
}

impl Sink {
    /// Starts the writer thread on `w`.
    ///
    /// # Errors
    /// The thread cannot be spawned.
    pub fn start(w: Writer) -> std::io::Result<Sink> {
        let (tx, rx) = bounded(QUEUE);
        let thread = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || run(w, rx))?;
        Ok(Sink {
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// Queues one message without blocking.
    pub fn push(&self, item: Item) -> Pushed {
        let Some(tx) = self.tx.as_ref() else {
            return Pushed::Failed;
        };
        match tx.try_send(item) {
            Ok(()) => Pushed::Queued,
            Err(TrySendError::Full(_)) => Pushed::Dropped,
            Err(TrySendError::Disconnected(_)) => Pushed::Failed,
        }
    }

    /// Lets the thread write everything queued, and returns its writer (or its error).
    ///
    /// # Errors
    /// The first write that failed, or a panic of the thread.
    pub fn finish(mut self) -> Result<Writer, McapError> {
        drop(self.tx.take());
        let t = self.thread.take();
        match t.map(JoinHandle::join) {
            Some(Ok(r)) => r,
            _ => Err(McapError::Io {
                path: "record-writer thread".into(),
                source: std::io::Error::other("the writer thread panicked"),
            }),
        }
    }
}
