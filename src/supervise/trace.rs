//! The recent tip signal for the live views: estimates (and the simulator's truth, when it
//! publishes it) gathered into 10 ms buckets in a ring of fixed size, each bucket keeping the
//! last value, its peak and sum of squares, so a window's peak and RMS are exact over every
//! estimate while the chart draws one point per bucket. Nothing allocates after start.

/// Width of one bucket, ns.
pub const BUCKET_NS: u64 = 10_000_000;

/// Buckets kept: 30 s.
pub const BUCKETS: usize = 3000;

/// One 10 ms bucket of tip estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bucket {
    /// Start of the bucket (acquisition time), CLOCK_MONOTONIC ns.
    pub t_ns: u64,
    /// The last estimate in the bucket, m.
    pub est_m: f64,
    /// The last truth matched in the bucket, m (NaN when none was).
    pub truth_m: f64,
    /// The last estimate's σ, m.
    pub sigma_m: f64,
    /// Largest |estimate| in the bucket, m.
    pub peak_m: f64,
    /// Sum of the squared estimates, m².
    pub sum_sq: f64,
    /// Estimates in the bucket.
    pub n: u64,
}

/// Peak and RMS of the estimates over a window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WindowStats {
    /// Largest |estimate|, m.
    pub peak_m: f64,
    /// Root mean square of the estimates, m.
    pub rms_m: f64,
    /// Estimates in the window.
    pub n: u64,
}

/// The ring of buckets.
#[derive(Debug, Clone)]
pub struct TipTrace {
    ring: Vec<Bucket>,
    /// Index of the newest bucket, valid when `len > 0`.
    head: usize,
    len: usize,
}

impl Default for TipTrace {
    fn default() -> Self {
        Self::new()
    }
}

impl TipTrace {
    /// An empty trace with its ring allocated.
    pub fn new() -> Self {
        let empty = Bucket {
            t_ns: 0,
            est_m: f64::NAN,
            truth_m: f64::NAN,
            sigma_m: f64::NAN,
            peak_m: 0.0,
            sum_sq: 0.0,
            n: 0,
        };
        TipTrace {
            ring: vec![empty; BUCKETS],
            head: 0,
            len: 0,
        }
    }

    /// Adds one estimate acquired at `t_ns` (with its matched truth, NaN when none). Out of
    /// order estimates older than the newest bucket go into the newest bucket. Non-finite
    /// estimates are left out.
    pub fn push(&mut self, t_ns: u64, est_m: f64, truth_m: f64, sigma_m: f64) {
        if !est_m.is_finite() {
            return;
        }
        let start = t_ns - t_ns % BUCKET_NS;
        if self.len == 0 || start > self.ring[self.head].t_ns {
            self.head = (self.head + 1) % BUCKETS;
            self.len = (self.len + 1).min(BUCKETS);
            let b = &mut self.ring[self.head];
            *b = Bucket {
                t_ns: start,
                truth_m: f64::NAN,
                peak_m: 0.0,
                sum_sq: 0.0,
                n: 0,
                ..*b
            };
        }
        let b = &mut self.ring[self.head];
        b.est_m = est_m;
        b.sigma_m = sigma_m;
        if truth_m.is_finite() {
            b.truth_m = truth_m;
        }
        b.peak_m = b.peak_m.max(est_m.abs());
        b.sum_sq += est_m * est_m;
        b.n += 1;
    }

    /// The buckets that start at or after `since_ns`, oldest first.
    pub fn since(&self, since_ns: u64) -> impl Iterator<Item = &Bucket> + '_ {
        (0..self.len)
            .rev()
            .map(move |k| &self.ring[(self.head + BUCKETS - k) % BUCKETS])
            .filter(move |b| b.t_ns >= since_ns)
    }

    /// The newest bucket.
    pub fn last(&self) -> Option<&Bucket> {
        (self.len > 0).then(|| &self.ring[self.head])
    }

    /// Peak and RMS of every estimate in the buckets since `since_ns`.
    pub fn window(&self, since_ns: u64) -> WindowStats {
        let (mut peak, mut sum, mut n) = (0.0f64, 0.0, 0u64);
        for b in self.since(since_ns) {
            peak = peak.max(b.peak_m);
            sum += b.sum_sq;
            n += b.n;
        }
        WindowStats {
            peak_m: peak,
            rms_m: if n > 0 { (sum / n as f64).sqrt() } else { 0.0 },
            n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine of amplitude A sampled at 1 kHz over whole periods: peak A, RMS A/√2 (exact
    /// closed forms), computed over every sample although the ring keeps 10 ms buckets.
    #[test]
    fn window_peak_and_rms_of_a_sine_match_the_closed_forms() {
        let mut t = TipTrace::new();
        let (a, f) = (0.004, 5.0);
        for k in 0..2000u64 {
            let ts = k as f64 * 1e-3;
            let x = a * (2.0 * std::f64::consts::PI * f * ts + 0.3).sin();
            t.push(k * 1_000_000, x, f64::NAN, 1e-5);
        }
        let w = t.window(0);
        assert_eq!(w.n, 2000);
        assert!((w.peak_m - a).abs() < a * 1e-3, "{}", w.peak_m);
        assert!((w.rms_m - a / 2f64.sqrt()).abs() < a * 1e-9, "{}", w.rms_m);
        assert_eq!(t.since(0).count(), 200);
        // The last second only: 100 buckets.
        assert_eq!(t.since(1_000_000_000).count(), 100);
    }

    #[test]
    fn the_ring_keeps_the_newest_buckets_and_skips_bad_values() {
        let mut t = TipTrace::new();
        for k in 0..(BUCKETS as u64 + 10) {
            t.push(
                k * BUCKET_NS,
                k as f64,
                if k % 2 == 0 { 1.0 } else { f64::NAN },
                0.0,
            );
        }
        t.push(5, f64::NAN, 0.0, 0.0);
        let first = t.since(0).next().unwrap();
        assert_eq!(first.t_ns, 10 * BUCKET_NS);
        assert_eq!(t.since(0).count(), BUCKETS);
        let last = t.last().unwrap();
        assert_eq!(last.est_m, (BUCKETS + 9) as f64);
        assert!(last.truth_m.is_nan());
    }
}
