//! The services that exist now under a prefix (`hubwatch list`, like `iox2 service list` and
//! `ros2 topic list -v`): iceoryx2's own listing (`Service::list`) gives each service's name,
//! messaging pattern, payload and header types and its nodes; the port counts come from the
//! service's dynamic configuration, read by opening it (typed by the contract for hubwatch's
//! publish–subscribe services; an event service needs no type). Opening never creates a port.

use iceoryx2::prelude::*;
use iceoryx2::service::static_config::message_type_details::TypeVariant;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as StaticPattern;
use serde::Serialize;

use crate::contract::{
    AccelSample, BoltStatus, BoltTruth, ImpedancePoint, ProcessStats, ServiceKind, SweepHeader,
    TipEstimate, TipTruth, TypeInfo,
};
use crate::transport::Payload;
use crate::transport::node::{IoxNode, Svc, TransportError, iox_config, service_name};
use crate::transport::ports::open::{Wire, attach};

/// One service as listed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServiceInfo {
    /// Service name, e.g. `hubwatch/tip`.
    pub name: String,
    /// `publish-subscribe`, `event`, `request-response` or `blackboard`.
    pub pattern: &'static str,
    /// Payload type name (publish–subscribe), e.g. `hubwatch::TipEstimate.v1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload_type: Option<String>,
    /// Payload size, bytes (of one element for a slice service).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload_bytes: Option<usize>,
    /// Whether the payload is a slice of elements.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice: Option<bool>,
    /// User-header type name, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub header_type: Option<String>,
    /// Publishers now (publish–subscribe; `None` when the type is not in the contract).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub publishers: Option<usize>,
    /// Subscribers now.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub subscribers: Option<usize>,
    /// Notifiers now (event).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub notifiers: Option<usize>,
    /// Listeners now (event).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub listeners: Option<usize>,
    /// Nodes attached to the service (alive or not yet cleaned up).
    pub nodes: usize,
}

fn pattern_name(p: &StaticPattern) -> &'static str {
    match p {
        StaticPattern::PublishSubscribe(_) => "publish-subscribe",
        StaticPattern::Event(_) => "event",
        StaticPattern::RequestResponse(_) => "request-response",
        StaticPattern::Blackboard(_) => "blackboard",
        _ => "other",
    }
}

/// Every service under `prefix` (static facts only; see [`list_services`] for the counts),
/// sorted by name then pattern.
///
/// # Errors
/// An invalid prefix, or iceoryx2 failing to list.
pub fn static_list(prefix: &str) -> Result<Vec<ServiceInfo>, TransportError> {
    let cfg = iox_config(prefix)?;
    let mut out = Vec::new();
    <Svc as Service>::list(&cfg, |d| {
        let s = &d.static_details;
        let mut info = ServiceInfo {
            name: s.name().to_string(),
            pattern: pattern_name(s.messaging_pattern()),
            payload_type: None,
            payload_bytes: None,
            slice: None,
            header_type: None,
            publishers: None,
            subscribers: None,
            notifiers: None,
            listeners: None,
            nodes: d.dynamic_details.as_ref().map_or(0, |n| n.nodes.len()),
        };
        if let StaticPattern::PublishSubscribe(ps) = s.messaging_pattern() {
            let t = ps.message_type_details();
            info.payload_type = Some(t.payload.type_name().to_string());
            info.payload_bytes = Some(t.payload.size());
            info.slice = Some(t.payload.variant() == TypeVariant::Dynamic);
            let h = t.user_header.type_name().to_string();
            if h != "()" {
                info.header_type = Some(h);
            }
        }
        out.push(info);
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Service {
        service: format!("(listing prefix {prefix})"),
        cause: format!("{e:?}"),
    })?;
    out.sort_by(|a, b| (&a.name, a.pattern).cmp(&(&b.name, b.pattern)));
    Ok(out)
}

/// Publishers and subscribers of the publish–subscribe service `name` carrying `W` with `H`.
fn ps_counts<W: Wire + ?Sized, H: std::fmt::Debug + ZeroCopySend>(
    node: &IoxNode,
    name: &str,
    ours: TypeInfo,
) -> Option<(usize, usize)> {
    let f = attach::<W, H>(node, name, ours).ok()?;
    let d = f.dynamic_config();
    Some((d.number_of_publishers(), d.number_of_subscribers()))
}

fn fixed<T: Payload>(node: &IoxNode, name: &str) -> Option<(usize, usize)> {
    ps_counts::<T, ()>(node, name, TypeInfo::of::<T>())
}

fn contract_counts(node: &IoxNode, name: &str) -> Option<(usize, usize)> {
    match ServiceKind::from_name(name)? {
        ServiceKind::Accel => fixed::<AccelSample>(node, name),
        ServiceKind::Impedance => {
            ps_counts::<[ImpedancePoint], SweepHeader>(node, name, TypeInfo::of::<ImpedancePoint>())
        }
        ServiceKind::Tip => fixed::<TipEstimate>(node, name),
        ServiceKind::Bolts => fixed::<BoltStatus>(node, name),
        ServiceKind::TruthTip => fixed::<TipTruth>(node, name),
        ServiceKind::TruthBolts => fixed::<BoltTruth>(node, name),
        ServiceKind::Stats => fixed::<ProcessStats>(node, name),
    }
}

fn event_counts(node: &IoxNode, name: &str) -> Option<(usize, usize)> {
    let sn = service_name(name).ok()?;
    let f = node.service_builder(&sn).event().open().ok()?;
    let d = f.dynamic_config();
    Some((d.number_of_notifiers(), d.number_of_listeners()))
}

/// Every service under the node's prefix with its port counts, sorted by name then pattern.
/// Counts of a publish–subscribe service whose type is not the contract's (a foreign
/// publisher, another build) stay `None`.
///
/// # Errors
/// As [`static_list`].
pub fn list_services(node: &IoxNode, prefix: &str) -> Result<Vec<ServiceInfo>, TransportError> {
    let mut all = static_list(prefix)?;
    for s in &mut all {
        match s.pattern {
            "publish-subscribe" => {
                if let Some((p, c)) = contract_counts(node, &s.name) {
                    (s.publishers, s.subscribers) = (Some(p), Some(c));
                }
            }
            "event" => {
                if let Some((n, l)) = event_counts(node, &s.name) {
                    (s.notifiers, s.listeners) = (Some(n), Some(l));
                }
            }
            _ => {}
        }
    }
    Ok(all)
}

/// Keeps the services whose name starts with `name_prefix` (`hubwatch/accel`); a leading `/`
/// (the ROS 2 spelling) is ignored.
pub fn filter_by_name(all: Vec<ServiceInfo>, name_prefix: Option<&str>) -> Vec<ServiceInfo> {
    match name_prefix {
        None => all,
        Some(p) => {
            let p = p.trim_start_matches('/');
            all.into_iter().filter(|s| s.name.starts_with(p)).collect()
        }
    }
}
