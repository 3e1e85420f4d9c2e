//! Alarm acknowledgements, shared by every control-room server through Zenoh: an operator's
//! acknowledgement of one alarm (hub, gateway run, `seq`) is published as a small JSON object on
//! `hubwatch/<site>/<hub>/alarms/ack` (cached by the publishing server, so a server that joins
//! later gets the history); each server keeps an [`AckBook`]. Pure: bytes and stamps in.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::keys::{HubId, parse};

/// Every hub's acknowledgement key.
pub const ALL_ACKS: &str = "hubwatch/*/*/alarms/ack";

/// `hubwatch/<site>/<hub>/alarms/ack`
pub fn ack_key(id: &HubId) -> String {
    format!("{}/ack", id.alarms())
}

/// One acknowledgement as sent on Zenoh.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ack {
    /// The alarm's gateway run.
    pub run_ns: u64,
    /// The alarm's `seq` within that run.
    pub seq: u64,
    /// Who acknowledged (operator name as typed on the page).
    pub by: String,
    /// When, Unix time ms (wall clock: shown to people, never compared with stamps).
    pub unix_ms: u64,
}

/// The longest operator name kept, bytes.
pub const MAX_BY: usize = 64;

/// The largest acknowledgement payload read, bytes (one is ~100 bytes of JSON).
pub const MAX_PAYLOAD: usize = 1024;

/// The most acknowledgements a book keeps; past it the one of the oldest gateway run (smallest
/// `run_ns`, then `seq`) is dropped first. The page's alarm log holds far fewer alarms.
pub const MAX_ACKS: usize = 20_000;

/// Why an acknowledgement was not used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AckError {
    /// The key is not `hubwatch/<site>/<hub>/alarms/ack`.
    #[error("{0}: not an acknowledgement key (hubwatch/<site>/<hub>/alarms/ack)")]
    Key(String),
    /// The payload is longer than [`MAX_PAYLOAD`].
    #[error("{key}: acknowledgement payload of {len} bytes (at most {MAX_PAYLOAD})")]
    TooLong {
        /// The key.
        key: String,
        /// Its length.
        len: usize,
    },
    /// The payload is not the JSON of an [`Ack`].
    #[error("{key}: acknowledgement payload: {why}")]
    Payload {
        /// The key.
        key: String,
        /// serde's reason.
        why: String,
    },
}

/// The hub an acknowledgement key is about.
pub fn hub_of(key: &str) -> Option<HubId> {
    let rest = key.strip_suffix("/alarms/ack")?;
    match parse(rest) {
        Some((id, super::keys::Topic::Hub)) => Some(id),
        _ => None,
    }
}

impl Ack {
    /// The JSON payload.
    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }

    /// An acknowledgement received on `key`.
    ///
    /// # Errors
    /// A key outside the acknowledgement space, or a payload that is not an [`Ack`].
    pub fn decode(key: &str, payload: &[u8]) -> Result<(HubId, Ack), AckError> {
        let id = hub_of(key).ok_or_else(|| AckError::Key(key.to_string()))?;
        if payload.len() > MAX_PAYLOAD {
            return Err(AckError::TooLong {
                key: key.to_string(),
                len: payload.len(),
            });
        }
        let mut a: Ack = serde_json::from_slice(payload).map_err(|e| AckError::Payload {
            key: key.to_string(),
            why: e.to_string(),
        })?;
        a.by = clip(&a.by);
        Ok((id, a))
    }
}

/// `by` cut to [`MAX_BY`] bytes at a character boundary, control characters removed.
pub fn clip(by: &str) -> String {
    let mut s = String::new();
    for c in by.chars().filter(|c| !c.is_control()) {
        if s.len() + c.len_utf8() > MAX_BY {
            break;
        }
        s.push(c);
    }
    s
}

/// Which alarms have been acknowledged, by `(site/hub, run_ns, seq)`; the first one wins.
#[derive(Debug, Clone, Default)]
pub struct AckBook {
    acks: BTreeMap<(String, u64, u64), Ack>,
}

impl AckBook {
    /// Records `a` about hub `id`; `false` if that alarm was already acknowledged.
    pub fn insert(&mut self, id: &HubId, a: Ack) -> bool {
        let k = (id.to_string(), a.run_ns, a.seq);
        if self.acks.contains_key(&k) {
            return false;
        }
        if self.acks.len() >= MAX_ACKS {
            let oldest = self
                .acks
                .keys()
                .min_by_key(|(_, run, seq)| (*run, *seq))
                .cloned();
            if let Some(o) = oldest {
                self.acks.remove(&o);
            }
        }
        self.acks.insert(k, a);
        true
    }

    /// The acknowledgement of an alarm, if any.
    pub fn get(&self, hub: &str, run_ns: u64, seq: u64) -> Option<&Ack> {
        self.acks.get(&(hub.to_string(), run_ns, seq))
    }

    /// Acknowledgements held.
    pub fn len(&self) -> usize {
        self.acks.len()
    }

    /// No acknowledgement held.
    pub fn is_empty(&self) -> bool {
        self.acks.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any bytes on an acknowledgement key: decoded or refused with the key named, never a
        /// panic, and a kept operator name is at most MAX_BY bytes without control characters.
        #[test]
        fn any_payload_decodes_or_is_refused_by_key(payload in proptest::collection::vec(any::<u8>(), 0..1500),
                                                     by in ".{0,200}") {
            let key = "hubwatch/s/h/alarms/ack";
            match Ack::decode(key, &payload) {
                Ok((id, a)) => {
                    prop_assert_eq!(id, HubId::new("s", "h"));
                    prop_assert!(a.by.len() <= MAX_BY);
                }
                Err(e) => prop_assert!(e.to_string().starts_with(key)),
            }
            let json = serde_json::json!({"run_ns": 1, "seq": 2, "by": by, "unix_ms": 3}).to_string();
            if json.len() <= MAX_PAYLOAD {
                let (_, a) = Ack::decode(key, json.as_bytes()).unwrap();
                prop_assert!(a.by.len() <= MAX_BY && !a.by.chars().any(char::is_control));
            }
        }
    }

    #[test]
    fn the_book_is_bounded_and_drops_the_oldest_run_first() {
        let id = HubId::new("s", "h");
        let mut book = AckBook::default();
        let ack = |run_ns, seq| Ack {
            run_ns,
            seq,
            by: "op".into(),
            unix_ms: 0,
        };
        for seq in 0..MAX_ACKS as u64 {
            assert!(book.insert(&id, ack(10, seq)));
        }
        assert!(book.insert(&id, ack(5, 0)));
        assert_eq!(book.len(), MAX_ACKS);
        // The newest insert is kept; the smallest (run, seq) before it went.
        assert!(book.insert(&id, ack(11, 0)));
        assert_eq!(book.len(), MAX_ACKS);
        assert!(book.get("s/h", 11, 0).is_some());
        assert!(book.get("s/h", 5, 0).is_none());
        assert!(book.get("s/h", 10, 0).is_none());
        assert!(book.get("s/h", 10, 1).is_some());
    }

    #[test]
    fn acks_round_trip_and_the_first_wins() {
        let id = HubId::new("north", "t-017");
        let key = ack_key(&id);
        assert_eq!(key, "hubwatch/north/t-017/alarms/ack");
        let a = Ack {
            run_ns: 5,
            seq: 3,
            by: "ana".into(),
            unix_ms: 1,
        };
        let (got_id, got) = Ack::decode(&key, &a.to_bytes()).expect("decodes");
        assert_eq!((got_id, &got), (id.clone(), &a));
        let mut book = AckBook::default();
        assert!(book.insert(&id, got));
        let later = Ack {
            by: "bo".into(),
            ..a.clone()
        };
        assert!(!book.insert(&id, later));
        assert_eq!(
            book.get("north/t-017", 5, 3).map(|a| a.by.as_str()),
            Some("ana")
        );
        assert!(book.get("north/t-017", 5, 4).is_none());
        assert_eq!(book.len(), 1);
    }

    #[test]
    fn bad_keys_and_payloads_are_named() {
        assert_eq!(
            Ack::decode("hubwatch/north/alarms/ack", b"{}"),
            Err(AckError::Key("hubwatch/north/alarms/ack".into()))
        );
        let e = Ack::decode("hubwatch/n/t/alarms/ack", b"{\"seq\":1}").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("hubwatch/n/t/alarms/ack: acknowledgement payload: missing field"),
            "{e}"
        );
        let long = "é".repeat(100);
        let p = format!("{{\"run_ns\":1,\"seq\":2,\"by\":\"{long}\\u0007\",\"unix_ms\":0}}");
        let (_, a) = Ack::decode("hubwatch/n/t/alarms/ack", p.as_bytes()).expect("ok");
        assert_eq!(a.by.len(), MAX_BY);
        assert!(a.by.chars().all(|c| c == 'é'));
    }
}
