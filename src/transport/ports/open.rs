//! Opening services: the contract's QoS applied to iceoryx2's builder, open-or-create for the
//! set's own processes and attach-only for tools, the event service beside each, and iceoryx2's
//! errors turned into [`TransportError`]s that name the service (and both type names on a
//! mismatch). Generic over the wire type `W` (`T` or `[T]`) and the user header `H`, so the
//! fixed-size and slice ports share every line of it.

use std::fmt::Debug;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::Builder as PsBuilder;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError as OpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError as OocError;

use crate::contract::{Overflow, Qos, TypeInfo};
use crate::transport::Payload;
use crate::transport::node::{IoxNode, Svc, TransportError, service_name};

/// iceoryx2's handle of an open publish–subscribe service.
pub(crate) type PortFactoryPs<W, H> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, W, H>;

/// What iceoryx2 can carry as a whole message: a `T` or a `[T]` of contract types. iceoryx2
/// implements opening separately for the two, so this trait picks the right one.
pub(crate) trait Wire: IceoryxSend + Debug + 'static {
    fn open_or_create<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OocError>;
    fn open<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OpenError>;
}

impl<T: Payload> Wire for T {
    fn open_or_create<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OocError> {
        b.open_or_create()
    }
    fn open<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OpenError> {
        b.open()
    }
}

impl<T: Payload> Wire for [T] {
    fn open_or_create<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OocError> {
        b.open_or_create()
    }
    fn open<H: Debug + ZeroCopySend>(
        b: PsBuilder<Self, H, Svc>,
    ) -> Result<PortFactoryPs<Self, H>, OpenError> {
        b.open()
    }
}

fn with_qos<W: Wire + ?Sized, H: Debug + ZeroCopySend>(
    b: PsBuilder<W, H, Svc>,
    q: &Qos,
) -> PsBuilder<W, H, Svc> {
    b.history_size(q.history)
        .subscriber_max_buffer_size(q.subscriber_buffer)
        .enable_safe_overflow(q.overflow == Overflow::DropOldest)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(q.max_nodes)
}

/// Opens (or creates) service `name` carrying `W` with header `H` and exactly `qos`; `ours`
/// names our element type in a mismatch error.
pub(crate) fn open<W: Wire + ?Sized, H: Debug + ZeroCopySend>(
    node: &IoxNode,
    name: &str,
    qos: &Qos,
    ours: TypeInfo,
) -> Result<PortFactoryPs<W, H>, TransportError> {
    let sn = service_name(name)?;
    let b = node
        .service_builder(&sn)
        .publish_subscribe::<W>()
        .user_header::<H>();
    W::open_or_create(with_qos(b, qos)).map_err(|e| map_open_error(node, name, ours, e))
}

/// Opens the existing service `name` asking for no QoS (tools).
pub(crate) fn attach<W: Wire + ?Sized, H: Debug + ZeroCopySend>(
    node: &IoxNode,
    name: &str,
    ours: TypeInfo,
) -> Result<PortFactoryPs<W, H>, TransportError> {
    let sn = service_name(name)?;
    let b = node
        .service_builder(&sn)
        .publish_subscribe::<W>()
        .user_header::<H>();
    W::open(b).map_err(|e| match e {
        OpenError::DoesNotExist => TransportError::NotFound {
            service: name.to_string(),
        },
        other => map_open_error(node, name, ours, OocError::PublishSubscribeOpenError(other)),
    })
}

fn map_open_error(node: &IoxNode, name: &str, ours: TypeInfo, e: OocError) -> TransportError {
    let service = name.to_string();
    let open = match e {
        OocError::PublishSubscribeOpenError(o) => o,
        other => {
            return TransportError::Service {
                service,
                cause: format!("{other:?}"),
            };
        }
    };
    match open {
        OpenError::IncompatibleTypes => {
            let (theirs, theirs_size) =
                existing_payload(node, name).unwrap_or_else(|| ("<unknown>".to_string(), 0));
            TransportError::IncompatibleType {
                service,
                ours: ours.type_name.to_string(),
                ours_size: ours.size,
                theirs,
                theirs_size,
            }
        }
        OpenError::IncompatibleOverflowBehavior
        | OpenError::DoesNotSupportRequestedMinBufferSize
        | OpenError::DoesNotSupportRequestedMinHistorySize
        | OpenError::DoesNotSupportRequestedMinSubscriberBorrowedSamples
        | OpenError::DoesNotSupportRequestedAmountOfPublishers
        | OpenError::DoesNotSupportRequestedAmountOfSubscribers
        | OpenError::DoesNotSupportRequestedAmountOfNodes => TransportError::IncompatibleQos {
            service,
            cause: format!("{open:?}"),
        },
        other => TransportError::Service {
            service,
            cause: format!("{other:?}"),
        },
    }
}

/// The payload type name and size of an existing publish–subscribe service, if it exists.
fn existing_payload(node: &IoxNode, name: &str) -> Option<(String, usize)> {
    let sn = service_name(name).ok()?;
    let details = <Svc as iceoryx2::service::Service>::details(
        &sn,
        node.config(),
        MessagingPattern::PublishSubscribe,
    )
    .ok()??;
    let t = details
        .static_details
        .publish_subscribe()
        .message_type_details();
    let name = t.payload.type_name().to_string();
    Some((name, t.payload.size()))
}

fn event_ports(
    node: &IoxNode,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, TransportError> {
    let sn = service_name(name)?;
    node.service_builder(&sn)
        .event()
        .max_notifiers(crate::contract::service::EVENT_MAX_NOTIFIERS)
        .max_listeners(crate::contract::service::EVENT_MAX_LISTENERS)
        .max_nodes(crate::contract::service::EVENT_MAX_NODES)
        .open_or_create()
        .map_err(|e| TransportError::Service {
            service: format!("{name} (event)"),
            cause: format!("{e:?}"),
        })
}

/// A listener on the event service of `name` when the subscriber will block on it.
pub(crate) fn listener_if(
    node: &IoxNode,
    name: &str,
    blocking: bool,
) -> Result<Option<Listener<Svc>>, TransportError> {
    if !blocking {
        return Ok(None);
    }
    event_ports(node, name)?
        .listener_builder()
        .create()
        .map(Some)
        .map_err(|e| port_err(name, "listener", e))
}

/// The notifier a publisher wakes blocked subscribers with.
pub(crate) fn notifier(node: &IoxNode, name: &str) -> Result<Notifier<Svc>, TransportError> {
    event_ports(node, name)?
        .notifier_builder()
        .create()
        .map_err(|e| port_err(name, "notifier", e))
}

pub(crate) fn port_err(name: &str, port: &'static str, e: impl Debug) -> TransportError {
    TransportError::Port {
        service: name.to_string(),
        port,
        cause: format!("{e:?}"),
    }
}

/// Whether a publish–subscribe service `name` exists under the node's prefix.
pub fn service_exists(node: &IoxNode, name: &str) -> bool {
    let Ok(sn) = service_name(name) else {
        return false;
    };
    <Svc as iceoryx2::service::Service>::does_exist(
        &sn,
        node.config(),
        MessagingPattern::PublishSubscribe,
    )
    .unwrap_or(false)
}
