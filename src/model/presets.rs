//! Named rigs with documented dimensions, their perturbed "truth" variants, and model updating.
//!
//! | preset | beam | force at | accelerometer at | why |
//! |---|---|---|---|---|
//! | `lab-beam` | Al 6061, 150 × 25.4 × 3.175 mm (assumed section), E = 69 GPa, ρ = 2700, 6 elements | 0.05 m | 0.15 m (tip) | the paper's non-collocated bench beam, f1 ≈ 115 Hz |
//! | `blade-1m` | 1 m, 100 × 12 mm (assumed), E = 17 GPa, ρ = 1800, 5 elements | 0.79 m | 0.79 m | the paper's blade rig, f1 ≈ 5.96 Hz |
//! | `blade-1m-tip` | as `blade-1m` | 1.0 m | 1.0 m | SCIENCE §10 accuracy runs (tip force, tip accelerometer) |
//! | `smd-2dof` | m1 = m2 = 1 kg, k1 = k2 = 1000 N/m, c1 = c2 = 1 N·s/m | m2 | m2 | 2-DOF verification, 3.1105 / 8.1434 Hz |
//!
//! Beams carry Rayleigh damping of 1 % on modes 1–2 (SCIENCE §1); deflection is read at the tip.

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::beam::{Beam, Element, rectangular_section};
use super::error::ModelError;
use super::modal::{Damping, SecondOrder, damping_matrix, modes};

/// A named model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Aluminium bench beam, non-collocated (force 5 cm from the root, accelerometer at the tip).
    #[serde(rename = "lab-beam")]
    LabBeam,
    /// 1 m blade, force and accelerometer 0.79 m from the root.
    #[default]
    #[serde(rename = "blade-1m")]
    Blade1m,
    /// 1 m blade, tip force and tip accelerometer (SCIENCE §10 conditions).
    #[serde(rename = "blade-1m-tip")]
    Blade1mTip,
    /// Two-DOF spring–mass–damper chain.
    #[serde(rename = "smd-2dof")]
    Smd2dof,
}

impl Preset {
    /// All presets, for listings.
    pub const ALL: [Preset; 4] = [
        Preset::LabBeam,
        Preset::Blade1m,
        Preset::Blade1mTip,
        Preset::Smd2dof,
    ];

    /// The preset's name as used on the command line and in TOML.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Preset::LabBeam => "lab-beam",
            Preset::Blade1m => "blade-1m",
            Preset::Blade1mTip => "blade-1m-tip",
            Preset::Smd2dof => "smd-2dof",
        }
    }

    /// The model description of this preset.
    #[must_use]
    pub fn spec(self) -> ModelSpec {
        match self {
            Preset::LabBeam => ModelSpec::Beam(BeamSpec {
                length_m: 0.15,
                n_elements: 6,
                e_pa: 69e9,
                rho_kgpm3: 2700.0,
                width_m: 0.0254,
                thickness_m: 0.003175,
                tip_thickness_ratio: 1.0,
                force_x_m: 0.05,
                accel_x_m: 0.15,
                deflection_x_m: 0.15,
                zeta: 0.01,
            }),
            Preset::Blade1m | Preset::Blade1mTip => {
                let at = if self == Preset::Blade1m { 0.79 } else { 1.0 };
                ModelSpec::Beam(BeamSpec {
                    length_m: 1.0,
                    n_elements: 5,
                    e_pa: 17e9,
                    rho_kgpm3: 1800.0,
                    width_m: 0.1,
                    thickness_m: 0.012,
                    tip_thickness_ratio: 1.0,
                    force_x_m: at,
                    accel_x_m: at,
                    deflection_x_m: 1.0,
                    zeta: 0.01,
                })
            }
            Preset::Smd2dof => ModelSpec::TwoDof(TwoDofSpec {
                m1_kg: 1.0,
                m2_kg: 1.0,
                k1_npm: 1000.0,
                k2_npm: 1000.0,
                c1_nspm: 1.0,
                c2_nspm: 1.0,
            }),
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or(ModelError::UnknownPreset)
    }
}

/// A cantilever with a rectangular section (optionally linearly tapered in thickness).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeamSpec {
    /// Free length, m.
    pub length_m: f64,
    /// Number of Hermite elements.
    pub n_elements: usize,
    /// Young's modulus, Pa.
    pub e_pa: f64,
    /// Density, kg/m³.
    pub rho_kgpm3: f64,
    /// Section width, m.
    pub width_m: f64,
    /// Section thickness at the root, m.
    pub thickness_m: f64,
    /// Tip thickness / root thickness (1 = uniform), evaluated at element mid-points.
    pub tip_thickness_ratio: f64,
    /// Force position from the root, m.
    pub force_x_m: f64,
    /// Accelerometer position from the root, m.
    pub accel_x_m: f64,
    /// Deflection read-out position from the root, m.
    pub deflection_x_m: f64,
    /// Rayleigh damping ratio on modes 1–2 (fraction).
    pub zeta: f64,
}

/// The 2-DOF chain ground–(k1, c1)–m1–(k2, c2)–m2, force on m2, accelerometer on m2,
/// deflection read at m1 (the paper's "displacement of the first mass").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TwoDofSpec {
    /// Mass 1, kg.
    pub m1_kg: f64,
    /// Mass 2, kg.
    pub m2_kg: f64,
    /// Spring to ground, N/m.
    pub k1_npm: f64,
    /// Spring between the masses, N/m.
    pub k2_npm: f64,
    /// Damper to ground, N·s/m.
    pub c1_nspm: f64,
    /// Damper between the masses, N·s/m.
    pub c2_nspm: f64,
}

/// Either model family (in JSON: `"family": "beam"` or `"two_dof"` beside the parameters).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "family", rename_all = "snake_case")]
pub enum ModelSpec {
    /// A finite-element cantilever.
    Beam(BeamSpec),
    /// The 2-DOF chain.
    TwoDof(TwoDofSpec),
}

/// Relative changes for a mismatched truth model, in percent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    /// Young's modulus (or spring stiffness) change, %.
    pub e_pct: f64,
    /// Density (or mass) change, %.
    pub mass_pct: f64,
    /// Damping-ratio (or damper) change, %.
    pub damping_pct: f64,
    /// Accelerometer position change, % of its distance from the root (beams only).
    pub accel_pos_pct: f64,
}

impl ModelSpec {
    /// The same model with the mismatch applied and, for beams, `n_elements` elements.
    #[must_use]
    pub fn perturbed(&self, mismatch: &Mismatch, n_elements: Option<usize>) -> Self {
        let f = |pct: f64| 1.0 + pct / 100.0;
        match self {
            ModelSpec::Beam(b) => ModelSpec::Beam(BeamSpec {
                n_elements: n_elements.unwrap_or(b.n_elements),
                e_pa: b.e_pa * f(mismatch.e_pct),
                rho_kgpm3: b.rho_kgpm3 * f(mismatch.mass_pct),
                zeta: b.zeta * f(mismatch.damping_pct),
                accel_x_m: (b.accel_x_m * f(mismatch.accel_pos_pct)).min(b.length_m),
                ..b.clone()
            }),
            ModelSpec::TwoDof(s) => ModelSpec::TwoDof(TwoDofSpec {
                m1_kg: s.m1_kg * f(mismatch.mass_pct),
                m2_kg: s.m2_kg * f(mismatch.mass_pct),
                k1_npm: s.k1_npm * f(mismatch.e_pct),
                k2_npm: s.k2_npm * f(mismatch.e_pct),
                c1_nspm: s.c1_nspm * f(mismatch.damping_pct),
                c2_nspm: s.c2_nspm * f(mismatch.damping_pct),
            }),
        }
    }

    /// The beam (for beam models).
    ///
    /// # Errors
    /// [`ModelError::NotABeam`] for the 2-DOF chain; property errors from [`Beam`].
    pub fn beam(&self) -> Result<Beam, ModelError> {
        let ModelSpec::Beam(b) = self else {
            return Err(ModelError::NotABeam);
        };
        if b.n_elements == 0 {
            return Err(ModelError::NoElements);
        }
        let h = b.length_m / b.n_elements as f64;
        let elements = (0..b.n_elements)
            .map(|i| {
                let xi_mid = (i as f64 + 0.5) / b.n_elements as f64;
                let t = b.thickness_m * (1.0 + (b.tip_thickness_ratio - 1.0) * xi_mid);
                let (ei_nm2, rho_a_kgpm) = rectangular_section(b.e_pa, b.rho_kgpm3, b.width_m, t);
                Element {
                    length_m: h,
                    ei_nm2,
                    rho_a_kgpm,
                }
            })
            .collect();
        Beam::from_elements(elements)
    }

    /// The second-order system (M, C, K and the three location vectors).
    ///
    /// # Errors
    /// Property, position and eigen errors of the model.
    pub fn second_order(&self) -> Result<SecondOrder, ModelError> {
        match self {
            ModelSpec::Beam(b) => {
                let beam = self.beam()?;
                let (k, m) = (beam.stiffness(), beam.mass());
                let second = if beam.n_dof() >= 2 { 1 } else { 0 };
                let damping = if second == 1 {
                    Damping::Rayleigh {
                        zeta: b.zeta,
                        modes: (0, 1),
                    }
                } else {
                    Damping::Modal {
                        zetas: vec![b.zeta],
                    }
                };
                let c = damping_matrix(&k, &m, &damping)?;
                Ok(SecondOrder {
                    m,
                    c,
                    k,
                    s_p: beam.location(b.force_x_m)?,
                    s_a: beam.location(b.accel_x_m)?,
                    s_d: beam.location(b.deflection_x_m)?,
                })
            }
            ModelSpec::TwoDof(s) => {
                for value in [s.m1_kg, s.m2_kg, s.k1_npm, s.k2_npm] {
                    if !(value.is_finite() && value > 0.0) {
                        return Err(ModelError::BadProperty { index: 0, value });
                    }
                }
                let chain = |a: f64, b: f64| DMatrix::from_row_slice(2, 2, &[a + b, -b, -b, b]);
                Ok(SecondOrder {
                    m: DMatrix::from_diagonal(&DVector::from_row_slice(&[s.m1_kg, s.m2_kg])),
                    c: chain(s.c1_nspm, s.c2_nspm),
                    k: chain(s.k1_npm, s.k2_npm),
                    s_p: DVector::from_row_slice(&[0.0, 1.0]),
                    s_a: DVector::from_row_slice(&[0.0, 1.0]),
                    s_d: DVector::from_row_slice(&[1.0, 0.0]),
                })
            }
        }
    }

    /// Natural frequencies, Hz, ascending.
    ///
    /// # Errors
    /// As [`ModelSpec::second_order`].
    pub fn freq_hz(&self) -> Result<Vec<f64>, ModelError> {
        let sys = self.second_order()?;
        Ok(modes(&sys.k, &sys.m)?.freq_hz())
    }

    /// Model updating: the same beam with E scaled so that f1 equals `f1_hz`.
    ///
    /// Math note: K is linear in E and M does not depend on it, so every ω scales as √E and
    /// E' = E·(f1_target/f1)² is exact, not an iteration.
    ///
    /// # Errors
    /// [`ModelError::NotABeam`] for the 2-DOF chain, [`ModelError::BadProperty`] for a
    /// non-positive or non-finite target.
    pub fn calibrated_to_f1(&self, f1_hz: f64) -> Result<Self, ModelError> {
        let ModelSpec::Beam(b) = self else {
            return Err(ModelError::NotABeam);
        };
        if !(f1_hz.is_finite() && f1_hz > 0.0) {
            return Err(ModelError::BadProperty {
                index: 0,
                value: f1_hz,
            });
        }
        let f1 = self.freq_hz()?[0];
        Ok(ModelSpec::Beam(BeamSpec {
            e_pa: b.e_pa * (f1_hz / f1).powi(2),
            ..b.clone()
        }))
    }
}

#[cfg(test)]
#[path = "presets_tests.rs"]
mod tests;
