//! Hardware-facing subcommands: `check-source` (conformance of an external publisher),
//! `record` (services to MCAP), `replay` (MCAP or CSV back onto the services) and `foxglove`
//! (the live Foxglove WebSocket bridge). What they
//! compute is in [`crate::tools`], the file format in [`crate::formats::mcap`];
//! docs/hardware.md is the user's guide.

pub mod check;
pub mod foxglove;
pub mod record;
pub mod replay;

pub use check::CheckSourceArgs;
pub use foxglove::FoxgloveArgs;
pub use record::RecordArgs;
pub use replay::ReplayArgs;
