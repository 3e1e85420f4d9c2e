//! `hubwatch pub`: publishes synthetic messages on a contract service, with the same QoS as the
//! real publishers, to check a deployment or a consumer by hand (like `ros2 topic pub`), and,
//! with `--fault`, to inject the bad input every consumer must survive.

use std::io::Write;
use std::time::Duration;

use clap::{Args, Subcommand, ValueEnum};

use super::ipc::SetArgs;
use crate::contract::*;
use crate::impedance::SweepBuffer;
use crate::latency::now_ns;
use crate::sim::bolts::WasherSim;
use crate::transport::{self, Publisher, SlicePublisher, create_node};

/// `hubwatch pub …`
#[derive(Debug, Subcommand)]
pub enum PubCommand {
    /// Publish `AccelSample`s (a 5 Hz sine of 1 m/s² unless a fault is asked for).
    Accel(PubAccelArgs),
    /// Publish impedance sweeps of the simulated smart washer (nominal washer, given torque).
    Sweep(PubSweepArgs),
}

/// Faults `hubwatch pub` can inject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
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

/// Options shared by both publishers.
#[derive(Debug, Args)]
pub struct PubCommon {
    /// Number of messages to send.
    #[arg(long, default_value_t = 1000)]
    pub count: u64,
    /// Messages per second (0: as fast as possible).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Wait until this many subscribers are connected before sending (at most --wait-s).
    #[arg(long, default_value_t = 0)]
    pub wait_subscribers: usize,
    /// Longest wait for subscribers, s.
    #[arg(long, default_value_t = 10.0)]
    pub wait_s: f64,
    /// Inject a fault into every 10th message.
    #[arg(long, value_enum)]
    pub fault: Option<Fault>,
    #[command(flatten)]
    pub(crate) set: SetArgs,
}

/// `hubwatch pub accel`
#[derive(Debug, Args)]
pub struct PubAccelArgs {
    /// Sensor id (service hubwatch/accel/<id>).
    #[arg(long, default_value_t = 0)]
    pub sensor: u32,
    #[command(flatten)]
    pub(crate) common: PubCommon,
}

/// `hubwatch pub sweep`
#[derive(Debug, Args)]
pub struct PubSweepArgs {
    /// Bolt id (service hubwatch/impedance/<id>).
    #[arg(long, default_value_t = 4)]
    pub bolt: u32,
    /// Points per sweep (2–4096; more than 1601 is an oversized sweep every consumer must reject).
    #[arg(long, default_value_t = 801)]
    pub points: usize,
    /// Bolt torque the washer is simulated at, ft-lb.
    #[arg(long, default_value_t = 25.0)]
    pub torque_ftlb: f64,
    #[command(flatten)]
    pub(crate) common: PubCommon,
}

impl PubCommand {
    /// Runs the publisher.
    ///
    /// # Errors
    /// A bad configuration, transport failures, no subscribers in time.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        match self {
            PubCommand::Accel(a) => a.run(out),
            PubCommand::Sweep(a) => a.run(out),
        }
    }
}

/// Sleeps (or spins the last 100 µs) until `deadline_ns`.
fn pace(deadline_ns: u64) {
    loop {
        let now = now_ns();
        if now >= deadline_ns {
            return;
        }
        let left = deadline_ns - now;
        if left > 200_000 {
            std::thread::sleep(Duration::from_nanos(left - 100_000));
        } else {
            std::hint::spin_loop();
        }
    }
}

fn wait_for(
    c: &PubCommon,
    node: &transport::IoxNode,
    count: impl Fn() -> usize,
) -> anyhow::Result<()> {
    let t0 = now_ns();
    while count() < c.wait_subscribers {
        if transport::stop_requested(node) {
            anyhow::bail!("interrupted while waiting for subscribers");
        }
        if now_ns() - t0 > (c.wait_s.max(0.0) * 1e9) as u64 {
            anyhow::bail!(
                "only {} of {} subscribers connected within {} s",
                count(),
                c.wait_subscribers,
                c.wait_s
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

fn every_tenth(i: u64) -> bool {
    i % 10 == 9
}

impl PubAccelArgs {
    fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let c = &self.common;
        let cfg = c.set.load()?;
        let node = create_node(
            &cfg.global.prefix,
            &format!("pub-accel-{}", std::process::id()),
        )?;
        let name = service::accel(self.sensor);
        let p = Publisher::<AccelSample>::open(
            &node,
            &name,
            &Qos::accel(cfg.stream.accel_rate_hz, cfg.stream.buffer_s),
        )?;
        wait_for(c, &node, || p.subscriber_count())?;
        p.connect();
        let period_ns = if c.rate_hz > 0.0 {
            (1e9 / c.rate_hz) as u64
        } else {
            0
        };
        let t0 = now_ns();
        let mut sent = 0;
        for i in 0..c.count {
            pace(t0 + i * period_ns);
            if i % 1024 == 0 && transport::stop_requested(&node) {
                break;
            }
            let t = now_ns();
            let mut s = AccelSample {
                seq: i,
                t_acq_ns: t,
                accel_mps2: (2.0 * std::f64::consts::PI * 5.0 * (t - t0) as f64 * 1e-9).sin(),
                sensor_id: self.sensor,
                flags: 0,
            };
            if every_tenth(i) {
                match c.fault {
                    Some(Fault::Nan) => s.accel_mps2 = f64::NAN,
                    Some(Fault::SeqBackwards) => s.seq = i.saturating_sub(5),
                    Some(Fault::WrongId) => s.sensor_id = self.sensor + 1000,
                    Some(Fault::FutureStamp) => s.t_acq_ns = t + 10_000_000_000,
                    _ => {}
                }
            }
            p.send(s)?;
            sent += 1;
        }
        writeln!(out, "sent {sent} AccelSample on {name}")?;
        Ok(())
    }
}

impl PubSweepArgs {
    fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let c = &self.common;
        let cfg = c.set.load()?;
        let node = create_node(
            &cfg.global.prefix,
            &format!("pub-sweep-{}", std::process::id()),
        )?;
        let name = service::impedance(self.bolt);
        let max = self.points.clamp(service::MAX_SWEEP_POINTS, 4096);
        let p = SlicePublisher::<ImpedancePoint, SweepHeader>::open(
            &node,
            &name,
            &Qos::impedance(),
            max,
        )?;
        wait_for(c, &node, || p.subscriber_count())?;
        p.connect();
        let n = self.points.clamp(2, max);
        let mut wcfg = cfg.sim.bolts.washer;
        wcfg.sweep.n_points = n;
        let washer = WasherSim::nominal(wcfg);
        let mut rng = WasherSim::noise_rng(cfg.sim.bolts.seed, self.bolt);
        let mut buf = SweepBuffer::with_capacity(n);
        let period_ns = if c.rate_hz > 0.0 {
            (1e9 / c.rate_hz) as u64
        } else {
            0
        };
        let t0 = now_ns();
        let mut sent = 0;
        for i in 0..c.count {
            pace(t0 + i * period_ns);
            if transport::stop_requested(&node) {
                break;
            }
            washer.sweep_into(self.torque_ftlb, &mut rng, &mut buf)?;
            let (f, z) = (buf.freq_hz(), buf.z_ohm());
            let fault = if every_tenth(i) { c.fault } else { None };
            let len = if fault == Some(Fault::Empty) {
                0
            } else {
                f.len()
            };
            let t = now_ns();
            let header = SweepHeader {
                seq: if fault == Some(Fault::SeqBackwards) {
                    i.saturating_sub(5)
                } else {
                    i
                },
                t_acq_ns: if fault == Some(Fault::FutureStamp) {
                    t + 10_000_000_000
                } else {
                    t
                },
                bolt_id: if fault == Some(Fault::WrongId) {
                    self.bolt + 1000
                } else {
                    self.bolt
                },
                n_points: len as u32,
                f_start_hz: wcfg.sweep.f_start_hz,
                f_stop_hz: wcfg.sweep.f_stop_hz,
                excitation_v: wcfg.sweep.excitation_v,
                ..Default::default()
            };
            p.send_with(header, len, |k| {
                let freq_hz = if fault == Some(Fault::NonMonotonic) && k == len / 2 {
                    f[0]
                } else {
                    f[k]
                };
                let z_re_ohm = if fault == Some(Fault::Nan) && k == 3 {
                    f64::NAN
                } else {
                    z[k].re
                };
                ImpedancePoint {
                    freq_hz,
                    z_re_ohm,
                    z_im_ohm: z[k].im,
                }
            })?;
            sent += 1;
        }
        writeln!(out, "sent {sent} sweeps of {n} points on {name}")?;
        Ok(())
    }
}
