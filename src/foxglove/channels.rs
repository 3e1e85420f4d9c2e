//! Which services the bridge serves and how: one Foxglove channel per service, topic
//! `/hubwatch/...` (as ROS 2 names topics), message encoding `cdr`, schema encoding `ros2msg`
//! with the schema name and data `record` writes ([`crate::formats::mcap::layout`]), and the
//! contract type name in the channel metadata. Plus the acceleration decimator and the
//! per-channel counters. Pure: no sockets, no shared memory.

use serde::Serialize;

use crate::contract::{ServiceKind, service};
use crate::formats::mcap::layout::{self, Encoding, TYPE_KEY};

/// One served service.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeTopic {
    /// The iceoryx2 service (`hubwatch/tip`).
    pub service: String,
    /// Its kind.
    pub kind: ServiceKind,
    /// The Foxglove topic (`/hubwatch/tip`).
    pub topic: String,
    /// Message encoding: `cdr`.
    pub message_encoding: &'static str,
    /// Schema name (`hubwatch/msg/TipEstimate`).
    pub schema_name: String,
    /// Schema encoding: `ros2msg`.
    pub schema_encoding: &'static str,
    /// The `ros2msg` definition, generated from the contract.
    pub schema: String,
    /// Channel metadata: the versioned contract type under [`TYPE_KEY`].
    pub type_name: &'static str,
    /// Forward one message in this many (acceleration: `foxglove.accel_decimate`; else 1).
    pub decimate: u32,
}

impl BridgeTopic {
    fn new(service: String, kind: ServiceKind, decimate: u32) -> Self {
        let e = Encoding::Cdr;
        let schema = String::from_utf8(layout::schema_data(e, kind)).unwrap_or_default();
        BridgeTopic {
            topic: e.topic(&service),
            kind,
            message_encoding: e.message_encoding(),
            schema_name: e.schema_name(kind),
            schema_encoding: e.schema_encoding(),
            schema,
            type_name: layout::type_of(kind).0,
            decimate: decimate.max(1),
            service,
        }
    }

    /// The channel metadata the server advertises.
    pub fn metadata(&self) -> std::collections::BTreeMap<String, String> {
        std::collections::BTreeMap::from([
            (TYPE_KEY.to_string(), self.type_name.to_string()),
            ("hubwatch.service".to_string(), self.service.clone()),
            ("hubwatch.decimate".to_string(), self.decimate.to_string()),
        ])
    }
}

/// The served services of a set whose accelerometer is `sensor_id`: tip, bolts, stats, both
/// truths, and the acceleration (one sample in `accel_decimate`), in that order.
pub fn topics(sensor_id: u32, accel_decimate: u32) -> Vec<BridgeTopic> {
    [
        (service::TIP.to_string(), ServiceKind::Tip, 1),
        (service::BOLTS.to_string(), ServiceKind::Bolts, 1),
        (service::STATS.to_string(), ServiceKind::Stats, 1),
        (service::TRUTH_TIP.to_string(), ServiceKind::TruthTip, 1),
        (service::TRUTH_BOLTS.to_string(), ServiceKind::TruthBolts, 1),
        (
            service::accel(sensor_id),
            ServiceKind::Accel,
            accel_decimate,
        ),
    ]
    .into_iter()
    .map(|(s, k, d)| BridgeTopic::new(s, k, d))
    .collect()
}

/// Keeps one message in `n`: the first, then every `n`-th after it.
#[derive(Debug, Clone, Copy)]
pub struct Decimator {
    n: u32,
    left: u32,
}

impl Decimator {
    /// Keeps one in `n` (0 reads as 1).
    pub fn new(n: u32) -> Self {
        Decimator {
            n: n.max(1),
            left: 0,
        }
    }

    /// Whether to forward the next message.
    pub fn keep(&mut self) -> bool {
        if self.left == 0 {
            self.left = self.n - 1;
            true
        } else {
            self.left -= 1;
            false
        }
    }

    /// Starts over (the next message is kept), e.g. when a client subscribes again.
    pub fn reset(&mut self) {
        self.left = 0;
    }
}

/// What the bridge did with one service's messages.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct TopicCounts {
    /// Messages received from shared memory.
    pub received: u64,
    /// Messages handed to the server (to every subscribed client's queue).
    pub sent: u64,
    /// Messages left out by the decimation (on purpose, not a loss).
    pub decimated: u64,
    /// Messages lost before the bridge: missing `seq` values while subscribed (the bridge's
    /// subscriber buffer overflowed: it fell behind).
    pub lost: u64,
    /// Messages that did not fit the channel's encoder (never expected: a counted bug).
    pub unencodable: u64,
    /// Times the bridge subscribed to the service (a client subscribed after none did).
    pub subscriptions: u64,
}

impl TopicCounts {
    /// Adds `o` into `self`.
    pub fn add(&mut self, o: &TopicCounts) {
        self.received += o.received;
        self.sent += o.sent;
        self.decimated += o.decimated;
        self.lost += o.lost;
        self.unencodable += o.unencodable;
        self.subscriptions += o.subscriptions;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_is_cdr_with_the_generated_ros2msg_schema() {
        let t = topics(3, 10);
        let names: Vec<&str> = t.iter().map(|t| t.topic.as_str()).collect();
        assert_eq!(
            names,
            [
                "/hubwatch/tip",
                "/hubwatch/bolts",
                "/hubwatch/stats",
                "/hubwatch/truth/tip",
                "/hubwatch/truth/bolts",
                "/hubwatch/accel/3"
            ]
        );
        for b in &t {
            assert_eq!(b.message_encoding, "cdr");
            assert_eq!(b.schema_encoding, "ros2msg");
            assert!(
                b.schema_name.starts_with("hubwatch/msg/"),
                "{}",
                b.schema_name
            );
            // The same schema `record` writes, and a field line per contract field.
            assert_eq!(
                b.schema.as_bytes(),
                layout::schema_data(Encoding::Cdr, b.kind)
            );
            assert!(b.type_name.starts_with("hubwatch."), "{}", b.type_name);
        }
        assert_eq!(t[0].schema_name, "hubwatch/msg/TipEstimate");
        assert!(
            t[0].schema.contains("float64 deflection_m\n"),
            "{}",
            t[0].schema
        );
        assert!(t[0].schema.contains("uint32 reserved\n"));
        assert_eq!((t[0].decimate, t[5].decimate), (1, 10));
        assert_eq!(t[5].metadata()["hubwatch.type"], "hubwatch.AccelSample.v1");
    }

    /// Every message path of the shipped layout names a served topic, and its field (and the
    /// field it filters on) is in that topic's schema: the layout cannot drift from the contract.
    #[test]
    fn the_shipped_layout_plots_only_fields_the_schemas_have() {
        fn paths(v: &serde_json::Value, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Object(m) => {
                    for (k, x) in m {
                        match (k.as_str(), x.as_str()) {
                            ("value" | "topicPath", Some(p)) if !p.is_empty() => {
                                out.push(p.to_string());
                            }
                            _ => paths(x, out),
                        }
                    }
                }
                serde_json::Value::Array(a) => a.iter().for_each(|x| paths(x, out)),
                _ => {}
            }
        }
        let text = include_str!("../../docs/foxglove-layout.json");
        let layout: serde_json::Value = serde_json::from_str(text).expect("layout is JSON");
        let mut found = Vec::new();
        paths(&layout, &mut found);
        assert!(found.len() >= 10, "{found:?}");
        let served = topics(0, 10);
        let has =
            |schema: &str, field: &str| schema.lines().any(|l| l.ends_with(&format!(" {field}")));
        for p in &found {
            let t = served
                .iter()
                .filter(|t| p.starts_with(&t.topic))
                .max_by_key(|t| t.topic.len())
                .unwrap_or_else(|| panic!("{p}: not a served topic"));
            let mut rest = &p[t.topic.len()..];
            if let Some(f) = rest.strip_prefix('{') {
                let (filter, after) = f.split_once('}').expect("closed filter");
                let field = filter.split("==").next().unwrap_or_default();
                assert!(has(&t.schema, field), "{p}: no field {field} to filter on");
                rest = after;
            }
            if let Some(field) = rest.strip_prefix('.') {
                let field = field.split('.').next().unwrap_or_default();
                assert!(
                    has(&t.schema, field),
                    "{p}: {} has no field {field}",
                    t.schema_name
                );
            }
        }
        for want in [
            "/hubwatch/tip.deflection_m",
            "/hubwatch/truth/tip.deflection_m",
            "/hubwatch/bolts",
        ] {
            assert!(found.iter().any(|p| p == want), "the layout lacks {want}");
        }
    }

    #[test]
    fn the_decimator_keeps_the_first_then_every_nth() {
        let mut d = Decimator::new(4);
        let kept: Vec<usize> = (0..10).filter(|_| d.keep()).collect();
        assert_eq!(kept, [0, 4, 8]);
        d.reset();
        assert!(d.keep());
        let mut one = Decimator::new(0);
        assert!((0..5).all(|_| one.keep()));
    }
}
