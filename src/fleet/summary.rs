//! One `TipSummary` per window of tip estimates: count, last, signed peak, RMS, last σ,
//! estimator latency p99, `seq` gaps and flags. Pure and allocation-free per estimate (the
//! latency histogram is sized once); the gateway closes a window on its period tick.

use crate::contract::{SUMMARY_FLAG_EMPTY, TipEstimate, TipSummary};
use crate::latency::LatencyHistogram;

/// The window being filled.
pub struct TipWindow {
    seq: u64,
    last_est_seq: Option<u64>,
    n: u32,
    gaps: u32,
    t_start_ns: u64,
    t_end_ns: u64,
    last_m: f64,
    peak_m: f64,
    sum_sq: f64,
    sigma_m: f64,
    flags: u32,
    latency: LatencyHistogram,
}

impl Default for TipWindow {
    fn default() -> Self {
        Self::new()
    }
}

impl TipWindow {
    /// An empty first window.
    pub fn new() -> Self {
        TipWindow {
            seq: 0,
            last_est_seq: None,
            n: 0,
            gaps: 0,
            t_start_ns: 0,
            t_end_ns: 0,
            last_m: 0.0,
            peak_m: 0.0,
            sum_sq: 0.0,
            sigma_m: 0.0,
            flags: 0,
            latency: LatencyHistogram::new(),
        }
    }

    /// Adds one estimate. No allocation.
    pub fn add(&mut self, e: &TipEstimate) {
        if let Some(prev) = self.last_est_seq
            && e.seq > prev + 1
        {
            let lost = e.seq - prev - 1;
            self.gaps = self
                .gaps
                .saturating_add(u32::try_from(lost).unwrap_or(u32::MAX));
        }
        self.last_est_seq = Some(e.seq);
        if self.n == 0 {
            self.t_start_ns = e.t_acq_ns;
        }
        self.n = self.n.saturating_add(1);
        self.t_end_ns = e.t_acq_ns;
        self.last_m = e.deflection_m;
        if e.deflection_m.abs() > self.peak_m.abs() || self.n == 1 {
            self.peak_m = e.deflection_m;
        }
        self.sum_sq += e.deflection_m * e.deflection_m;
        self.sigma_m = e.sigma_m;
        self.flags |= e.flags;
        self.latency.record(e.t_est_ns.saturating_sub(e.t_acq_ns));
    }

    /// Estimates in the open window.
    pub fn len(&self) -> u32 {
        self.n
    }

    /// Whether the open window holds no estimate.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Closes the window into a summary stamped `t_pub_ns` and opens the next.
    pub fn close(&mut self, t_pub_ns: u64) -> TipSummary {
        let n = self.n;
        let s = TipSummary {
            seq: self.seq,
            t_start_ns: self.t_start_ns,
            t_end_ns: self.t_end_ns,
            t_pub_ns,
            samples: n,
            gaps: self.gaps,
            last_m: self.last_m,
            peak_m: self.peak_m,
            rms_m: if n == 0 {
                0.0
            } else {
                (self.sum_sq / f64::from(n)).sqrt()
            },
            sigma_m: self.sigma_m,
            latency_p99_ns: if n == 0 {
                0
            } else {
                self.latency.percentiles().p99_ns
            },
            flags: self.flags | if n == 0 { SUMMARY_FLAG_EMPTY } else { 0 },
            _reserved: 0,
        };
        self.seq += 1;
        self.n = 0;
        self.gaps = 0;
        self.t_start_ns = 0;
        self.t_end_ns = 0;
        self.last_m = 0.0;
        self.peak_m = 0.0;
        self.sum_sq = 0.0;
        self.sigma_m = 0.0;
        self.flags = 0;
        self.latency.reset();
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::TIP_FLAG_GAP;

    fn est(seq: u64, d: f64, lat_ns: u64, flags: u32) -> TipEstimate {
        TipEstimate {
            seq,
            t_acq_ns: 1_000 + seq * 100_000,
            t_est_ns: 1_000 + seq * 100_000 + lat_ns,
            deflection_m: d,
            sigma_m: 0.01 * seq as f64,
            flags,
            ..Default::default()
        }
    }

    #[test]
    fn a_window_of_a_sine_has_its_closed_form_rms_and_peak() {
        // 1000 samples over exactly 10 periods of 0.3·sin: RMS = 0.3/√2, |peak| = 0.3.
        let mut w = TipWindow::new();
        for i in 0..1000u64 {
            let d = 0.3 * (std::f64::consts::TAU * i as f64 / 100.0 + 0.25).sin();
            w.add(&est(i, d, 20_000 + (i % 100) * 100, 0));
        }
        let s = w.close(7);
        assert_eq!(s.samples, 1000);
        assert_eq!((s.seq, s.t_pub_ns, s.gaps, s.flags), (0, 7, 0, 0));
        assert!((s.rms_m - 0.3 / 2f64.sqrt()).abs() < 1e-12, "{}", s.rms_m);
        assert!((s.peak_m.abs() - 0.3).abs() < 2e-3, "{}", s.peak_m);
        assert_eq!(s.t_start_ns, 1_000);
        assert_eq!(s.t_end_ns, 1_000 + 999 * 100_000);
        assert_eq!(s.sigma_m, 0.01 * 999.0);
        // Latencies 20 000 + k·100 ns, k = 0..99 equally often: p99 is k = 98 (to 0.1 %).
        let want = 20_000.0 + 98.0 * 100.0;
        assert!(
            (s.latency_p99_ns as f64 - want).abs() / want < 1e-3,
            "{}",
            s.latency_p99_ns
        );
    }

    #[test]
    fn gaps_flags_and_empty_windows() {
        let mut w = TipWindow::new();
        w.add(&est(10, -0.5, 1, 0));
        w.add(&est(11, 0.2, 1, 0));
        w.add(&est(15, 0.1, 1, TIP_FLAG_GAP));
        let s = w.close(1);
        assert_eq!((s.samples, s.gaps, s.flags), (3, 3, TIP_FLAG_GAP));
        assert_eq!((s.peak_m, s.last_m), (-0.5, 0.1));
        let e = w.close(2);
        assert_eq!((e.seq, e.samples, e.flags), (1, 0, SUMMARY_FLAG_EMPTY));
        assert_eq!((e.rms_m, e.latency_p99_ns), (0.0, 0));
        // The gap across windows is counted in the window it ends in.
        w.add(&est(17, 0.0, 1, 0));
        assert_eq!(w.close(3).gaps, 1);
    }
}
