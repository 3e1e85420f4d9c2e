//! The top of the bench: [`run`] walks a [`Plan`] (ping-pong cases, then paced rates), prints
//! a line per case as it goes and returns the [`Report`]; [`run_peer`] is what a peer process
//! started by [`super::peer::PeerGuard`] does. A case that fails is reported and skipped, so
//! one broken transport does not hide the others.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

use super::peer::{Launcher, PeerCommand};
use super::plan::Plan;
use super::results::{PacedResult, Report, Transport};
use super::{e2e, hub, paced, pingpong, ratios, raw, render, sock, sys};

/// Runs what a peer process was started for, until its pinger stops it.
///
/// # Errors
/// Transport failures; the pinger sees them as a peer that stopped answering.
pub fn run_peer(cmd: &PeerCommand) -> anyhow::Result<()> {
    let role = match cmd {
        PeerCommand::PeerPace(p) => return paced::pacer(p),
        PeerCommand::PeerEcho(role) => role,
    };
    if let Some(cpu) = role.cpu {
        sys::pin_current_thread(cpu).with_context(|| format!("pinning the peer to CPU {cpu}"))?;
    }
    match role.transport {
        Transport::RawIceoryx2 => raw::echo(role),
        Transport::Hubwatch => hub::echo(role),
        Transport::UnixSocket => sock::echo(role),
        Transport::Threads => anyhow::bail!("the thread transport has no peer process"),
    }
}

/// Runs the raw baseline, the filter timing and the real path at `rate_hz`.
pub fn run_rate(
    rate_hz: f64,
    secs: f64,
    launcher: &Launcher,
    hubwatch: Option<&Path>,
) -> PacedResult {
    let mut errors = Vec::new();
    let raw = paced::run_raw(rate_hz, secs, launcher)
        .map_err(|e| errors.push(format!("raw {rate_hz} Hz: {e:#}")))
        .ok();
    let filter_step = e2e::filter_step(rate_hz)
        .map_err(|e| errors.push(format!("filter step: {e:#}")))
        .unwrap_or_default();
    let e2e = match hubwatch {
        Some(h) => e2e::run_e2e(rate_hz, secs, h)
            .map_err(|e| errors.push(format!("end to end {rate_hz} Hz: {e:#}")))
            .ok(),
        None => None,
    };
    PacedResult {
        rate_hz,
        duration_s: secs,
        raw,
        e2e,
        filter_step,
        errors,
    }
}

/// Runs `plan`: ping-pong cases, then paced runs (the real path needs the `hubwatch` binary).
/// Progress goes to `out`.
///
/// # Errors
/// Only when writing to `out` fails; failed cases are listed in the report.
pub fn run(
    plan: &Plan,
    launcher: &Launcher,
    hubwatch: Option<&Path>,
    command: &str,
    out: &mut dyn Write,
) -> anyhow::Result<Report> {
    run_with_progress(plan, launcher, hubwatch, command, out, &mut |_, _, _| {})
}

/// The expected cost of each step of `plan`, s: a ping-pong case's time budget, a paced
/// rate's two runs plus a set's start and stop. For a progress bar's ETA, not a promise.
pub fn step_weights(plan: &Plan) -> Vec<f64> {
    let cases = plan.cases().into_iter().map(|(_, b)| b.max_s);
    let paced = plan.paced.iter().map(|&(_, secs)| 2.0 * secs + 6.0);
    cases.chain(paced).collect()
}

/// [`run`], calling `progress(done, total, what)` before each step with the weights of
/// [`step_weights`] (and once at the end with `done == total`).
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    plan: &Plan,
    launcher: &Launcher,
    hubwatch: Option<&Path>,
    command: &str,
    out: &mut dyn Write,
    progress: &mut dyn FnMut(f64, f64, &str),
) -> anyhow::Result<Report> {
    let weights = step_weights(plan);
    let total: f64 = weights.iter().sum();
    let mut done = 0.0;
    let mut step = weights.iter();
    let mut next = |what: &str, progress: &mut dyn FnMut(f64, f64, &str)| {
        progress(done, total, what);
        done += step.next().copied().unwrap_or(0.0);
    };
    let machine = sys::describe_machine(plan.pinning);
    writeln!(
        out,
        "hubwatch bench on {} ({} CPUs, kernel {}), pinger CPU {:?}, peer CPU {:?}",
        machine.cpu_model,
        machine.cpus,
        machine.kernel,
        plan.pinning.ping_cpu,
        plan.pinning.pong_cpu
    )?;
    let mut pingpong = Vec::new();
    let mut failures = Vec::new();
    for (case, budget) in plan.cases() {
        let what = format!(
            "{} {} {} B",
            case.transport.as_str(),
            case.mode,
            case.payload_bytes
        );
        next(&what, progress);
        match pingpong::run_case(case, budget, plan.pinning, launcher) {
            Ok(r) => {
                writeln!(out, "{}", render::case_line(&r))?;
                pingpong.push(r);
            }
            Err(e) => {
                let msg = format!(
                    "{} {} {} B: {e:#}",
                    case.transport.as_str(),
                    case.mode,
                    case.payload_bytes
                );
                writeln!(out, "FAILED {msg}")?;
                failures.push(msg);
            }
        }
        out.flush()?;
    }
    let mut paced_results = Vec::new();
    for &(rate, secs) in &plan.paced {
        next(&format!("paced {rate} Hz"), progress);
        let r = run_rate(rate, secs, launcher, hubwatch);
        writeln!(out, "{}", render::paced_line(&r))?;
        failures.extend(r.errors.iter().cloned());
        paced_results.push(r);
    }
    progress(total, total, "done");
    let ratios = ratios::ratios(&pingpong, &paced_results);
    Ok(Report {
        command: command.to_string(),
        machine,
        pingpong,
        paced: paced_results,
        ratios,
        failures,
    })
}
