//! Rate-paced open-loop runs. The baseline is raw iceoryx2 one way: a pacer process publishes
//! at the rate (sleeping to each deadline as `sensor-sim` does in block mode) and this process
//! busy-polls, as the estimator does. The end-to-end run starts the real set (`hubwatch up`
//! with the stream rate set) and subscribes to its estimates: acquisition → filter done comes
//! from the estimator's stamps, filter done → estimate received is measured here. Latencies
//! from a deadline get coordinated-omission correction, applied after the run (inline it costs
//! O(latency / interval) per record and can make a 50 kHz receiver fall behind for good).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{Context, anyhow};
use iceoryx2::config::Config as IoxConfig;
use iceoryx2::prelude::*;
use serde::Serialize;

use super::report::Ratio;
use crate::contract::{TipEstimate, service};
use crate::latency::hist::fmt_ns;
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::run::Wake;
use crate::transport::{Activity, Inputs, Subscriber, WaitMode, create_node, run_loop};

/// The raw baseline's message: the same size as `AccelSample`.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("hubwatch.bench.Paced.v1")]
#[repr(C)]
pub struct PacedMsg {
    /// +1 per message; `u64::MAX` stops the receiver.
    pub seq: u64,
    /// The deadline the pacer aimed at, CLOCK_MONOTONIC ns.
    pub t_sched_ns: u64,
    /// When the pacer loaned the sample, CLOCK_MONOTONIC ns.
    pub t_send_ns: u64,
    /// Padding to 32 bytes.
    pub _reserved: u64,
}

const SERVICE: &str = "hwb/paced";

/// Raw iceoryx2 paced one-way result.
#[derive(Debug, Clone, Serialize)]
pub struct RawPaced {
    /// Send stamp → received, ns.
    pub one_way: Percentiles,
    /// Deadline → received, ns, corrected for coordinated omission.
    pub from_deadline_co: Percentiles,
    /// Messages lost (seq gaps).
    pub drops: u64,
    /// Messages received.
    pub received: u64,
}

/// The real sensor-sim → estimator path.
#[derive(Debug, Clone, Serialize)]
pub struct EndToEnd {
    /// Acquisition stamp → filter done, as recorded (no correction): compared with the raw
    /// one-way, which is stamp-based too.
    pub acq_to_est: Percentiles,
    /// Acquisition stamp → filter done (estimator's stamp), corrected for coordinated omission.
    pub acq_to_est_co: Percentiles,
    /// Filter done → estimate received by this process (block mode), ns.
    pub est_to_rx: Percentiles,
    /// Acquisition → estimate received, corrected.
    pub acq_to_rx_co: Percentiles,
    /// Estimates lost on the way to this process (source_seq gaps).
    pub gaps_seen: u64,
    /// Samples the estimator reported lost, from `hubwatch up --summary-json`.
    pub estimator_dropped: Option<u64>,
    /// Estimates received.
    pub received: u64,
}

/// One paced rate.
#[derive(Debug, Clone, Serialize)]
pub struct PacedResult {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Seconds of each run.
    pub duration_s: f64,
    /// Raw iceoryx2 one way.
    pub raw: Option<RawPaced>,
    /// The real path.
    pub e2e: Option<EndToEnd>,
    /// One step of the configured filter, timed alone in this process, ns.
    pub filter_step: Percentiles,
    /// Why a part failed.
    pub errors: Vec<String>,
}

fn iox_err(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> anyhow::Error {
    move |e| anyhow!("raw iceoryx2 paced: {what}: {e:?}")
}

fn raw_node(prefix: &str) -> anyhow::Result<Node<ipc::Service>> {
    let mut cfg = IoxConfig::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| iox_err("prefix")(&e))?;
    NodeBuilder::new()
        .config(&cfg)
        .create::<ipc::Service>()
        .map_err(|e| iox_err("node")(&e))
}

fn raw_service(
    node: &Node<ipc::Service>,
    rate_hz: f64,
) -> anyhow::Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, PacedMsg, ()>,
> {
    let q = crate::contract::Qos::accel(rate_hz, 1.0);
    let sn: ServiceName = SERVICE.try_into().map_err(|e| iox_err("name")(&e))?;
    node.service_builder(&sn)
        .publish_subscribe::<PacedMsg>()
        .history_size(0)
        .subscriber_max_buffer_size(q.subscriber_buffer)
        .enable_safe_overflow(true)
        .max_publishers(2)
        .max_subscribers(2)
        .max_nodes(4)
        .open_or_create()
        .map_err(|e| iox_err("service")(&e))
}

fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        );
    }
}

/// The pacer peer (`--role pace:RATE:SECONDS:PREFIX`): waits for the subscriber, publishes at
/// the rate for the duration, then sends the stop message.
///
/// # Errors
/// A malformed spec or iceoryx2 failures.
pub fn pacer(spec: &str) -> anyhow::Result<()> {
    let parts: Vec<&str> = spec.split(':').collect();
    let [rate, secs, prefix] = parts.as_slice() else {
        anyhow::bail!("--role pace:{spec}: expected pace:rate:seconds:prefix");
    };
    let rate_hz: f64 = rate.parse().context("pace rate")?;
    let secs: f64 = secs.parse().context("pace seconds")?;
    let node = raw_node(prefix)?;
    let svc = raw_service(&node, rate_hz)?;
    let publisher = svc
        .publisher_builder()
        .create()
        .map_err(|e| iox_err("publisher")(&e))?;
    let wait_until = now_ns() + 5_000_000_000;
    while svc.dynamic_config().number_of_subscribers() == 0 && now_ns() < wait_until {
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    let interval_ns = (1e9 / rate_hz) as u64;
    let n = (secs * rate_hz) as u64;
    let t0 = now_ns() + 1_000_000;
    for seq in 0..n {
        let deadline = t0 + seq * interval_ns;
        sleep_until(deadline);
        while now_ns() < deadline {
            core::hint::spin_loop();
        }
        let t_send_ns = now_ns();
        publisher
            .loan_uninit()
            .map_err(|e| iox_err("loan")(&e))?
            .write_payload(PacedMsg {
                seq,
                t_sched_ns: deadline,
                t_send_ns,
                _reserved: 0,
            })
            .send()
            .map_err(|e| iox_err("send")(&e))?;
    }
    for _ in 0..3 {
        let stop = PacedMsg {
            seq: u64::MAX,
            t_sched_ns: 0,
            t_send_ns: 0,
            _reserved: 0,
        };
        let _ = publisher.send_copy(stop);
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// Raw one-way at `rate_hz` for `secs`: the pacer as a peer process, this process spinning.
///
/// # Errors
/// iceoryx2 failures, or a pacer that never starts.
pub fn run_raw(
    rate_hz: f64,
    secs: f64,
    launcher: &super::peer::Launcher,
) -> anyhow::Result<RawPaced> {
    let prefix = super::unique_prefix();
    let result = (|| {
        let node = raw_node(&prefix)?;
        let svc = raw_service(&node, rate_hz)?;
        let sub = svc
            .subscriber_builder()
            .create()
            .map_err(|e| iox_err("subscriber")(&e))?;
        let mut child = super::peer::PeerGuard::spawn_spec(
            launcher,
            &format!("pace:{rate_hz}:{secs}:{prefix}"),
        )?;
        let interval_ns = (1e9 / rate_hz) as u64;
        let (mut one_way, mut co) = (LatencyHistogram::new(), LatencyHistogram::new());
        let (mut drops, mut received, mut next_seq) = (0u64, 0u64, 0u64);
        let give_up = now_ns() + ((secs + 10.0) * 1e9) as u64;
        let mut next_signal_check = 0u64;
        'outer: loop {
            while let Some(s) = sub.receive().map_err(|e| iox_err("receive")(&e))? {
                let t = now_ns();
                let m = *s.payload();
                drop(s);
                if m.seq == u64::MAX {
                    break 'outer;
                }
                drops += m.seq.saturating_sub(next_seq);
                next_seq = m.seq + 1;
                received += 1;
                one_way.record(t.saturating_sub(m.t_send_ns));
                co.record(t.saturating_sub(m.t_sched_ns));
            }
            let now = now_ns();
            if now > give_up {
                break;
            }
            // iceoryx2 holds SIGINT/SIGTERM for the node: ask it every 5 ms.
            if now >= next_signal_check {
                if node.wait(Duration::ZERO).is_err() {
                    anyhow::bail!("terminated");
                }
                next_signal_check = now + 5_000_000;
            }
            core::hint::spin_loop();
        }
        child.finish_ref(Duration::from_secs(2));
        if received == 0 {
            anyhow::bail!("raw paced: nothing received");
        }
        Ok(RawPaced {
            one_way: one_way.percentiles(),
            from_deadline_co: co.corrected(interval_ns).percentiles(),
            drops,
            received,
        })
    })();
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    result
}

/// The filter's step cost, each step timed alone (≈ 20 ns of clock overhead included).
pub fn filter_step(rate_hz: f64) -> anyhow::Result<Percentiles> {
    let cfg = crate::config::Config::load(None)?;
    let fcfg = crate::kalman::TipFilterConfig {
        rate_hz,
        ..cfg.tip.clone()
    };
    let mut f = crate::kalman::build(&fcfg).context("designing the tip filter")?;
    let mut h = LatencyHistogram::new();
    let mut acc = 0.0;
    for i in 0..200_000u32 {
        let y = (f64::from(i) * 0.01).sin();
        let t = now_ns();
        if let Ok(e) = f.step(y) {
            acc += e.deflection_m;
        }
        h.record(now_ns() - t);
    }
    std::hint::black_box(acc);
    Ok(h.percentiles())
}

/// The real path at `rate_hz` for `secs`: `hubwatch up` as a child, estimates received here.
///
/// # Errors
/// A set that cannot start, or no estimates.
pub fn run_e2e(rate_hz: f64, secs: f64, hubwatch: &Path) -> anyhow::Result<EndToEnd> {
    let prefix = super::unique_prefix();
    let dir = std::env::temp_dir();
    let cfg_path: PathBuf = dir.join(format!("{prefix}bench.toml"));
    let json_path: PathBuf = dir.join(format!("{prefix}summary.json"));
    std::fs::write(
        &cfg_path,
        format!("[global]\nprefix = \"{prefix}\"\n\n[stream]\naccel_rate_hz = {rate_hz:.1}\n"),
    )?;
    let result = (|| {
        let child = Command::new(hubwatch)
            .arg("up")
            .arg("--config")
            .arg(&cfg_path)
            .arg("--duration")
            .arg(format!("{}", secs + 3.0))
            .arg("--summary-json")
            .arg(&json_path)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .with_context(|| format!("starting {} up", hubwatch.display()))?;
        let mut guard = super::peer::PeerGuard::from_child(child);
        let node = create_node(&prefix, "bench_e2e")?;
        let t_attach = now_ns() + 15_000_000_000;
        let sub = loop {
            match Subscriber::<TipEstimate>::attach(&node, service::TIP, true) {
                Ok(s) => break s,
                Err(_) if now_ns() < t_attach => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => return Err(e).context("attaching to hubwatch/tip"),
            }
        };
        let interval_ns = (1e9 / rate_hz) as u64;
        let mut a2e_raw = LatencyHistogram::new();
        let (mut a2e, mut e2r, mut a2r) = (
            LatencyHistogram::new(),
            LatencyHistogram::new(),
            LatencyHistogram::new(),
        );
        let (mut gaps, mut received, mut last) = (0u64, 0u64, None::<u64>);
        // Skip the first second: start-up transients (filter design, first connections).
        let t_measure = now_ns() + 1_000_000_000;
        let t_end = t_measure + (secs * 1e9) as u64;
        let inputs = Inputs::new().with(&sub);
        run_loop::<anyhow::Error>(
            &node,
            WaitMode::Block,
            &inputs,
            Duration::from_millis(50),
            |w| {
                let now = now_ns();
                if now >= t_end {
                    return Ok(Activity::Stop);
                }
                if w == Wake::Tick {
                    return Ok(Activity::Idle);
                }
                let mut any = false;
                while let Some(e) = sub.receive()? {
                    any = true;
                    let t = now_ns();
                    if let Some(l) = last {
                        gaps += e.source_seq.saturating_sub(l + 1);
                    }
                    last = Some(e.source_seq);
                    if t < t_measure {
                        continue;
                    }
                    received += 1;
                    a2e_raw.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
                    a2e.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
                    e2r.record(t.saturating_sub(e.t_est_ns));
                    a2r.record(t.saturating_sub(e.t_acq_ns));
                }
                Ok(if any { Activity::Busy } else { Activity::Idle })
            },
        )?;
        drop(sub);
        drop(node);
        guard.finish_ref(Duration::from_secs(8));
        let estimator_dropped = std::fs::read_to_string(&json_path)
            .ok()
            .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
            .and_then(|v| {
                v["processes"].as_array()?.iter().find_map(|p| {
                    (p["name"] == "estimator")
                        .then(|| p["dropped"].as_u64())
                        .flatten()
                })
            });
        if received == 0 {
            anyhow::bail!("end to end: no estimates received");
        }
        Ok(EndToEnd {
            acq_to_est: a2e_raw.percentiles(),
            acq_to_est_co: a2e.corrected(interval_ns).percentiles(),
            est_to_rx: e2r.percentiles(),
            acq_to_rx_co: a2r.corrected(interval_ns).percentiles(),
            gaps_seen: gaps,
            estimator_dropped,
            received,
        })
    })();
    let _ = std::fs::remove_file(&cfg_path);
    let _ = std::fs::remove_file(&json_path);
    let _ = crate::transport::cleanup::clean_prefix(&prefix);
    result
}

/// Runs the raw baseline, the filter timing and the real path at `rate_hz`.
pub fn run_rate(
    rate_hz: f64,
    secs: f64,
    launcher: &super::peer::Launcher,
    hubwatch: Option<&Path>,
) -> PacedResult {
    let mut errors = Vec::new();
    let raw = run_raw(rate_hz, secs, launcher)
        .map_err(|e| errors.push(format!("raw {rate_hz} Hz: {e:#}")))
        .ok();
    let filter_step = filter_step(rate_hz)
        .map_err(|e| errors.push(format!("filter step: {e:#}")))
        .unwrap_or_default();
    let e2e = match hubwatch {
        Some(h) => run_e2e(rate_hz, secs, h)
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

/// One human line per paced rate.
pub fn line(r: &PacedResult) -> String {
    let raw = r.raw.as_ref().map_or("raw failed".to_string(), |x| {
        format!(
            "raw one-way p50 {} p99 {} drops {}",
            fmt_ns(x.one_way.p50_ns),
            fmt_ns(x.one_way.p99_ns),
            x.drops
        )
    });
    let e2e = r.e2e.as_ref().map_or("e2e failed".to_string(), |x| {
        format!(
            "acq→est p50 {} p99 {} (CO p50 {}) | est→rx p50 {} | est drops {:?} gaps {}",
            fmt_ns(x.acq_to_est.p50_ns),
            fmt_ns(x.acq_to_est.p99_ns),
            fmt_ns(x.acq_to_est_co.p50_ns),
            fmt_ns(x.est_to_rx.p50_ns),
            x.estimator_dropped,
            x.gaps_seen
        )
    });
    format!(
        "paced {:>6.0} Hz: {raw} | filter p50 {} | {e2e} {}",
        r.rate_hz,
        fmt_ns(r.filter_step.p50_ns),
        r.errors.join("; ")
    )
}

/// The end-to-end ratio at each rate: acquisition → filter done over (raw one way + one step).
pub fn ratios(rs: &[PacedResult]) -> Vec<Ratio> {
    rs.iter()
        .filter_map(|r| {
            let (raw, e2e) = (r.raw.as_ref()?, r.e2e.as_ref()?);
            let base = raw.one_way.p50_ns + r.filter_step.p50_ns;
            Some(Ratio {
                what: format!(
                    "paced {:.0} Hz p50: acq→estimate / (raw one-way + filter step)",
                    r.rate_hz
                ),
                ratio: e2e.acq_to_est.p50_ns as f64 / base.max(1) as f64,
                target: 1.5,
                guard: None,
            })
        })
        .collect()
}

fn us(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1e3)
}

/// Paced tables (µs).
pub fn markdown(rs: &[PacedResult]) -> String {
    if rs.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n### Paced open loop (µs; CO = corrected for coordinated omission)\n\n\
         | rate Hz | path / hop | samples | p50 | p90 | p99 | p99.9 | p99.99 | max | lost |\n\
         |---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let row = |s: &mut String, rate: f64, what: &str, p: &Percentiles, lost: String| {
        s.push_str(&format!(
            "| {rate:.0} | {what} | {} | {} | {} | {} | {} | {} | {} | {lost} |\n",
            p.count,
            us(p.p50_ns),
            us(p.p90_ns),
            us(p.p99_ns),
            us(p.p999_ns),
            us(p.p9999_ns),
            us(p.max_ns)
        ));
    };
    for r in rs {
        if let Some(x) = &r.raw {
            row(
                &mut s,
                r.rate_hz,
                "raw iceoryx2 one way (send → receive)",
                &x.one_way,
                x.drops.to_string(),
            );
            row(
                &mut s,
                r.rate_hz,
                "raw iceoryx2 deadline → receive (CO)",
                &x.from_deadline_co,
                x.drops.to_string(),
            );
        }
        row(
            &mut s,
            r.rate_hz,
            "filter step alone (in process)",
            &r.filter_step,
            "–".into(),
        );
        if let Some(x) = &r.e2e {
            let lost = x
                .estimator_dropped
                .map_or("?".to_string(), |d| d.to_string());
            row(
                &mut s,
                r.rate_hz,
                "real path: acquisition → filter done (stamps)",
                &x.acq_to_est,
                lost.clone(),
            );
            row(
                &mut s,
                r.rate_hz,
                "real path: acquisition → filter done (CO)",
                &x.acq_to_est_co,
                lost.clone(),
            );
            row(
                &mut s,
                r.rate_hz,
                "real path: filter done → estimate received (block)",
                &x.est_to_rx,
                x.gaps_seen.to_string(),
            );
            row(
                &mut s,
                r.rate_hz,
                "real path: acquisition → estimate received (CO)",
                &x.acq_to_rx_co,
                lost,
            );
        }
        for e in &r.errors {
            s.push_str(&format!(
                "| {:.0} | failed: {e} | | | | | | | | |\n",
                r.rate_hz
            ));
        }
    }
    s
}
