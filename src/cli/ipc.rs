//! Transport subcommands: `contract`, `config show|check`, `echo`, `hz`, `clean`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::config::Config;
use crate::contract::print::{self, Sizing};
use crate::transport;

mod list;
mod watch;

pub use list::ListArgs;

use super::common::SetArgs;
pub use watch::{EchoArgs, HzArgs};

/// `hubwatch contract`
#[derive(Debug, Args)]
pub struct ContractArgs {
    /// Print JSON (services, QoS and byte layouts).
    #[arg(long, conflicts_with = "markdown")]
    pub json: bool,
    /// Print the Markdown of docs/contract.md.
    #[arg(long, conflicts_with_all = ["ros2msg", "idl"])]
    pub markdown: bool,
    /// Print every type as a ROS 2 message definition (the MCAP and Foxglove schemas).
    #[arg(long, conflicts_with_all = ["json", "idl"])]
    pub ros2msg: bool,
    /// Print every type as OMG IDL (module hubwatch::msg).
    #[arg(long, conflicts_with = "json")]
    pub idl: bool,
    /// Print the Python module of the contract (examples/python/hubwatch_contract.py).
    #[arg(long, conflicts_with_all = ["json", "markdown", "ros2msg", "idl"])]
    pub python: bool,
    /// Print the C11 header of the contract (examples/c/hubwatch_contract.h).
    #[arg(long, conflicts_with_all = ["json", "markdown", "ros2msg", "idl", "python"])]
    pub c_header: bool,
    /// Size stream buffers for this configuration (default: the embedded one).
    #[arg(long, env = "HUBWATCH_CONFIG")]
    pub config: Option<PathBuf>,
}

impl ContractArgs {
    /// Prints the contract.
    ///
    /// # Errors
    /// A bad configuration file, or a write failure.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = Config::load(self.config.as_deref())?;
        let sizing = Sizing {
            rate_hz: cfg.stream.accel_rate_hz,
            buffer_s: cfg.stream.buffer_s,
        };
        if self.json {
            writeln!(out, "{}", print::json(sizing)?)?;
        } else if self.python {
            write!(out, "{}", crate::contract::bindings::python())?;
        } else if self.c_header {
            write!(out, "{}", crate::contract::bindings::c_header())?;
        } else if self.ros2msg {
            write!(out, "{}", crate::contract::schema::ros2msg_all())?;
        } else if self.idl {
            write!(out, "{}", crate::contract::schema::idl_all())?;
        } else if self.markdown {
            write!(out, "{}", print::markdown(sizing))?;
        } else {
            write!(out, "{}", print::text(sizing))?;
        }
        Ok(())
    }
}

/// `hubwatch config`
#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the effective configuration (the embedded default, overlaid by --config).
    Show {
        /// Configuration file.
        #[arg(long, env = "HUBWATCH_CONFIG")]
        config: Option<PathBuf>,
    },
    /// Validate a configuration file; exits non-zero with the problem named.
    Check {
        /// The file to check.
        file: PathBuf,
    },
}

impl ConfigCommand {
    /// Runs the command.
    ///
    /// # Errors
    /// The first problem in the file, naming key and line or range.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            ConfigCommand::Show { config } => {
                let cfg = Config::load(config.as_deref())?;
                write!(out, "{}", cfg.to_toml()?)?;
            }
            ConfigCommand::Check { file } => {
                // Exactly what `up` runs before it starts anything.
                let cfg = Config::load_runnable(Some(file))?;
                let order = cfg.start_order()?;
                writeln!(
                    out,
                    "{}: ok (prefix {}, {} Hz, processes in start order: {})",
                    file.display(),
                    cfg.global.prefix,
                    cfg.stream.accel_rate_hz,
                    order.join(", ")
                )?;
            }
        }
        Ok(())
    }
}

/// `hubwatch clean`
#[derive(Debug, Args)]
pub struct CleanArgs {
    #[command(flatten)]
    set: SetArgs,
}

impl CleanArgs {
    /// Removes dead nodes and, if nothing of the prefix runs, its shared-memory files.
    ///
    /// # Errors
    /// A bad configuration or prefix.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let prefix = &cfg.global.prefix;
        let r = transport::cleanup::clean_prefix(prefix)
            .with_context(|| format!("cleaning prefix {prefix}"))?;
        writeln!(
            out,
            "prefix {prefix}: removed {} dead node(s), {} file(s); {} node(s) alive{}",
            r.dead_nodes_removed,
            r.files_removed.len(),
            r.alive_nodes,
            if r.alive_nodes > 0 {
                " (their files were left alone)"
            } else {
                ""
            }
        )?;
        Ok(())
    }
}
