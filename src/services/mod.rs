//! The service processes' library side: what `hubwatch-sensor-sim`, `hubwatch-estimator` and
//! `hubwatch-classifier` run ([`sensor_sim`], [`estimator`], [`classifier`]), and what they share:
//! how a service learns its name, prefix, configuration and wait mode ([`ServiceArgs`], from
//! flags or the launch environment of [`crate::formats::launch`]). Each consumer's
//! per-message logic is a pure core ([`estimator::EstimatorCore`],
//! [`classifier::ClassifierCore`]); its `run` is transport glue. The binaries in `services/`
//! only call [`service_main`].

pub mod classifier;
pub mod estimator;
pub mod log;
pub mod sensor_sim;

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::config::Config;
use crate::formats::launch::env;
use crate::transport::WaitMode;

/// Arguments every service takes; each falls back to the variable the launcher sets.
#[derive(Debug, Clone, Args)]
pub struct ServiceArgs {
    /// Configuration file (overlaid on the embedded default).
    #[arg(long, env = env::CONFIG)]
    pub config: Option<PathBuf>,
    /// iceoryx2 prefix of the set (overrides the configuration).
    #[arg(long, env = env::PREFIX)]
    pub prefix: Option<String>,
    /// This process's name (in heartbeats and logs).
    #[arg(long, env = env::NAME)]
    pub name: Option<String>,
    /// Wait mode: spin, block or hybrid.
    #[arg(long, env = env::WAIT)]
    pub wait: Option<WaitMode>,
    /// Restarts so far (set by the launcher).
    #[arg(long, env = env::RESTARTS, default_value_t = 0)]
    pub restarts: u64,
}

/// What a service runs with, resolved from its arguments.
#[derive(Debug, Clone)]
pub struct ServiceEnv {
    /// The effective configuration.
    pub cfg: Config,
    /// Name for heartbeats and logs.
    pub name: String,
    /// Wait mode.
    pub wait: WaitMode,
    /// Restarts so far.
    pub restarts: u64,
}

impl ServiceArgs {
    /// Loads the configuration and applies the overrides; `default_name` and `default_wait`
    /// come from the process entry of that name when the launcher did not say.
    ///
    /// # Errors
    /// A bad configuration file or prefix.
    pub fn resolve(&self, default_name: &str) -> anyhow::Result<ServiceEnv> {
        let mut cfg = Config::load(self.config.as_deref())?;
        if let Some(p) = &self.prefix {
            let from = format!("--prefix / {}", env::PREFIX);
            if p.is_empty() {
                anyhow::bail!("{from}: the prefix is empty (1–32 characters of A–Z, a–z, 0–9, _)");
            }
            cfg.global.prefix = p.clone();
            cfg.validate().with_context(|| format!("{from} `{p}`"))?;
        }
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let wait = self
            .wait
            .or_else(|| cfg.process.get(&name).map(|p| p.wait))
            .unwrap_or(WaitMode::Block);
        Ok(ServiceEnv {
            cfg,
            name,
            wait,
            restarts: self.restarts,
        })
    }
}

/// The whole `main` of a service binary: parses [`ServiceArgs`], resolves them for the
/// process named `default_name`, runs `run`, prints an error chain and maps it to the exit code.
pub fn service_main(
    binary: &str,
    default_name: &str,
    run: fn(&ServiceEnv) -> anyhow::Result<()>,
) -> std::process::ExitCode {
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        svc: ServiceArgs,
    }
    let cli = <Cli as clap::Parser>::parse();
    log::init();
    tracing::debug!(
        "{binary} {}: configuration {}, prefix {}, name {}, wait {}",
        env!("CARGO_PKG_VERSION"),
        cli.svc
            .config
            .as_ref()
            .map_or("(embedded default)".to_string(), |p| p
                .display()
                .to_string()),
        cli.svc
            .prefix
            .as_deref()
            .unwrap_or("(from the configuration)"),
        cli.svc.name.as_deref().unwrap_or(default_name),
        cli.svc
            .wait
            .map_or("(from the configuration)".to_string(), |w| w.to_string()),
    );
    match cli.svc.resolve(default_name).and_then(|env| run(&env)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{binary}: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_launch_variable_is_read_by_a_service_flag() {
        // The launch contract: each variable `up` sets is the env fallback of one flag.
        let cmd = <ServiceArgs as Args>::augment_args(clap::Command::new("svc"));
        let read: Vec<String> = cmd
            .get_arguments()
            .filter_map(|a| a.get_env())
            .map(|e| e.to_string_lossy().into_owned())
            .collect();
        let mut want: Vec<String> = env::ALL.iter().map(|s| s.to_string()).collect();
        let mut got = read.clone();
        want.sort();
        got.sort();
        assert_eq!(got, want);
    }

    #[test]
    fn an_empty_prefix_names_the_flag_and_the_variable() {
        let args = ServiceArgs {
            config: None,
            prefix: Some(String::new()),
            name: None,
            wait: None,
            restarts: 0,
        };
        let e = format!("{:#}", args.resolve("estimator").unwrap_err());
        assert!(e.starts_with("--prefix / HUBWATCH_PREFIX"), "{e}");
    }
}
