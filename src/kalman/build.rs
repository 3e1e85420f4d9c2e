//! Building a filter from its configuration ([`build`]) and running one over a whole record
//! ([`estimate_record`]). Design allocates; the returned filter's steps never do. Every built
//! filter sits behind the range check and state guard ([`super::guard::Guarded`]).

use nalgebra::DMatrix;

use crate::contract::{TIP_FLAG_GAP, TIP_FLAG_GUARD, TIP_FLAG_RESET};

use super::config::TipFilterConfig;
use super::design::FilterModel;
use super::dmakf::{DmAkf, ForceStats};
use super::filter::{FilterKind, KalmanError, TipEstimate, TipFilter};
use super::gdm::Gdm;
use super::gmakf::GmAkf;
use super::gmakf_adaptive::GmAkfAdaptive;
use super::guard::Guarded;
use super::sskf::Sskf;
use super::tvkf::Tvkf;

/// Designs the configured filter (allocation happens here, never in `step`).
///
/// # Errors
/// Configuration, model, DARE and inversion errors.
pub fn build(config: &TipFilterConfig) -> Result<Box<dyn TipFilter>, KalmanError> {
    config.validate()?;
    let model = FilterModel::new(config)?;
    build_from_model(config, &model)
}

/// As [`build`], for an already-built design model.
///
/// # Errors
/// DARE and inversion errors.
pub fn build_from_model(
    config: &TipFilterConfig,
    model: &FilterModel,
) -> Result<Box<dyn TipFilter>, KalmanError> {
    let inner: Box<dyn TipFilter> = match config.filter {
        FilterKind::Sskf => Box::new(Sskf::new(model)?),
        FilterKind::Tvkf => {
            let n = model.n_states();
            Box::new(Tvkf::new(model, DMatrix::zeros(n, n))?)
        }
        FilterKind::Gdm => {
            let cutoff = config.hp_cutoff_hz.unwrap_or(model.freq_hz[0] / 10.0);
            Box::new(Gdm::new(
                model,
                config.rate_hz,
                (cutoff > 0.0).then_some(cutoff),
            )?)
        }
        FilterKind::DmAkf => Box::new(DmAkf::new(
            model,
            config.walk_per_sample(),
            config.dummy_per_sample(),
            ForceStats {
                sigma_n: config.force_sigma_n,
                bandwidth_hz: config.force_bandwidth_hz,
            },
        )?),
        // No model-error forces for the GM-AKF: on every DOF (rotations included) they
        // dominate its innovation at any ratio the other filters use (1e-3: NIS 0.03, band
        // NRMSE 14 % against 0.92 and 7.7 % without them; docs/accuracy.md); the mismatch is
        // left to the force state.
        FilterKind::GmAkf => Box::new(GmAkf::new(
            model,
            config.force_sigma_n,
            config.force_bandwidth_hz,
            0.0,
        )?),
        FilterKind::GmAkfAdaptive => Box::new(GmAkfAdaptive::new(
            model,
            config.force_sigma_n,
            config.force_bandwidth_hz,
            config.force_adapt_s,
        )?),
    };
    Ok(Box::new(Guarded::new(
        inner,
        config.full_scale_mps2,
        config.guard_deflection_m,
    )))
}

/// Steps `filter` over a whole record: each estimate with flags 0, or, for a rejected sample,
/// the prediction through it ([`TipFilter::skip`]) with [`TIP_FLAG_GAP`]; when the state
/// guard reset the filter on that sample, also [`TIP_FLAG_RESET`] and [`TIP_FLAG_GUARD`]
/// (the flags of the live `TipEstimate`).
#[must_use]
pub fn estimate_record(filter: &mut dyn TipFilter, accel_mps2: &[f64]) -> Vec<(TipEstimate, u32)> {
    accel_mps2
        .iter()
        .map(|&y| match filter.step(y) {
            Ok(e) => (e, 0),
            Err(KalmanError::StateGuard { .. }) => (
                filter.skip(),
                TIP_FLAG_GAP | TIP_FLAG_RESET | TIP_FLAG_GUARD,
            ),
            Err(_) => (filter.skip(), TIP_FLAG_GAP),
        })
        .collect()
}
