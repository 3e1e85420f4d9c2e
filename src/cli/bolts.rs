//! Bolt subcommands: `simulate bolts`, `calibrate`, `classify`, `eval bolts`.

use std::io::Write;

use clap::Args;

/// `hubwatch simulate bolts`
#[derive(Debug, Args)]
pub struct SimulateBoltsArgs {}

impl SimulateBoltsArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch simulate bolts` is not built yet")
    }
}

/// `hubwatch calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {}

impl CalibrateArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch calibrate` is not built yet")
    }
}

/// `hubwatch classify`
#[derive(Debug, Args)]
pub struct ClassifyArgs {}

impl ClassifyArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch classify` is not built yet")
    }
}

/// `hubwatch eval bolts`
#[derive(Debug, Args)]
pub struct EvalBoltsArgs {}

impl EvalBoltsArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch eval bolts` is not built yet")
    }
}
