//! The library side of the operator tools (`echo`, `hz`, `check-source`, `record`, `replay`,
//! `pub`): what they compute and publish, so the commands in [`crate::cli`] only parse
//! arguments and print, and tests can call the same code.
//!
//! - [`any`]: a subscriber of any contract service by name, with each message's publisher;
//! - [`checks`]: the value checks of one message (shared by `check-source` and `replay`);
//! - [`echo`]: a message as JSON or text;
//! - [`hz`]: rate, loss and latency per publisher;
//! - [`conformance`]: `check-source`'s verdict on a publisher;
//! - [`record`]: services into an MCAP file, with exact loss;
//! - [`replay`], [`replayer`]: checking a recording or CSVs, publishing them on the original
//!   schedule;
//! - [`publish`]: synthetic and deliberately faulty messages, paced;
//! - [`foxglove`]: the live Foxglove bridge's loop (subscriptions follow the clients').
//!
//! Depends on `contract`, `transport`, `latency`, `formats`, `config`, `sim`; nothing but
//! `cli` depends on it.

pub mod any;
pub mod checks;
#[cfg(test)]
mod checks_props;
pub mod conformance;
pub mod echo;
pub mod error;
pub mod foxglove;
pub mod hz;
pub mod publish;
pub mod record;
pub mod record_sink;
pub mod replay;
pub mod replayer;

pub use error::ToolError;
