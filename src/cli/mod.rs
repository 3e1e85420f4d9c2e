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
pub mod progress;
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
    /// The services that exist now: type, messaging pattern, publishers and subscribers.
    List(ipc::ListArgs),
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
        Command::List(a) => a.run(out),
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

#[cfg(test)]
mod duration_flag_tests {
    use clap::Parser;

    use super::*;

    fn parse(args: &[&str]) -> Command {
        let mut v = vec!["hubwatch"];
        v.extend_from_slice(args);
        Cli::try_parse_from(v)
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .command
    }

    /// One flag per command family takes a duration with its unit (and plain seconds).
    #[test]
    fn every_family_reads_durations_with_units() {
        let Command::Up(a) = parse(&["up", "--duration", "5m"]) else {
            panic!()
        };
        assert_eq!(a.duration, Some(300.0));
        let Command::Status(a) = parse(&["status", "--seconds", "250ms"]) else {
            panic!()
        };
        assert_eq!(a.seconds, 0.25);
        let Command::Hz(a) = parse(&["hz", "hubwatch/tip", "--seconds", "1m30s"]) else {
            panic!()
        };
        assert_eq!(a.seconds, Some(90.0));
        let Command::Echo(a) = parse(&["echo", "hubwatch/tip", "--timeout-s", "2h"]) else {
            panic!()
        };
        assert_eq!(a.timeout_s, 7200.0);
        let Command::CheckSource(a) =
            parse(&["check-source", "hubwatch/accel/0", "--seconds", "10s"])
        else {
            panic!()
        };
        assert_eq!(a.seconds, 10.0);
        let Command::Record(a) = parse(&[
            "record",
            "--out",
            "x.mcap",
            "hubwatch/tip",
            "--duration",
            "1h",
        ]) else {
            panic!()
        };
        assert_eq!(a.duration, Some(3600.0));
        let Command::Replay(a) = parse(&[
            "replay",
            "x.mcap",
            "--linger-s",
            "0",
            "--max-gap-s",
            "500ms",
        ]) else {
            panic!()
        };
        assert_eq!((a.linger_s, a.max_gap_s), (0.0, 0.5));
        let Command::Simulate(SimulateCommand::Tip(a)) =
            parse(&["simulate", "tip", "--seconds", "2m", "--out", "x"])
        else {
            panic!()
        };
        assert_eq!(a.seconds, 120.0);
        let Command::Bench(a) = parse(&["bench", "--paced-s", "20s"]) else {
            panic!()
        };
        assert_eq!(a.paced_s, Some(20.0));
        let Command::Bench(a) = parse(&[
            "bench",
            "--live",
            "--seconds",
            "5s",
            "--rates",
            "1000,10000",
            "--modes",
            "spin,block",
        ]) else {
            panic!()
        };
        assert_eq!((a.seconds, a.rates.len(), a.modes.len()), (Some(5.0), 2, 2));
        let Command::Fleet(fleet::FleetCommand::Simulate(a)) =
            parse(&["fleet", "simulate", "--hubs", "3", "--duration", "30s"])
        else {
            panic!()
        };
        assert_eq!(a.duration, Some(30.0));
        let Command::Top(a) = parse(&["top", "--once", "100x30", "--seconds", "1.5"]) else {
            panic!()
        };
        assert_eq!(a.seconds, 1.5);
        // A bad one names the flag and the text.
        let e = Cli::try_parse_from(["hubwatch", "status", "--seconds", "soon"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--seconds") && e.contains("`soon`: not a duration"),
            "{e}"
        );
        assert!(Cli::try_parse_from(["hubwatch", "up", "--duration", "0s"]).is_err());
        assert!(
            Cli::try_parse_from(["hubwatch", "bench", "--seconds", "5s"]).is_err(),
            "--seconds needs --live"
        );
    }
}
