//! Test support shared by the filter tests: a truth drawn from the Gauss–Markov force model.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::TipFilterConfig;
use crate::model::{ContinuousModel, Preset};

/// A truth drawn from the Gauss–Markov model of `c` (`blade-1m-tip`, its force statistics, model-error
/// forces at its `model_error_ratio`) at `c.rate_hz`, started in its stationary state.
pub(crate) struct GmTruth {
    phi: DMatrix<f64>,
    l: DMatrix<f64>,
    h: DVector<f64>,
    d_row: DVector<f64>,
    z: DVector<f64>,
    xi: DVector<f64>,
    rng: rand_chacha::ChaCha8Rng,
}

impl GmTruth {
    pub(crate) fn new(c: &TipFilterConfig, seed: u64) -> Self {
        let sys = Preset::Blade1mTip.spec().second_order().unwrap();
        let cm = ContinuousModel::from_second_order(&sys).unwrap();
        let gm = crate::model::GaussMarkovModel::new(
            &cm,
            c.force_sigma_n,
            c.force_bandwidth_hz,
            c.model_error_ratio,
        )
        .unwrap();
        let (phi, q) = gm.discretise(c.rate_hz).unwrap();
        // Q spans ~20 decades (force rate vs beam displacements): factor its correlation
        // matrix, then scale back, so every block keeps its digits.
        let scale = DMatrix::from_diagonal(&q.diagonal().map(|v| v.max(f64::MIN_POSITIVE).sqrt()));
        let scale_inv = DMatrix::from_diagonal(&scale.diagonal().map(|v| 1.0 / v));
        let eig = (&scale_inv * &q * &scale_inv).symmetric_eigen();
        let l = &scale
            * &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
        let na = gm.n_states();
        let mut t = Self {
            phi,
            l,
            h: gm.h.transpose(),
            d_row: gm.d_row.transpose(),
            z: DVector::zeros(na),
            xi: DVector::zeros(na),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        };
        // Warm up into the stationary state: 20 s.
        for _ in 0..(20.0 * c.rate_hz) as usize {
            t.advance();
        }
        t
    }

    fn advance(&mut self) {
        for v in self.xi.iter_mut() {
            *v = StandardNormal.sample(&mut self.rng);
        }
        self.z = &self.phi * &self.z + &self.l * &self.xi;
    }

    /// The accelerometer reading (noise σ `sigma_v`) and the true deflection of this sample;
    /// then one step on.
    pub(crate) fn next(&mut self, sigma_v: f64) -> (f64, f64) {
        let v: f64 = StandardNormal.sample(&mut self.rng);
        let out = (self.h.dot(&self.z) + sigma_v * v, self.d_row.dot(&self.z));
        self.advance();
        out
    }
}
