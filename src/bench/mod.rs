//! Latency benchmarks with their baselines in the same run (issue 6), shared by
//! `hubwatch bench` and `cargo bench` (`bench/transport.rs`).
//!
//! Three layers, each depending only on the ones above it in this list:
//!
//! - data: [`results`] (cases and what they measured), [`plan`] (what a run measures);
//! - measurements: [`sys`] (pinning, CPU time), [`rounds`] (seq codec, histogram),
//!   [`peer`] (the second process), the transports [`raw`] (raw iceoryx2, no hubwatch layer;
//!   the one place outside `transport` and `contract` that imports iceoryx2, on purpose),
//!   [`hub`] (the same through [`crate::transport`]), [`sock`] (Unix socket), [`threads`]
//!   (crossbeam channels), one case end to end ([`pingpong`]), rate-paced runs ([`paced`]: raw
//!   one way; [`e2e`]: the real sensor-sim → estimator path);
//! - verdict and rendering, from results only: [`ratios`] (ratios and the guard), [`render`]
//!   (lines, Markdown, files), [`plot`] (PNGs);
//!
//! and [`run`](mod@run) on top: walks a plan, and runs a peer process's role.
//!
//! Every two-process case runs the peer as a second process under its own iceoryx2 prefix,
//! pinned to another CPU than the pinger, and removes the prefix's shared memory after. Round
//! trips are recorded in an hdrhistogram (no allocation per sample); percentiles, never means,
//! are reported.

pub mod e2e;
pub mod hub;
pub mod live;
pub mod paced;
pub mod peer;
pub mod pingpong;
pub mod plan;
pub mod plot;
pub mod ratios;
pub mod raw;
pub mod render;
pub mod results;
pub mod rounds;
pub mod run;
pub mod sock;
pub mod sys;
pub mod threads;

pub use peer::{Launcher, PeerCommand};
pub use plan::Plan;
pub use results::{Report, Transport};
pub use run::{run, run_peer};
