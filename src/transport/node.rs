//! Node creation with prefix isolation, and the transport error type.

use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::signal::SignalHandler;

/// The iceoryx2 service flavour hubwatch uses everywhere: inter-process, shared memory.
pub type Svc = ipc::Service;

/// A node of this process: the owner of every port it opens.
pub type IoxNode = Node<Svc>;

/// Why a transport operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// The prefix is not a valid prefix (see [`super::prefix::check_prefix`]).
    #[error("invalid prefix `{prefix}`: {why}")]
    Prefix {
        /// The rejected prefix.
        prefix: String,
        /// The rule it breaks.
        why: super::prefix::PrefixError,
    },
    /// A service or node name iceoryx2 rejects.
    #[error("invalid name `{name}`")]
    Name {
        /// The rejected name.
        name: String,
    },
    /// The node could not be created.
    #[error("creating node `{node}` with prefix `{prefix}`: {cause}")]
    Node {
        /// Node name.
        node: String,
        /// Prefix.
        prefix: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// Nobody has created the service (yet).
    #[error("service {service} does not exist (is the process set running with this prefix?)")]
    NotFound {
        /// Service name.
        service: String,
    },
    /// The service exists with another payload type: the two sides were built from different
    /// contracts (or a hardware publisher's struct does not match).
    #[error(
        "service {service}: type mismatch: this process uses {ours} ({ours_size} bytes), \
         the running service carries {theirs} ({theirs_size} bytes)"
    )]
    IncompatibleType {
        /// Service name.
        service: String,
        /// Our payload type name.
        ours: String,
        /// Our payload size, bytes.
        ours_size: usize,
        /// The existing service's payload type name.
        theirs: String,
        /// The existing service's payload size, bytes.
        theirs_size: usize,
    },
    /// The service exists with a different QoS.
    #[error("service {service}: QoS does not match the running service: {cause}")]
    IncompatibleQos {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// Opening or creating a service failed for another reason.
    #[error("service {service}: {cause}")]
    Service {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// Creating a port (publisher, subscriber, notifier, listener, waitset) failed.
    #[error("service {service}: creating {port}: {cause}")]
    Port {
        /// Service name.
        service: String,
        /// Which port.
        port: &'static str,
        /// iceoryx2's reason.
        cause: String,
    },
    /// Loaning a sample failed (publisher out of chunks, or a slice larger than allowed).
    #[error("loaning a sample: {0:?}")]
    Loan(iceoryx2::port::LoanError),
    /// Sending a sample failed.
    #[error("sending a sample: {0:?}")]
    Send(iceoryx2::port::SendError),
    /// Receiving a sample failed.
    #[error("receiving a sample: {0:?}")]
    Receive(iceoryx2::port::ReceiveError),
    /// Waking a blocked subscriber failed.
    #[error("notifying listeners: {0:?}")]
    Notify(iceoryx2::port::notifier::NotifierNotifyError),
    /// The wait loop failed.
    #[error("waiting: {0}")]
    Wait(String),
}

/// An iceoryx2 configuration that starts from the built-in defaults (never a stray
/// `config/iceoryx2.toml` in the working directory) with `prefix` as `global.prefix`.
///
/// # Errors
/// [`TransportError::Prefix`] when the prefix breaks a rule of
/// [`super::prefix::check_prefix`].
pub fn iox_config(prefix: &str) -> Result<IoxConfig, TransportError> {
    let bad = |why| TransportError::Prefix {
        prefix: prefix.to_string(),
        why,
    };
    super::prefix::check_prefix(prefix).map_err(bad)?;
    let mut cfg = IoxConfig::default();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|_| bad(super::prefix::PrefixError::Empty))?;
    Ok(cfg)
}

/// Creates this process's node under `prefix`, named `name`, and installs iceoryx2's
/// SIGINT/SIGTERM handler at once (so a termination request is never fatal, even before the
/// first wait).
///
/// # Errors
/// An invalid prefix or name, or a node iceoryx2 cannot create.
pub fn create_node(prefix: &str, name: &str) -> Result<IoxNode, TransportError> {
    let cfg = iox_config(prefix)?;
    let node_name = NodeName::new(name).map_err(|_| TransportError::Name {
        name: name.to_string(),
    })?;
    // Install iceoryx2's SIGINT/SIGTERM handler before the node exists: a supervisor that sees
    // the node may signal at once, and before the handler a SIGTERM is fatal (no clean-up of
    // the node's shared memory). The first check installs it; a request caught in between is
    // latched here.
    if SignalHandler::termination_requested() {
        super::signal::note_termination();
    }
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&cfg)
        .create::<Svc>()
        .map_err(|e| TransportError::Node {
            node: name.to_string(),
            prefix: prefix.to_string(),
            cause: format!("{e:?}"),
        })?;
    Ok(node)
}

pub(crate) fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    // `/hubwatch/tip` (the ROS 2 and Foxglove spelling) names the same service as `hubwatch/tip`.
    let name = crate::contract::service::normalize(name);
    ServiceName::new(name).map_err(|_| TransportError::Name {
        name: name.to_string(),
    })
}
