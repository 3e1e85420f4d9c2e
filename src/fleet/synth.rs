//! Synthetic hubs for `fleet simulate`: many light hubs in one process, on one Zenoh session,
//! publishing the gateway's types at the gateway's rates — a tip window per summary period
//! (from a seeded sinusoidal deflection at the sensor rate), every bolt's light on change and
//! every few seconds, three processes' health at the stats rate, alarms from the same
//! [`HubMonitor`] — and answering raw queries from a generated ring (each sample a function
//! of its `seq`, so nothing is stored). A script can loosen a bolt of one hub (`--loosen`), or
//! make every hub's light flap (`--flap`, for alarm latency at scale).

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use zenoh::session::Session;

use super::alarms::{HubMonitor, Limits};
use super::hub::{HubLink, reply_samples};
use super::keys::HubId;
use super::summary::TipWindow;
use crate::contract::{AccelSample, BoltStatus, ProcessStats, TipEstimate, bolt_status};

/// The bolts of a synthetic hub (the default `hub.bolt_ids`).
pub const BOLTS: [u32; 6] = [1, 4, 6, 9, 12, 14];

/// A scripted loosening: hub `hub` (index), bolt `bolt` goes yellow at `at_s`, red 2 s later.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loosen {
    /// Index of the synthetic hub.
    pub hub: usize,
    /// The bolt.
    pub bolt: u32,
    /// Seconds after start.
    pub at_s: f64,
}

impl std::str::FromStr for Loosen {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let p: Vec<&str> = s.split(':').collect();
        let bad = || format!("--loosen {s}: write HUB:BOLT:SECONDS (e.g. 1:4:5)");
        let [h, b, t] = p.as_slice() else {
            return Err(bad());
        };
        let at_s: f64 = t.parse().map_err(|_| bad())?;
        if !(at_s >= 0.0 && at_s.is_finite()) {
            return Err(bad());
        }
        Ok(Loosen {
            hub: h.parse().map_err(|_| bad())?,
            bolt: b.parse().map_err(|_| bad())?,
            at_s,
        })
    }
}

/// Rates and script of the synthetic hubs.
#[derive(Debug, Clone)]
pub struct SynthPlan {
    /// Sensor rate, Hz.
    pub rate_hz: f64,
    /// Summary period, s.
    pub summary_period_s: f64,
    /// Bolt re-send period, s.
    pub bolts_every_s: f64,
    /// Stats period, s.
    pub stats_period_s: f64,
    /// Seconds a raw query may ask for.
    pub ring_s: f64,
    /// Scripted loosenings.
    pub loosen: Vec<Loosen>,
    /// Every hub's bolt 1 toggles yellow/green this often (s), phases spread; 0 = never.
    pub flap_s: f64,
    /// Seed of the tip signals.
    pub seed: u64,
}

impl SynthPlan {
    /// The rates of a default `[stream]` and `[fleet]` section, with this script.
    pub fn with_defaults(loosen: Vec<Loosen>, flap_s: f64, seed: u64) -> Self {
        let fleet = crate::config::FleetConfig::default();
        SynthPlan {
            rate_hz: crate::config::StreamConfig::default().accel_rate_hz,
            summary_period_s: fleet.summary_period_s,
            bolts_every_s: fleet.bolts_every_s,
            stats_period_s: fleet.stats_period_s,
            ring_s: fleet.raw_ring_s,
            loosen,
            flap_s,
            seed,
        }
    }
}

/// The raw signal of a synthetic hub: sample `seq` is a function of `seq` alone.
#[derive(Debug, Clone, Copy)]
pub struct Signal {
    /// Stamp of sample 0, ns.
    pub t0_ns: u64,
    /// Sample period, ns.
    pub dt_ns: u64,
    /// Deflection amplitude, m.
    pub amp_m: f64,
    /// Frequency, Hz.
    pub f_hz: f64,
    /// Sensor id.
    pub sensor: u32,
}

impl Signal {
    fn phase(&self, seq: u64) -> f64 {
        std::f64::consts::TAU * self.f_hz * (seq as f64 * self.dt_ns as f64 * 1e-9)
    }

    /// The deflection at sample `seq`, m.
    pub fn deflection(&self, seq: u64) -> f64 {
        self.amp_m * self.phase(seq).sin()
    }

    /// Sample `seq`: the acceleration of that deflection, −(2πf)²·x.
    pub fn sample(&self, seq: u64) -> AccelSample {
        let w = std::f64::consts::TAU * self.f_hz;
        AccelSample {
            seq,
            t_acq_ns: self.t0_ns + seq * self.dt_ns,
            accel_mps2: -w * w * self.deflection(seq),
            sensor_id: self.sensor,
            flags: 0,
        }
    }

    /// The seq of the newest sample at `now_ns`.
    pub fn seq_at(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.t0_ns) / self.dt_ns
    }

    /// The samples of the `seconds` before `now_ns`, as the gateway's ring would hold them.
    pub fn last_seconds(&self, now_ns: u64, seconds: f64) -> Vec<AccelSample> {
        let last = self.seq_at(now_ns);
        let n = ((seconds * 1e9) as u64 / self.dt_ns).min(last + 1);
        (last + 1 - n..=last).map(|s| self.sample(s)).collect()
    }
}

struct Synth {
    link: HubLink,
    sig: Signal,
    window: TipWindow,
    monitor: HubMonitor,
    next_seq: u64,
    lights: [u32; BOLTS.len()],
    stats: [ProcessStats; 3],
}

/// Every synthetic hub of one process.
pub struct SynthFleet {
    hubs: Vec<Synth>,
    plan: SynthPlan,
    t0_ns: u64,
    next_bolts_ns: u64,
    next_stats_ns: u64,
}

fn ns(s: f64) -> u64 {
    (s * 1e9) as u64
}

impl SynthFleet {
    /// Declares `ids` on `session`, starting at `t0_ns`.
    ///
    /// # Errors
    /// Zenoh refusing a declaration.
    pub fn declare(
        session: &Session,
        ids: &[HubId],
        plan: SynthPlan,
        t0_ns: u64,
    ) -> Result<Self, zenoh::Error> {
        let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
        let mut hubs = Vec::with_capacity(ids.len());
        for id in ids {
            let sig = Signal {
                t0_ns,
                dt_ns: (1e9 / plan.rate_hz) as u64,
                amp_m: rng.gen_range(0.2..0.8),
                f_hz: rng.gen_range(0.5..1.5),
                sensor: 0,
            };
            let raw_sig = Arc::new(sig);
            let link = HubLink::declare(session, id.clone(), plan.ring_s, move |r| {
                let v = if r.sensor == raw_sig.sensor {
                    raw_sig.last_seconds(crate::latency::now_ns(), r.seconds)
                } else {
                    Vec::new()
                };
                let _ = reply_samples(&r, &v);
            })?;
            let names = ["sensor-sim", "estimator", "classifier"];
            let stats = names.map(|n| {
                let mut s = ProcessStats::default();
                s.set_name(n);
                s
            });
            let limits = Limits {
                hung_after_ns: u64::MAX,
                stale_after_ns: u64::MAX,
            };
            hubs.push(Synth {
                link,
                sig,
                window: TipWindow::new(),
                monitor: HubMonitor::new(t0_ns, limits),
                next_seq: 0,
                lights: [bolt_status::GREEN; BOLTS.len()],
                stats,
            });
        }
        Ok(SynthFleet {
            hubs,
            plan,
            t0_ns,
            next_bolts_ns: t0_ns,
            next_stats_ns: t0_ns,
        })
    }

    /// Hubs simulated.
    pub fn len(&self) -> usize {
        self.hubs.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.hubs.is_empty()
    }

    /// The light bolt `bolt` of hub `i` should show at `t_s` after start.
    fn scripted(&self, i: usize, bolt: u32, t_s: f64) -> u32 {
        for l in &self.plan.loosen {
            if l.hub == i && l.bolt == bolt && t_s >= l.at_s {
                return if t_s >= l.at_s + 2.0 {
                    bolt_status::RED
                } else {
                    bolt_status::YELLOW
                };
            }
        }
        if self.plan.flap_s > 0.0 && bolt == BOLTS[0] {
            let phase = i as f64 / self.hubs.len().max(1) as f64;
            let k = (t_s / self.plan.flap_s + phase).floor() as i64;
            if k % 2 == 1 {
                return bolt_status::YELLOW;
            }
        }
        bolt_status::GREEN
    }

    /// One summary period: each hub's window from its signal, lights, health, alarms.
    pub fn step(&mut self, now_ns: u64) {
        let t_s = now_ns.saturating_sub(self.t0_ns) as f64 * 1e-9;
        let bolts_due = now_ns >= self.next_bolts_ns;
        if bolts_due {
            self.next_bolts_ns = now_ns + ns(self.plan.bolts_every_s);
        }
        let stats_due = now_ns >= self.next_stats_ns;
        if stats_due {
            self.next_stats_ns = now_ns + ns(self.plan.stats_period_s);
        }
        for i in 0..self.hubs.len() {
            let want = BOLTS.map(|b| self.scripted(i, b, t_s));
            let h = &mut self.hubs[i];
            h.tip_window(now_ns);
            h.lights_step(&want, bolts_due, now_ns);
            if stats_due {
                h.stats_step(now_ns);
            }
        }
    }

    /// Messages, payload bytes and refusals over every hub.
    pub fn sent(&self) -> (u64, u64, u64) {
        self.hubs.iter().fold((0, 0, 0), |(m, b, e), h| {
            let s = h.link.sent;
            (m + s.messages, b + s.bytes, e + s.errors)
        })
    }
}

impl Synth {
    fn tip_window(&mut self, now_ns: u64) {
        let last = self.sig.seq_at(now_ns);
        while self.next_seq <= last {
            let s = self.next_seq;
            let t = self.sig.t0_ns + s * self.sig.dt_ns;
            let e = TipEstimate {
                seq: s,
                source_seq: s,
                t_acq_ns: t,
                t_est_ns: t + 20_000,
                deflection_m: self.sig.deflection(s),
                sigma_m: 0.004,
                ..Default::default()
            };
            self.window.add(&e);
            self.next_seq += 1;
        }
        let s = self.window.close(crate::latency::now_ns());
        self.link.put_tip(&s);
    }

    fn lights_step(&mut self, want: &[u32], periodic: bool, now_ns: u64) {
        for (k, &b) in BOLTS.iter().enumerate() {
            let changed = want[k] != self.lights[k];
            if !(changed || periodic) {
                continue;
            }
            self.lights[k] = want[k];
            let s = BoltStatus {
                seq: 0,
                t_acq_ns: now_ns,
                t_est_ns: now_ns,
                bolt_id: b,
                status: want[k],
                torque_ftlb: if want[k] == bolt_status::GREEN {
                    240.0
                } else {
                    120.0
                },
                ..Default::default()
            };
            self.link.put_bolt(&s);
            if let Some(mut a) = self.monitor.on_bolt(&s, now_ns) {
                a.t_pub_ns = crate::latency::now_ns();
                self.link.put_alarm(&a);
            }
        }
    }

    fn stats_step(&mut self, now_ns: u64) {
        for s in &mut self.stats {
            s.seq += 1;
            s.t_ns = now_ns;
            s.received += 10_000;
            s.published += 10_000;
            let name = s.name_str().into_owned();
            self.link.put_stats(&name, s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generated_ring_is_a_function_of_seq() {
        let sig = Signal {
            t0_ns: 1_000,
            dt_ns: 100_000,
            amp_m: 0.5,
            f_hz: 1.0,
            sensor: 0,
        };
        let now = 1_000 + 25_000 * 100_000 + 50; // sample 25 000 is the newest
        let w = sig.last_seconds(now, 0.5);
        assert_eq!(w.len(), 5000);
        assert_eq!(w.last().map(|s| s.seq), Some(25_000));
        assert_eq!(w[0], sig.sample(20_001));
        // 2.25 s at 1 Hz: x = 0.5·sin(4.5π) = A, so a = −(2π)²·A.
        let s = sig.sample(22_500);
        assert!((s.accel_mps2 + (std::f64::consts::TAU).powi(2) * 0.5).abs() < 1e-9);
        assert_eq!(sig.last_seconds(0, 1.0).len(), 1);
    }

    #[test]
    fn loosen_parses_and_names_bad_input() {
        assert_eq!(
            "1:4:5".parse::<Loosen>(),
            Ok(Loosen {
                hub: 1,
                bolt: 4,
                at_s: 5.0
            })
        );
        assert_eq!(
            "1:4".parse::<Loosen>(),
            Err("--loosen 1:4: write HUB:BOLT:SECONDS (e.g. 1:4:5)".into())
        );
        assert!("1:4:-1".parse::<Loosen>().is_err());
    }
}
