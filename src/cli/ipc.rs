//! Transport subcommands: `contract`, `config`, `echo`, `hz`, `clean`.

use std::io::Write;

use clap::{Args, Subcommand};

/// `hubwatch contract`
#[derive(Debug, Args)]
pub struct ContractArgs {}
impl ContractArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("not built yet")
    }
}
/// `hubwatch config`
#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the effective configuration.
    Show,
}
impl ConfigCommand {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("not built yet")
    }
}
/// `hubwatch echo`
#[derive(Debug, Args)]
pub struct EchoArgs {}
impl EchoArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("not built yet")
    }
}
/// `hubwatch hz`
#[derive(Debug, Args)]
pub struct HzArgs {}
impl HzArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("not built yet")
    }
}
/// `hubwatch clean`
#[derive(Debug, Args)]
pub struct CleanArgs {}
impl CleanArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("not built yet")
    }
}
