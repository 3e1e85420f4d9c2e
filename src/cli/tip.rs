//! Tip-deflection subcommands: `model`, `simulate tip`, `estimate`, `eval tip`.

use std::io::Write;

use clap::Args;

/// `hubwatch model`
#[derive(Debug, Args)]
pub struct ModelArgs {}

impl ModelArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch model` is not built yet")
    }
}

/// `hubwatch simulate tip`
#[derive(Debug, Args)]
pub struct SimulateTipArgs {}

impl SimulateTipArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch simulate tip` is not built yet")
    }
}

/// `hubwatch estimate`
#[derive(Debug, Args)]
pub struct EstimateArgs {}

impl EstimateArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch estimate` is not built yet")
    }
}

/// `hubwatch eval tip`
#[derive(Debug, Args)]
pub struct EvalTipArgs {}

impl EvalTipArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Not built yet.
    pub fn run(&self, _out: &mut dyn Write) -> anyhow::Result<()> {
        anyhow::bail!("`hubwatch eval tip` is not built yet")
    }
}
