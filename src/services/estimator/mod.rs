//! `hubwatch-estimator`: one tip-deflection estimate per acceleration sample.
//!
//! [`core`] holds the per-sample logic ([`EstimatorCore`], tested with recorded input);
//! [`run`] is transport glue: receive, hand the sample to the core, stamp, publish, record
//! latency, heartbeat. A bad sample (NaN, `seq` backwards or jumping, stamp backwards or in
//! the future, another sensor's id) is counted as invalid and never reaches the filter.

pub mod core;

use anyhow::Context;

pub use self::core::{EstimatorCore, EstimatorSetup, Invalid, Outcome};
use super::ServiceEnv;
use crate::contract::{AccelSample, Qos, Role, TipEstimate, service};
use crate::latency::heartbeat::HEARTBEAT_PERIOD;
use crate::latency::{Heartbeat, now_ns};
use crate::transport::run::{Activity, Wake};
use crate::transport::{Inputs, Publisher, Subscriber, create_node, run_loop};

/// Runs the estimator until SIGINT/SIGTERM.
///
/// # Errors
/// A filter that cannot be designed from the configuration, or transport failures.
pub fn run(env: &ServiceEnv) -> anyhow::Result<()> {
    let cfg = &env.cfg;
    let (rate, buf) = (cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
    // The live set runs at the stream rate whatever `[tip] rate_hz` says (that is for offline
    // use); `config check` builds the same filter with the same call.
    let filter = cfg.tip_filter().context("designing the tip filter")?;
    let mut core = EstimatorCore::new(EstimatorSetup::from_config(cfg), filter, now_ns());
    let node = create_node(&cfg.global.prefix, &env.name)?;
    let accel_name = service::accel(cfg.stream.sensor_id);
    let sub = Subscriber::<AccelSample>::open(
        &node,
        &accel_name,
        &Qos::accel(rate, buf),
        env.wait.needs_notification(),
    )?;
    let tip = Publisher::<TipEstimate>::open(&node, service::TIP, &Qos::tip(rate, buf))?;
    let mut hb = Heartbeat::open(&node, &env.name, Role::Estimator, env.restarts)?;
    hb.publish()?;
    let (name, w) = (&env.name, env.wait);
    tracing::info!(
        "{name}: {} filter on {} at {rate} Hz, wait {w}, reading {accel_name}",
        cfg.tip.filter,
        cfg.tip.preset
    );
    let inputs = Inputs::new().with(&sub);
    run_loop(&node, env.wait, &inputs, HEARTBEAT_PERIOD, |wake| {
        if wake == Wake::Tick {
            let stale = core.stale(now_ns());
            if stale != hb.stale {
                let now = if stale { "stale" } else { "back" };
                if stale {
                    tracing::warn!("{name}: input {accel_name} {now}");
                } else {
                    tracing::info!("{name}: input {accel_name} {now}");
                }
            }
            hb.stale = stale;
            hb.counters = core.counters();
            hb.publish()?;
            return Ok::<_, anyhow::Error>(Activity::Idle);
        }
        let mut activity = Activity::Idle;
        while let Some((s, origin)) = sub.receive_from()? {
            activity = Activity::Busy;
            if let Outcome::Estimate(mut e) = core.on_sample(&s, origin, now_ns()) {
                e.t_est_ns = now_ns();
                tip.send(e)?;
                hb.record_latency(e.t_est_ns.saturating_sub(e.t_acq_ns));
            }
        }
        Ok(activity)
    })?;
    // A last heartbeat with the exact final counts, flagged final, so a summary never lags.
    hb.counters = core.counters();
    hb.publish_final()?;
    let (c, p) = (hb.counters, hb.total.percentiles());
    tracing::info!(
        "{name}: stopping; {} received, {} published, {} lost, {} invalid; acq→est p50 {} ns p99 {} ns max {} ns",
        c.received,
        c.published,
        c.dropped,
        c.invalid,
        p.p50_ns,
        p.p99_ns,
        p.max_ns
    );
    Ok(())
}
