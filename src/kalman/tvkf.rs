//! Time-varying Kalman filter with the Joseph-form covariance update.
//!
//! Math note: per sample, s = CP⁻Cᵀ + R, K = P⁻Cᵀ/s, x⁺ = x⁻ + K(y − Cx⁻),
//! P⁺ = (I − KC)P⁻(I − KC)ᵀ + KRKᵀ (valid for any K; evaluated as three rank-one updates,
//! which is the same expression expanded for a scalar measurement),
//! then x⁻' = Ãx⁺ + SR⁻¹y and P⁻' = ÃP⁺Ãᵀ + Q̃. A skipped sample predicts with A_d and the full Q.
//! All products go through preallocated buffers (gemv with β), so a step allocates nothing.

use nalgebra::{DMatrix, DVector};

use super::design::FilterModel;
use super::filter::{
    FilterCounters, FilterKind, KalmanError, TipEstimate, TipFilter, check_sample,
};

/// The time-varying filter.
#[derive(Debug, Clone)]
pub struct Tvkf {
    a_tilde: DMatrix<f64>,
    a_tilde_t: DMatrix<f64>,
    q_tilde: DMatrix<f64>,
    a_d: DMatrix<f64>,
    a_d_t: DMatrix<f64>,
    q: DMatrix<f64>,
    s_over_r: DVector<f64>,
    c: DVector<f64>,
    r: f64,
    d_row: DVector<f64>,
    v_row: DVector<f64>,
    p0: DMatrix<f64>,
    x: DVector<f64>,
    p: DMatrix<f64>,
    k: DVector<f64>,
    pct: DVector<f64>,
    w: DMatrix<f64>,
    xt: DVector<f64>,
    counters: FilterCounters,
}

impl Tvkf {
    /// A filter starting from x = 0 and P⁻ = `p0`.
    ///
    /// # Errors
    /// [`KalmanError::BadConfig`] when `p0` does not match the model size.
    pub fn new(model: &FilterModel, p0: DMatrix<f64>) -> Result<Self, KalmanError> {
        let n = model.n_states();
        if p0.shape() != (n, n) {
            return Err(KalmanError::BadConfig {
                field: "p0",
                value: p0.nrows() as f64,
            });
        }
        Ok(Self {
            a_tilde_t: model.a_tilde.transpose(),
            a_tilde: model.a_tilde.clone(),
            q_tilde: model.q_tilde.clone(),
            a_d_t: model.dm.a.transpose(),
            a_d: model.dm.a.clone(),
            q: model.q.clone(),
            s_over_r: &model.s / model.r,
            c: model.dm.c.transpose(),
            r: model.r,
            d_row: model.dm.d_row.transpose(),
            v_row: model.dm.v_row.transpose(),
            p: p0.clone(),
            p0,
            x: DVector::zeros(n),
            k: DVector::zeros(n),
            pct: DVector::zeros(n),
            w: DMatrix::zeros(n, n),
            xt: DVector::zeros(n),
            counters: FilterCounters::default(),
        })
    }

    /// The current prior covariance P⁻.
    #[must_use]
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// P ← a P aᵀ + q, using `at` = aᵀ and the scratch matrix.
    ///
    /// Column by column with `gemv`: nalgebra's `gemm` on dynamic matrices hands large
    /// products to `matrixmultiply`, which allocates its packing buffers on every call (the
    /// allocation-counting test in `tests/tip.rs` caught two per step). Same n³ flops.
    fn propagate(
        p: &mut DMatrix<f64>,
        w: &mut DMatrix<f64>,
        a: &DMatrix<f64>,
        at: &DMatrix<f64>,
        q: &DMatrix<f64>,
    ) {
        for j in 0..p.ncols() {
            w.column_mut(j).gemv(1.0, p, &at.column(j), 0.0);
        }
        p.copy_from(q);
        for j in 0..p.ncols() {
            p.column_mut(j).gemv(1.0, a, &w.column(j), 1.0);
        }
        symmetrise(p);
    }
}

fn symmetrise(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    for i in 0..n {
        for j in (i + 1)..n {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

impl TipFilter for Tvkf {
    fn step(&mut self, accel_mps2: f64) -> Result<TipEstimate, KalmanError> {
        check_sample(accel_mps2, &mut self.counters)?;
        self.pct.gemv(1.0, &self.p, &self.c, 0.0);
        let s = self.c.dot(&self.pct) + self.r;
        if !(s.is_finite() && s > 0.0) {
            self.counters.rejected += 1;
            return Err(KalmanError::InnovationVariance { variance: s });
        }
        self.k.copy_from(&self.pct);
        self.k /= s;
        let innovation = accel_mps2 - self.c.dot(&self.x);
        self.x.axpy(innovation, &self.k, 1.0);
        // Math note: the Joseph form for one scalar measurement, expanded exactly with
        // h = P⁻Cᵀ and s = Ch + R: (I − KC)P⁻(I − KC)ᵀ + KRKᵀ = P⁻ − Khᵀ − hKᵀ + sKKᵀ.
        // Valid for any K, like the matrix form, but three rank-one updates (O(n²)) instead
        // of two n³ products.
        self.p.ger(-1.0, &self.k, &self.pct, 1.0);
        self.p.ger(-1.0, &self.pct, &self.k, 1.0);
        self.p.ger(s, &self.k, &self.k, 1.0);
        symmetrise(&mut self.p);
        self.pct.gemv(1.0, &self.p, &self.d_row, 0.0);
        let var = self.d_row.dot(&self.pct);
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x),
            velocity_mps: self.v_row.dot(&self.x),
            sigma_m: var.max(0.0).sqrt(),
            innovation_mps2: innovation,
            innovation_var: s,
        };
        self.xt.gemv(1.0, &self.a_tilde, &self.x, 0.0);
        self.xt.axpy(accel_mps2, &self.s_over_r, 1.0);
        std::mem::swap(&mut self.x, &mut self.xt);
        Self::propagate(
            &mut self.p,
            &mut self.w,
            &self.a_tilde,
            &self.a_tilde_t,
            &self.q_tilde,
        );
        debug_assert!(
            self.p
                .diagonal()
                .iter()
                .all(|v| *v >= -1e-300 && v.is_finite())
        );
        self.counters.steps += 1;
        Ok(est)
    }

    fn skip(&mut self) -> TipEstimate {
        self.pct.gemv(1.0, &self.p, &self.d_row, 0.0);
        let est = TipEstimate {
            deflection_m: self.d_row.dot(&self.x),
            velocity_mps: self.v_row.dot(&self.x),
            sigma_m: self.d_row.dot(&self.pct).max(0.0).sqrt(),
            innovation_mps2: 0.0,
            innovation_var: 0.0,
        };
        self.xt.gemv(1.0, &self.a_d, &self.x, 0.0);
        std::mem::swap(&mut self.x, &mut self.xt);
        Self::propagate(&mut self.p, &mut self.w, &self.a_d, &self.a_d_t, &self.q);
        self.counters.skipped += 1;
        est
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
        self.p.copy_from(&self.p0);
    }

    fn counters(&self) -> FilterCounters {
        self.counters
    }

    fn kind(&self) -> FilterKind {
        FilterKind::Tvkf
    }

    fn gain(&self) -> Option<&DVector<f64>> {
        Some(&self.k)
    }
}
