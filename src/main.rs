//! The `hubwatch` command: parses the command line and calls [`hubwatch::cli::run`].

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = hubwatch::cli::Cli::parse();
    // Library code that logs (the fleet's sessions) goes through `tracing`; the CLI's own
    // output stays on stdout/stderr as before.
    hubwatch::services::log::init();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match hubwatch::cli::run(&cli, &mut out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hubwatch: {e:#}");
            ExitCode::FAILURE
        }
    }
}
