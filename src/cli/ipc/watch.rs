//! `hubwatch echo` and `hubwatch hz`: typed views of any contract service. Rates come from the
//! messages' own `seq` and `t_acq_ns` stamps, not from arrival times, so a tool that wakes late
//! does not misreport the publisher.

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

use clap::Args;
use serde::Serialize;
use serde_json::Value;

use super::{SetArgs, TOOL_WAIT, attach_retry, attach_slices_retry, tool_node};
use crate::contract::*;
use crate::latency::hist::fmt_ns;
use crate::latency::{LatencyHistogram, Percentiles, now_ns};
use crate::transport::run::{Activity, Exit, Wake};
use crate::transport::{Inputs, IoxNode, run_loop};

/// `hubwatch echo`
#[derive(Debug, Args)]
pub struct EchoArgs {
    /// Service name, e.g. hubwatch/accel/0, hubwatch/tip, hubwatch/impedance/4, hubwatch/stats.
    pub service: String,
    /// Stop after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
    /// One JSON object per line (sweeps include every point).
    #[arg(long)]
    pub json: bool,
    /// Give up after this many seconds (waiting for the service included).
    #[arg(long, default_value_t = 3600.0)]
    pub timeout_s: f64,
    #[command(flatten)]
    set: SetArgs,
}

/// `hubwatch hz`
#[derive(Debug, Args)]
pub struct HzArgs {
    /// Service name, e.g. hubwatch/accel/0.
    pub service: String,
    /// Measure for this long, s (default: until Ctrl-C), printing a line per second.
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Print the final report as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    set: SetArgs,
}

fn kind(name: &str) -> anyhow::Result<ServiceKind> {
    ServiceKind::from_name(name).ok_or_else(|| {
        anyhow::anyhow!(
            "`{name}` is not a hubwatch service (hubwatch/accel/<id>, hubwatch/impedance/<id>, \
             hubwatch/tip, hubwatch/bolts, hubwatch/truth/tip, hubwatch/truth/bolts, hubwatch/stats)"
        )
    })
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s.clamp(0.0, 1e9))
}

/// Renders a message as JSON, showing `ProcessStats::name` as text and hiding `_reserved`.
fn to_value<T: Serialize>(m: &T) -> Value {
    let mut v = serde_json::to_value(m).unwrap_or(Value::Null);
    if let Value::Object(map) = &mut v {
        map.remove("_reserved");
        if let Some(Value::Array(bytes)) = map.get("name") {
            let b: Vec<u8> = bytes
                .iter()
                .filter_map(|x| x.as_u64())
                .map(|x| x as u8)
                .collect();
            let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
            let text = String::from_utf8_lossy(&b[..end]).into_owned();
            map.insert("name".into(), Value::String(text));
        }
    }
    v
}

fn text_line(v: &Value) -> String {
    match v {
        Value::Object(map) => map
            .iter()
            .map(|(k, x)| format!("{k}={x}"))
            .collect::<Vec<_>>()
            .join(" "),
        other => other.to_string(),
    }
}

impl EchoArgs {
    /// Prints messages as they arrive.
    ///
    /// # Errors
    /// Not a contract service, a bad configuration, transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let k = kind(&self.service)?;
        let cfg = self.set.load()?;
        let node = tool_node(&cfg, "echo")?;
        match k {
            ServiceKind::Accel => self.fixed::<AccelSample>(&node, out),
            ServiceKind::Tip => self.fixed::<TipEstimate>(&node, out),
            ServiceKind::Bolts => self.fixed::<BoltStatus>(&node, out),
            ServiceKind::TruthTip => self.fixed::<TipTruth>(&node, out),
            ServiceKind::TruthBolts => self.fixed::<BoltTruth>(&node, out),
            ServiceKind::Stats => self.fixed::<ProcessStats>(&node, out),
            ServiceKind::Impedance => self.sweeps(&node, out),
        }
    }

    fn fixed<T>(&self, node: &IoxNode, out: &mut dyn Write) -> anyhow::Result<()>
    where
        T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + Serialize + 'static,
    {
        let deadline = now_ns() + secs(self.timeout_s).as_nanos() as u64;
        let sub = attach_retry::<T>(node, &self.service, secs(self.timeout_s))?;
        let inputs = Inputs::new().with(&sub);
        let mut n = 0u64;
        let limit = self.count.unwrap_or(u64::MAX);
        run_loop(
            node,
            TOOL_WAIT,
            &inputs,
            Duration::from_millis(100),
            |wake| {
                if wake == Wake::Tick {
                    return Ok(if now_ns() > deadline {
                        Activity::Stop
                    } else {
                        Activity::Idle
                    });
                }
                let mut a = Activity::Idle;
                while n < limit {
                    let Some(m) = sub.receive()? else { break };
                    let v = to_value(&m);
                    let line = if self.json {
                        v.to_string()
                    } else {
                        text_line(&v)
                    };
                    writeln!(out, "{line}")?;
                    n += 1;
                    a = Activity::Busy;
                }
                Ok::<_, anyhow::Error>(if n >= limit { Activity::Stop } else { a })
            },
        )?;
        out.flush()?;
        Ok(())
    }

    fn sweeps(&self, node: &IoxNode, out: &mut dyn Write) -> anyhow::Result<()> {
        let deadline = now_ns() + secs(self.timeout_s).as_nanos() as u64;
        let sub = attach_slices_retry(node, &self.service, secs(self.timeout_s))?;
        let inputs = Inputs::new().with_slices(&sub);
        let mut n = 0u64;
        let limit = self.count.unwrap_or(u64::MAX);
        run_loop(
            node,
            TOOL_WAIT,
            &inputs,
            Duration::from_millis(100),
            |wake| {
                if wake == Wake::Tick {
                    return Ok(if now_ns() > deadline {
                        Activity::Stop
                    } else {
                        Activity::Idle
                    });
                }
                let mut a = Activity::Idle;
                while n < limit {
                    let line = sub.receive_with(|h, pts| {
                        let mut v = to_value(h);
                        if let Value::Object(map) = &mut v {
                            map.insert("points_received".into(), Value::from(pts.len()));
                            if self.json {
                                map.insert(
                                    "points".into(),
                                    serde_json::to_value(pts).unwrap_or(Value::Null),
                                );
                                return v.to_string();
                            }
                        }
                        let span = match (pts.first(), pts.last()) {
                            (Some(a), Some(b)) => format!(" freq_hz={}..{}", a.freq_hz, b.freq_hz),
                            _ => String::new(),
                        };
                        format!("{}{span}", text_line(&v))
                    })?;
                    let Some(line) = line else { break };
                    writeln!(out, "{line}")?;
                    n += 1;
                    a = Activity::Busy;
                }
                Ok::<_, anyhow::Error>(if n >= limit { Activity::Stop } else { a })
            },
        )?;
        out.flush()?;
        Ok(())
    }
}

/// Rate, loss and latency of one source on a service, from its own stamps.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SourceStats {
    /// The source (sensor id, bolt id or pid).
    pub source: u64,
    /// Messages received.
    pub received: u64,
    /// Rate from stamps: (last seq − first seq) / (last t_acq − first t_acq), Hz.
    pub rate_hz: f64,
    /// Messages lost: missing `seq` values.
    pub lost: u64,
    /// Gaps (runs of missing `seq`).
    pub gaps: u64,
    /// Messages whose `seq` went backwards or repeated (a restarted publisher, or a bad one).
    pub seq_backwards: u64,
    /// Standard deviation of the spacing of consecutive `t_acq_ns`, ns (pacing jitter).
    pub interval_std_ns: f64,
    /// Acquisition → receipt latency.
    pub latency: Percentiles,
    #[serde(skip)]
    first: Option<(u64, u64)>,
    #[serde(skip)]
    last: Option<(u64, u64)>,
    #[serde(skip)]
    intervals: (u64, f64, f64),
    #[serde(skip)]
    hist: LatencyHistogram,
}

impl SourceStats {
    fn add(&mut self, seq: u64, t_acq: u64, now: u64) {
        self.received += 1;
        self.hist.record(now.saturating_sub(t_acq));
        if let Some((ls, lt)) = self.last {
            if seq > ls {
                if seq > ls + 1 {
                    self.gaps += 1;
                    self.lost += seq - ls - 1;
                } else if t_acq >= lt {
                    // Welford on the spacing of consecutive samples only.
                    let d = (t_acq - lt) as f64;
                    let (n, mean, m2) = &mut self.intervals;
                    *n += 1;
                    let delta = d - *mean;
                    *mean += delta / *n as f64;
                    *m2 += delta * (d - *mean);
                }
            } else {
                self.seq_backwards += 1;
                self.first = Some((seq, t_acq));
            }
        } else {
            self.first = Some((seq, t_acq));
        }
        self.last = Some((seq, t_acq));
    }

    fn finish(&mut self) {
        if let (Some((fs, ft)), Some((ls, lt))) = (self.first, self.last)
            && lt > ft
        {
            self.rate_hz = (ls - fs) as f64 / ((lt - ft) as f64 * 1e-9);
        }
        let (n, _, m2) = self.intervals;
        self.interval_std_ns = if n > 1 {
            (m2 / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        self.latency = self.hist.percentiles();
    }
}

/// The `hz` report of one service.
#[derive(Debug, Clone, Default, Serialize)]
pub struct HzReport {
    /// Service name.
    pub service: String,
    /// Seconds measured.
    pub seconds: f64,
    /// One entry per source.
    pub sources: Vec<SourceStats>,
}

impl HzArgs {
    /// Measures the service until `--seconds` pass or Ctrl-C.
    ///
    /// # Errors
    /// Not a contract service, a bad configuration, transport failures.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let k = kind(&self.service)?;
        let cfg = self.set.load()?;
        let node = tool_node(&cfg, "hz")?;
        let report = match k {
            ServiceKind::Accel => self.fixed::<AccelSample>(&node, out)?,
            ServiceKind::Tip => self.fixed::<TipEstimate>(&node, out)?,
            ServiceKind::Bolts => self.fixed::<BoltStatus>(&node, out)?,
            ServiceKind::TruthTip => self.fixed::<TipTruth>(&node, out)?,
            ServiceKind::TruthBolts => self.fixed::<BoltTruth>(&node, out)?,
            ServiceKind::Stats => self.fixed::<ProcessStats>(&node, out)?,
            ServiceKind::Impedance => self.sweeps(&node, out)?,
        };
        if self.json {
            writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
        } else {
            writeln!(out, "final:")?;
            print_report(&report, out)?;
        }
        Ok(())
    }

    fn measure(
        &self,
        node: &IoxNode,
        inputs: &Inputs<'_>,
        out: &mut dyn Write,
        mut drain: impl FnMut(&mut BTreeMap<u64, SourceStats>) -> anyhow::Result<bool>,
    ) -> anyhow::Result<HzReport> {
        let t0 = now_ns();
        let end = self.seconds.map(|s| t0 + secs(s).as_nanos() as u64);
        let mut by_source: BTreeMap<u64, SourceStats> = BTreeMap::new();
        let mut next_print = t0 + 1_000_000_000;
        let exit = run_loop(
            node,
            TOOL_WAIT,
            inputs,
            Duration::from_millis(100),
            |wake| {
                if wake == Wake::Data {
                    return Ok(if drain(&mut by_source)? {
                        Activity::Busy
                    } else {
                        Activity::Idle
                    });
                }
                let now = now_ns();
                if now >= next_print && !self.json {
                    next_print += 1_000_000_000;
                    let mut snapshot = HzReport {
                        service: self.service.clone(),
                        seconds: (now - t0) as f64 * 1e-9,
                        sources: by_source.values().cloned().collect(),
                    };
                    snapshot.sources.iter_mut().for_each(SourceStats::finish);
                    print_report(&snapshot, out)?;
                }
                Ok::<_, anyhow::Error>(if end.is_some_and(|e| now >= e) {
                    Activity::Stop
                } else {
                    Activity::Idle
                })
            },
        )?;
        let _ = exit == Exit::Terminated;
        let mut report = HzReport {
            service: self.service.clone(),
            seconds: (now_ns() - t0) as f64 * 1e-9,
            sources: by_source.into_values().collect(),
        };
        report.sources.iter_mut().for_each(SourceStats::finish);
        Ok(report)
    }

    fn fixed<T>(&self, node: &IoxNode, out: &mut dyn Write) -> anyhow::Result<HzReport>
    where
        T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + Stamped + 'static,
    {
        let wait = self.seconds.map_or(3600.0, |s| s.max(1.0));
        let sub = attach_retry::<T>(node, &self.service, secs(wait))?;
        let inputs = Inputs::new().with(&sub);
        self.measure(node, &inputs, out, |by| {
            let mut any = false;
            while let Some(m) = sub.receive()? {
                let now = now_ns();
                let s = by.entry(m.source_key()).or_insert_with(|| SourceStats {
                    source: m.source_key(),
                    ..Default::default()
                });
                s.add(m.seq(), m.t_acq_ns(), now);
                any = true;
            }
            Ok(any)
        })
    }

    fn sweeps(&self, node: &IoxNode, out: &mut dyn Write) -> anyhow::Result<HzReport> {
        let wait = self.seconds.map_or(3600.0, |s| s.max(1.0));
        let sub = attach_slices_retry(node, &self.service, secs(wait))?;
        let inputs = Inputs::new().with_slices(&sub);
        self.measure(node, &inputs, out, |by| {
            let mut any = false;
            while let Some(h) = sub.receive_with(|h, _| *h)? {
                let now = now_ns();
                let s = by.entry(h.source_key()).or_insert_with(|| SourceStats {
                    source: h.source_key(),
                    ..Default::default()
                });
                s.add(h.seq, h.t_acq_ns, now);
                any = true;
            }
            Ok(any)
        })
    }
}

fn print_report(r: &HzReport, out: &mut dyn Write) -> anyhow::Result<()> {
    if r.sources.is_empty() {
        writeln!(out, "{}: no messages in {:.1} s", r.service, r.seconds)?;
    }
    for s in &r.sources {
        writeln!(
            out,
            "{} [source {}]: {:.1} Hz from stamps, {} received, {} lost in {} gaps, {} backwards; \
             jitter σ {}; latency p50 {} p99 {} p99.9 {} max {}",
            r.service,
            s.source,
            s.rate_hz,
            s.received,
            s.lost,
            s.gaps,
            s.seq_backwards,
            fmt_ns(s.interval_std_ns as u64),
            fmt_ns(s.latency.p50_ns),
            fmt_ns(s.latency.p99_ns),
            fmt_ns(s.latency.p999_ns),
            fmt_ns(s.latency.max_ns),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_and_loss_come_from_stamps() {
        let mut s = SourceStats::default();
        // 10 kHz stamps; seq 5 and 6 lost; receipt times irregular (must not matter).
        for seq in (0..20u64).filter(|q| *q != 5 && *q != 6) {
            s.add(seq, 1_000_000 + seq * 100_000, 5_000_000 + seq * 37);
        }
        s.finish();
        assert!((s.rate_hz - 10_000.0).abs() < 1e-6, "{}", s.rate_hz);
        assert_eq!((s.lost, s.gaps, s.received), (2, 1, 18));
        assert!(s.interval_std_ns.abs() < 1e-9);
    }

    #[test]
    fn backwards_seq_is_counted_and_restarts_the_rate_base() {
        let mut s = SourceStats::default();
        for seq in 0..5u64 {
            s.add(seq, seq * 1_000, seq * 1_000);
        }
        s.add(0, 10_000, 10_000); // a restarted publisher
        s.add(1, 11_000, 11_000);
        s.finish();
        assert_eq!(s.seq_backwards, 1);
        assert!((s.rate_hz - 1e6).abs() < 1e-3);
    }
}
