//! The one error type of [`super`]: every variant names the file, and those about a message
//! name its number (1-based, in file order) and its topic.

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapError {
    /// The file could not be read, created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start as an MCAP file (no magic, or an unreadable header).
    #[error("{path}: not an MCAP file: {reason}")]
    NotMcap {
        /// The file.
        path: String,
        /// What the MCAP reader said.
        reason: String,
    },
    /// A record could not be read: truncation, a CRC mismatch, a bad length.
    #[error(
        "{path}: corrupt or truncated MCAP at message {message} (byte {at_byte} of {file_bytes}, {read} messages read): {reason}"
    )]
    Corrupt {
        /// The file.
        path: String,
        /// The message being read when it failed (1-based).
        message: u64,
        /// Messages read before it.
        read: u64,
        /// How far reading had got, bytes: the record at fault ends at or before this.
        at_byte: u64,
        /// Size of the file, bytes.
        file_bytes: u64,
        /// What the MCAP reader said.
        reason: String,
    },
    /// A channel whose topic is not a hubwatch service.
    #[error("{path}: message {message}: topic {topic:?} is not a hubwatch service")]
    Topic {
        /// The file.
        path: String,
        /// The message (1-based).
        message: u64,
        /// Its topic.
        topic: String,
    },
    /// A channel whose schema or encoding is not the contract's.
    #[error(transparent)]
    Schema(Box<SchemaMismatch>),
    /// A payload whose size does not fit the type.
    #[error("{path}: message {message} on {topic}: {bytes} bytes, {what}")]
    Size {
        /// The file.
        path: String,
        /// The message (1-based).
        message: u64,
        /// Its topic.
        topic: String,
        /// Its size.
        bytes: usize,
        /// What the size should have been.
        what: String,
    },
    /// The MCAP writer failed.
    #[error("{path}: writing MCAP: {source}")]
    Write {
        /// The file.
        path: String,
        /// The mcap crate's error.
        source: ::mcap::McapError,
    },
}

/// A channel whose schema or encoding is not the contract's (boxed in [`McapError`]: it is
/// the largest case).
#[derive(Debug, thiserror::Error)]
#[error(
    "{path}: message {message} on {topic}: unknown schema {schema:?} / encoding {encoding:?} (expected {want} in {want_encoding})"
)]
pub struct SchemaMismatch {
    /// The file.
    pub path: String,
    /// The message (1-based).
    pub message: u64,
    /// Its topic.
    pub topic: String,
    /// The schema name found (`<none>` without one).
    pub schema: String,
    /// The message encoding found.
    pub encoding: String,
    /// The contract type name expected.
    pub want: &'static str,
    /// The message encoding expected.
    pub want_encoding: &'static str,
}
