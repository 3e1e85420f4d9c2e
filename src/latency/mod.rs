//! Monotonic stamps, latency histograms, percentiles, the `ProcessStats` heartbeat.
