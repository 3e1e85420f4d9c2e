//! The wind farm on Zenoh (issue 14): each hub's gateway sends answers — tip summaries, bolt
//! lights, process health, alarms — continuously and raw data only on request; the fleet side
//! turns what arrives into one view of every hub. Floor 5 (beside `tools`): it uses
//! `transport`, `contract`, `config`, `latency` and `formats`, and nothing imports it but the
//! CLI and the gateway binary. Zenoh is named only here.
//!
//! - [`keys`]: the key space `hubwatch/<site>/<hub>/…`, built and parsed;
//! - [`wire`]: CDR framing of the contract types;
//! - [`ring`], [`summary`], [`alarms`]: the gateway's pure parts (raw ring, tip windows, alarm
//!   decisions);
//! - [`session`]: Zenoh sessions (client, router, TLS, access control);
//! - [`acl`]: the site router's access control, generated from the hubs and clients;
//! - [`hub`]: one hub's publishers, liveliness token and queryables;
//! - [`gateway`]: `hubwatch-gateway` — iceoryx2 in, Zenoh out, never blocking the set;
//! - [`view`]: the pure [`view::FleetView`] (JSON for `fleet status` and a web server);
//! - [`client`]: the fleet side — status, raw query to MCAP;
//! - [`text`], [`tui`], [`watch`]: the view in words, on a terminal screen, and `fleet watch`;
//! - [`synth`], [`simulate`]: synthetic hubs and `fleet simulate` (real sets too);
//! - [`bench`]: `fleet bench`, the scale table;
//! - [`acks`]: alarm acknowledgements shared by the control-room servers (`fleet serve`).

pub mod acks;
pub mod acl;
pub mod alarms;
pub mod bench;
pub mod client;
pub mod gateway;
pub mod hub;
pub mod keys;
pub mod ring;
pub mod session;
pub mod simulate;
pub mod summary;
pub mod synth;
pub mod text;
pub mod tui;
pub mod view;
pub mod watch;
pub mod wire;
