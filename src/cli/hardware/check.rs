//! `hubwatch check-source`: conformance of whatever publishes on a service.
//!
//! Checks, each PASS or FAIL with its numbers: the contract (type name, size and QoS open
//! against the set's), messages arrive, `seq` +1 with no gap and never back, `t_acq_ns`
//! increasing and never in the future, values finite and in range (accel: |a| ≤ the limit,
//! `sensor_id` = the service's id; sweeps: shape as [`super::mcapfmt::check_sweep`], `bolt_id`
//! = the service's id), and for accel the rate from stamps against `stream.accel_rate_hz`, with
//! its jitter (standard deviation of the spacing, at most one period unless `--max-jitter-us`).

use std::io::Write;
use std::time::Duration;

use anyhow::bail;
use clap::Args;

use super::mcapfmt;
use super::record::qos_of;
use crate::cli::ipc::SetArgs;
use crate::contract::{
    AccelSample, BoltStatus, BoltTruth, ImpedancePoint, ProcessStats, ServiceKind, Stamped,
    SweepHeader, TipEstimate, TipTruth,
};
use crate::latency::now_ns;
use crate::transport::{IoxNode, SliceSubscriber, Subscriber, create_node, service_exists, signal};

/// `hubwatch check-source`
#[derive(Debug, Args)]
pub struct CheckSourceArgs {
    /// The service, e.g. hubwatch/accel/0 or hubwatch/impedance/4.
    pub service: String,
    /// How long to listen, s.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Expected accel rate, Hz (default: stream.accel_rate_hz of the configuration).
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Allowed rate error, fraction.
    #[arg(long, default_value_t = 0.02)]
    pub rate_tol: f64,
    /// Largest allowed σ of the accel sample spacing, µs (default: one sample period).
    #[arg(long)]
    pub max_jitter_us: Option<f64>,
    /// Largest plausible |acceleration|, m/s².
    #[arg(long, default_value_t = 2000.0)]
    pub max_accel_mps2: f64,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

/// Running tallies of one source.
#[derive(Debug, Default)]
struct Tally {
    received: u64,
    first: Option<(u64, u64)>,
    last: Option<(u64, u64)>,
    lost: u64,
    gaps: u64,
    seq_back: u64,
    t_back: u64,
    future: u64,
    bad_values: u64,
    first_bad: Option<String>,
    // Welford over consecutive spacings, ns.
    n_int: u64,
    mean_int: f64,
    m2_int: f64,
}

impl Tally {
    fn add(&mut self, seq: u64, t: u64, now: u64, bad: Option<String>) {
        self.received += 1;
        if t > now {
            self.future += 1;
        }
        if let Some(b) = bad {
            self.bad_values += 1;
            self.first_bad.get_or_insert(format!("seq {seq}: {b}"));
        }
        if let Some((ls, lt)) = self.last {
            if seq <= ls {
                self.seq_back += 1;
            } else if seq > ls + 1 {
                self.gaps += 1;
                self.lost += seq - ls - 1;
            }
            if t <= lt {
                self.t_back += 1;
            } else if seq == ls + 1 {
                let d = (t - lt) as f64;
                self.n_int += 1;
                let delta = d - self.mean_int;
                self.mean_int += delta / self.n_int as f64;
                self.m2_int += delta * (d - self.mean_int);
            }
        } else {
            self.first = Some((seq, t));
        }
        self.last = Some((seq, t));
    }

    fn rate_hz(&self) -> f64 {
        match (self.first, self.last) {
            (Some((fs, ft)), Some((ls, lt))) if lt > ft && ls > fs => {
                (ls - fs) as f64 / ((lt - ft) as f64 * 1e-9)
            }
            _ => 0.0,
        }
    }

    fn jitter_ns(&self) -> f64 {
        if self.n_int > 1 {
            (self.m2_int / (self.n_int - 1) as f64).sqrt()
        } else {
            0.0
        }
    }
}

fn service_id(name: &str) -> Option<u32> {
    name.rsplit('/').next().and_then(|s| s.parse().ok())
}

impl CheckSourceArgs {
    /// Listens for `--seconds`, prints the report, fails if any check fails.
    ///
    /// # Errors
    /// A failed check (after the report), a bad configuration, or an unknown service.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let Some(kind) = ServiceKind::from_name(&self.service) else {
            bail!(
                "{:?} is not a hubwatch service (see `hubwatch contract`)",
                self.service
            );
        };
        let node = create_node(&cfg.global.prefix, &format!("check-{}", std::process::id()))?;
        let mut fails = 0;
        let mut line = |out: &mut dyn Write, ok: bool, what: &str, detail: String| {
            if !ok {
                fails += 1;
            }
            writeln!(
                out,
                "{:<10} {:<4}  {detail}",
                what,
                if ok { "PASS" } else { "FAIL" }
            )
        };
        writeln!(
            out,
            "check-source {} (prefix {}, {} s)",
            self.service, cfg.global.prefix, self.seconds
        )?;
        // Contract: the service must exist, and open with our type and the set's QoS.
        let deadline = now_ns() + (self.seconds.max(1.0) * 1e9) as u64;
        while !service_exists(&node, &self.service) {
            if now_ns() > deadline || signal::sleep(&node, Duration::from_millis(20)) {
                line(
                    out,
                    false,
                    "contract",
                    "no such service: nothing publishes on it".into(),
                )?;
                bail!("check-source: 1 check failed");
            }
        }
        let qos = qos_of(kind, &cfg);
        let (type_name, size) = mcapfmt::type_of(kind);
        let tally = match self.listen(&node, kind, &qos) {
            Ok(t) => {
                line(
                    out,
                    true,
                    "contract",
                    format!(
                        "{type_name} ({size} bytes), QoS history {} buffer {} {:?}",
                        qos.history, qos.subscriber_buffer, qos.overflow
                    ),
                )?;
                t
            }
            Err(e) => {
                line(out, false, "contract", format!("{e:#}"))?;
                bail!("check-source: contract mismatch");
            }
        };
        let t = &tally;
        line(
            out,
            t.received >= 2,
            "messages",
            format!("{} received", t.received),
        )?;
        let seq_text = match (t.first, t.last) {
            (Some((f, _)), Some((l, _))) => format!("seq {f}..{l}"),
            _ => "no seq".into(),
        };
        line(
            out,
            t.lost == 0 && t.seq_back == 0,
            "seq",
            format!(
                "{seq_text}: {} lost in {} gap(s), {} backwards/repeated",
                t.lost, t.gaps, t.seq_back
            ),
        )?;
        line(
            out,
            t.t_back == 0 && t.future == 0,
            "stamps",
            format!(
                "{} not increasing, {} in the future (CLOCK_MONOTONIC)",
                t.t_back, t.future
            ),
        )?;
        line(
            out,
            t.bad_values == 0,
            "values",
            match &t.first_bad {
                None => "all finite and in range".into(),
                Some(b) => format!("{} bad, first: {b}", t.bad_values),
            },
        )?;
        let rate = t.rate_hz();
        let jitter_us = t.jitter_ns() * 1e-3;
        if kind == ServiceKind::Accel {
            let want = self.rate_hz.unwrap_or(cfg.stream.accel_rate_hz);
            let err = if want > 0.0 {
                (rate - want).abs() / want
            } else {
                1.0
            };
            line(
                out,
                err <= self.rate_tol,
                "rate",
                format!(
                    "{rate:.2} Hz from stamps, expected {want} Hz (error {:.3} %, limit {:.1} %)",
                    err * 100.0,
                    self.rate_tol * 100.0
                ),
            )?;
            let limit_us = self.max_jitter_us.unwrap_or(1e6 / want.max(1e-9));
            line(
                out,
                jitter_us <= limit_us,
                "jitter",
                format!(
                    "spacing σ {jitter_us:.1} µs, mean {:.1} µs (limit σ ≤ {limit_us:.1} µs)",
                    t.mean_int * 1e-3
                ),
            )?;
        } else {
            writeln!(
                out,
                "{:<10} info  {rate:.3} Hz from stamps, spacing σ {jitter_us:.1} µs",
                "rate"
            )?;
        }
        if fails > 0 {
            bail!("check-source: {fails} check(s) failed");
        }
        writeln!(out, "all checks passed")?;
        Ok(())
    }

    fn listen(
        &self,
        node: &IoxNode,
        kind: ServiceKind,
        qos: &crate::contract::Qos,
    ) -> anyhow::Result<Tally> {
        let id = service_id(&self.service);
        let max_a = self.max_accel_mps2;
        match kind {
            ServiceKind::Accel => self.fixed::<AccelSample>(node, qos, |s| {
                if !s.accel_mps2.is_finite() || s.accel_mps2.abs() > max_a {
                    Some(format!("accel_mps2 = {} (limit ±{max_a})", s.accel_mps2))
                } else if Some(s.sensor_id) != id {
                    Some(format!("sensor_id {} on {:?}", s.sensor_id, id))
                } else {
                    None
                }
            }),
            ServiceKind::Tip => self.fixed::<TipEstimate>(node, qos, |e| {
                (!(e.deflection_m.is_finite() && e.sigma_m.is_finite()))
                    .then(|| "non-finite estimate".into())
            }),
            ServiceKind::Bolts => self.fixed::<BoltStatus>(node, qos, |_| None),
            ServiceKind::TruthTip => self.fixed::<TipTruth>(node, qos, |_| None),
            ServiceKind::TruthBolts => self.fixed::<BoltTruth>(node, qos, |_| None),
            ServiceKind::Stats => self.fixed::<ProcessStats>(node, qos, |_| None),
            ServiceKind::Impedance => {
                let sub = SliceSubscriber::<ImpedancePoint, SweepHeader>::open(
                    node,
                    &self.service,
                    qos,
                    false,
                )?;
                self.collect(node, |t| {
                    let mut n = 0;
                    while let Some((h, bad)) = sub.receive_with(|h, pts| {
                        let bad = mcapfmt::check_sweep(h, pts).err().or_else(|| {
                            (Some(h.bolt_id) != id)
                                .then(|| format!("bolt_id {} on {:?}", h.bolt_id, id))
                        });
                        (*h, bad)
                    })? {
                        t.add(h.seq, h.t_acq_ns, now_ns(), bad);
                        n += 1;
                    }
                    Ok(n)
                })
            }
        }
    }

    fn fixed<T>(
        &self,
        node: &IoxNode,
        qos: &crate::contract::Qos,
        check: impl Fn(&T) -> Option<String>,
    ) -> anyhow::Result<Tally>
    where
        T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + Stamped + 'static,
    {
        let sub = Subscriber::<T>::open(node, &self.service, qos, false)?;
        self.collect(node, |t| {
            let mut n = 0;
            while let Some(m) = sub.receive()? {
                t.add(m.seq(), m.t_acq_ns(), now_ns(), check(&m));
                n += 1;
            }
            Ok(n)
        })
    }

    fn collect(
        &self,
        node: &IoxNode,
        mut drain: impl FnMut(&mut Tally) -> anyhow::Result<u64>,
    ) -> anyhow::Result<Tally> {
        let mut t = Tally::default();
        let end = now_ns() + (self.seconds.max(0.0) * 1e9) as u64;
        while now_ns() < end {
            let n = drain(&mut t)?;
            let pause = if n == 0 {
                Duration::from_millis(1)
            } else {
                Duration::ZERO
            };
            if signal::sleep(node, pause) {
                break;
            }
        }
        drain(&mut t)?;
        Ok(t)
    }
}
