//! iceoryx2 behind one small API: node creation with prefix isolation ([`node`]), typed ports
//! opened with the contract's QoS ([`ports`]), the wait modes ([`wait`], [`run`]), termination
//! requests ([`signal`]) and cleanup of a prefix ([`cleanup`]). Nothing else in hubwatch imports
//! iceoryx2 (except the derive in `contract`), so an upgrade touches two modules.

pub mod cleanup;
pub mod node;
pub mod ports;
pub mod run;
pub mod signal;
pub mod wait;

pub use node::{IoxNode, TransportError, create_node, iox_config};
pub use ports::{Publisher, SlicePublisher, SliceSubscriber, Subscriber, service_exists};
pub use run::{Activity, Inputs, run_loop};
pub use signal::{stop_latched, stop_requested};
pub use wait::WaitMode;
