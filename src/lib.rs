//! hubwatch: real-time monitoring of a wind-turbine blade tip and its hub bolts, as a set of
//! processes that talk through iceoryx2 zero-copy shared memory.
//!
//! # Map of the crate
//!
//! | module | owns |
//! |---|---|
//! | [`contract`] | message types, service names, one QoS builder per service, the time base, contract printing |
//! | [`transport`] | iceoryx2 node with prefix isolation, typed ports, wait modes, cleanup |
//! | [`latency`] | histograms, percentiles, the one pacer, the `ProcessStats` heartbeat |
//! | [`config`] | `hubwatch.toml` schema, embedded default, validation |
//! | [`model`] | finite-element beam, 2-DOF model, damping, modal reduction, discretisation |
//! | [`kalman`] | steady-state, time-varying and input-state Kalman filters, DARE |
//! | [`impedance`] | PZT admittance, peak and damping estimation |
//! | [`bolts`] | calibration, torque inversion, red/yellow/green, damage indices |
//! | [`sim`] | seeded truth simulators (beam, bolted hub) and the evaluations built on them |
//! | [`stream`] | the contract's `seq` rule applied: gaps, new sources, rejections, intervals |
//! | [`services`] | what the service processes run: sensor-sim, estimator, classifier |
//! | [`supervise`] | the launcher behind `hubwatch up` |
//! | [`bench`] | latency benchmarks with raw baselines (`hubwatch bench`, `cargo bench`) |
//! | [`formats`] | file and environment formats: CSV, MCAP, the launch environment |
//! | [`foxglove`] | the live Foxglove view: served channels and their schemas, the SDK's WebSocket server |
//! | [`tools`] | what the operator tools compute: echo, hz, check-source, record, replay, pub |
//! | [`fleet`] | the wind farm on Zenoh: the hub gateway, the fleet view, synthetic hubs, raw on demand |
//! | [`web`] | `fleet serve`: the control-room web page, its JSON API and live updates |
//! | [`plot`] | PNG figures, drawn only from result structs |
//! | [`cli`] | the `hubwatch` subcommands (the binary only parses and calls these) |
//!
//! Dependencies point one way: `contract ← transport ← latency ← services`, and `contract ←
//! stream ← services` (the `seq` rule, pure). The science modules
//! (`model`, `kalman`, `impedance`, `bolts`, `sim`) are pure: no iceoryx2, no I/O, no clocks.
//! The floors, the rules and where each concern lives: `docs/architecture.md`.
#![warn(missing_docs)]

pub mod bench;
pub mod bolts;
pub mod cli;
pub mod config;
pub mod contract;
pub mod dashboard;
pub mod fleet;
pub mod formats;
pub mod foxglove;
pub mod impedance;
pub mod kalman;
pub mod latency;
pub mod metrics;
pub mod model;
pub mod plot;
pub mod services;
pub mod sim;
pub mod stream;
pub mod supervise;
pub mod tools;
pub mod transport;
pub mod web;
