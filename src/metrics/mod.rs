//! `--metrics ADDR` for `hubwatch up` and `hubwatch top`: Prometheus / OpenMetrics text over
//! HTTP, encoded by `prometheus-client` from a snapshot the view refreshes (twice a second):
//! per process the received / published / dropped / invalid / restarts counters, the latency
//! quantiles of its last heartbeat window and its CPU share; per bolt the status, torque and
//! age of the last status; the tip's window peak and RMS and the acquisition → estimate
//! quantiles since start. After `up` stops, the snapshot holds the summary's own numbers.
//!
//! Floor: beside `dashboard` (above `supervise`, below `cli`). The server is a plain
//! `std::net` loop on a thread of its own: one short GET at a time, bounded reads.

pub mod server;

use std::sync::{Arc, Mutex};

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric};
use prometheus_client::metrics::counter::ConstCounter;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::registry::Registry;

use crate::dashboard::model::{BoltRow, Light, ProcRow, TipPane};
use crate::supervise::view::Summary;

/// One process's numbers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProcMetrics {
    /// Its name.
    pub name: String,
    /// Totals over all its runs.
    pub received: u64,
    /// Published.
    pub published: u64,
    /// Dropped (seq gaps).
    pub dropped: u64,
    /// Rejected as invalid.
    pub invalid: u64,
    /// Restarts by the launcher.
    pub restarts: u64,
    /// Latency p50 / p99 of the last heartbeat window, s (what it measures: `kind`).
    pub latency_s: Option<(f64, f64)>,
    /// What the latency measures (`acq→est`, `pace late`, …).
    pub kind: String,
    /// Share of one core, %.
    pub cpu_pct: Option<f64>,
}

/// One bolt's numbers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoltMetrics {
    /// Bolt id.
    pub id: u32,
    /// The wire code (`bolt_status`: 0 unknown / no data, 1 green, 2 yellow, 3 red,
    /// 4 invalid), or -1 when the last status is stale.
    pub status: i64,
    /// Torque estimate, ft·lbf (NaN without data).
    pub torque_ftlb: f64,
    /// Age of the last status, s (NaN without data).
    pub age_s: f64,
}

/// Everything one scrape reports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Snapshot {
    /// Processes.
    pub procs: Vec<ProcMetrics>,
    /// Bolts.
    pub bolts: Vec<BoltMetrics>,
    /// Tip window peak and RMS, m.
    pub tip_window_m: (f64, f64),
    /// Tip estimates received.
    pub tip_estimates: u64,
    /// Acquisition → estimate p50 / p99 since start, s.
    pub tip_latency_s: (f64, f64),
}

/// A bolt light as a number: the wire code, -1 for stale.
pub fn status_code(l: Light) -> i64 {
    use crate::contract::bolt_status as b;
    i64::from(match l {
        Light::Green => b::GREEN,
        Light::Yellow => b::YELLOW,
        Light::Red => b::RED,
        Light::Invalid => b::INVALID,
        Light::NoData => b::UNKNOWN,
        Light::Stale => return -1,
    })
}

/// The number of a status name as the summary writes it (`green`, `stale`, `no data`, …).
pub fn status_code_of_name(name: &str) -> i64 {
    match name {
        "stale" => -1,
        _ => crate::contract::bolt_status::TABLE
            .iter()
            .find(|(_, n, _)| *n == name)
            .map_or(0, |(c, _, _)| i64::from(*c)),
    }
}

impl Snapshot {
    /// From the dashboard's panes (live numbers).
    pub fn from_panes(procs: &[ProcRow], bolts: &[BoltRow], tip: &TipPane) -> Self {
        Snapshot {
            procs: procs
                .iter()
                .map(|p| ProcMetrics {
                    name: p.name.clone(),
                    received: p.received,
                    published: p.published,
                    dropped: p.drops,
                    invalid: p.invalid,
                    restarts: p.restarts,
                    latency_s: p
                        .p50_ns
                        .zip(p.p99_ns)
                        .map(|(a, b)| (a as f64 * 1e-9, b as f64 * 1e-9)),
                    kind: p.lat_kind.to_string(),
                    cpu_pct: p.cpu_pct,
                })
                .collect(),
            bolts: bolts
                .iter()
                .map(|b| BoltMetrics {
                    id: b.id,
                    status: status_code(b.light),
                    torque_ftlb: b.torque.0,
                    age_s: b.age_s.unwrap_or(f64::NAN),
                })
                .collect(),
            tip_window_m: (tip.peak_mm * 1e-3, tip.rms_mm * 1e-3),
            tip_estimates: tip.estimates,
            tip_latency_s: (tip.lat_p50_ns as f64 * 1e-9, tip.lat_p99_ns as f64 * 1e-9),
        }
    }

    /// The final numbers: the summary's counters, statuses and torques over the live ones.
    pub fn apply_summary(&mut self, s: &Summary) {
        for p in &s.processes {
            let m = match self.procs.iter_mut().find(|m| m.name == p.name) {
                Some(m) => m,
                None => {
                    self.procs.push(ProcMetrics {
                        name: p.name.clone(),
                        ..Default::default()
                    });
                    self.procs.last_mut().expect("just pushed")
                }
            };
            (m.received, m.published, m.dropped, m.invalid, m.restarts) =
                (p.received, p.published, p.dropped, p.invalid, p.restarts);
            m.cpu_pct = None;
        }
        for b in &s.bolts {
            if let Some(m) = self.bolts.iter_mut().find(|m| m.id == b.bolt_id) {
                m.torque_ftlb = b.torque_ftlb;
                m.status = status_code_of_name(b.status);
            }
        }
        self.tip_estimates = s.tip_estimates;
        self.tip_latency_s = (
            s.tip_latency.p50_ns as f64 * 1e-9,
            s.tip_latency.p99_ns as f64 * 1e-9,
        );
    }
}

/// The snapshot a scrape encodes, shared between the view and the server.
#[derive(Debug, Clone, Default)]
pub struct Shared(Arc<Mutex<Snapshot>>);

impl Shared {
    /// Replaces the snapshot.
    pub fn set(&self, s: Snapshot) {
        if let Ok(mut g) = self.0.lock() {
            *g = s;
        }
    }

    /// Changes the snapshot in place.
    pub fn update(&self, f: impl FnOnce(&mut Snapshot)) {
        if let Ok(mut g) = self.0.lock() {
            f(&mut g);
        }
    }

    /// The registry whose only collector reads this snapshot.
    pub fn registry(&self) -> Registry {
        let mut r = Registry::with_prefix("hubwatch");
        r.register_collector(Box::new(self.clone()));
        r
    }

    /// The OpenMetrics text of the snapshot.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = prometheus_client::encoding::text::encode(&mut s, &self.registry());
        s
    }
}

type Labels = Vec<(String, String)>;

fn family<M: EncodeMetric>(
    e: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    items: Vec<(Labels, M)>,
) -> Result<(), std::fmt::Error> {
    let Some(first) = items.first() else {
        return Ok(());
    };
    let mut d = e.encode_descriptor(name, help, None, first.1.metric_type())?;
    for (labels, m) in &items {
        m.encode(d.encode_family(labels)?)?;
    }
    Ok(())
}

fn lab(k: &str, v: impl ToString) -> Labels {
    vec![(k.to_string(), v.to_string())]
}

impl Collector for Shared {
    fn encode(&self, mut e: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let s = self.0.lock().map(|g| g.clone()).unwrap_or_default();
        let per = |f: fn(&ProcMetrics) -> u64| -> Vec<(Labels, ConstCounter<u64>)> {
            s.procs
                .iter()
                .map(|p| (lab("process", &p.name), ConstCounter::new(f(p))))
                .collect()
        };
        family(
            &mut e,
            "process_received",
            "Messages received, over all runs",
            per(|p| p.received),
        )?;
        family(
            &mut e,
            "process_published",
            "Messages published, over all runs",
            per(|p| p.published),
        )?;
        family(
            &mut e,
            "process_dropped",
            "Messages lost (seq gaps), over all runs",
            per(|p| p.dropped),
        )?;
        family(
            &mut e,
            "process_invalid",
            "Messages rejected as invalid, over all runs",
            per(|p| p.invalid),
        )?;
        family(
            &mut e,
            "process_restarts",
            "Restarts by the launcher",
            per(|p| p.restarts),
        )?;
        let mut q = Vec::new();
        for p in &s.procs {
            if let Some((p50, p99)) = p.latency_s {
                for (qv, v) in [("0.5", p50), ("0.99", p99)] {
                    let l = vec![
                        ("process".to_string(), p.name.clone()),
                        ("measures".to_string(), p.kind.clone()),
                        ("quantile".to_string(), qv.to_string()),
                    ];
                    q.push((l, ConstGauge::new(v)));
                }
            }
        }
        family(
            &mut e,
            "process_latency_seconds",
            "Latency quantiles of the last 0.1 s heartbeat window (label measures says what)",
            q,
        )?;
        let cpu = s
            .procs
            .iter()
            .filter_map(|p| {
                p.cpu_pct
                    .map(|c| (lab("process", &p.name), ConstGauge::new(c)))
            })
            .collect();
        family(
            &mut e,
            "process_cpu_percent",
            "Share of one core over the last second, %",
            cpu,
        )?;
        let bolts = |f: fn(&BoltMetrics) -> f64| -> Vec<(Labels, ConstGauge<f64>)> {
            s.bolts
                .iter()
                .map(|b| (lab("bolt", b.id), ConstGauge::new(f(b))))
                .collect()
        };
        family(
            &mut e,
            "bolt_status",
            "Wire status code: 0 unknown/no data, 1 green, 2 yellow, 3 red, 4 invalid; -1 stale",
            bolts(|b| b.status as f64),
        )?;
        family(
            &mut e,
            "bolt_torque_ftlb",
            "Torque estimate, ft-lbf",
            bolts(|b| b.torque_ftlb),
        )?;
        family(
            &mut e,
            "bolt_status_age_seconds",
            "Age of the last status, s",
            bolts(|b| b.age_s),
        )?;
        let none = Labels::new;
        family(
            &mut e,
            "tip_window_peak_meters",
            "Peak |deflection| over the dashboard window",
            vec![(none(), ConstGauge::new(s.tip_window_m.0))],
        )?;
        family(
            &mut e,
            "tip_window_rms_meters",
            "RMS deflection over the dashboard window",
            vec![(none(), ConstGauge::new(s.tip_window_m.1))],
        )?;
        family(
            &mut e,
            "tip_estimates",
            "Tip estimates received",
            vec![(none(), ConstCounter::new(s.tip_estimates))],
        )?;
        let lat = vec![
            (lab("quantile", "0.5"), ConstGauge::new(s.tip_latency_s.0)),
            (lab("quantile", "0.99"), ConstGauge::new(s.tip_latency_s.1)),
        ];
        family(
            &mut e,
            "tip_latency_seconds",
            "Acquisition to estimate latency since start",
            lat,
        )
    }
}

/// How often the live snapshot is refreshed, ns.
const REFRESH_NS: u64 = 500_000_000;

/// A launcher view that also refreshes the metrics snapshot, around any other view.
pub struct Metered<'a> {
    inner: &'a mut dyn crate::supervise::live::Live,
    shared: Shared,
    setup: crate::dashboard::Setup,
    next_ns: u64,
}

impl<'a> Metered<'a> {
    /// Wraps `inner`; the snapshot goes to `shared`.
    pub fn new(
        inner: &'a mut dyn crate::supervise::live::Live,
        shared: Shared,
        setup: crate::dashboard::Setup,
    ) -> Self {
        Metered {
            inner,
            shared,
            setup,
            next_ns: 0,
        }
    }
}

impl crate::supervise::live::Live for Metered<'_> {
    fn line(
        &mut self,
        l: &crate::supervise::logs::LogLine,
        out: &mut dyn std::io::Write,
    ) -> anyhow::Result<()> {
        self.inner.line(l, out)
    }

    fn tick(
        &mut self,
        t: &crate::supervise::live::Tick<'_>,
        out: &mut dyn std::io::Write,
    ) -> anyhow::Result<crate::supervise::live::Control> {
        use crate::dashboard::model;
        if t.now_ns >= self.next_ns {
            self.next_ns = t.now_ns + REFRESH_NS;
            let procs = model::rows_from_launcher(t.procs, t.mon, t.cpu, t.now_ns);
            let bolts = model::bolt_rows(t.mon, &self.setup.bolt_ids, t.now_ns);
            let tip = model::tip_pane(t.mon, crate::dashboard::TIP_WINDOW_S, t.now_ns);
            self.shared.set(Snapshot::from_panes(&procs, &bolts, &tip));
        }
        self.inner.tick(t, out)
    }

    fn finish(&mut self) {
        self.inner.finish();
    }
}
