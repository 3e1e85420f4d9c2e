//! `hubwatch pub` as library code: synthetic messages on a contract service with the same QoS
//! as the real publishers, paced by the one [`Pacer`], and with a [`Fault`] the bad input every
//! consumer must survive. The message builders are pure (index and time in, message out), so
//! what each fault does is tested without shared memory.

use std::time::Duration;

use crate::config::Config;
use crate::contract::{AccelSample, ImpedancePoint, Qos, SweepHeader, service};
use crate::impedance::SweepBuffer;
use crate::latency::{Paced, Pacer, now_ns};
use crate::sim::bolts::{WasherConfig, WasherSim};
use crate::transport::{IoxNode, Publisher, SlicePublisher, WaitMode, stop_requested};

use super::error::ToolError;

/// Faults `hubwatch pub` can inject into every 10th message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Fault {
    /// Every 10th value is NaN (accel) or a point's impedance is NaN (sweep).
    Nan,
    /// Every 10th message repeats an older `seq`.
    SeqBackwards,
    /// Every 10th sweep has a non-increasing frequency.
    NonMonotonic,
    /// Every 10th message carries an unknown sensor / bolt id.
    WrongId,
    /// Every 10th sweep is empty.
    Empty,
    /// Every 10th message is stamped 10 s in the future.
    FutureStamp,
}

/// How a publisher sends, whatever the message.
#[derive(Debug, Clone, Copy)]
pub struct PubPlan {
    /// Messages to send.
    pub count: u64,
    /// Messages per second (0: as fast as possible).
    pub rate_hz: f64,
    /// Subscribers to wait for before sending.
    pub wait_subscribers: usize,
    /// Longest wait for them, s.
    pub wait_s: f64,
    /// The fault of every 10th message.
    pub fault: Option<Fault>,
}

/// Points a sweep publisher may send: from a two-point sweep (too short for any consumer) to
/// 4096 (past the contract's 1601: an oversized sweep consumers must reject).
pub const SWEEP_POINTS_RANGE: std::ops::RangeInclusive<usize> = 2..=4096;

impl Fault {
    /// The command-line name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Fault::Nan => "nan",
            Fault::SeqBackwards => "seq-backwards",
            Fault::NonMonotonic => "non-monotonic",
            Fault::WrongId => "wrong-id",
            Fault::Empty => "empty",
            Fault::FutureStamp => "future-stamp",
        }
    }

    /// Whether the fault exists for accelerometer samples (`empty` and `non-monotonic` are
    /// faults of a sweep's points).
    #[must_use]
    pub fn applies_to_accel(self) -> bool {
        !matches!(self, Fault::Empty | Fault::NonMonotonic)
    }
}

/// Refuses a fault that `pub accel` cannot inject, rather than sending clean samples.
///
/// # Errors
/// [`ToolError::Input`] naming the fault and the ones that apply.
pub fn check_accel_fault(fault: Option<Fault>) -> Result<(), ToolError> {
    match fault {
        Some(f) if !f.applies_to_accel() => Err(ToolError::Input(format!(
            "--fault {}: a sweep fault; samples take nan, seq-backwards, wrong-id or future-stamp",
            f.name()
        ))),
        _ => Ok(()),
    }
}

/// Refuses a sweep size outside [`SWEEP_POINTS_RANGE`] rather than clamping it.
///
/// # Errors
/// [`ToolError::Input`] naming the value and the range.
pub fn check_sweep_points(points: usize) -> Result<(), ToolError> {
    if SWEEP_POINTS_RANGE.contains(&points) {
        return Ok(());
    }
    Err(ToolError::Input(format!(
        "--points {points}: give {}–{} (more than {} is an oversized sweep)",
        SWEEP_POINTS_RANGE.start(),
        SWEEP_POINTS_RANGE.end(),
        service::MAX_SWEEP_POINTS
    )))
}

/// A future stamp's lead: 10 s.
const FUTURE_NS: u64 = 10_000_000_000;

/// The fault message `i` carries (every 10th, counting from 0: 9, 19, …).
pub fn fault_of(i: u64, fault: Option<Fault>) -> Option<Fault> {
    if i % 10 == 9 { fault } else { None }
}

/// Sample `i` at time `t_ns` of a stream that started at `t0_ns`: a 5 Hz sine of 1 m/s², with
/// message `i`'s fault applied.
pub fn accel_message(
    i: u64,
    t_ns: u64,
    t0_ns: u64,
    sensor: u32,
    fault: Option<Fault>,
) -> AccelSample {
    let t_s = t_ns.saturating_sub(t0_ns) as f64 * 1e-9;
    let mut s = AccelSample {
        seq: i,
        t_acq_ns: t_ns,
        accel_mps2: (2.0 * std::f64::consts::PI * 5.0 * t_s).sin(),
        sensor_id: sensor,
        flags: 0,
    };
    match fault_of(i, fault) {
        Some(Fault::Nan) => s.accel_mps2 = f64::NAN,
        Some(Fault::SeqBackwards) => s.seq = i.saturating_sub(5),
        Some(Fault::WrongId) => s.sensor_id = sensor.saturating_add(1000),
        Some(Fault::FutureStamp) => s.t_acq_ns = t_ns.saturating_add(FUTURE_NS),
        _ => {}
    }
    s
}

/// The header of sweep `i` (of `len` points, at `t_ns`) with its fault applied.
pub fn sweep_header(
    i: u64,
    t_ns: u64,
    bolt: u32,
    len: usize,
    washer: &WasherConfig,
    fault: Option<Fault>,
) -> SweepHeader {
    let f = fault_of(i, fault);
    SweepHeader {
        seq: if f == Some(Fault::SeqBackwards) {
            i.saturating_sub(5)
        } else {
            i
        },
        t_acq_ns: if f == Some(Fault::FutureStamp) {
            t_ns.saturating_add(FUTURE_NS)
        } else {
            t_ns
        },
        bolt_id: if f == Some(Fault::WrongId) {
            bolt.saturating_add(1000)
        } else {
            bolt
        },
        n_points: len as u32,
        f_start_hz: washer.sweep.f_start_hz,
        f_stop_hz: washer.sweep.f_stop_hz,
        excitation_v: washer.sweep.excitation_v,
        ..Default::default()
    }
}

/// Point `k` of sweep `i` (of `len` points) from the simulated sweep `buf`, with its fault.
pub fn sweep_point(
    i: u64,
    k: usize,
    len: usize,
    buf: &SweepBuffer,
    fault: Option<Fault>,
) -> ImpedancePoint {
    let (f, z) = (buf.freq_hz(), buf.z_ohm());
    let fault = fault_of(i, fault);
    ImpedancePoint {
        freq_hz: if fault == Some(Fault::NonMonotonic) && k == len / 2 {
            f[0]
        } else {
            f[k]
        },
        z_re_ohm: if fault == Some(Fault::Nan) && k == 3 {
            f64::NAN
        } else {
            z[k].re
        },
        z_im_ohm: z[k].im,
    }
}

fn wait_for(plan: &PubPlan, node: &IoxNode, count: impl Fn() -> usize) -> Result<(), ToolError> {
    let t0 = now_ns();
    while count() < plan.wait_subscribers {
        if stop_requested(node) {
            return Err(ToolError::Stopped(
                "interrupted while waiting for subscribers".into(),
            ));
        }
        if now_ns().saturating_sub(t0) > (plan.wait_s.max(0.0) * 1e9) as u64 {
            return Err(ToolError::Input(format!(
                "only {} of {} subscribers connected within {} s",
                count(),
                plan.wait_subscribers,
                plan.wait_s
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Sends `plan.count` messages, each built by `send(i)`, on the pacer's deadlines; stops early
/// on SIGINT/SIGTERM. Returns how many were sent.
fn paced(
    plan: &PubPlan,
    node: &IoxNode,
    mut send: impl FnMut(u64) -> Result<(), ToolError>,
) -> Result<u64, ToolError> {
    let mut pacer = if plan.rate_hz > 0.0 {
        let p = Pacer::new(plan.rate_hz, now_ns(), WaitMode::Hybrid)
            .map_err(|e| ToolError::Input(format!("--rate-hz: {e}")))?;
        Some(p)
    } else {
        None
    };
    let mut sent = 0;
    while sent < plan.count {
        if let Some(p) = &mut pacer
            && p.wait() == Paced::Interrupted
        {
            if stop_requested(node) {
                break;
            }
            continue;
        }
        if sent % 1024 == 0 && stop_requested(node) {
            break;
        }
        send(sent)?;
        sent += 1;
    }
    Ok(sent)
}

/// Publishes samples on `hubwatch/accel/<sensor>`; returns (sent, service name).
///
/// # Errors
/// Transport failures, a refused rate, or too few subscribers in time.
pub fn publish_accel(
    node: &IoxNode,
    cfg: &Config,
    plan: &PubPlan,
    sensor: u32,
) -> Result<(u64, String), ToolError> {
    check_accel_fault(plan.fault)?;
    let name = service::accel(sensor);
    let qos = Qos::accel(cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
    let p = Publisher::<AccelSample>::open(node, &name, &qos)?;
    wait_for(plan, node, || p.subscriber_count())?;
    p.connect();
    let t0 = now_ns();
    let sent = paced(plan, node, |i| {
        p.send(accel_message(i, now_ns(), t0, sensor, plan.fault))?;
        Ok(())
    })?;
    Ok((sent, name))
}

/// What a sweep publisher sends.
#[derive(Debug, Clone, Copy)]
pub struct SweepPlan {
    /// Bolt id (service `hubwatch/impedance/<id>`).
    pub bolt: u32,
    /// Points per sweep, 2–4096 (more than 1601 is an oversized sweep consumers must reject).
    pub points: usize,
    /// Torque the nominal washer is simulated at, ft-lb.
    pub torque_ftlb: f64,
}

/// Publishes simulated sweeps; returns (sent, points per sweep, service name).
///
/// # Errors
/// Transport failures, a refused rate, a washer the simulator refuses, or too few subscribers.
pub fn publish_sweeps(
    node: &IoxNode,
    cfg: &Config,
    plan: &PubPlan,
    sp: &SweepPlan,
) -> Result<(u64, usize, String), ToolError> {
    check_sweep_points(sp.points)?;
    let name = service::impedance(sp.bolt);
    let max = sp.points.max(service::MAX_SWEEP_POINTS);
    let p =
        SlicePublisher::<ImpedancePoint, SweepHeader>::open(node, &name, &Qos::impedance(), max)?;
    wait_for(plan, node, || p.subscriber_count())?;
    p.connect();
    let n = sp.points;
    let mut wcfg = cfg.sim.bolts.washer;
    wcfg.sweep.n_points = n;
    let washer = WasherSim::nominal(wcfg);
    let mut rng = WasherSim::noise_rng(cfg.sim.bolts.seed, sp.bolt);
    let mut buf = SweepBuffer::with_capacity(n);
    let sent = paced(plan, node, |i| {
        washer.sweep_into(sp.torque_ftlb, &mut rng, &mut buf)?;
        let len = if fault_of(i, plan.fault) == Some(Fault::Empty) {
            0
        } else {
            buf.freq_hz().len()
        };
        let header = sweep_header(i, now_ns(), sp.bolt, len, &wcfg, plan.fault);
        p.send_with(header, len, |k| sweep_point(i, k, len, &buf, plan.fault))?;
        Ok(())
    })?;
    Ok((sent, n, name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_every_tenth_message_carries_the_fault() {
        let f = Some(Fault::SeqBackwards);
        let seqs: Vec<u64> = (0..20).map(|i| accel_message(i, 0, 0, 0, f).seq).collect();
        let mut want: Vec<u64> = (0..20).collect();
        want[9] = 4;
        want[19] = 14;
        assert_eq!(seqs, want);
        let s = accel_message(9, 5, 0, 2, Some(Fault::WrongId));
        assert_eq!(s.sensor_id, 1002);
        let s = accel_message(19, 5, 0, 2, Some(Fault::FutureStamp));
        assert_eq!(s.t_acq_ns, 5 + FUTURE_NS);
        assert!(
            accel_message(29, 5, 0, 2, Some(Fault::Nan))
                .accel_mps2
                .is_nan()
        );
        assert!(
            accel_message(28, 5, 0, 2, Some(Fault::Nan))
                .accel_mps2
                .is_finite()
        );
    }

    #[test]
    fn sweep_only_faults_and_out_of_range_sizes_are_refused_not_ignored() {
        for f in [Fault::Empty, Fault::NonMonotonic] {
            let e = check_accel_fault(Some(f)).unwrap_err().to_string();
            assert!(e.contains(f.name()) && e.contains("seq-backwards"), "{e}");
        }
        for f in [
            Fault::Nan,
            Fault::SeqBackwards,
            Fault::WrongId,
            Fault::FutureStamp,
        ] {
            assert!(check_accel_fault(Some(f)).is_ok());
        }
        assert!(check_accel_fault(None).is_ok());
        for bad in [0, 1, 4097, 5000] {
            let e = check_sweep_points(bad).unwrap_err().to_string();
            assert!(
                e.contains(&format!("--points {bad}")) && e.contains("2–4096"),
                "{e}"
            );
        }
        for ok in [2, 801, 1601, 1602, 4096] {
            assert!(check_sweep_points(ok).is_ok());
        }
    }

    #[test]
    fn the_clean_signal_is_a_5_hz_sine() {
        // A quarter period of 5 Hz is 50 ms: the peak.
        let s = accel_message(0, 1_050_000_000, 1_000_000_000, 0, None);
        assert!((s.accel_mps2 - 1.0).abs() < 1e-12, "{}", s.accel_mps2);
    }
}
