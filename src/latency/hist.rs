//! Latency histograms in nanoseconds on hdrhistogram, sized once so recording never allocates.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Largest latency recorded exactly, ns (60 s); longer ones are clamped to it and still counted.
pub const MAX_TRACKED_NS: u64 = 60_000_000_000;

/// A latency histogram, 1 ns … 60 s at 3 significant digits (0.1 % resolution).
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    h: Histogram<u64>,
}

/// Percentiles of a histogram, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Number of records.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// 99.99th percentile.
    pub p9999_ns: u64,
    /// Largest record.
    pub max_ns: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram with all its buckets allocated.
    pub fn new() -> Self {
        // The bounds are constants that hdrhistogram accepts (low ≥ 1, high ≥ 2·low, sigfig ≤ 5),
        // so neither constructor can fail; aborting on the impossible keeps `new` infallible.
        let h = Histogram::new_with_bounds(1, MAX_TRACKED_NS, 3)
            .or_else(|_| Histogram::new(3))
            .unwrap_or_else(|_| std::process::abort());
        LatencyHistogram { h }
    }

    /// Records one latency (clamped to 1 ns … [`MAX_TRACKED_NS`]). No allocation.
    pub fn record(&mut self, ns: u64) {
        self.h.saturating_record(ns.clamp(1, MAX_TRACKED_NS));
    }

    /// Records one latency of a paced stream with coordinated-omission correction: a record
    /// longer than `interval_ns` also adds the samples that would have waited behind it.
    pub fn record_corrected(&mut self, ns: u64, interval_ns: u64) {
        let ns = ns.clamp(1, MAX_TRACKED_NS);
        if self.h.record_correct(ns, interval_ns).is_err() {
            self.h.saturating_record(ns);
        }
    }

    /// A copy with coordinated-omission correction applied after the fact (as
    /// [`LatencyHistogram::record_corrected`] would have, record by record). A loop that must
    /// keep up with a fast stream records plainly and corrects at the end: correcting inline
    /// costs O(latency / interval) per record, which at 50 kHz turns one backlog into a spiral.
    pub fn corrected(&self, interval_ns: u64) -> LatencyHistogram {
        LatencyHistogram {
            h: self.h.clone_correct(interval_ns.max(1)),
        }
    }

    /// Adds every record of `other`.
    pub fn merge(&mut self, other: &LatencyHistogram) {
        // Same bounds on both sides, so `add` cannot fail for range reasons.
        let _ = self.h.add(&other.h);
    }

    /// Forgets every record (keeps the buckets).
    pub fn reset(&mut self) {
        self.h.reset();
    }

    /// Number of records.
    pub fn len(&self) -> u64 {
        self.h.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.h.is_empty()
    }

    /// The value at quantile `q` (0 … 1), ns; 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.h.is_empty() {
            0
        } else {
            self.h.value_at_quantile(q)
        }
    }

    /// p50 … max of the records.
    pub fn percentiles(&self) -> Percentiles {
        if self.h.is_empty() {
            return Percentiles::default();
        }
        Percentiles {
            count: self.h.len(),
            p50_ns: self.h.value_at_quantile(0.50),
            p90_ns: self.h.value_at_quantile(0.90),
            p99_ns: self.h.value_at_quantile(0.99),
            p999_ns: self.h.value_at_quantile(0.999),
            p9999_ns: self.h.value_at_quantile(0.9999),
            max_ns: self.h.max(),
        }
    }
}

/// Formats nanoseconds for people: `850 ns`, `12.3 µs`, `4.56 ms`, `1.20 s`.
pub fn fmt_ns(ns: u64) -> String {
    let v = ns as f64;
    if ns < 1_000 {
        format!("{ns} ns")
    } else if ns < 1_000_000 {
        format!("{:.1} µs", v / 1e3)
    } else if ns < 1_000_000_000 {
        format!("{:.2} ms", v / 1e6)
    } else {
        format!("{:.2} s", v / 1e9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_uniform_ramp_match_the_exact_order_statistics() {
        let mut h = LatencyHistogram::new();
        for v in 1..=100_000u64 {
            h.record(v * 10); // 10 ns … 1 ms
        }
        let p = h.percentiles();
        assert_eq!(p.count, 100_000);
        // 3 significant digits: each value is within 0.1 % of the exact quantile.
        let close = |got: u64, want: f64| ((got as f64 - want) / want).abs() < 1e-3;
        assert!(close(p.p50_ns, 500_000.0), "{p:?}");
        assert!(close(p.p99_ns, 990_000.0), "{p:?}");
        assert!(close(p.p999_ns, 999_000.0), "{p:?}");
        assert!(close(p.max_ns, 1_000_000.0), "{p:?}");
    }

    #[test]
    fn coordinated_omission_correction_adds_the_hidden_waiters() {
        // One 10 ms stall in a 1 kHz stream hides 9 samples that would have waited 9, 8, … 1 ms.
        let mut h = LatencyHistogram::new();
        h.record_corrected(10_000_000, 1_000_000);
        assert_eq!(h.len(), 10);
        assert!(h.quantile_ns(0.0) <= 1_001_000);
    }

    #[test]
    fn out_of_range_values_are_clamped_not_lost() {
        let mut h = LatencyHistogram::new();
        h.record(0);
        h.record(u64::MAX);
        assert_eq!(h.len(), 2);
        assert!(h.percentiles().max_ns >= MAX_TRACKED_NS);
    }

    #[test]
    fn human_format() {
        assert_eq!(fmt_ns(850), "850 ns");
        assert_eq!(fmt_ns(12_345), "12.3 µs");
        assert_eq!(fmt_ns(4_560_000), "4.56 ms");
    }
}
