//! The steady-state filter with compile-time sizes (`SMatrix`, stack storage, unrolled
//! kernels), for the live estimator when the state count is known (20 for the blade).

use nalgebra::{SMatrix, SVector};

use super::sskf::Sskf;
use super::{FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample};

/// [`Sskf`] with `N` states fixed at compile time; same equations, same results.
#[derive(Debug, Clone)]
pub struct SskfN<const N: usize> {
    phi: SMatrix<f64, N, N>,
    a_d: SMatrix<f64, N, N>,
    gamma: SVector<f64, N>,
    c: SVector<f64, N>,
    d_row: SVector<f64, N>,
    v_row: SVector<f64, N>,
    k: nalgebra::DVector<f64>,
    d_k: f64,
    v_k: f64,
    sigma_m: f64,
    x: SVector<f64, N>,
    tmp: SVector<f64, N>,
    counters: FilterCounters,
}

impl<const N: usize> SskfN<N> {
    /// Copies a designed [`Sskf`] into static storage.
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] (field `n_states`) when the filter does not have `N` states.
    pub fn from_sskf(f: &Sskf) -> Result<Self, KalmanError> {
        let p = f.parts();
        if p.phi.nrows() != N {
            return Err(KalmanError::BadConfig {
                field: "n_states",
                value: p.phi.nrows() as f64,
            });
        }
        Ok(Self {
            phi: SMatrix::from_fn(|i, j| p.phi[(i, j)]),
            a_d: SMatrix::from_fn(|i, j| p.a_d[(i, j)]),
            gamma: SVector::from_fn(|i, _| p.gamma[i]),
            c: SVector::from_fn(|i, _| p.c[i]),
            d_row: SVector::from_fn(|i, _| p.d_row[i]),
            v_row: SVector::from_fn(|i, _| p.v_row[i]),
            k: f.design().k.clone(),
            d_k: p.d_k,
            v_k: p.v_k,
            sigma_m: p.sigma_m,
            x: SVector::zeros(),
            tmp: SVector::zeros(),
            counters: FilterCounters::default(),
        })
    }
}

impl<const N: usize> TipFilter for SskfN<N> {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        let innovation = accel_mps2 - self.c.dot(&self.x);
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x) + self.d_k * innovation,
            velocity_mps: self.v_row.dot(&self.x) + self.v_k * innovation,
            sigma_m: self.sigma_m,
            innovation_mps2: innovation,
        };
        self.tmp.gemv(1.0, &self.phi, &self.x, 0.0);
        self.tmp.axpy(accel_mps2, &self.gamma, 1.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.steps += 1;
        debug_assert!(est.deflection_m.is_finite() && est.sigma_m.is_finite());
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x),
            velocity_mps: self.v_row.dot(&self.x),
            sigma_m: self.sigma_m,
            innovation_mps2: 0.0,
        };
        self.tmp.gemv(1.0, &self.a_d, &self.x, 0.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::Sskf
    }

    fn gain(&self) -> Option<&nalgebra::DVector<f64>> {
        Some(&self.k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kalman::{FilterModel, TipFilterConfig};

    #[test]
    fn static_filter_reproduces_the_dynamic_one() {
        let model = FilterModel::new(&TipFilterConfig::default()).unwrap();
        let mut dynamic = Sskf::new(&model).unwrap();
        let mut fixed = SskfN::<20>::from_sskf(&dynamic).unwrap();
        for i in 0..2000 {
            let y = (i as f64 * 0.05).sin() * 10.0;
            let a = dynamic.step(y).unwrap();
            let b = fixed.step(y).unwrap();
            // Same arithmetic in a different summation order: agreement to ~1e-12 relative.
            assert!(
                (a.deflection_m - b.deflection_m).abs() <= 1e-12 * a.deflection_m.abs().max(1e-6)
            );
        }
        assert!(matches!(
            SskfN::<4>::from_sskf(&dynamic),
            Err(KalmanError::BadConfig { .. })
        ));
        assert!(fixed.step(f64::NAN).is_err());
    }
}
