//! Reading a configuration: parse a user file, lay it over the embedded default key by key,
//! then run [`Config::validate`]. Parse errors carry the user's own line numbers.

use std::path::Path;

use super::{Config, ConfigError, DEFAULT_TOML};

/// Lays `user` over `base`: tables merge key by key, everything else (values, arrays) is
/// replaced, and each `process.NAME` table is replaced whole, so a swapped-in publisher does not
/// inherit the simulator's arguments.
fn overlay(base: &mut toml::Table, user: toml::Table, path: &str) {
    for (k, v) in user {
        let key_path = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) if path != "process" => {
                overlay(b, u, &key_path);
            }
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn read(p: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
        path: p.display().to_string(),
        source,
    })
}

impl Config {
    /// The embedded default (the root `hubwatch.toml`).
    ///
    /// # Errors
    /// Only if the embedded file is broken, which a unit test rules out.
    pub fn embedded() -> Result<Config, ConfigError> {
        Self::parse_only(DEFAULT_TOML, "embedded default")
    }

    fn parse_only(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let mut cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        super::fleet::gate_gateway(&mut cfg);
        super::foxglove::gate_foxglove(&mut cfg);
        Ok(cfg)
    }

    /// Parses `text` as a user file over the embedded default, then validates the result.
    ///
    /// # Errors
    /// Syntax, type and unknown-key errors with their line; range errors naming the key.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        // Parse the user file alone first: its syntax, type and unknown-key errors then carry
        // the user's own line numbers.
        Self::parse_only(text, origin)?;
        let parse_err = |origin: &str, e: toml::de::Error| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        let mut merged: toml::Table =
            toml::from_str(DEFAULT_TOML).map_err(|e| parse_err("embedded default", e))?;
        let user: toml::Table = toml::from_str(text).map_err(|e| parse_err(origin, e))?;
        overlay(&mut merged, user, "");
        let mut cfg: Config = toml::Value::Table(merged)
            .try_into()
            .map_err(|e| parse_err(origin, e))?;
        super::fleet::gate_gateway(&mut cfg);
        super::foxglove::gate_foxglove(&mut cfg);
        cfg.validate().map_err(|e| e.located(origin, text))?;
        Ok(cfg)
    }

    /// As [`Config::from_toml_str`], then builds every part the services build
    /// ([`Config::check_runnable`]); errors name the file, the key's line and the key.
    ///
    /// # Errors
    /// As [`Config::from_toml_str`], and whatever part cannot be built.
    pub fn runnable_from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let cfg = Self::from_toml_str(text, origin)?;
        cfg.check_runnable().map_err(|e| e.located(origin, text))?;
        Ok(cfg)
    }

    /// As [`Config::load`], then [`Config::check_runnable`]: what `config check` and `up` run.
    ///
    /// # Errors
    /// As [`Config::runnable_from_toml_str`].
    pub fn load_runnable(path: Option<&Path>) -> Result<Config, ConfigError> {
        match path {
            None => {
                let cfg = Self::load(None)?;
                cfg.check_runnable()?;
                Ok(cfg)
            }
            Some(p) => {
                let text = read(p)?;
                Self::runnable_from_toml_str(&text, &p.display().to_string())
            }
        }
    }

    /// Loads `path` over the embedded default, or the embedded default alone when `None`.
    ///
    /// # Errors
    /// As [`Config::from_toml_str`], plus a read error naming the file.
    pub fn load(path: Option<&Path>) -> Result<Config, ConfigError> {
        match path {
            None => {
                let cfg = Self::embedded()?;
                cfg.validate()?;
                Ok(cfg)
            }
            Some(p) => {
                let text = read(p)?;
                Self::from_toml_str(&text, &p.display().to_string())
            }
        }
    }
}
