//! [`Guarded`]: the input range check and the state guard around any [`TipFilter`]. A finite
//! sample beyond the accelerometer's full scale is refused before it reaches the filter
//! ([`KalmanError::OutOfRange`]); an estimate that is non-finite or beyond the plausible
//! deflection resets the filter ([`KalmanError::StateGuard`]). Both are counted in
//! [`FilterCounters`]. One comparison or two per step; nothing allocates.

use nalgebra::DVector;

use super::filter::{FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter};

/// A filter behind the range check and the state guard. See the [module docs](self).
#[derive(Debug)]
pub struct Guarded {
    inner: Box<dyn TipFilter>,
    full_scale_mps2: f64,
    guard_deflection_m: f64,
    out_of_range: u64,
    guard_resets: u64,
}

impl Guarded {
    /// `inner` behind a full scale of `full_scale_mps2` and a plausible deflection of at most
    /// `guard_deflection_m` (both positive; [`super::TipFilterConfig::validate`] checks them).
    #[must_use]
    pub fn new(inner: Box<dyn TipFilter>, full_scale_mps2: f64, guard_deflection_m: f64) -> Self {
        Guarded {
            inner,
            full_scale_mps2,
            guard_deflection_m,
            out_of_range: 0,
            guard_resets: 0,
        }
    }

    fn plausible(&self, e: &TipEstimate) -> bool {
        e.deflection_m.abs() <= self.guard_deflection_m
            && e.velocity_mps.is_finite()
            && e.sigma_m.is_finite()
            && e.innovation_mps2.is_finite()
    }

    /// Resets the filter and counts it.
    fn trip(&mut self, deflection_m: f64) -> KalmanError {
        self.inner.reset();
        self.guard_resets = self.guard_resets.saturating_add(1);
        KalmanError::StateGuard {
            deflection_m,
            limit_m: self.guard_deflection_m,
        }
    }
}

impl TipFilter for Guarded {
    /// As the inner filter's step, plus: a finite sample with |a| above the full scale is
    /// refused with [`KalmanError::OutOfRange`] (state unchanged); an implausible estimate
    /// (non-finite, or |deflection| above the guard) resets the filter and returns
    /// [`KalmanError::StateGuard`].
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        if accel_mps2.abs() > self.full_scale_mps2 && accel_mps2.is_finite() {
            self.out_of_range = self.out_of_range.saturating_add(1);
            return Err(KalmanError::OutOfRange {
                value: accel_mps2,
                full_scale: self.full_scale_mps2,
            });
        }
        let e = self.inner.step(accel_mps2)?;
        if self.plausible(&e) {
            Ok(e)
        } else {
            Err(self.trip(e.deflection_m))
        }
    }

    /// The inner prediction; an implausible one resets the filter and returns its first
    /// estimate instead (counted as a guard reset).
    fn skip(&mut self) -> TipEstimate {
        let e = self.inner.skip();
        if self.plausible(&e) {
            e
        } else {
            self.trip(e.deflection_m);
            self.inner.skip()
        }
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn counters(&self) -> FilterCounters {
        FilterCounters {
            out_of_range: self.out_of_range,
            guard_resets: self.guard_resets,
            ..self.inner.counters()
        }
    }

    fn kind(&self) -> FilterKind {
        self.inner.kind()
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        self.inner.gain()
    }
}
