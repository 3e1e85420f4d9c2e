//! `[fleet]`: how this hub's gateway joins a wind farm over Zenoh (site and hub names, the
//! router endpoints, TLS files, the summary cadence, the raw ring), and its validation. The
//! section is optional: without it the set has no gateway.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// `[fleet]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FleetConfig {
    /// The site (wind farm) this hub belongs to: one Zenoh key chunk, 1–64 of
    /// `[A-Za-z0-9_-]`. Keys are `hubwatch/<site>/<hub>/…`.
    pub site: String,
    /// This hub's name within the site, same rule as `site`.
    pub hub: String,
    /// Zenoh endpoints of the site router(s), `tcp/HOST:PORT` or `tls/HOST:PORT` (1–8).
    pub connect: Vec<String>,
    /// Endpoints the gateway itself listens on (usually none: it is a client of the router).
    pub listen: Vec<String>,
    /// One `TipSummary` per this many seconds of estimates, s (0.01–10).
    pub summary_period_s: f64,
    /// A bolt's status is re-sent at least this often even without a change, s (0.5–600).
    pub bolts_every_s: f64,
    /// Process health (`.../stats/<process>`) is sent once per this period, s (0.1–60).
    pub stats_period_s: f64,
    /// Seconds of raw acceleration kept for `.../raw/accel/<sensor>` queries (1–120).
    pub raw_ring_s: f64,
    /// TLS: the CA certificate that signs the router's (and, with mutual TLS, ours), PEM.
    pub tls_root_ca: Option<String>,
    /// TLS: this gateway's certificate, PEM (mutual TLS; the router refuses a client without one).
    pub tls_cert: Option<String>,
    /// TLS: this gateway's private key, PEM.
    pub tls_key: Option<String>,
}

impl Default for FleetConfig {
    fn default() -> Self {
        FleetConfig {
            site: "site".into(),
            hub: "hub".into(),
            connect: vec!["tcp/127.0.0.1:7447".into()],
            listen: Vec::new(),
            summary_period_s: 0.1,
            bolts_every_s: 5.0,
            stats_period_s: 1.0,
            raw_ring_s: 30.0,
            tls_root_ca: None,
            tls_cert: None,
            tls_key: None,
        }
    }
}

/// Why a name is not one Zenoh key chunk we accept, or `None` when it is.
pub fn chunk_error(name: &str) -> Option<&'static str> {
    if name.is_empty() || name.len() > 64 {
        return Some("must be 1–64 characters");
    }
    if !name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
    {
        return Some("may hold only A–Z, a–z, 0–9, _ and -");
    }
    None
}

/// Why an endpoint is not `tcp/HOST:PORT` or `tls/HOST:PORT`, or `None` when it is.
pub fn endpoint_error(e: &str) -> Option<&'static str> {
    let Some(rest) = e.strip_prefix("tcp/").or_else(|| e.strip_prefix("tls/")) else {
        return Some("must start with tcp/ or tls/");
    };
    let Some((host, port)) = rest.rsplit_once(':') else {
        return Some("must be PROTO/HOST:PORT");
    };
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Some("needs a host and a port 0–65535");
    }
    None
}

fn invalid(key: &str, why: String) -> ConfigError {
    ConfigError::Invalid {
        key: format!("fleet.{key}"),
        why,
    }
}

fn range(key: &str, v: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    if !(min <= v && v <= max) {
        return Err(ConfigError::OutOfRange {
            key: format!("fleet.{key}"),
            value: v,
            min,
            max,
            unit: "s",
        });
    }
    Ok(())
}

impl FleetConfig {
    /// Checks names, endpoints, ranges and that the TLS files come as a set.
    ///
    /// # Errors
    /// The first problem, naming the `fleet.` key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (key, v) in [("site", &self.site), ("hub", &self.hub)] {
            if let Some(why) = chunk_error(v) {
                return Err(invalid(key, format!("`{v}` {why}")));
            }
        }
        if self.connect.is_empty() || self.connect.len() > 8 {
            return Err(invalid("connect", "list 1 to 8 endpoints".into()));
        }
        let lists = [("connect", &self.connect), ("listen", &self.listen)];
        for (key, list) in lists {
            for (i, e) in list.iter().enumerate() {
                if let Some(why) = endpoint_error(e) {
                    return Err(invalid(&format!("{key}[{i}]"), format!("`{e}` {why}")));
                }
            }
        }
        range("summary_period_s", self.summary_period_s, 0.01, 10.0)?;
        range("bolts_every_s", self.bolts_every_s, 0.5, 600.0)?;
        range("stats_period_s", self.stats_period_s, 0.1, 60.0)?;
        range("raw_ring_s", self.raw_ring_s, 1.0, 120.0)?;
        let tls = [&self.tls_root_ca, &self.tls_cert, &self.tls_key];
        let uses_tls = self.connect.iter().any(|e| e.starts_with("tls/"));
        if uses_tls && self.tls_root_ca.is_none() {
            return Err(invalid(
                "tls_root_ca",
                "a tls/ endpoint needs the CA certificate".into(),
            ));
        }
        if self.tls_cert.is_some() != self.tls_key.is_some() {
            return Err(invalid(
                "tls_cert",
                "tls_cert and tls_key go together".into(),
            ));
        }
        if let Some(f) = tls.into_iter().flatten().find(|f| f.trim().is_empty()) {
            return Err(invalid("tls_root_ca", format!("`{f}` is an empty path")));
        }
        Ok(())
    }
}

/// The name of the gateway's entry in the process table.
pub const GATEWAY_PROCESS: &str = "gateway";

/// Without a `[fleet]` section the gateway has nothing to join: its process entry is disabled,
/// whatever the file says, so a set without a fleet runs exactly as before.
pub(crate) fn gate_gateway(cfg: &mut super::Config) {
    if cfg.fleet.is_none()
        && let Some(p) = cfg.process.get_mut(GATEWAY_PROCESS)
    {
        p.enabled = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(f: FleetConfig) -> String {
        f.validate().expect_err("accepted").to_string()
    }

    #[test]
    fn default_is_valid() {
        FleetConfig::default().validate().expect("valid");
    }

    #[test]
    fn the_gateway_runs_only_with_a_fleet_section() {
        let c = super::super::Config::load(None).expect("default");
        assert!(c.fleet.is_none());
        assert!(!c.process[GATEWAY_PROCESS].enabled);
        assert!(!c.start_order().expect("order").contains(&GATEWAY_PROCESS));
        let c = super::super::Config::from_toml_str("[fleet]\nsite = \"s1\"\nhub = \"h7\"\n", "t")
            .expect("valid");
        assert!(c.process[GATEWAY_PROCESS].enabled);
        assert_eq!(c.fleet.as_ref().map(|f| f.hub.as_str()), Some("h7"));
        assert_eq!(
            c.start_order().expect("order").last(),
            Some(&GATEWAY_PROCESS)
        );
        let e = super::super::Config::from_toml_str("[fleet]\nhub = \"a b\"\n", "t.toml")
            .expect_err("bad hub");
        assert_eq!(
            e.to_string(),
            "t.toml:2: fleet.hub: `a b` may hold only A–Z, a–z, 0–9, _ and -"
        );
    }

    #[test]
    fn names_endpoints_and_ranges_are_named() {
        let f = |m: fn(&mut FleetConfig)| {
            let mut c = FleetConfig::default();
            m(&mut c);
            err(c)
        };
        assert_eq!(
            f(|c| c.hub = "a/b".into()),
            "fleet.hub: `a/b` may hold only A–Z, a–z, 0–9, _ and -"
        );
        assert_eq!(
            f(|c| c.site = String::new()),
            "fleet.site: `` must be 1–64 characters"
        );
        assert_eq!(
            f(|c| c.connect = vec!["tcp/h:1".into(), "udp/h:1".into()]),
            "fleet.connect[1]: `udp/h:1` must start with tcp/ or tls/"
        );
        assert_eq!(
            f(|c| c.connect = vec!["tcp/h:99999".into()]),
            "fleet.connect[0]: `tcp/h:99999` needs a host and a port 0–65535"
        );
        assert_eq!(
            f(|c| c.raw_ring_s = 0.5),
            "fleet.raw_ring_s = 0.5 is out of range: allowed 1 ..= 120 s"
        );
        assert!(f(|c| c.summary_period_s = f64::NAN).starts_with("fleet.summary_period_s = NaN"));
        assert_eq!(
            f(|c| c.connect = vec!["tls/h:7447".into()]),
            "fleet.tls_root_ca: a tls/ endpoint needs the CA certificate"
        );
        assert_eq!(
            f(|c| c.tls_cert = Some("c.pem".into())),
            "fleet.tls_cert: tls_cert and tls_key go together"
        );
    }
}
