//! Transport and pipeline latency, two processes, with raw baselines in the same run:
//! `cargo bench --bench transport` (the full plan, about 8 minutes) or
//! `cargo bench --bench transport -- --quick`. Shares all its code with `hubwatch bench`
//! (`hubwatch::bench`); this binary re-executes itself with `--role` as the peer process.

use std::process::ExitCode;

use hubwatch::bench::{self, Plan, peer::Launcher};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--role") {
        return match args.get(i + 1).map(|s| bench::peer::run_role(s)) {
            Some(Ok(())) => ExitCode::SUCCESS,
            Some(Err(e)) => {
                eprintln!("bench peer: {e:#}");
                ExitCode::FAILURE
            }
            None => ExitCode::FAILURE,
        };
    }
    let quick = args.iter().any(|a| a == "--quick");
    let plan = if quick { Plan::quick() } else { Plan::full() };
    let hubwatch = std::path::PathBuf::from(env!("CARGO_BIN_EXE_hubwatch"));
    let run = || -> anyhow::Result<()> {
        let launcher = Launcher::current(&[])?;
        let mut out = std::io::stdout();
        let cmd = if quick {
            "cargo bench --bench transport -- --quick"
        } else {
            "cargo bench --bench transport"
        };
        let report = bench::run(&plan, &launcher, Some(&hubwatch), cmd, &mut out)?;
        bench::report::finish(&report, None, None, None, false, &mut out)
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}
