//! The message contract every hubwatch process shares: payload types ([`messages`]), service
//! names and QoS ([`service`]), the `seq` rule ([`seq`]), the contract as data ([`spec`], [`layout`]) and its printed forms
//! ([`print`], [`schema`]: ros2msg and IDL), and the time base every stamp uses ([`clock`]). Nothing here opens shared memory; [`crate::transport`] applies these values.

pub mod clock;
pub mod kind;
pub mod layout;
pub mod messages;
pub mod print;
pub mod schema;
pub mod seq;
pub mod service;
pub mod spec;

pub use kind::{ServiceKind, Stamped};
pub use messages::*;
pub use service::{Overflow, Qos};
pub use spec::{ServiceSpec, TypeInfo, specs, type_name_of};

/// The iceoryx2 version every process of a set must run.
pub const ICEORYX2_VERSION: &str = "0.10.0";
