//! Typed publishers and subscribers opened with the contract's QoS. Every publisher also owns
//! a notifier on the event service of the same name, so a blocking consumer is woken; with no
//! blocking consumer the notify costs no syscall (iceoryx2 sends one datagram per listener).
//!
//! - `open`: services, QoS, event services and error mapping, generic over the wire type
//!   (`T` or `[T]`), and [`service_exists`];
//! - `shared`: the port core both twins are made of (port, notifier or listener, service);
//! - [`Publisher`] / [`Subscriber`]: fixed-size messages;
//! - [`SlicePublisher`] / [`SliceSubscriber`]: slices with a user header (sweeps).

mod fixed;
pub(crate) mod open;
mod shared;
mod slice;

pub use fixed::{Publisher, Subscriber};
pub use open::service_exists;
pub use slice::{SlicePublisher, SliceSubscriber};
