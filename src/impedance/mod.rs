//! PZT smart-washer admittance model and damping estimation from impedance sweeps.
//!
//! # What lives here
//! - [`pzt`]: the Liang–Sun–Rogers 1-D electromechanical admittance of a PZT patch on a host
//!   with modal drive-point receptance, and the exact coupled-mode damping (the truth the
//!   estimators are scored against).
//! - [`halfpower`]: peak refinement and half-power crossings with the **exact** inversions
//!   (mobility and displacement forms) and the classical formula for comparison.
//! - [`rfp`]: rational-fraction-polynomial fit (Levy start, Sanathanan–Koerner passes).
//! - [`estimate`]: the sweep-to-damping pipeline with every validity check, allocation-free
//!   after construction ([`DampingEstimator`]).
//! - [`wrong`]: the two wrong estimators, kept to show their bias.
//!
//! # Units and invariants
//! Frequencies in Hz, impedance in ohm, admittance in siemens, capacitance in farad.
//! `damping_ratio` is a fraction (0.02, not 2 %). A sweep is `freq_hz: &[f64]` (strictly
//! increasing) and `z_ohm: &[Complex<f64>]` of equal length; this module never sees the wire
//! contract. An unusable sweep gives an [`InvalidReason`], never a number.
#![forbid(unsafe_code)]

use nalgebra::Complex;

mod checks;
pub mod estimate;
pub mod halfpower;
pub mod pzt;
pub mod rfp;
pub mod wrong;

pub use estimate::{
    DampingEstimate, DampingEstimator, EstimatorConfig, EstimatorConfigError, Method,
};

/// Largest sweep any analyser we support produces (SCIENCE §9: 401–1601 points). Workspaces
/// are sized for it at construction.
pub const MAX_SWEEP_POINTS: usize = 1601;

/// Fewest points a sweep may have: the peak, both half-power crossings and the edge
/// baselines each need several samples; below 32 none of the checks is meaningful.
pub const MIN_SWEEP_POINTS: usize = 32;

/// Why a sweep did not give a damping ratio. Each variant has a stable numeric code
/// ([`InvalidReason::code`]) carried on the wire as `BoltStatus::reason`.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InvalidReason {
    /// The sweep has no points.
    #[error("empty sweep")]
    EmptySweep,
    /// More points than the workspace holds ([`MAX_SWEEP_POINTS`] unless configured).
    #[error("oversized sweep: {n} points, capacity {capacity}")]
    OversizedSweep {
        /// Points received.
        n: usize,
        /// Workspace capacity.
        capacity: usize,
    },
    /// Fewer than [`MIN_SWEEP_POINTS`] points.
    #[error("too few points: {n}, need {min}")]
    TooFewPoints {
        /// Points received.
        n: usize,
        /// Minimum.
        min: usize,
    },
    /// `freq_hz` and `z_ohm` differ in length.
    #[error("length mismatch: {n_freq} frequencies, {n_z} impedances")]
    LengthMismatch {
        /// Frequencies.
        n_freq: usize,
        /// Impedances.
        n_z: usize,
    },
    /// A NaN or infinite frequency or impedance (or a zero impedance) at `index`.
    #[error("non-finite value at point {index}")]
    NonFinite {
        /// Offending point.
        index: usize,
    },
    /// `freq_hz[index] <= freq_hz[index - 1]`, or a non-positive frequency.
    #[error("frequency not strictly increasing at point {index}")]
    NonMonotonicFrequency {
        /// Offending point.
        index: usize,
    },
    /// The resonant conductance has no positive maximum.
    #[error("no peak in the window")]
    NoPeak,
    /// The maximum is at the first or last point: the mode is outside the window.
    #[error("peak at the sweep edge (point {index})")]
    PeakAtEdge {
        /// Index of the maximum.
        index: usize,
    },
    /// Several samples sit exactly at the maximum: the analyser clipped.
    #[error("clipped peak: {n_flat} samples at the maximum")]
    ClippedPeak {
        /// Samples at the maximum.
        n_flat: usize,
    },
    /// A half-power crossing is missing on one side (`upper` = above the peak).
    #[error("missing half-power crossing ({})", if *upper { "upper" } else { "lower" })]
    MissingCrossing {
        /// Which side.
        upper: bool,
    },
    /// Fewer points per half-power bandwidth than required.
    #[error("under-resolved: {ppb:.1} points per half-power bandwidth, need {min:.1}")]
    UnderResolved {
        /// Points per bandwidth found.
        ppb: f64,
        /// Minimum.
        min: f64,
    },
    /// The resonant peak is too small against the noise.
    #[error("peak only {snr:.1} x noise std, need {min:.1}")]
    LowSnr {
        /// Peak / noise std.
        snr: f64,
        /// Minimum.
        min: f64,
    },
    /// Another peak inside ±3 bandwidths of the main one (coupled structural resonance).
    #[error("several peaks: a second one at {freq_hz:.0} Hz")]
    MultiplePeaks {
        /// Frequency of the second peak.
        freq_hz: f64,
    },
    /// The fit's normal equations were singular or its pole left the window.
    #[error("fit failed")]
    FitFailed,
    /// The fitted damping ratio is not in (0, `max`].
    #[error("non-physical damping ratio {damping_ratio:.4}")]
    NonPhysicalFit {
        /// Fitted value (fraction).
        damping_ratio: f64,
    },
    /// The PZT capacitance moved from the calibrated value (PZT, bond or cable fault).
    #[error("capacitance drifted by {rel_change:+.3} (limit {limit:.3})")]
    DriftedC0 {
        /// (C0 − C0_ref) / C0_ref.
        rel_change: f64,
        /// Allowed |relative change|.
        limit: f64,
    },
    /// A bolt id the classifier has no room for.
    #[error("unknown bolt id {bolt_id}")]
    UnknownBolt {
        /// The id.
        bolt_id: u32,
    },
}

impl InvalidReason {
    /// Stable numeric code for the wire (`BoltStatus::reason`); 0 means "no reason" (valid).
    #[must_use]
    pub fn code(&self) -> u32 {
        match self {
            Self::EmptySweep => 1,
            Self::OversizedSweep { .. } => 2,
            Self::TooFewPoints { .. } => 3,
            Self::LengthMismatch { .. } => 4,
            Self::NonFinite { .. } => 5,
            Self::NonMonotonicFrequency { .. } => 6,
            Self::NoPeak => 7,
            Self::PeakAtEdge { .. } => 8,
            Self::ClippedPeak { .. } => 9,
            Self::MissingCrossing { .. } => 10,
            Self::UnderResolved { .. } => 11,
            Self::LowSnr { .. } => 12,
            Self::MultiplePeaks { .. } => 13,
            Self::FitFailed => 14,
            Self::NonPhysicalFit { .. } => 15,
            Self::DriftedC0 { .. } => 16,
            Self::UnknownBolt { .. } => 17,
        }
    }

    /// Short text for a wire code (for tools that only see the number).
    #[must_use]
    pub fn code_text(code: u32) -> &'static str {
        match code {
            0 => "ok",
            1 => "empty sweep",
            2 => "oversized sweep",
            3 => "too few points",
            4 => "length mismatch",
            5 => "non-finite value",
            6 => "frequency not increasing",
            7 => "no peak",
            8 => "peak at sweep edge",
            9 => "clipped peak",
            10 => "missing half-power crossing",
            11 => "under-resolved half-power band",
            12 => "low peak-to-noise ratio",
            13 => "several peaks",
            14 => "fit failed",
            15 => "non-physical fit",
            16 => "drifted capacitance",
            17 => "unknown bolt",
            _ => "unknown reason",
        }
    }
}

/// A reusable sweep buffer sized once (no reallocation per sweep): what the simulator fills
/// and what a service copies wire points into.
#[derive(Debug, Clone)]
pub struct SweepBuffer {
    freq_hz: Vec<f64>,
    z_ohm: Vec<Complex<f64>>,
    capacity: usize,
}

/// Returned by [`SweepBuffer::push`] when the buffer is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("sweep buffer full ({capacity} points)")]
pub struct SweepFull {
    /// The buffer's capacity.
    pub capacity: usize,
}

impl SweepBuffer {
    /// A buffer for up to `capacity` points (use [`MAX_SWEEP_POINTS`]).
    #[must_use]
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            freq_hz: Vec::with_capacity(capacity),
            z_ohm: Vec::with_capacity(capacity),
            capacity,
        }
    }

    /// Empties the buffer, keeping its storage.
    pub fn clear(&mut self) {
        self.freq_hz.clear();
        self.z_ohm.clear();
    }

    /// Appends one point.
    ///
    /// # Errors
    /// [`SweepFull`] when `capacity` points are already held; nothing is added.
    pub fn push(&mut self, freq_hz: f64, z_re_ohm: f64, z_im_ohm: f64) -> Result<(), SweepFull> {
        if self.freq_hz.len() >= self.capacity {
            return Err(SweepFull {
                capacity: self.capacity,
            });
        }
        self.freq_hz.push(freq_hz);
        self.z_ohm.push(Complex::new(z_re_ohm, z_im_ohm));
        Ok(())
    }

    /// Frequencies, Hz.
    #[must_use]
    pub fn freq_hz(&self) -> &[f64] {
        &self.freq_hz
    }

    /// Impedances, ohm.
    #[must_use]
    pub fn z_ohm(&self) -> &[Complex<f64>] {
        &self.z_ohm
    }

    /// Number of points held.
    #[must_use]
    pub fn len(&self) -> usize {
        self.freq_hz.len()
    }

    /// True when no points are held.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.freq_hz.is_empty()
    }

    /// Capacity in points.
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}
