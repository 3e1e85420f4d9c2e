//! The fleet's Zenoh key space, built and parsed in one place:
//!
//! | key | payload |
//! |---|---|
//! | `hubwatch/<site>/<hub>` | liveliness token of the hub's gateway |
//! | `hubwatch/<site>/<hub>/tip` | `TipSummary` per window |
//! | `hubwatch/<site>/<hub>/bolts/<bolt>` | `BoltStatus` on change and every few seconds |
//! | `hubwatch/<site>/<hub>/stats/<process>` | `ProcessStats` at 1 Hz |
//! | `hubwatch/<site>/<hub>/alarms` | `Alarm` (advanced publisher: history, recovery) |
//! | `hubwatch/<site>/<hub>/raw/accel/<sensor>?seconds=N` | queryable: `sequence<AccelSample>` |
//! | `hubwatch/<site>/<hub>/schema/<type>` | queryable: the type's layout as JSON |

/// The root of every fleet key.
pub const ROOT: &str = "hubwatch";

/// Every hub's liveliness token.
pub const ALL_HUBS: &str = "hubwatch/*/*";

/// Every data key of every hub (summaries, bolts, stats, alarms).
pub const ALL_DATA: &str = "hubwatch/*/*/**";

/// Every hub's alarms.
pub const ALL_ALARMS: &str = "hubwatch/*/*/alarms";

/// A hub's address: site and hub name.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub struct HubId {
    /// The site.
    pub site: String,
    /// The hub within the site.
    pub hub: String,
}

impl HubId {
    /// A hub id from its two names.
    pub fn new(site: &str, hub: &str) -> Self {
        HubId {
            site: site.to_string(),
            hub: hub.to_string(),
        }
    }

    /// `hubwatch/<site>/<hub>`: the liveliness token, and the start of every key of the hub.
    pub fn base(&self) -> String {
        format!("{ROOT}/{}/{}", self.site, self.hub)
    }

    /// `…/tip`
    pub fn tip(&self) -> String {
        format!("{}/tip", self.base())
    }

    /// `…/bolts/<bolt>`
    pub fn bolt(&self, bolt: u32) -> String {
        format!("{}/bolts/{bolt}", self.base())
    }

    /// `…/stats/<process>`
    pub fn stats(&self, process: &str) -> String {
        format!("{}/stats/{process}", self.base())
    }

    /// `…/alarms`
    pub fn alarms(&self) -> String {
        format!("{}/alarms", self.base())
    }

    /// `…/raw/accel/<sensor>`
    pub fn raw_accel(&self, sensor: u32) -> String {
        format!("{}/raw/accel/{sensor}", self.base())
    }

    /// `…/raw/accel/*`: the queryable of every sensor of the hub.
    pub fn raw_accel_all(&self) -> String {
        format!("{}/raw/accel/*", self.base())
    }

    /// `…/schema/*`
    pub fn schema_all(&self) -> String {
        format!("{}/schema/*", self.base())
    }

    /// `site/hub` as written on the command line.
    pub fn parse_cli(s: &str) -> Option<HubId> {
        let (site, hub) = s.split_once('/')?;
        let ok = |c: &str| crate::config::fleet::chunk_error(c).is_none();
        (ok(site) && ok(hub)).then(|| HubId::new(site, hub))
    }
}

impl std::fmt::Display for HubId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.site, self.hub)
    }
}

/// What a received key is about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Topic {
    /// The hub itself (its liveliness token).
    Hub,
    /// A tip summary.
    Tip,
    /// A bolt's status.
    Bolt(u32),
    /// A process's health.
    Stats(String),
    /// An alarm.
    Alarms,
    /// Anything else under the hub (raw replies, schemas): ignored by the view.
    Other,
}

/// Splits a key into the hub and the topic, or `None` for a key outside `hubwatch/<site>/<hub>`.
pub fn parse(key: &str) -> Option<(HubId, Topic)> {
    let mut it = key.split('/');
    if it.next()? != ROOT {
        return None;
    }
    let site = it.next()?;
    let hub = it.next()?;
    let id = HubId::new(site, hub);
    let rest: Vec<&str> = it.collect();
    let topic = match rest.as_slice() {
        [] => Topic::Hub,
        ["tip"] => Topic::Tip,
        ["bolts", b] => match b.parse() {
            Ok(n) => Topic::Bolt(n),
            Err(_) => Topic::Other,
        },
        ["stats", p] => Topic::Stats((*p).to_string()),
        ["alarms"] => Topic::Alarms,
        _ => Topic::Other,
    };
    Some((id, topic))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_keys_parse_back() {
        let h = HubId::new("north", "t-017");
        assert_eq!(h.base(), "hubwatch/north/t-017");
        assert_eq!(parse(&h.base()), Some((h.clone(), Topic::Hub)));
        assert_eq!(parse(&h.tip()), Some((h.clone(), Topic::Tip)));
        assert_eq!(parse(&h.bolt(4)), Some((h.clone(), Topic::Bolt(4))));
        assert_eq!(
            parse(&h.stats("estimator")),
            Some((h.clone(), Topic::Stats("estimator".into())))
        );
        assert_eq!(parse(&h.alarms()), Some((h.clone(), Topic::Alarms)));
        assert_eq!(parse(&h.raw_accel(0)), Some((h.clone(), Topic::Other)));
        assert_eq!(parse("other/north/t"), None);
        assert_eq!(parse("hubwatch/north"), None);
        assert_eq!(HubId::parse_cli("north/t-017"), Some(h));
        assert_eq!(HubId::parse_cli("north"), None);
        assert_eq!(HubId::parse_cli("north/a b"), None);
    }
}
