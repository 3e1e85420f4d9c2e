//! The service processes' library side: what `hubwatch-sensor-sim`, `hubwatch-estimator` and
//! `hubwatch-classifier` run ([`sensor_sim`], [`estimator`], [`classifier`]), and what they share:
//! how a service learns its name, prefix, configuration and wait mode ([`ServiceArgs`]), and
//! the input checks every consumer applies to `seq` and stamps ([`SeqCheck`]).
//! The binaries in `services/` only parse arguments and call `run`.

pub mod classifier;
pub mod estimator;
pub mod sensor_sim;

use std::path::PathBuf;

use clap::Args;

use crate::config::Config;
use crate::supervise::child::env;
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
            cfg.global.prefix = p.clone();
            cfg.validate()?;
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

/// What [`SeqCheck::check`] says about one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// In order; `lost` messages are missing before it (a gap).
    Ok {
        /// Messages missing between the previous one and this.
        lost: u64,
    },
    /// A new publisher (restarted): tracking starts again from this message.
    NewSource,
    /// `seq` not above the previous one from the same publisher.
    SeqBackwards,
    /// `t_acq_ns` below the previous one from the same publisher.
    TimeBackwards,
    /// `t_acq_ns` later than now plus the allowed skew.
    Future,
}

/// Clock skew tolerated for "stamped in the future": 1 ms. All processes of a host share
/// CLOCK_MONOTONIC, so anything beyond scheduling noise is a bad stamp.
pub const FUTURE_SKEW_NS: u64 = 1_000_000;

/// Tracks `seq` and `t_acq_ns` of one source. A message that fails a check is not accepted
/// (the tracked state is kept), so one bad message cannot derail the stream.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeqCheck {
    last: Option<(u128, u64, u64)>,
}

impl SeqCheck {
    /// Checks one message from publisher `origin` at local time `now_ns`; updates the state
    /// only for accepted messages.
    pub fn check(&mut self, origin: u128, seq: u64, t_acq_ns: u64, now_ns: u64) -> SeqVerdict {
        if t_acq_ns > now_ns.saturating_add(FUTURE_SKEW_NS) {
            return SeqVerdict::Future;
        }
        match self.last {
            Some((o, s, t)) if o == origin => {
                if seq <= s {
                    SeqVerdict::SeqBackwards
                } else if t_acq_ns < t {
                    SeqVerdict::TimeBackwards
                } else {
                    self.last = Some((origin, seq, t_acq_ns));
                    SeqVerdict::Ok { lost: seq - s - 1 }
                }
            }
            Some(_) => {
                self.last = Some((origin, seq, t_acq_ns));
                SeqVerdict::NewSource
            }
            None => {
                self.last = Some((origin, seq, t_acq_ns));
                SeqVerdict::Ok { lost: 0 }
            }
        }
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
    match cli.svc.resolve(default_name).and_then(|env| run(&env)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{binary}: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_backwards_and_restarts() {
        let mut c = SeqCheck::default();
        let now = 1_000_000_000;
        assert_eq!(c.check(1, 0, 10, now), SeqVerdict::Ok { lost: 0 });
        assert_eq!(c.check(1, 1, 20, now), SeqVerdict::Ok { lost: 0 });
        assert_eq!(c.check(1, 5, 30, now), SeqVerdict::Ok { lost: 3 });
        assert_eq!(c.check(1, 3, 40, now), SeqVerdict::SeqBackwards);
        assert_eq!(c.check(1, 6, 25, now), SeqVerdict::TimeBackwards);
        // the rejected ones did not move the state
        assert_eq!(c.check(1, 6, 35, now), SeqVerdict::Ok { lost: 0 });
        assert_eq!(
            c.check(1, 7, now + 2 * FUTURE_SKEW_NS, now),
            SeqVerdict::Future
        );
        assert_eq!(c.check(2, 0, 50, now), SeqVerdict::NewSource);
        assert_eq!(c.check(2, 1, 60, now), SeqVerdict::Ok { lost: 0 });
    }
}
