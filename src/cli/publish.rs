//! `hubwatch pub`: publishes synthetic messages on a contract service, with the same QoS as the
//! real publishers, to check a deployment or a consumer by hand (like `ros2 topic pub`), and,
//! with `--fault`, to inject the bad input every consumer must survive. The messages and the
//! pacing are [`crate::tools::publish`].

use std::io::Write;

use clap::{Args, Subcommand};

use super::common::SetArgs;
use crate::tools::publish::{self, Fault, PubPlan, SweepPlan};
use crate::transport::create_node;

/// `hubwatch pub …`
#[derive(Debug, Subcommand)]
pub enum PubCommand {
    /// Publish `AccelSample`s (a 5 Hz sine of 1 m/s² unless a fault is asked for).
    Accel(PubAccelArgs),
    /// Publish impedance sweeps of the simulated smart washer (nominal washer, given torque).
    Sweep(PubSweepArgs),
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
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration0_s, default_value_t = 10.0)]
    pub wait_s: f64,
    /// Inject a fault into every 10th message.
    #[arg(long, value_enum)]
    pub fault: Option<Fault>,
    #[command(flatten)]
    pub(crate) set: SetArgs,
}

impl PubCommon {
    fn plan(&self) -> PubPlan {
        PubPlan {
            count: self.count,
            rate_hz: self.rate_hz,
            wait_subscribers: self.wait_subscribers,
            wait_s: self.wait_s,
            fault: self.fault,
        }
    }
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
        let (common, what) = match self {
            PubCommand::Accel(a) => (&a.common, "accel"),
            PubCommand::Sweep(a) => (&a.common, "sweep"),
        };
        let cfg = common.set.load()?;
        let node_name = format!("pub-{what}-{}", std::process::id());
        let node = create_node(&cfg.global.prefix, &node_name)?;
        match self {
            PubCommand::Accel(a) => {
                let (sent, name) = publish::publish_accel(&node, &cfg, &common.plan(), a.sensor)?;
                writeln!(out, "sent {sent} AccelSample on {name}")?;
            }
            PubCommand::Sweep(a) => {
                let sp = SweepPlan {
                    bolt: a.bolt,
                    points: a.points,
                    torque_ftlb: a.torque_ftlb,
                };
                let (sent, n, name) = publish::publish_sweeps(&node, &cfg, &common.plan(), &sp)?;
                writeln!(out, "sent {sent} sweeps of {n} points on {name}")?;
            }
        }
        Ok(())
    }
}
