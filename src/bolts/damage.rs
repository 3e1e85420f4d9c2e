//! Damage indices.
//!
//! - **Amplitude index** [paper]: `DI = P(T)/P_loose`, P the peak of the *resonant* part of
//!   the conductance (baseline removed, not raw |Z|). 1 = loose, → 0 as torque → ∞. Since
//!   P ∝ 1/ζ, DI ≈ ζ_loose/ζ(T).
//! - **Park et al.** metrics of a sweep `R1` against a baseline `R0` (Re Z or Re Y), which
//!   detect any change (temperature too):
//!   `RMSD = 100√(Σ(R1 − R0)²/ΣR0²) %`, `MAPD = (100/N)Σ|(R1 − R0)/R0| %`,
//!   `CCD = 1 − corrcoef(R0, R1)`.
//!
//! All return `None` on mismatched or empty input, a zero reference, or non-finite values.
#![forbid(unsafe_code)]

/// Amplitude damage index `resonant_peak_s / loose_resonant_peak_s`.
#[must_use]
pub fn amplitude_index(resonant_peak_s: f64, loose_resonant_peak_s: f64) -> Option<f64> {
    let di = resonant_peak_s / loose_resonant_peak_s;
    (loose_resonant_peak_s > 0.0 && di.is_finite()).then_some(di)
}

fn same_len(r0: &[f64], r1: &[f64]) -> bool {
    !r0.is_empty() && r0.len() == r1.len() && r0.iter().chain(r1).all(|v| v.is_finite())
}

/// Root-mean-square deviation, %.
#[must_use]
pub fn rmsd_pct(r0: &[f64], r1: &[f64]) -> Option<f64> {
    if !same_len(r0, r1) {
        return None;
    }
    let num: f64 = r0.iter().zip(r1).map(|(a, b)| (b - a) * (b - a)).sum();
    let den: f64 = r0.iter().map(|a| a * a).sum();
    (den > 0.0).then(|| 100.0 * (num / den).sqrt())
}

/// Mean absolute percentage deviation, %.
#[must_use]
pub fn mapd_pct(r0: &[f64], r1: &[f64]) -> Option<f64> {
    if !same_len(r0, r1) || r0.contains(&0.0) {
        return None;
    }
    Some(
        100.0 / r0.len() as f64
            * r0.iter()
                .zip(r1)
                .map(|(a, b)| ((b - a) / a).abs())
                .sum::<f64>(),
    )
}

/// Correlation-coefficient deviation `1 − ρ(R0, R1)`.
#[must_use]
pub fn ccd(r0: &[f64], r1: &[f64]) -> Option<f64> {
    if !same_len(r0, r1) {
        return None;
    }
    let n = r0.len() as f64;
    let m0 = r0.iter().sum::<f64>() / n;
    let m1 = r1.iter().sum::<f64>() / n;
    let (mut c, mut v0, mut v1) = (0.0, 0.0, 0.0);
    for (a, b) in r0.iter().zip(r1) {
        c += (a - m0) * (b - m1);
        v0 += (a - m0) * (a - m0);
        v1 += (b - m1) * (b - m1);
    }
    let den = (v0 * v1).sqrt();
    (den > 0.0).then(|| 1.0 - c / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn park_metrics_by_hand() {
        let r0 = [1.0, 2.0, 3.0, 4.0];
        let r1 = [1.1, 2.0, 2.7, 4.0];
        // Σ(Δ²) = 0.01 + 0.09 = 0.1, ΣR0² = 30 → 100√(1/300) = 5.7735 %.
        assert!((rmsd_pct(&r0, &r1).unwrap() - 100.0 * (0.1f64 / 30.0).sqrt()).abs() < 1e-12);
        // (0.1 + 0.1)/4 · 100 = 5 %.
        assert!((mapd_pct(&r0, &r1).unwrap() - 5.0).abs() < 1e-12);
        assert!(ccd(&r0, &r0).unwrap().abs() < 1e-15);
        // Scaling does not change the correlation.
        let r2: Vec<f64> = r0.iter().map(|v| 3.0 * v + 1.0).collect();
        assert!(ccd(&r0, &r2).unwrap().abs() < 1e-15);
        assert!((ccd(&r0, &[4.0, 3.0, 2.0, 1.0]).unwrap() - 2.0).abs() < 1e-15);
        assert_eq!(rmsd_pct(&r0, &r1[..3]), None);
        assert_eq!(amplitude_index(1.0, 0.0), None);
        assert_eq!(amplitude_index(0.5, 2.0), Some(0.25));
    }
}
