//! The error type of model building and discretisation.

/// Errors building or discretising a model.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A beam needs at least one element.
    #[error("a beam needs at least one element")]
    NoElements,
    /// An element length, stiffness or mass (or a target value) is not positive and finite.
    #[error("element {index}: property {value} is not positive and finite")]
    BadProperty {
        /// Element index (0 for scalar inputs).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A force, sensor or read-out position is not on the free beam (0, L].
    #[error("position {x_m} m is not on the beam (0, {length_m}] m")]
    PositionOutside {
        /// Requested position, m.
        x_m: f64,
        /// Beam length, m.
        length_m: f64,
    },
    /// A matrix that must be positive definite or invertible is not.
    #[error("a matrix that must be positive definite or invertible is not")]
    Singular,
    /// A damping description does not fit the model.
    #[error("damping description does not fit the model")]
    BadDamping,
    /// A modal reduction asked for 0 or more modes than DOFs.
    #[error("cannot keep {k_modes} modes of a {n_dof}-DOF model")]
    BadModeCount {
        /// Requested modes.
        k_modes: usize,
        /// Available DOFs.
        n_dof: usize,
    },
    /// The sample rate is outside the supported range.
    #[error("sample rate {rate_hz} Hz is outside 1 Hz – 50 kHz")]
    BadRate {
        /// Requested rate, Hz.
        rate_hz: f64,
    },
    /// A matrix exponential met or produced a non-finite value.
    #[error("matrix exponential is not finite (input non-finite or overflow)")]
    NonFinite,
    /// A beam-only operation was asked of the 2-DOF chain.
    #[error("this operation needs a beam model")]
    NotABeam,
    /// The preset name is not one of lab-beam, blade-1m, blade-1m-tip, smd-2dof.
    #[error("unknown preset (expected lab-beam, blade-1m, blade-1m-tip or smd-2dof)")]
    UnknownPreset,
    /// The input hold is not zoh or foh.
    #[error("unknown input hold (expected zoh or foh)")]
    UnknownHold,
}
