//! MCAP recordings of hubwatch services: how messages sit in the file ([`layout`]), writing a
//! recording ([`writer`]) into a partial file renamed at the end ([`output`]), and reading one
//! back with every structural check and allocation bound before anything is published
//! ([`reader`], [`bounds`]). Errors ([`McapError`]) name the file and the position (message
//! number, byte offset) of what was wrong.
//!
//! The standard layout (`record` writes it; what `ros2 bag record -s mcap` writes):
//!
//! - Profile `ros2`; one channel per service, topic `/` + service name (`/hubwatch/accel/0`).
//! - Message encoding `cdr`: the 4-byte header `00 01 00 00`, then the `#[repr(C)]` bytes
//!   unchanged (they are plain CDR); a sweep adds a `uint32` point count and padding between
//!   its header and its points ([`crate::formats::cdr`]).
//! - Schema encoding `ros2msg`, name `hubwatch/msg/<Type>` (`hubwatch/msg/Sweep` for sweeps),
//!   data from [`crate::contract::schema`]; channel metadata `hubwatch.type` = the versioned
//!   contract type (`hubwatch.AccelSample.v1`).
//! - `log_time` = CLOCK_REALTIME ns when the recorder received the message, `publish_time` =
//!   its own monotonic stamp (`t_acq_ns`); MCAP `sequence` = the low 32 bits of `seq`.
//! - Metadata records `hubwatch` (version, commit, host, prefix), `config` (the effective
//!   configuration as TOML) and `contract` (`hubwatch contract --json`); the calibration in
//!   use as an attachment.
//!
//! The round-1 layout is still read: profile `hubwatch`, topic = service name, message
//! encoding [`MESSAGE_ENCODING`] (the bytes as in shared memory), schema encoding
//! [`SCHEMA_ENCODING`] (the layout as JSON), both times CLOCK_MONOTONIC.

pub mod bounds;
pub mod error;
pub mod layout;
pub mod output;
pub mod reader;
pub mod writer;

pub use error::McapError;
pub use layout::{Encoding, MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING};
pub use reader::{Input, Recorded, Recording, read_recording};
pub use writer::{Channel, McapWriter, Stamps};
