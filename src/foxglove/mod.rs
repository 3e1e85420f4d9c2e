//! The live Foxglove view: a Foxglove WebSocket server (Foxglove's own SDK, the `foxglove`
//! crate) that serves the set's services as `cdr` channels with their `ros2msg` schemas, the
//! same encoding `record` writes ([`crate::formats::cdr`], [`crate::contract::schema`]).
//!
//! - [`channels`]: which services become which channels (topic, schema, type), the
//!   acceleration decimator and the bridge's counters: pure, tested without sockets;
//! - [`server`]: the SDK side: the server, one raw channel per service, whether a client
//!   subscribes, sending one encoded message;
//! - [`overflow`]: counting the SDK's reports that a slow client's outbox overflowed.
//!
//! The loop that subscribes to the set and feeds the server is `tools::foxglove` (a tool like
//! `record`: it never blocks the set, and counts what it loses); `hubwatch foxglove` runs it
//! alone or as the set's process `foxglove`.

pub mod channels;
pub mod overflow;
pub mod server;

pub use channels::{BridgeTopic, Decimator, TopicCounts, topics};
pub use overflow::client_overflow_reports;
pub use server::{LiveServer, ServerError};
