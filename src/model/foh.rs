//! First-order-hold (FOH) discretisation: the force varies linearly between samples, as a real
//! force does, instead of being held ([`super::zoh`]). Written in the state change
//! ξ = x − Γ₁u of SCIENCE §2a, so the model keeps the ZOH form every filter uses.
//!
//! Math note: with u(t) = u_k + (u_{k+1} − u_k)t/Δt over one interval,
//! x_{k+1} = Φx_k + Γ₀u_k + Γ₁(u_{k+1} − u_k), Γ₀ = ∫₀^Δt e^{As}ds B,
//! Γ₁ = (1/Δt)∫₀^Δt e^{A(Δt−s)}B s ds. With ξ_k = x_k − Γ₁u_k:
//! ξ_{k+1} = Φξ_k + (ΦΓ₁ + Γ₀ − Γ₁)u_k and y_k = Cξ_k + (CΓ₁ + D)u_k. So B′ = ΦΓ₁ + Γ₀ − Γ₁
//! and D′ = CΓ₁ + D replace B_d and D; Φ and C are unchanged. The read-outs of ξ differ from
//! those of x by d_rowΓ₁u_k (deflection) and v_rowΓ₁u_k (velocity), which the filters leave
//! out: Γ₁'s position part is second order in Δt (≈ Δt²/6 per unit modal force), far below
//! the deflections scored. Van Loan's block exponential gives Φ, Γ₀, Γ₁ at
//! once: expm([[A, B, 0], [0, 0, 1/Δt], [0, 0, 0]]Δt) = [[Φ, Γ₀, Γ₁], [0, 1, 1], [0, 0, 1]].
//! Model-error forces stay ZOH (white noise has no shape between samples).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::discrete::{ContinuousModel, DiscreteModel, RATE_RANGE_HZ, expm, zoh};
use super::error::ModelError;

/// How a filter model assumes the unknown force behaves between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputHold {
    /// Held constant over each sample interval (zero-order hold).
    #[default]
    Zoh,
    /// Linear between samples (first-order hold), in the state ξ = x − Γ₁u.
    Foh,
}

impl std::str::FromStr for InputHold {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "zoh" => Ok(InputHold::Zoh),
            "foh" => Ok(InputHold::Foh),
            _ => Err(ModelError::UnknownHold),
        }
    }
}

impl std::fmt::Display for InputHold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            InputHold::Zoh => "zoh",
            InputHold::Foh => "foh",
        })
    }
}

/// Φ, Γ₀ and Γ₁ of one FOH interval.
pub type FohGammas = (DMatrix<f64>, DVector<f64>, DVector<f64>);

/// Φ, Γ₀ and Γ₁ of the FOH at `rate_hz` (see the module's math note).
///
/// # Errors
/// [`ModelError::BadRate`] outside [`RATE_RANGE_HZ`]; [`ModelError::NonFinite`] on overflow.
pub fn foh_gammas(model: &ContinuousModel, rate_hz: f64) -> Result<FohGammas, ModelError> {
    if !(rate_hz.is_finite() && (RATE_RANGE_HZ.0..=RATE_RANGE_HZ.1).contains(&rate_hz)) {
        return Err(ModelError::BadRate { rate_hz });
    }
    let dt_s = 1.0 / rate_hz;
    let n = model.n_states();
    let mut m = DMatrix::zeros(n + 2, n + 2);
    m.view_mut((0, 0), (n, n)).copy_from(&(&model.a * dt_s));
    m.view_mut((0, n), (n, 1)).copy_from(&(&model.b * dt_s));
    m[(n, n + 1)] = 1.0;
    let e = expm(&m)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).column(0).into_owned(),
        e.view((0, n + 1), (n, 1)).column(0).into_owned(),
    ))
}

/// The FOH model at `rate_hz` in the ZOH form: B′ and D′ in place of B_d and D.
///
/// # Errors
/// As [`foh_gammas`] and [`zoh`].
pub fn foh(model: &ContinuousModel, rate_hz: f64) -> Result<DiscreteModel, ModelError> {
    let (phi, g0, g1) = foh_gammas(model, rate_hz)?;
    let mut dm = zoh(model, rate_hz)?;
    dm.b = &phi * &g1 + &g0 - &g1;
    dm.d = model.c.dot(&g1.transpose()) + model.d;
    Ok(dm)
}

/// A model discretised with the given hold.
///
/// # Errors
/// As [`zoh`] / [`foh`].
pub fn discretise(
    model: &ContinuousModel,
    rate_hz: f64,
    hold: InputHold,
) -> Result<DiscreteModel, ModelError> {
    match hold {
        InputHold::Zoh => zoh(model, rate_hz),
        InputHold::Foh => foh(model, rate_hz),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SecondOrder;

    fn two_dof() -> ContinuousModel {
        let sys = SecondOrder {
            m: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.5]),
            c: DMatrix::from_row_slice(2, 2, &[2.0, -1.0, -1.0, 1.0]),
            k: DMatrix::from_row_slice(2, 2, &[2000.0, -1000.0, -1000.0, 1000.0]),
            s_p: DVector::from_row_slice(&[0.0, 1.0]),
            s_a: DVector::from_row_slice(&[0.0, 1.0]),
            s_d: DVector::from_row_slice(&[1.0, 0.0]),
        };
        ContinuousModel::from_second_order(&sys).unwrap()
    }

    /// ẋ = Ax + Bu(t) by classical RK4 with `sub` steps over one interval, u linear.
    fn rk4(
        cm: &ContinuousModel,
        x: &DVector<f64>,
        u0: f64,
        u1: f64,
        dt: f64,
        sub: usize,
    ) -> DVector<f64> {
        let h = dt / sub as f64;
        let u = |t: f64| u0 + (u1 - u0) * t / dt;
        let f = |t: f64, x: &DVector<f64>| &cm.a * x + &cm.b * u(t);
        let mut x = x.clone();
        for i in 0..sub {
            let t = i as f64 * h;
            let k1 = f(t, &x);
            let k2 = f(t + h / 2.0, &(&x + &k1 * (h / 2.0)));
            let k3 = f(t + h / 2.0, &(&x + &k2 * (h / 2.0)));
            let k4 = f(t + h, &(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    #[test]
    fn foh_matches_fine_step_integration_with_a_linear_force() {
        let cm = two_dof();
        let rate = 200.0;
        let dt = 1.0 / rate;
        let (phi, g0, g1) = foh_gammas(&cm, rate).unwrap();
        let dm = foh(&cm, rate).unwrap();
        // A force that changes every sample; the truth integrates it exactly linear in between.
        let u: Vec<f64> = (0..=60)
            .map(|k| (0.37 * k as f64).sin() + 0.2 * (k % 3) as f64)
            .collect();
        let mut x = DVector::zeros(4);
        let mut xi = &x - &g1 * u[0];
        for k in 0..60 {
            let x_next = rk4(&cm, &x, u[k], u[k + 1], dt, 2000);
            let via_gammas = &phi * &x + &g0 * u[k] + &g1 * (u[k + 1] - u[k]);
            // RK4 error (hω)⁴ with h = 2.5e-6 s, ω ≈ 60 rad/s: far below 1e-12 relative.
            let scale = x_next.amax().max(1e-12);
            assert!((&via_gammas - &x_next).amax() / scale < 1e-10, "step {k}");
            // The ξ model: ξ_{k+1} = Φξ_k + B′u_k, and y = Cξ + D′u equals Cx + Du.
            xi = &dm.a * &xi + &dm.b * u[k];
            let x_back = &xi + &g1 * u[k + 1];
            assert!((&x_back - &x_next).amax() / scale < 1e-10, "ξ step {k}");
            let y_x = cm.c.dot(&x_next.transpose()) + cm.d * u[k + 1];
            let y_xi = dm.c.dot(&xi.transpose()) + dm.d * u[k + 1];
            assert!(
                (y_x - y_xi).abs() <= 1e-9 * y_x.abs().max(1.0),
                "y step {k}"
            );
            x = x_next;
        }
        // A constant force: FOH and ZOH agree (Γ₁ multiplies a zero change).
        let z = zoh(&cm, rate).unwrap();
        let x1 = &phi * DVector::from_element(4, 0.1) + &g0 * 2.0;
        let x2 = &z.a * DVector::from_element(4, 0.1) + &z.b * 2.0;
        assert!((x1 - x2).amax() < 1e-15);
    }

    #[test]
    fn holds_parse_and_print() {
        assert_eq!("zoh".parse::<InputHold>(), Ok(InputHold::Zoh));
        assert_eq!("foh".parse::<InputHold>(), Ok(InputHold::Foh));
        assert!("linear".parse::<InputHold>().is_err());
        assert_eq!(InputHold::Foh.to_string(), "foh");
    }

    /// D′ of `blade-1m-tip` at 1 kHz by an independent route: the modal closed form. D′ = CΛ + D
    /// is the accelerometer reading at the end of one sample of a unit force ramp 0 → 1 from
    /// rest (x(T) = Λ, u(T) = 1). With classical (Rayleigh) damping each mode is an SDOF
    /// η″ + cη′ + ω²η = g·t/T, solved exactly: particular part (g/ω²)(t − c/ω²)/T plus
    /// A₁e^{λ₁t} + A₂e^{λ₂t} for rest initial conditions, and y(T) = Σ aᵢηᵢ″(T).
    #[test]
    fn foh_feedthrough_of_the_blade_tip_matches_the_modal_closed_form() {
        use crate::model::{Preset, modes};
        use nalgebra::Complex;
        let sys = Preset::Blade1mTip.spec().second_order().unwrap();
        let md = modes(&sys.k, &sys.m).unwrap();
        let phi = &md.shapes;
        let modal_c = phi.transpose() * &sys.c * phi;
        let t = 1e-3;
        let (mut d_zoh, mut d_foh) = (0.0, 0.0);
        for i in 0..md.omega_rps.len() {
            for j in 0..md.omega_rps.len() {
                if i != j {
                    // Rayleigh damping is classical: the modes do not couple.
                    assert!(modal_c[(i, j)].abs() < 1e-8 * modal_c[(i, i)].abs());
                }
            }
            let (w, c) = (md.omega_rps[i], modal_c[(i, i)]);
            let g = phi.column(i).dot(&sys.s_p);
            let a = phi.column(i).dot(&sys.s_a);
            d_zoh += a * g;
            let disc = Complex::new(c * c - 4.0 * w * w, 0.0).sqrt();
            let (l1, l2) = ((-c + disc) * 0.5, (-c - disc) * 0.5);
            let (s0, v0) = (g * c / (w.powi(4) * t), -g / (w * w * t));
            let a1 = (v0 - l2 * s0) / (l1 - l2);
            let a2 = -a1 + s0;
            let acc = a1 * l1 * l1 * (l1 * t).exp() + a2 * l2 * l2 * (l2 * t).exp();
            d_foh += a * acc.re;
        }
        let cm = ContinuousModel::from_second_order(&sys).unwrap();
        let dm = foh(&cm, 1000.0).unwrap();
        assert!(
            (cm.d - d_zoh).abs() < 1e-9 * cm.d,
            "D {} vs modal {d_zoh}",
            cm.d
        );
        assert!(
            (dm.d - d_foh).abs() < 1e-6 * d_foh.abs(),
            "D′ {} vs modal {d_foh}",
            dm.d
        );
        // 7.07, not the ≈ 11.9 SCIENCE §2a quoted (see docs/accuracy.md).
        assert!((dm.d - 7.07).abs() < 0.01, "{}", dm.d);
    }
}
