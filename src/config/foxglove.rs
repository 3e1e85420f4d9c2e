//! `[foxglove]`: the live Foxglove WebSocket bridge of the set (`hubwatch foxglove`, see
//! docs/foxglove.md): whether `up` runs it as the process `foxglove`, where it listens, and
//! how much of the acceleration stream it forwards. Off by default: `foxglove.enabled = true`
//! is the one line that adds it to the set.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// `[foxglove]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FoxgloveConfig {
    /// Run the bridge as process `foxglove` of the set (`[process.foxglove]`).
    pub enabled: bool,
    /// Address of the WebSocket server, `HOST:PORT` (port 0: any free port). Keep it on
    /// 127.0.0.1 unless the network is trusted: the protocol has no authentication.
    pub listen: String,
    /// Forward one acceleration sample in this many (1–100 000; 10 turns 10 kHz into 1 kHz).
    /// Acceleration is subscribed to only while a Foxglove client subscribes to it.
    pub accel_decimate: u32,
    /// Messages the SDK queues per client before it drops the oldest (64–1 000 000).
    pub client_backlog: u32,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        FoxgloveConfig {
            enabled: false,
            listen: "127.0.0.1:8765".into(),
            accel_decimate: 10,
            client_backlog: 16384,
        }
    }
}

/// The name of the bridge's entry in the process table.
pub const FOXGLOVE_PROCESS: &str = "foxglove";

/// Splits `HOST:PORT` (`[v6]:PORT` too) into host and port.
///
/// # Errors
/// No port, a port outside 0–65535, or an empty host; the message quotes the text.
pub fn split_listen(listen: &str) -> Result<(String, u16), String> {
    let bad = || format!("`{listen}` is not HOST:PORT (e.g. 127.0.0.1:8765; port 0 picks one)");
    let (host, port) = listen.rsplit_once(':').ok_or_else(bad)?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(bad());
    }
    let port = port.parse::<u16>().map_err(|_| bad())?;
    Ok((host.to_string(), port))
}

impl FoxgloveConfig {
    /// Checks the address and the ranges.
    ///
    /// # Errors
    /// The first bad key, named `foxglove.<key>`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let invalid = |key: &str, why: String| ConfigError::Invalid {
            key: format!("foxglove.{key}"),
            why,
        };
        split_listen(&self.listen).map_err(|e| invalid("listen", e))?;
        if !(1..=100_000).contains(&self.accel_decimate) {
            return Err(invalid(
                "accel_decimate",
                format!(
                    "{} is out of range: allowed 1 ..= 100000",
                    self.accel_decimate
                ),
            ));
        }
        if !(64..=1_000_000).contains(&self.client_backlog) {
            return Err(invalid(
                "client_backlog",
                format!(
                    "{} is out of range: allowed 64 ..= 1000000",
                    self.client_backlog
                ),
            ));
        }
        Ok(())
    }
}

/// `foxglove.enabled = true` turns the bridge's process entry on (it is off in the embedded
/// default); a file that enables `[process.foxglove]` itself runs it too.
pub(crate) fn gate_foxglove(cfg: &mut super::Config) {
    if cfg.foxglove.enabled
        && let Some(p) = cfg.process.get_mut(FOXGLOVE_PROCESS)
    {
        p.enabled = true;
    }
}

#[cfg(test)]
mod tests {
    use super::super::Config;
    use super::*;

    #[test]
    fn the_bridge_is_off_by_default_and_one_line_turns_it_on() {
        let c = Config::load(None).expect("default");
        assert!(!c.foxglove.enabled);
        assert!(!c.process[FOXGLOVE_PROCESS].enabled);
        assert!(!c.start_order().expect("order").contains(&FOXGLOVE_PROCESS));
        let c = Config::from_toml_str("foxglove.enabled = true\n", "t").expect("valid");
        assert!(c.process[FOXGLOVE_PROCESS].enabled);
        let order = c.start_order().expect("order");
        let at = |n: &str| order.iter().position(|p| *p == n).expect(n);
        assert!(at(FOXGLOVE_PROCESS) > at("estimator"), "{order:?}");
        assert_eq!(c.process[FOXGLOVE_PROCESS].args, ["foxglove"]);
    }

    #[test]
    fn bad_values_name_the_key_and_line() {
        assert_eq!(
            split_listen("127.0.0.1:8765"),
            Ok(("127.0.0.1".into(), 8765))
        );
        assert_eq!(split_listen("[::1]:0"), Ok(("::1".into(), 0)));
        for bad in ["8765", ":8765", "h:70000", "h:x"] {
            assert!(split_listen(bad).is_err(), "{bad}");
        }
        let e = Config::from_toml_str("[foxglove]\nlisten = \"localhost\"\n", "f.toml");
        assert_eq!(
            e.expect_err("bad listen").to_string(),
            "f.toml:2: foxglove.listen: `localhost` is not HOST:PORT (e.g. 127.0.0.1:8765; \
             port 0 picks one)"
        );
        let e = Config::from_toml_str("[foxglove]\naccel_decimate = 0\n", "f.toml");
        assert_eq!(
            e.expect_err("bad decimation").to_string(),
            "f.toml:2: foxglove.accel_decimate: 0 is out of range: allowed 1 ..= 100000"
        );
    }
}
