//! The `hubwatch` subcommands: clap argument structs, a call into the library, and the
//! output. `src/main.rs` only parses the command line and calls [`run`]; what a command
//! computes lives in the library ([`crate::tools`], [`crate::bench`], [`crate::supervise`],
//! [`crate::sim`], …) so tests call the same code.
//!
//! One file per area: [`tip`] (model, simulate tip, estimate, eval tip), [`bolts`] (simulate
//! bolts, calibrate, classify, eval bolts), [`ipc`] (contract, config, echo, hz, clean),
//! [`hardware`] (check-source, record, replay), [`publish`] (pub), [`set`] (up, status, top, logs),
//! [`bench`], [`fleet`]; [`common`] holds what several share (which set, a tool's node).

use std::io::Write;

use clap::{Parser, Subcommand};

pub mod bench;
pub mod bolts;
pub mod common;
pub mod fleet;
pub mod hardware;
pub mod ipc;
pub mod publish;
pub mod set;
pub mod tip;

/// hubwatch: real-time blade tip-deflection and hub-bolt monitoring over iceoryx2.
#[derive(Debug, Parser)]
#[command(name = "hubwatch", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// All subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start, supervise and stop the process set (the main job).
    Up(set::UpArgs),
    /// Show a running set's processes, from their heartbeats.
    Status(set::StatusArgs),
    /// The live dashboard of a running set (from another terminal).
    Top(set::TopArgs),
    /// Print (or follow) the log files of a run: every process's output, timestamped.
    Logs(set::LogsArgs),
    /// Print the message contract: services, type names, sizes, alignments, QoS.
    Contract(ipc::ContractArgs),
    /// Show or check the configuration.
    #[command(subcommand)]
    Config(ipc::ConfigCommand),
    /// Print typed messages received on a service.
    Echo(ipc::EchoArgs),
    /// Measure the rate, gaps and latency of a service from its messages' own stamps.
    Hz(ipc::HzArgs),
    /// Publish synthetic (or deliberately faulty) messages on a service.
    #[command(subcommand, name = "pub")]
    Pub(publish::PubCommand),
    /// Check that whatever publishes on a service meets the contract (rate, seq, stamps, values).
    CheckSource(hardware::CheckSourceArgs),
    /// Record services to an MCAP file (lossless, or the loss is reported and the exit fails).
    Record(hardware::RecordArgs),
    /// Publish an MCAP recording or CSV files on the live services (stands in for sensor-sim).
    Replay(hardware::ReplayArgs),
    /// Remove the shared memory and dead nodes of a prefix.
    Clean(ipc::CleanArgs),
    /// The discrete beam model and filter gains, or model calibration.
    Model(tip::ModelArgs),
    /// Offline truth simulations written to CSV.
    #[command(subcommand)]
    Simulate(SimulateCommand),
    /// Run a tip-deflection filter over an acceleration CSV.
    Estimate(tip::EstimateArgs),
    /// Fit the damping–torque calibration from simulated or measured sweeps.
    Calibrate(bolts::CalibrateArgs),
    /// Classify impedance sweeps (CSV) into torque intervals and red/yellow/green.
    Classify(bolts::ClassifyArgs),
    /// Accuracy evaluations against truth.
    #[command(subcommand)]
    Eval(EvalCommand),
    /// Latency benchmarks with raw iceoryx2, Unix-socket and thread baselines in the same run.
    Bench(bench::BenchArgs),
    /// The wind farm on Zenoh: router, status, watch, raw query, simulation.
    #[command(subcommand)]
    Fleet(fleet::FleetCommand),
    /// Print a shell completion script: `hubwatch completions bash > /etc/bash_completion.d/hubwatch`.
    Completions(CompletionsArgs),
    /// Print the man page (roff): `hubwatch man | man -l -`.
    Man,
}

/// `hubwatch completions SHELL`
#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// `hubwatch simulate …`
#[derive(Debug, Subcommand)]
pub enum SimulateCommand {
    /// Simulate the blade under an excitation: time, force, true deflection, measured acceleration.
    Tip(tip::SimulateTipArgs),
    /// Simulate smart-washer impedance sweeps at given torques.
    Bolts(bolts::SimulateBoltsArgs),
}

/// `hubwatch eval …`
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// The tip-deflection evaluation matrix.
    Tip(tip::EvalTipArgs),
    /// The bolt-classifier campaign.
    Bolts(bolts::EvalBoltsArgs),
}

/// Runs one parsed command, writing its report to `out`.
///
/// # Errors
/// Whatever the subcommand reports: bad files, bad configuration, transport failures.
pub fn run(cli: &Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    match &cli.command {
        Command::Up(a) => a.run(out),
        Command::Status(a) => a.run(out),
        Command::Top(a) => a.run(out),
        Command::Logs(a) => a.run(out),
        Command::Contract(a) => a.run(out),
        Command::Config(c) => c.run(out),
        Command::Echo(a) => a.run(out),
        Command::Hz(a) => a.run(out),
        Command::Clean(a) => a.run(out),
        Command::CheckSource(a) => a.run(out),
        Command::Record(a) => a.run(out),
        Command::Replay(a) => a.run(out),
        Command::Pub(c) => c.run(out),
        Command::Model(a) => a.run(out),
        Command::Simulate(SimulateCommand::Tip(a)) => a.run(out),
        Command::Simulate(SimulateCommand::Bolts(a)) => a.run(out),
        Command::Estimate(a) => a.run(out),
        Command::Calibrate(a) => a.run(out),
        Command::Classify(a) => a.run(out),
        Command::Eval(EvalCommand::Tip(a)) => a.run(out),
        Command::Eval(EvalCommand::Bolts(a)) => a.run(out),
        Command::Bench(a) => a.run(out),
        Command::Fleet(c) => c.run(out),
        Command::Completions(a) => {
            use clap::CommandFactory;
            clap_complete::generate(a.shell, &mut Cli::command(), "hubwatch", out);
            Ok(())
        }
        Command::Man => {
            use clap::CommandFactory;
            clap_mangen::Man::new(Cli::command()).render(out)?;
            Ok(())
        }
    }
}
