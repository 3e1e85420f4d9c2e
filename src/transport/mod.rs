//! iceoryx2 behind one small API: node creation with prefix isolation ([`node`]), typed ports
//! opened with the contract's QoS ([`ports`]), the wait modes ([`wait`], [`run`]), termination
//! requests ([`signal`]), the prefix rule ([`prefix`]) and cleanup of a prefix ([`cleanup`]). Nothing else in hubwatch imports
//! iceoryx2 (except the derive in `contract`), so an upgrade touches two modules.

pub mod cleanup;
pub mod list;
pub mod node;
pub mod ports;
pub mod prefix;
pub mod run;
pub mod signal;
pub mod wait;

pub use node::{IoxNode, TransportError, create_node, iox_config};
pub use ports::{Publisher, SlicePublisher, SliceSubscriber, Subscriber, service_exists};
pub use run::{Activity, Inputs, run_loop};
pub use signal::{stop_latched, stop_requested};
pub use wait::WaitMode;

/// What a port can carry: a `#[repr(C)]` contract type iceoryx2 can send by copy. Code
/// outside `transport` writes `T: Payload` and never names iceoryx2's `ZeroCopySend`.
pub trait Payload: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static {}

impl<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static> Payload for T {}
