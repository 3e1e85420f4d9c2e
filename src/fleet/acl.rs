//! The site router's Zenoh access control (`fleet router --acl F`), generated from who is who:
//! every hub is a TLS client whose certificate's common name is `<hub>.<site>` and may publish
//! (summaries, lights, health, alarms, its liveliness token, replies to raw queries) only under
//! `hubwatch/<site>/<hub>/**`; the fleet clients (control room, `fleet status/watch/query`) are
//! named by their common names and may subscribe to and query every hub but publish nothing.
//! Everything else is denied (`default_permission: deny`). Pure: names in, the JSON5
//! `access_control` object out (`hubwatch fleet acl` prints it; docs/security.md explains it).
//!
//! Zenoh's ACL checks each message against rules whose key expressions *include* the message's
//! key; `**` does not reach verbatim chunks, so each key set also names the `@adv/**` keys of
//! the advanced publisher and subscriber (alarm history, recovery, detection).

use serde_json::{Value, json};

use super::keys::HubId;

/// The certificate common name a hub's gateway must present: `<hub>.<site>`.
pub fn hub_common_name(id: &HubId) -> String {
    format!("{}.{}", id.hub, id.site)
}

/// The key expressions of `base` and of its advanced-pub/sub metadata.
fn keys_under(base: &str) -> Value {
    json!([format!("{base}/**"), format!("{base}/**/@adv/**")])
}

/// Interest and query messages a router passes *to* a hub on any fleet key: subscriber
/// declarations and (wildcard) queries carry no data, and a hub must see them to answer the
/// alarm-history and raw queries of the fleet.
const TO_HUB: [&str; 4] = [
    "declare_subscriber",
    "declare_liveliness_subscriber",
    "query",
    "liveliness_query",
];

/// What a hub may send, and receive, under its own keys.
const OWN: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

/// What a fleet client may send: subscriptions and queries, no data.
const CLIENT_IN: [&str; 5] = [
    "declare_subscriber",
    "declare_liveliness_subscriber",
    "query",
    "liveliness_query",
    // The advanced subscriber's detection token, under `…/@adv/sub/…`.
    "liveliness_token",
];

/// What a fleet client may send on the alarm-acknowledgement keys only (`fleet serve` publishes
/// an operator's acknowledgement with an advanced publisher whose cache answers the late
/// joiners' history queries): the one kind of data a client puts.
const CLIENT_ACKS: [&str; 5] = [
    "put",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_subscriber",
];

/// What a fleet client may receive: everything the hubs publish and answer.
const CLIENT_OUT: [&str; 5] = [
    "put",
    "delete",
    "reply",
    "liveliness_token",
    "declare_queryable",
];

/// The `access_control` object for `hubs` and the fleet clients named `clients` (their
/// certificates' common names).
pub fn access_control(hubs: &[HubId], clients: &[String]) -> Value {
    let fleet = keys_under("hubwatch");
    let mut rules = vec![
        json!({"id": "to-hubs", "messages": TO_HUB, "flows": ["egress"],
               "permission": "allow", "key_exprs": fleet}),
        json!({"id": "client-in", "messages": CLIENT_IN, "flows": ["ingress"],
               "permission": "allow", "key_exprs": fleet}),
        json!({"id": "client-out", "messages": CLIENT_OUT, "flows": ["egress"],
               "permission": "allow", "key_exprs": fleet}),
        json!({"id": "client-acks", "messages": CLIENT_ACKS, "flows": ["ingress"],
               "permission": "allow", "key_exprs": keys_under(super::acks::ALL_ACKS)}),
    ];
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    if !clients.is_empty() {
        subjects.push(json!({"id": "fleet-clients", "cert_common_names": clients}));
        policies.push(
            json!({"id": "fleet-clients", "rules": ["client-in", "client-out", "client-acks"],
                             "subjects": ["fleet-clients"]}),
        );
    }
    for id in hubs {
        let name = format!("hub-{}-{}", id.site, id.hub);
        rules.push(
            json!({"id": name, "messages": OWN, "flows": ["ingress", "egress"],
                          "permission": "allow", "key_exprs": keys_under(&id.base())}),
        );
        subjects.push(json!({"id": name, "cert_common_names": [hub_common_name(id)]}));
        policies.push(json!({"id": name, "rules": [name, "to-hubs"], "subjects": [name]}));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// [`access_control`] as the text of an ACL file.
pub fn file_text(hubs: &[HubId], clients: &[String]) -> String {
    let v = access_control(hubs, clients);
    let body = serde_json::to_string_pretty(&v).unwrap_or_default();
    format!(
        "// Zenoh access control of a hubwatch site router: `hubwatch fleet router --acl THIS`.\n\
         // Generated by `hubwatch fleet acl`; a hub's certificate common name is <hub>.<site>.\n{body}\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hub_owns_only_its_keys_and_clients_only_read() {
        let hubs = [HubId::new("s", "a"), HubId::new("s", "b")];
        let v = access_control(&hubs, &["fleet".into()]);
        assert_eq!(v["default_permission"], "deny");
        assert_eq!(hub_common_name(&hubs[1]), "b.s");
        let rule = |id: &str| {
            v["rules"]
                .as_array()
                .and_then(|r| r.iter().find(|x| x["id"] == id))
                .cloned()
                .unwrap_or(Value::Null)
        };
        assert_eq!(
            rule("hub-s-a")["key_exprs"],
            json!(["hubwatch/s/a/**", "hubwatch/s/a/**/@adv/**"])
        );
        // Clients never publish data.
        let cin = rule("client-in")["messages"].to_string();
        assert!(
            !cin.contains("\"put\"") && !cin.contains("\"reply\""),
            "{cin}"
        );
        // ... but acknowledgements of alarms, and nothing else.
        assert_eq!(
            rule("client-acks")["key_exprs"],
            json!([
                "hubwatch/*/*/alarms/ack/**",
                "hubwatch/*/*/alarms/ack/**/@adv/**"
            ])
        );
        // Data reaches a hub only under its own keys.
        assert!(!rule("to-hubs")["messages"].to_string().contains("put"));
        let subj = &v["subjects"][2];
        assert_eq!(subj["cert_common_names"], json!(["b.s"]));
        // Zenoh parses what we generate.
        let mut c = zenoh::Config::default();
        c.insert_json5("access_control", &v.to_string())
            .expect("zenoh accepts the ACL");
    }
}
