//! Latency benchmarks with their baselines in the same run (issue 6), shared by
//! `hubwatch bench` and `cargo bench` (`bench/transport.rs`).
//!
//! - [`raw`]: raw iceoryx2 ping-pong, no hubwatch layer (the one place outside `transport` and
//!   `contract` that imports iceoryx2, on purpose);
//! - [`hub`]: the same through [`crate::transport`] and its `run_loop`;
//! - [`sock`]: Unix domain socket ping-pong; [`threads`]: crossbeam channels between threads;
//! - [`paced`]: rate-paced open-loop runs, raw one-way and the real sensor-sim → estimator path;
//! - [`report`]: machine description, JSON, Markdown, plots, and the ratio guard.
//!
//! Every two-process case runs the peer as a second process ([`peer`]) under its own iceoryx2
//! prefix, pinned to another CPU than the pinger, and removes the prefix's shared memory after.
//! Round trips are recorded in an hdrhistogram (no allocation per sample); percentiles, never
//! means, are reported.

pub mod hub;
pub mod paced;
pub mod peer;
pub mod plot;
pub mod raw;
pub mod report;
pub mod sock;
pub mod threads;

use std::io::Write;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use anyhow::bail;
use serde::Serialize;

use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::WaitMode;
use peer::{Launcher, PeerGuard, Role};

/// The seq of the message that tells a peer to stop.
pub(crate) const STOP: u64 = u64::MAX;
/// Subscriber buffer of the ping-pong services (ping-pong has one message in flight).
pub(crate) const SUB_BUFFER: usize = 16;

/// The seq in the first eight bytes of a message (little endian).
pub(crate) fn seq_of(p: &[u8]) -> u64 {
    let mut b = [0u8; 8];
    let n = p.len().min(8);
    b[..n].copy_from_slice(&p[..n]);
    u64::from_le_bytes(b)
}

/// Puts `seq` into the first eight bytes of the sender's prepared message. Every sender then
/// writes the whole message once into its outgoing buffer (shared-memory chunk, socket write,
/// channel buffer), so all transports pay the same producer cost and differ only by their own.
pub(crate) fn stamp(src: &mut [u8], seq: u64) {
    let n = src.len().min(8);
    src[..n].copy_from_slice(&seq.to_le_bytes()[..n]);
}

/// What carries the ping-pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Transport {
    /// iceoryx2's own API, no hubwatch layer.
    RawIceoryx2,
    /// hubwatch's transport layer and run loop.
    Hubwatch,
    /// A Unix domain stream socket.
    UnixSocket,
    /// Crossbeam channels between two threads of one process.
    Threads,
}

impl Transport {
    /// All transports, baseline first.
    pub const ALL: [Transport; 4] = [
        Transport::RawIceoryx2,
        Transport::Hubwatch,
        Transport::UnixSocket,
        Transport::Threads,
    ];

    /// Short name.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::RawIceoryx2 => "raw-iceoryx2",
            Transport::Hubwatch => "hubwatch",
            Transport::UnixSocket => "unix-socket",
            Transport::Threads => "threads",
        }
    }

    /// Parses a short name.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(s: &str) -> anyhow::Result<Self> {
        match Transport::ALL.iter().find(|t| t.as_str() == s) {
            Some(t) => Ok(*t),
            None => bail!("unknown transport `{s}` (raw-iceoryx2, hubwatch, unix-socket, threads)"),
        }
    }
}

/// How long a case runs.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Budget {
    /// Round trips wanted.
    pub samples: u64,
    /// Wall-clock cap, s: a slow case stops earlier and reports the count it reached.
    pub max_s: f64,
}

/// The sample counter and histogram of one case, with a stall watchdog.
pub struct Rounds {
    hist: LatencyHistogram,
    budget: Budget,
    started_ns: u64,
    last_progress_ns: u64,
    issued: u64,
}

/// A peer that makes no progress for this long is given up on.
const STALL_NS: u64 = 5_000_000_000;
/// Seqs of measured round trips start here (warm-up pings use 0).
const FIRST_SEQ: u64 = 1;

impl Rounds {
    /// A counter for `budget`; the stall watchdog starts now.
    pub fn new(budget: Budget) -> Self {
        let now = now_ns();
        Rounds {
            hist: LatencyHistogram::new(),
            budget,
            started_ns: now,
            last_progress_ns: now,
            issued: 0,
        }
    }

    /// Starts the measured phase.
    pub fn start(&mut self) {
        self.started_ns = now_ns();
        self.last_progress_ns = self.started_ns;
    }

    /// The seq of the next round trip, or `None` when the budget is spent.
    pub fn next_seq(&mut self) -> Option<u64> {
        let elapsed_s = (now_ns() - self.started_ns) as f64 * 1e-9;
        if self.issued >= self.budget.samples || elapsed_s >= self.budget.max_s {
            return None;
        }
        self.issued += 1;
        Some(FIRST_SEQ + self.issued)
    }

    /// Records one round trip.
    pub fn record(&mut self, ns: u64) {
        self.hist.record(ns);
        self.last_progress_ns = now_ns();
    }

    /// Fails when nothing happened for [`STALL_NS`].
    ///
    /// # Errors
    /// A stalled peer.
    pub fn check_deadline(&self) -> anyhow::Result<()> {
        if now_ns().saturating_sub(self.last_progress_ns) > STALL_NS {
            bail!("the peer stopped answering (no progress for 5 s)");
        }
        Ok(())
    }

    fn elapsed_s(&self) -> f64 {
        (now_ns() - self.started_ns) as f64 * 1e-9
    }
}

/// One ping-pong case.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Case {
    /// Transport.
    pub transport: Transport,
    /// Wait mode of both sides.
    pub mode: WaitMode,
    /// Message size, bytes (at least 8: the seq).
    pub payload_bytes: usize,
}

/// Where the two sides run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Pinning {
    /// CPU of the pinger (this process), if pinned.
    pub ping_cpu: Option<usize>,
    /// CPU of the peer process or thread, if pinned.
    pub pong_cpu: Option<usize>,
}

impl Pinning {
    /// Different CPUs when there are two or more (the last two: CPU 0 takes most interrupts on
    /// a VM), none on a one-CPU machine.
    pub fn auto() -> Self {
        let n = peer::online_cpus();
        if n >= 2 {
            Pinning {
                ping_cpu: Some(n - 2),
                pong_cpu: Some(n - 1),
            }
        } else {
            Pinning {
                ping_cpu: None,
                pong_cpu: None,
            }
        }
    }
}

/// The result of one ping-pong case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// What ran.
    pub case: Case,
    /// `"two processes"` or `"two threads"`.
    pub topology: &'static str,
    /// Round-trip time percentiles, ns (one way is about half).
    pub rtt: Percentiles,
    /// Measured seconds.
    pub elapsed_s: f64,
    /// CPU use of the pinger over the measured phase, % of one core.
    pub ping_cpu_pct: f64,
    /// CPU use of the peer over its life (start-up included), % of one core, when known.
    pub pong_cpu_pct: Option<f64>,
    /// The peer exited by itself after the stop message.
    pub peer_clean_exit: bool,
    /// The whole histogram for CDF plots: (quantile, ns) pairs.
    #[serde(skip)]
    pub cdf: Vec<(f64, u64)>,
}

static RUN: AtomicU32 = AtomicU32::new(0);

/// A short iceoryx2 prefix unique to this process and case.
pub fn unique_prefix() -> String {
    format!(
        "hb{}_{}_{}_",
        std::process::id(),
        RUN.fetch_add(1, Ordering::Relaxed),
        now_ns() % 100_000
    )
}

fn cdf_of(h: &LatencyHistogram) -> Vec<(f64, u64)> {
    const QS: [f64; 14] = [
        0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 0.99, 0.995, 0.999, 0.9995, 0.9999, 0.99999, 1.0,
    ];
    QS.iter().map(|q| (*q, h.quantile_ns(*q))).collect()
}

/// Runs one ping-pong case to its budget.
///
/// # Errors
/// Transport failures, a peer that cannot start or stops answering.
pub fn run_case(
    case: Case,
    budget: Budget,
    pin: Pinning,
    launcher: &Launcher,
) -> anyhow::Result<CaseResult> {
    if case.payload_bytes < 8 {
        bail!(
            "payload {} B: at least 8 bytes (the seq)",
            case.payload_bytes
        );
    }
    if let Some(c) = pin.ping_cpu {
        peer::pin_current_thread(c)?;
    }
    let prefix = unique_prefix();
    let mut rounds = Rounds::new(budget);
    let role = Role {
        transport: case.transport,
        mode: case.mode,
        payload_bytes: case.payload_bytes,
        cpu: pin.pong_cpu,
        prefix: prefix.clone(),
    };
    let mut guard: Option<PeerGuard> = None;
    let cpu0 = peer::thread_cpu_s();
    let t_spawn = now_ns();
    let mut start_peer = || -> anyhow::Result<()> {
        guard = Some(PeerGuard::spawn(launcher, &role)?);
        Ok(())
    };
    let mut pong_cpu_s = None;
    let outcome = match case.transport {
        Transport::RawIceoryx2 => raw::ping(
            &prefix,
            case.payload_bytes,
            case.mode,
            &mut rounds,
            &mut start_peer,
        ),
        Transport::Hubwatch => hub::ping(
            &prefix,
            case.payload_bytes,
            case.mode,
            &mut rounds,
            &mut start_peer,
        ),
        Transport::UnixSocket => sock::ping(
            &prefix,
            case.payload_bytes,
            case.mode,
            &mut rounds,
            &mut start_peer,
        ),
        Transport::Threads => {
            threads::ping(case.payload_bytes, case.mode, pin.pong_cpu, &mut rounds)
                .map(|cpu| pong_cpu_s = Some(cpu))
        }
    };
    let elapsed_s = rounds.elapsed_s();
    let ping_cpu_s = peer::thread_cpu_s() - cpu0;
    let mut peer_clean_exit = case.transport == Transport::Threads;
    if let Some(g) = guard {
        let life_s = (now_ns() - t_spawn) as f64 * 1e-9;
        pong_cpu_s = g.cpu_s().map(|c| c * elapsed_s / life_s.max(1e-9));
        peer_clean_exit = g.finish(Duration::from_secs(2));
    }
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    peer::unpin_current_thread();
    outcome?;
    let rtt = rounds.hist.percentiles();
    Ok(CaseResult {
        case,
        topology: if case.transport == Transport::Threads {
            "two threads"
        } else {
            "two processes"
        },
        rtt,
        elapsed_s,
        ping_cpu_pct: 100.0 * ping_cpu_s / elapsed_s.max(1e-9),
        pong_cpu_pct: pong_cpu_s.map(|c| 100.0 * c / elapsed_s.max(1e-9)),
        peer_clean_exit,
        cdf: cdf_of(&rounds.hist),
    })
}

/// What a run measures.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Transports to compare.
    pub transports: Vec<Transport>,
    /// Wait modes.
    pub modes: Vec<WaitMode>,
    /// Payload sizes in spin mode, bytes (the smallest is the headline size).
    pub payloads_spin: Vec<usize>,
    /// Payload sizes in block and hybrid mode, bytes (fewer: each case costs seconds).
    pub payloads_block: Vec<usize>,
    /// Budget of a spin case.
    pub spin_budget: Budget,
    /// Budget of a block or hybrid case (each round trip pays two kernel wake-ups).
    pub block_budget: Budget,
    /// Paced runs: (rate Hz, seconds) (empty: none).
    pub paced: Vec<(f64, f64)>,
    /// Pinning of the ping-pong sides.
    pub pinning: Pinning,
}

impl Plan {
    /// The full run (about 8 minutes): 10⁶ round trips per spin case (30 s cap), 64 B … 1 MiB
    /// in spin, 64 B and 64 KiB for 5 s each in block and hybrid, paced 1 and 10 kHz for 20 s and
    /// 50 kHz for 60 s.
    pub fn full() -> Self {
        Plan {
            transports: Transport::ALL.to_vec(),
            modes: vec![WaitMode::Spin, WaitMode::Block, WaitMode::Hybrid],
            payloads_spin: vec![64, 4096, 65536, 1 << 20],
            payloads_block: vec![64, 65536],
            spin_budget: Budget {
                samples: 1_000_000,
                max_s: 30.0,
            },
            block_budget: Budget {
                samples: 1_000_000,
                max_s: 5.0,
            },
            // 60 s at 50 kHz is the zero-drop criterion of issue 6.
            paced: vec![(1_000.0, 20.0), (10_000.0, 20.0), (50_000.0, 60.0)],
            pinning: Pinning::auto(),
        }
    }

    /// About a minute: 64 B and 64 KiB in spin, 64 B in block, 1.5 s per case, paced 10 kHz.
    pub fn quick() -> Self {
        Plan {
            transports: Transport::ALL.to_vec(),
            modes: vec![WaitMode::Spin, WaitMode::Block],
            payloads_spin: vec![64, 65536],
            payloads_block: vec![64],
            spin_budget: Budget {
                samples: 200_000,
                max_s: 1.5,
            },
            block_budget: Budget {
                samples: 50_000,
                max_s: 1.5,
            },
            paced: vec![(10_000.0, 5.0)],
            pinning: Pinning::auto(),
        }
    }
}

/// Runs every ping-pong case of `plan`, printing a line per case to `out`. A case that fails
/// is reported and skipped, so one broken transport does not hide the others.
///
/// # Errors
/// Only when writing to `out` fails.
pub fn run_pingpong(
    plan: &Plan,
    launcher: &Launcher,
    out: &mut dyn Write,
) -> anyhow::Result<(Vec<CaseResult>, Vec<String>)> {
    let mut results = Vec::new();
    let mut failures = Vec::new();
    for &mode in &plan.modes {
        let payloads = if mode == WaitMode::Spin {
            &plan.payloads_spin
        } else {
            &plan.payloads_block
        };
        for &payload_bytes in payloads {
            for &transport in &plan.transports {
                let case = Case {
                    transport,
                    mode,
                    payload_bytes,
                };
                let budget = if mode == WaitMode::Spin {
                    plan.spin_budget
                } else {
                    plan.block_budget
                };
                match run_case(case, budget, plan.pinning, launcher) {
                    Ok(r) => {
                        writeln!(out, "{}", report::case_line(&r))?;
                        results.push(r);
                    }
                    Err(e) => {
                        let msg =
                            format!("{} {} {} B: {e:#}", transport.as_str(), mode, payload_bytes);
                        writeln!(out, "FAILED {msg}")?;
                        failures.push(msg);
                    }
                }
                out.flush()?;
            }
        }
    }
    Ok((results, failures))
}

/// Runs `plan`: ping-pong cases, then paced runs (the real path needs the `hubwatch` binary).
/// Progress goes to `out`.
///
/// # Errors
/// Only when writing to `out` fails; failed cases are listed in the report.
pub fn run(
    plan: &Plan,
    launcher: &Launcher,
    hubwatch: Option<&std::path::Path>,
    command: &str,
    out: &mut dyn Write,
) -> anyhow::Result<report::Report> {
    let machine = report::Machine::describe(plan.pinning);
    writeln!(
        out,
        "hubwatch bench on {} ({} CPUs, kernel {}), pinger CPU {:?}, peer CPU {:?}",
        machine.cpu_model,
        machine.cpus,
        machine.kernel,
        plan.pinning.ping_cpu,
        plan.pinning.pong_cpu
    )?;
    let (pingpong, mut failures) = run_pingpong(plan, launcher, out)?;
    let mut paced_results = Vec::new();
    for &(rate, secs) in &plan.paced {
        let r = paced::run_rate(rate, secs, launcher, hubwatch);
        writeln!(out, "{}", paced::line(&r))?;
        failures.extend(r.errors.iter().cloned());
        paced_results.push(r);
    }
    let ratios = report::ratios(&pingpong, &paced_results);
    Ok(report::Report {
        command: command.to_string(),
        machine,
        pingpong,
        paced: paced_results,
        ratios,
        failures,
    })
}
