//! Replay as a source: the checked messages of [`super::replay`] published on the live
//! services on their [`Schedule`], keeping their `seq` and restamping `t_acq_ns` to the replay
//! clock (consumers refuse stamps from the future).

use std::collections::BTreeMap;
use std::time::Duration;

use crate::config::Config;
use crate::contract::{AccelSample, ImpedancePoint, ServiceKind, SweepHeader, service};
use crate::formats::mcap::{Input, Recorded};
use crate::latency::now_ns;
use crate::latency::pace::sleep_until;
use crate::transport::{IoxNode, Publisher, SlicePublisher, WaitMode, signal};

use super::error::ToolError;
use super::replay::Schedule;

enum Port {
    Accel(Publisher<AccelSample>),
    Sweep(SlicePublisher<ImpedancePoint, SweepHeader>),
}

/// What a replay published.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Replayed {
    /// Messages published.
    pub published: u64,
    /// Of which acceleration samples.
    pub accel: u64,
    /// Of which sweeps.
    pub sweeps: u64,
    /// Seconds from the first message to the last.
    pub took_s: f64,
    /// Gaps in the input longer than `--max-gap-s`, shortened to it.
    pub gaps_shortened: u64,
}

/// The publishers of a replay, one per service its messages go to.
pub struct Replayer {
    ports: BTreeMap<String, Port>,
}

impl Replayer {
    /// Opens a publisher, with the set's QoS, for every service `items` name.
    ///
    /// # Errors
    /// A service that is not an input service, or transport failures.
    pub fn open(node: &IoxNode, cfg: &Config, items: &[Recorded]) -> Result<Self, ToolError> {
        let mut ports = BTreeMap::new();
        for r in items {
            if ports.contains_key(&r.service) {
                continue;
            }
            let kind = ServiceKind::from_name(&r.service).ok_or_else(|| {
                // (`from_name` accepts `/hubwatch/...`; recordings keep the iceoryx2 spelling.)
                ToolError::Input(format!("{} is not a hubwatch service", r.service))
            })?;
            let qos = kind.qos(cfg.stream.accel_rate_hz, cfg.stream.buffer_s);
            let port = match kind {
                ServiceKind::Accel => Port::Accel(Publisher::open(node, &r.service, &qos)?),
                ServiceKind::Impedance => Port::Sweep(SlicePublisher::open(
                    node,
                    &r.service,
                    &qos,
                    service::MAX_SWEEP_POINTS,
                )?),
                _ => {
                    return Err(ToolError::Input(format!(
                        "{} is not an input service; replay publishes accel and sweeps only",
                        r.service
                    )));
                }
            };
            ports.insert(r.service.clone(), port);
        }
        Ok(Replayer { ports })
    }

    /// Services published on.
    pub fn services(&self) -> usize {
        self.ports.len()
    }

    /// Waits until every service has a subscriber, at most `timeout_s`, then connects.
    ///
    /// # Errors
    /// A service still without subscriber at the deadline, or a stop request.
    pub fn wait_subscribers(&self, node: &IoxNode, timeout_s: f64) -> Result<(), ToolError> {
        let deadline = now_ns().saturating_add((timeout_s.max(0.0) * 1e9) as u64);
        for (name, p) in &self.ports {
            while timeout_s > 0.0 && subscribers(p) == 0 {
                if now_ns() > deadline {
                    return Err(ToolError::Input(format!(
                        "no subscriber on {name} after {timeout_s} s"
                    )));
                }
                if signal::sleep(node, Duration::from_millis(5)) {
                    return Err(ToolError::Stopped("stopped before replay began".into()));
                }
            }
        }
        for p in self.ports.values() {
            match p {
                Port::Accel(p) => p.connect(),
                Port::Sweep(p) => p.connect(),
            }
        }
        Ok(())
    }

    /// Publishes `items` in order on `schedule`, each restamped at sending.
    ///
    /// # Errors
    /// Transport failures, or a stop request (naming how far it got).
    pub fn run(
        &self,
        node: &IoxNode,
        items: &[Recorded],
        mut schedule: Schedule,
    ) -> Result<Replayed, ToolError> {
        let mut done = Replayed::default();
        let start = now_ns();
        let stopped =
            |n: u64| ToolError::Stopped(format!("stopped after {n} of {} message(s)", items.len()));
        for r in items {
            if let Some(due) = schedule.due_ns(r.t_orig_ns) {
                // Hybrid: sleep to just before the due time, spin the rest for even pacing. A
                // signal cuts the sleep short: stop if it was a stop request, else wait again.
                while !sleep_until(WaitMode::Hybrid, due) {
                    if signal::stop_requested(node) {
                        return Err(stopped(done.published));
                    }
                }
            }
            match (&r.input, self.ports.get(&r.service)) {
                (Input::Accel(s), Some(Port::Accel(p))) => {
                    p.send(AccelSample {
                        t_acq_ns: now_ns(),
                        ..*s
                    })?;
                    done.accel += 1;
                }
                (Input::Sweep(h, pts), Some(Port::Sweep(p))) => {
                    let h = SweepHeader {
                        t_acq_ns: now_ns(),
                        ..*h
                    };
                    p.send_with(h, pts.len(), |i| pts[i])?;
                    done.sweeps += 1;
                }
                _ => {
                    return Err(ToolError::Input(format!(
                        "internal: no publisher of this kind for {}",
                        r.service
                    )));
                }
            }
            done.published += 1;
            if done.published.is_multiple_of(1024) && signal::stop_requested(node) {
                return Err(stopped(done.published));
            }
        }
        done.took_s = now_ns().saturating_sub(start) as f64 * 1e-9;
        done.gaps_shortened = schedule.shortened;
        Ok(done)
    }
}

fn subscribers(p: &Port) -> usize {
    match p {
        Port::Accel(p) => p.subscriber_count(),
        Port::Sweep(p) => p.subscriber_count(),
    }
}
