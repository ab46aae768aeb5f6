//! The continuous options a fit may move, each with the bounds that keep it physical.

use crate::model::friction::FrictionLaw;
use crate::model::options::ModelOptions;
use serde::{Deserialize, Serialize};

/// A continuous option that calibration can fit, with its bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// μ90/μ0 of the sine friction law (the scale of μ drops out of every motion).
    FrictionRatio,
    PouchMass,
    PouchPosition,
    StepDeg,
}

impl Parameter {
    pub fn parse(name: &str) -> Option<Parameter> {
        Some(match name {
            "friction" | "friction_ratio" => Parameter::FrictionRatio,
            "pouch_mass" => Parameter::PouchMass,
            "pouch_position" => Parameter::PouchPosition,
            "step" | "step_deg" => Parameter::StepDeg,
            _ => return None,
        })
    }
    pub fn name(&self) -> &'static str {
        match self {
            Parameter::FrictionRatio => "friction_ratio",
            Parameter::PouchMass => "pouch_mass_g",
            Parameter::PouchPosition => "pouch_position",
            Parameter::StepDeg => "step_deg",
        }
    }
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Parameter::FrictionRatio => (0.25, 4.0),
            Parameter::PouchMass => (0.0, 5.0),
            Parameter::PouchPosition => (0.05, 0.95),
            Parameter::StepDeg => (0.1, 1.0),
        }
    }
    pub fn get(&self, o: &ModelOptions) -> f64 {
        match self {
            Parameter::FrictionRatio => match &o.friction {
                FrictionLaw::Sine { mu0, mu90 } => mu90 / mu0,
                _ => 1.0,
            },
            Parameter::PouchMass => o.pouch_mass_g,
            Parameter::PouchPosition => o.pouch_position,
            Parameter::StepDeg => o.step_deg,
        }
    }
    pub fn set(&self, o: &mut ModelOptions, v: f64) {
        match self {
            Parameter::FrictionRatio => {
                let mu0 = o.friction.mu_flat();
                o.friction = FrictionLaw::Sine { mu0, mu90: mu0 * v };
            }
            Parameter::PouchMass => o.pouch_mass_g = v,
            Parameter::PouchPosition => o.pouch_position = v,
            Parameter::StepDeg => o.step_deg = v,
        }
    }
}
