//! What an experiment saw: the measurement file's observations, each figure with its σ, and the
//! rules a file must meet before a fit runs its schedules hundreds of times.

use crate::error::FieldError;
use crate::model::design::{Design, PointId};
use crate::model::schedule::Schedule;
use serde::{Deserialize, Serialize};

/// A measured figure and its standard uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    pub value: f64,
    pub sigma: f64,
}

/// Which way the sheet was seen to turn, with the turn per cycle (degrees) that counts as one σ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnSense {
    pub value: Sense,
    pub sigma_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    Left,
    Right,
}

/// A COM position seen at the end of a cycle (the cycle's index over the whole schedule).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPoint {
    pub cycle: usize,
    pub com: [f64; 2],
    pub sigma: f64,
}

/// β values (degrees) where the contact set was seen to change as the sheet folds from flat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactChanges {
    pub beta: Vec<f64>,
    pub sigma: f64,
}

/// The contact set seen at β (degrees) while folding from flat; σ counts points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contacts {
    pub beta: f64,
    pub points: Vec<PointId>,
    pub sigma: f64,
}

/// One experiment and what was seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    pub name: String,
    /// Where the figures come from, and what was assumed.
    #[serde(default)]
    pub note: Option<String>,
    pub design: Design,
    pub schedule: Schedule,
    /// The segment whose cycles the per-cycle figures describe (default 0).
    #[serde(default)]
    pub segment: usize,
    /// Which of its cycles (0-based) were measured; default: all but the first, which carries
    /// the start-up (the model's first cycle can differ from later ones).
    #[serde(default)]
    pub cycles: Option<Vec<u32>>,
    /// COM displacement per cycle, mm.
    #[serde(default)]
    pub step_mm: Option<Measured>,
    /// Heading change per cycle, degrees, CCW positive.
    #[serde(default)]
    pub heading_change_deg: Option<Measured>,
    /// Change of the COM path's tangent within one cycle, degrees (not the heading change).
    #[serde(default)]
    pub tangent_change_deg: Option<Measured>,
    #[serde(default)]
    pub turn_sense: Option<TurnSense>,
    #[serde(default)]
    pub com_path: Option<Vec<PathPoint>>,
    #[serde(default)]
    pub contact_changes: Option<ContactChanges>,
    #[serde(default)]
    pub contacts: Option<Contacts>,
}

/// A measurement file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observations {
    pub observations: Vec<Observation>,
}

/// Most observations a file may hold, and most COM points one may list.
pub const MAX_OBSERVATIONS: usize = 100;
pub const MAX_PATH_POINTS: usize = 1000;
/// Most cycles one observation's schedule may ask for (a fit runs it hundreds of times).
pub const MAX_OBSERVATION_CYCLES: u64 = 1000;

impl Observation {
    /// The number of figures this observation gives (a fit needs at least one).
    pub fn figures(&self) -> usize {
        [
            self.step_mm.is_some(),
            self.heading_change_deg.is_some(),
            self.tangent_change_deg.is_some(),
            self.turn_sense.is_some(),
        ]
        .iter()
        .filter(|&&b| b)
        .count()
            + self.com_path.as_ref().map_or(0, Vec::len)
            + self.contact_changes.as_ref().map_or(0, |c| c.beta.len())
            + usize::from(self.contacts.is_some())
    }
}

impl Observations {
    pub fn validate(&self) -> Result<(), FieldError> {
        let err = |field: String, rule: String| Err(FieldError::new(field, rule));
        if self.observations.is_empty() || self.observations.len() > MAX_OBSERVATIONS {
            return err(
                "observations".into(),
                format!("needs 1 to {MAX_OBSERVATIONS} observations (got {})", self.observations.len()),
            );
        }
        for (i, o) in self.observations.iter().enumerate() {
            let at = |f: &str| format!("observations[{i}].{f}");
            if self.observations[..i].iter().any(|p| p.name == o.name) {
                return err(at("name"), format!("names must be unique ({} repeats)", crate::error::quote(&o.name)));
            }
            o.design.validate().map_err(|e| FieldError::from(e).within(&at("design")))?;
            o.schedule.validate().map_err(|e| e.within(&at("schedule")))?;
            if o.schedule.cycles() > MAX_OBSERVATION_CYCLES {
                return err(at("schedule"), format!("may have at most {MAX_OBSERVATION_CYCLES} cycles"));
            }
            if o.figures() == 0 {
                return err(
                    format!("observations[{i}]"),
                    "gives no figure to fit (step_mm, heading_change_deg, tangent_change_deg, turn_sense, com_path, contact_changes or contacts)".into(),
                );
            }
            if o.com_path.as_ref().is_some_and(|p| p.len() > MAX_PATH_POINTS) {
                return err(at("com_path"), format!("may list at most {MAX_PATH_POINTS} points"));
            }
            if o.segment >= o.schedule.segments.len() {
                return err(at("segment"), format!("the schedule has {} segments", o.schedule.segments.len()));
            }
            let n = o.schedule.segments[o.segment].cycles;
            if let Some(c) = &o.cycles
                && (c.is_empty() || c.iter().any(|&k| k >= n))
            {
                return err(at("cycles"), format!("must be a non-empty list of cycle indices below {n}"));
            }
            let sigmas = [
                ("step_mm.sigma", o.step_mm.map(|m| (m.value, m.sigma))),
                ("heading_change_deg.sigma", o.heading_change_deg.map(|m| (m.value, m.sigma))),
                ("tangent_change_deg.sigma", o.tangent_change_deg.map(|m| (m.value, m.sigma))),
                ("turn_sense.sigma_deg", o.turn_sense.map(|t| (0.0, t.sigma_deg))),
                ("contact_changes.sigma", o.contact_changes.as_ref().map(|c| (0.0, c.sigma))),
                ("contacts.sigma", o.contacts.as_ref().map(|c| (c.beta, c.sigma))),
            ];
            for (f, v) in sigmas {
                if let Some((value, sigma)) = v
                    && !(value.is_finite() && sigma.is_finite() && sigma > 0.0)
                {
                    return err(at(f), "value and sigma must be finite, sigma > 0".into());
                }
            }
            let total: u32 = o.schedule.segments.iter().map(|s| s.cycles).sum();
            for (k, p) in o.com_path.iter().flatten().enumerate() {
                if p.cycle >= total as usize
                    || !(p.sigma.is_finite() && p.sigma > 0.0)
                    || !p.com.iter().all(|x| x.is_finite())
                {
                    return err(at(&format!("com_path[{k}]")), format!("cycle below {total}, finite com, sigma > 0"));
                }
            }
            if let Some(c) = &o.contact_changes
                && (c.beta.len() > MAX_PATH_POINTS || c.beta.iter().any(|b| !(0.0..=180.0).contains(b)))
            {
                return err(at("contact_changes.beta"), "β must lie in [0, 180]".into());
            }
            if let Some(c) = &o.contacts
                && !(0.0..=180.0).contains(&c.beta)
            {
                return err(at("contacts.beta"), "β must lie in [0, 180]".into());
            }
        }
        Ok(())
    }
}
