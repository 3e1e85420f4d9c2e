//! `hubwatch-sensor-sim`: the simulated sensors of one hub.
//!
//! The main thread is the accelerometer: it paces `AccelSample`s (and the matching `TipTruth`)
//! on absolute deadlines t₀ + k/rate, so the mean rate is exact and jitter is measured (the
//! lateness of each sample against its deadline goes into the heartbeat's latency) rather than
//! accumulated. A second thread, with its own node, is the impedance analyser: it sweeps each
//! bolt of the hub scenario on its cadence (staggered across bolts) and publishes the sweep
//! and the `BoltTruth`. Sweeps take far longer to compute than a sample period, so keeping them
//! off the pacing thread keeps the accelerometer on time.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use anyhow::Context;

use super::ServiceEnv;
use crate::contract::*;
use crate::impedance::SweepBuffer;
use crate::latency::heartbeat::HEARTBEAT_PERIOD;
use crate::latency::{Heartbeat, Paced, Pacer, now_ns};
use crate::sim::bolts::hub::HubScenario;
use crate::transport::{self, Publisher, SlicePublisher, WaitMode, create_node};

/// How often the pacing loop asks whether a signal arrived: every 5 ms of samples.
const SIGNAL_POLL_NS: u64 = 5_000_000;

/// Runs the simulator until SIGINT/SIGTERM.
///
/// # Errors
/// A bad simulator configuration, or transport failures (in either thread).
pub fn run(env: &ServiceEnv) -> anyhow::Result<()> {
    let cfg = &env.cfg;
    let (rate, buf) = (cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
    // The live set runs at the stream's rate and sweeps the hub's bolts at the stream's
    // cadence, whatever the offline sections say; `config check` builds both the same way.
    let mut sim = cfg.tip_simulator().context("building the truth beam")?;
    let scenario = cfg.hub_scenario().context("building the hub scenario")?;

    let node = create_node(&cfg.global.prefix, &env.name)?;
    let sensor_id = cfg.stream.sensor_id;
    let accel =
        Publisher::<AccelSample>::open(&node, &service::accel(sensor_id), &Qos::accel(rate, buf))?;
    let truth = Publisher::<TipTruth>::open(&node, service::TRUTH_TIP, &Qos::tip(rate, buf))?;
    let mut hb = Heartbeat::open(&node, &env.name, Role::SensorSim, env.restarts)?;

    let sweeps_sent = Arc::new(AtomicU64::new(0));
    let sweeper = {
        let cfg = cfg.clone();
        let name = format!("{}-sweeps", env.name);
        let sent = Arc::clone(&sweeps_sent);
        std::thread::Builder::new()
            .name("sweeps".into())
            .spawn(move || sweep_loop(&cfg, &name, scenario, &sent))
            .context("starting the sweep thread")?
    };
    hb.publish()?;
    tracing::info!(
        "{}: {} on {} at {rate} Hz (truth σ_v {:.3} m/s²), sweeping bolts {:?} every {} s, wait {}",
        env.name,
        cfg.sim.tip.excitation,
        cfg.sim.tip.preset,
        sim.sigma_v_mps2(),
        cfg.hub.bolt_ids,
        cfg.stream.sweep_period_s,
        env.wait
    );

    let t0 = now_ns() + 1_000_000;
    let mut pacer = Pacer::new(rate, t0, env.wait).context("pacing the accelerometer")?;
    let mut next_beat = t0 + HEARTBEAT_PERIOD.as_nanos() as u64;
    let mut next_poll = t0;
    let mut accel_sent = 0u64;
    let result = loop {
        let (k, deadline) = match pacer.wait() {
            Paced::Due(slot) => (slot.index, slot.deadline_ns),
            Paced::Interrupted if transport::stop_requested(&node) => break Ok(()),
            Paced::Interrupted => continue,
        };
        // The sample exists once computed: stamp it then, so its latency downstream is
        // transport and filtering only.
        let s = sim.next_sample();
        let t_acq_ns = now_ns();
        if let Err(e) = accel.send(AccelSample {
            seq: k,
            t_acq_ns,
            accel_mps2: s.accel_mps2,
            sensor_id,
            flags: 0,
        }) {
            break Err(e.into());
        }
        if let Err(e) = truth.send(TipTruth {
            seq: k,
            t_acq_ns,
            deflection_m: s.deflection_m,
            force_n: s.force_n,
        }) {
            break Err(e.into());
        }
        accel_sent += 1;
        hb.record_latency(t_acq_ns.saturating_sub(deadline));
        if t_acq_ns >= next_beat {
            next_beat += HEARTBEAT_PERIOD.as_nanos() as u64;
            hb.counters.published = accel_sent + sweeps_sent.load(Ordering::Relaxed);
            if let Err(e) = hb.publish() {
                break Err(e.into());
            }
        }
        if t_acq_ns >= next_poll {
            next_poll = t_acq_ns + SIGNAL_POLL_NS;
            if transport::stop_requested(&node) {
                break Ok(());
            }
            if sweeper.is_finished() {
                break Err(SweeperEnded.into());
            }
        }
    };
    // Make sure the sweep thread sees the stop, then collect its verdict.
    transport::signal::note_termination();
    let swept = match sweeper.join() {
        Ok(r) => r,
        Err(_) => Err(anyhow::anyhow!("the sweep thread panicked")),
    };
    // A last heartbeat with the exact final counts, flagged final, after a normal stop; its
    // failure never hides the sweep thread's own error.
    hb.counters.published = accel_sent + sweeps_sent.load(Ordering::Relaxed);
    let fin = if result.is_ok() {
        hb.publish_final().map_err(anyhow::Error::from)
    } else {
        Ok(())
    };
    tracing::info!(
        "{}: stopping; {accel_sent} samples, {} sweeps; pacing lateness p50 {} ns p99 {} ns max {} ns",
        env.name,
        sweeps_sent.load(Ordering::Relaxed),
        hb.total.quantile_ns(0.5),
        hb.total.quantile_ns(0.99),
        hb.total.percentiles().max_ns
    );
    verdict(result.and(fin), swept)
}

/// The main loop ended because the sweep thread had finished (its own error says why).
#[derive(Debug, thiserror::Error)]
#[error("the sweep thread stopped without an error")]
struct SweeperEnded;

/// The process's result from the accelerometer loop's and the sweep thread's: the sweep
/// thread's own error is never hidden behind "it stopped".
fn verdict(accel: anyhow::Result<()>, sweeps: anyhow::Result<()>) -> anyhow::Result<()> {
    match (accel, sweeps) {
        (Ok(()), r) => r.context("the sweep thread"),
        (Err(e), Err(s)) if e.is::<SweeperEnded>() => Err(s.context("the sweep thread")),
        (Err(e), Ok(())) => Err(e),
        (Err(e), Err(s)) => Err(e.context(format!("(and the sweep thread: {s:#})"))),
    }
}

/// The impedance analyser: one sweep per bolt per period, staggered across the bolts.
fn sweep_loop(
    cfg: &crate::config::Config,
    name: &str,
    mut scenario: HubScenario,
    sent: &AtomicU64,
) -> anyhow::Result<()> {
    let node = create_node(&cfg.global.prefix, name)?;
    let ids = cfg.hub.bolt_ids.clone();
    let mut pubs = Vec::with_capacity(ids.len());
    for &id in &ids {
        pubs.push(SlicePublisher::<ImpedancePoint, SweepHeader>::open(
            &node,
            &service::impedance(id),
            &Qos::impedance(),
            service::MAX_SWEEP_POINTS,
        )?);
    }
    let truth = Publisher::<BoltTruth>::open(&node, service::TRUTH_BOLTS, &Qos::latest())?;
    let settings = cfg.sim.bolts.washer.sweep;
    let mut buf = SweepBuffer::with_capacity(service::MAX_SWEEP_POINTS);
    // One slot per bolt per sweep period, staggered across the bolts.
    let t0 = now_ns();
    let mut pacer = Pacer::new(
        ids.len() as f64 / cfg.stream.sweep_period_s,
        t0,
        WaitMode::Block,
    )
    .context("pacing the sweeps")?;
    // Each impedance service has its own publisher, so its own seq; truth/bolts is one
    // publisher for all bolts, so one counter (the contract's seq rule).
    let mut seqs = vec![0u64; ids.len()];
    let mut truth_seq = 0u64;
    loop {
        // This thread waits on its node (which sees a termination request) rather than in
        // the pacer, so a stop is noticed within 20 ms whichever thread the signal hit.
        let due = pacer.next_slot().deadline_ns;
        while now_ns() < due {
            if transport::stop_latched() {
                return Ok(());
            }
            let left = due.saturating_sub(now_ns());
            if transport::signal::sleep(&node, Duration::from_nanos(left.min(20_000_000))) {
                return Ok(());
            }
        }
        let slot = pacer.advance().index;
        let i = (slot % ids.len() as u64) as usize;
        let t_s = (now_ns() - t0) as f64 * 1e-9;
        let truth_sample = scenario
            .sweep_into(ids[i], t_s, &mut buf)
            .context("simulating a sweep")?;
        let (f, z) = (buf.freq_hz(), buf.z_ohm());
        let t_acq_ns = now_ns();
        let header = SweepHeader {
            seq: seqs[i],
            t_acq_ns,
            bolt_id: ids[i],
            n_points: f.len() as u32,
            f_start_hz: settings.f_start_hz,
            f_stop_hz: settings.f_stop_hz,
            excitation_v: settings.excitation_v,
            flags: 0,
            _reserved: 0,
        };
        pubs[i].send_with(header, f.len(), |k| ImpedancePoint {
            freq_hz: f[k],
            z_re_ohm: z[k].re,
            z_im_ohm: z[k].im,
        })?;
        truth.send(BoltTruth {
            seq: truth_seq,
            source_seq: seqs[i],
            t_acq_ns,
            bolt_id: ids[i],
            _reserved: 0,
            torque_ftlb: truth_sample.torque_ftlb,
        })?;
        seqs[i] += 1;
        truth_seq += 1;
        sent.fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_threads_error_is_never_hidden() {
        // Issue 11 item 13: only "the sweep thread stopped" used to come out.
        let sweeps = || {
            Err(anyhow::anyhow!(
                "simulating a sweep: washer n_points 100000"
            ))
        };
        let e = verdict(Err(SweeperEnded.into()), sweeps()).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "the sweep thread: simulating a sweep: washer n_points 100000"
        );
        let e = verdict(Ok(()), sweeps()).unwrap_err();
        assert!(format!("{e:#}").contains("n_points 100000"), "{e:#}");
        let e = verdict(Err(anyhow::anyhow!("sending a sample")), sweeps()).unwrap_err();
        assert!(format!("{e:#}").contains("n_points 100000"), "{e:#}");
        assert!(verdict(Ok(()), Ok(())).is_ok());
        let e = verdict(Err(SweeperEnded.into()), Ok(())).unwrap_err();
        assert_eq!(e.to_string(), "the sweep thread stopped without an error");
    }
}
