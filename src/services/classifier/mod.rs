//! `hubwatch-classifier`: one `BoltStatus` per impedance sweep, for every bolt of the hub.
//!
//! [`core`] holds the per-sweep logic ([`ClassifierCore`], tested with recorded input); [`run`]
//! is transport glue: each sweep is handed to the core where it lies in shared memory (the
//! core copies it once into buffers sized at start), then the status is stamped and published.
//! Contract-level faults get reason codes of their own ([`reason`]). Every change of a bolt's
//! light is logged as one line a person can read.

pub mod core;

use anyhow::Context;

pub use self::core::{ClassifierCore, ClassifierSetup, LightChange, reason};
use super::ServiceEnv;
use crate::contract::{BoltStatus, ImpedancePoint, Qos, Role, SweepHeader, service};
use crate::latency::heartbeat::HEARTBEAT_PERIOD;
use crate::latency::{Heartbeat, now_ns};
use crate::transport::run::{Activity, Wake};
use crate::transport::{Inputs, Publisher, SliceSubscriber, create_node, run_loop};

/// Runs the classifier until SIGINT/SIGTERM.
///
/// # Errors
/// An unreadable calibration, a bad classifier configuration, or transport failures.
pub fn run(env: &ServiceEnv) -> anyhow::Result<()> {
    let cfg = &env.cfg;
    // The same call `config check` makes.
    let clf = cfg.bolt_classifier().context("classifier configuration")?;
    let setup = ClassifierSetup::from_config(cfg);
    let ids = &cfg.hub.bolt_ids;
    let mut core = ClassifierCore::new(setup, clf, ids, now_ns());
    let node = create_node(&cfg.global.prefix, &env.name)?;
    let blocking = env.wait.needs_notification();
    let subs = ids
        .iter()
        .map(|&id| {
            SliceSubscriber::open(&node, &service::impedance(id), &Qos::impedance(), blocking)
        })
        .collect::<Result<Vec<SliceSubscriber<ImpedancePoint, SweepHeader>>, _>>()?;
    let out = Publisher::<BoltStatus>::open(&node, service::BOLTS, &Qos::latest())?;
    let mut hb = Heartbeat::open(&node, &env.name, Role::Classifier, env.restarts)?;
    hb.publish()?;
    let name = &env.name;
    let (period_s, w) = (setup.sweep_period_s, env.wait);
    tracing::info!("{name}: classifying bolts {ids:?} (a sweep every {period_s} s), wait {w}");
    let inputs = subs.iter().fold(Inputs::new(), |i, s| i.with_slices(s));
    run_loop(&node, env.wait, &inputs, HEARTBEAT_PERIOD, |wake| {
        if wake == Wake::Tick {
            hb.stale = core.stale(now_ns());
            hb.counters = core.counters();
            hb.publish()?;
            return Ok::<_, anyhow::Error>(Activity::Idle);
        }
        let mut activity = Activity::Idle;
        for (i, sub) in subs.iter().enumerate() {
            while let Some(mut msg) =
                sub.receive_from_with(|h, pts, origin| core.on_sweep(i, h, pts, origin, now_ns()))?
            {
                activity = Activity::Busy;
                msg.t_est_ns = now_ns();
                out.send(msg)?;
                hb.record_latency(msg.t_est_ns.saturating_sub(msg.t_acq_ns));
                if let Some(change) = core.light_change() {
                    // A light change is rare (hysteresis), never per sweep.
                    if change.status.status == crate::contract::bolt_status::RED {
                        tracing::warn!("{name}: {change}");
                    } else {
                        tracing::info!("{name}: {change}");
                    }
                }
            }
        }
        Ok(activity)
    })?;
    // A last heartbeat with the exact final counts, flagged final, so a summary never lags.
    hb.counters = core.counters();
    hb.publish_final()?;
    let c = hb.counters;
    let (n, p, i, l) = (c.received, c.published, c.invalid, c.dropped);
    tracing::info!("{name}: stopping; {n} sweeps, {p} published, {i} invalid, {l} lost");
    Ok(())
}
