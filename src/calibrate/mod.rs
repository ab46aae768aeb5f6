//! Calibration: fit the model's open choices to measured trajectories (weighted least squares)
//! and compare its discrete alternatives. Pure computation; the CLI reads and prints.
//!
//! An observation is an experiment (design, schedule) and what was seen, each figure with its
//! uncertainty σ; the residual of a figure is (model − seen)/σ and the cost is Σ residual².

pub mod cross;
mod fit;
mod observation;
mod parameter;
mod reading;
mod residual;

pub use fit::{Fit, Fitted, MAX_RESTARTS, fit};
pub use observation::{
    ContactChanges, Contacts, MAX_OBSERVATION_CYCLES, MAX_OBSERVATIONS, MAX_PATH_POINTS, Measured, Observation,
    Observations, PathPoint, Sense, TurnSense,
};
pub use parameter::Parameter;
pub use reading::Reading;
pub use residual::{Residual, cost, cost_per_observation, residuals};

use crate::error::FieldError;
use crate::model::options::ModelOptions;
use fit::check;
use serde::{Deserialize, Serialize};

/// The whole calibration: every candidate set of options judged in sample and by
/// leave-one-design-out cross-validation ([`cross`]), and the one adopted by its rule.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Calibration {
    /// The adopted candidate's name (the model's defaults unless another predicts the left-out
    /// designs better with no parameter at a bound).
    pub adopted: String,
    /// Its options, fitted on every observation.
    pub recommended: ModelOptions,
    pub candidates: Vec<cross::Assessment>,
    pub seed: u64,
}

/// `progress` is called once per fit (from rayon's threads); [`cross::fits`] says how many.
pub fn calibrate(
    obs: &Observations,
    base: &ModelOptions,
    params: &[Parameter],
    restarts: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<Calibration, FieldError> {
    check(obs, base, params, restarts)?;
    let candidates = cross::cross_validate(obs, base, params, restarts, seed, progress);
    let adopted = cross::adopt(&candidates);
    Ok(Calibration {
        adopted: candidates[adopted].candidate.name.clone(),
        recommended: candidates[adopted].fit.options.clone(),
        candidates,
        seed,
    })
}
