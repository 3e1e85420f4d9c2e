//! The raw ring: the last seconds of `AccelSample`s exactly as received, for the gateway's
//! `raw/accel/<sensor>` queryable. Sized once at start; a push overwrites the oldest sample and
//! never allocates. Only a query (off the sample path, on request) copies out.

use crate::contract::AccelSample;

/// A fixed-capacity ring of samples.
pub struct RawRing {
    buf: Vec<AccelSample>,
    /// Index the next push writes.
    next: usize,
    /// Samples held (≤ capacity).
    len: usize,
}

impl RawRing {
    /// A ring for `seconds` at `rate_hz` (at least one sample).
    pub fn new(seconds: f64, rate_hz: f64) -> Self {
        let cap = (seconds * rate_hz).ceil().max(1.0) as usize;
        RawRing {
            buf: vec![AccelSample::default(); cap],
            next: 0,
            len: 0,
        }
    }

    /// Samples it can hold.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Samples held now.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one sample, overwriting the oldest when full. No allocation.
    pub fn push(&mut self, s: AccelSample) {
        let cap = self.buf.len();
        self.buf[self.next] = s;
        self.next = (self.next + 1) % cap;
        self.len = (self.len + 1).min(cap);
    }

    /// The held samples, oldest first.
    fn iter(&self) -> impl Iterator<Item = &AccelSample> {
        let cap = self.buf.len();
        let start = (self.next + cap - self.len) % cap;
        (0..self.len).map(move |i| &self.buf[(start + i) % cap])
    }

    /// The samples of the last `seconds` (by their own `t_acq_ns`, counted back from the newest),
    /// oldest first.
    pub fn last_seconds(&self, seconds: f64) -> Vec<AccelSample> {
        let Some(newest) = self.iter().last().map(|s| s.t_acq_ns) else {
            return Vec::new();
        };
        let span = (seconds.max(0.0) * 1e9) as u64;
        let from = newest.saturating_sub(span);
        self.iter()
            .filter(|s| s.t_acq_ns > from || span == 0 && s.t_acq_ns == newest)
            .copied()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(seq: u64) -> AccelSample {
        AccelSample {
            seq,
            t_acq_ns: seq * 1_000_000, // 1 kHz
            accel_mps2: seq as f64 * 0.5,
            sensor_id: 0,
            flags: 0,
        }
    }

    #[test]
    fn keeps_the_newest_capacity_samples_in_order() {
        let mut r = RawRing::new(0.01, 1000.0); // 10 samples
        assert_eq!(r.capacity(), 10);
        assert!(r.last_seconds(1.0).is_empty());
        for i in 0..25 {
            r.push(s(i));
        }
        assert_eq!(r.len(), 10);
        let all: Vec<u64> = r.last_seconds(100.0).iter().map(|x| x.seq).collect();
        assert_eq!(all, (15..25).collect::<Vec<_>>());
    }

    #[test]
    fn last_seconds_counts_back_from_the_newest_stamp() {
        let mut r = RawRing::new(2.0, 1000.0);
        for i in 0..1500 {
            r.push(s(i));
        }
        // newest t = 1499 ms; 0.2 s back: stamps in (1299 ms, 1499 ms] = 200 samples.
        let w = r.last_seconds(0.2);
        assert_eq!(w.len(), 200);
        assert_eq!(w.first().map(|x| x.seq), Some(1300));
        assert_eq!(w.last().map(|x| x.seq), Some(1499));
        assert_eq!(w[7], s(1307));
    }
}
