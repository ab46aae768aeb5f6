//! The JSON documents the interfaces print and serve (degrees and mm), and strict parsing of
//! the ones they read. Shared by the CLI and, later, the HTTP API.

use crate::crawl::{Anchor, CycleResult, FailureAt, Phase, Run, Step, beta_deg};
use crate::geometry::{Design, PointId};
use crate::options::ModelOptions;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Bad input: which field, and which rule it breaks. One line when displayed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{source_name}: {field}: {rule}")]
pub struct InputError {
    /// What was read (a file name, or "request body").
    pub source_name: String,
    pub field: String,
    pub rule: String,
}

impl InputError {
    pub fn new(source_name: &str, field: impl Into<String>, rule: impl Into<String>) -> InputError {
        InputError { source_name: source_name.into(), field: field.into(), rule: rule.into() }
    }
}

/// Parses `text` as a `T`, rejecting unknown fields; errors name the JSON path of the field.
pub fn parse<T: DeserializeOwned>(text: &str, source_name: &str) -> Result<T, InputError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let mut msg = inner.to_string();
        // serde_json appends " at line L column C"; keep the message to one short line.
        if let Some(i) = msg.find(" at line ") {
            msg.truncate(i);
        }
        if inner.is_syntax() || inner.is_eof() {
            msg = format!("not valid JSON ({msg}; numbers must be finite, NaN and Infinity are not JSON)");
        }
        let field = if path == "." { "(document)".to_string() } else { path };
        InputError::new(source_name, field, msg)
    })?;
    de.end().map_err(|e| InputError::new(source_name, "(document)", format!("trailing characters: {e}")))?;
    Ok(value)
}

pub fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

#[derive(Serialize)]
pub struct CycleOut {
    pub segment: usize,
    pub cycle: u32,
    pub com: [f64; 2],
    pub heading_deg: f64,
    pub step_mm: f64,
    pub turn_deg: f64,
    pub tangent_change_deg: f64,
    pub anchors: Vec<&'static str>,
    pub contacts: Vec<&'static str>,
}

impl From<&CycleResult> for CycleOut {
    fn from(c: &CycleResult) -> Self {
        CycleOut {
            segment: c.segment,
            cycle: c.cycle,
            com: [c.com.x, c.com.y],
            heading_deg: deg(c.heading),
            step_mm: c.step_mm,
            turn_deg: deg(c.turn),
            tangent_change_deg: deg(c.tangent_change),
            anchors: c.anchors.iter().map(|p| p.name()).collect(),
            contacts: c.contacts.names(),
        }
    }
}

#[derive(Serialize)]
pub struct PoseOut {
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
}

#[derive(Serialize)]
pub struct ContactOut {
    pub point: &'static str,
    #[serde(rename = "N_mN")]
    pub n_mn: f64,
    pub mu: f64,
    pub psi_deg: f64,
}

#[derive(Serialize)]
pub struct StepOut {
    pub phase: Phase,
    pub beta: f64,
    pub pose: PoseOut,
    pub com: [f64; 2],
    pub contacts: Vec<ContactOut>,
    /// The sticking contact, if one stuck.
    pub anchor: Option<&'static str>,
    /// stick, slipping (no anchor), transition (facet change) or inertial (fast step).
    pub hold: &'static str,
}

impl From<&Step> for StepOut {
    fn from(s: &Step) -> Self {
        StepOut {
            phase: s.phase,
            beta: beta_deg(s.beta),
            pose: PoseOut { x: s.pose.x, y: s.pose.y, heading_deg: deg(s.pose.phi) },
            com: [s.com.x, s.com.y],
            contacts: s
                .facet
                .iter()
                .map(|p: PointId| {
                    let i = p.index();
                    ContactOut { point: p.name(), n_mn: s.normal[i], mu: s.mu[i], psi_deg: deg(s.psi[i]) }
                })
                .collect(),
            anchor: s.anchor.point().map(|p| p.name()),
            hold: match s.anchor {
                Anchor::Point(_) => "stick",
                Anchor::Slipping => "slipping",
                Anchor::Transition => "transition",
                Anchor::Inertial => "inertial",
            },
        }
    }
}

#[derive(Serialize)]
pub struct FailureOut {
    pub failure: &'static str,
    pub beta: f64,
    pub segment: Option<usize>,
    pub cycle: Option<u32>,
}

impl From<&FailureAt> for FailureOut {
    fn from(f: &FailureAt) -> Self {
        FailureOut { failure: f.failure.name(), beta: beta_deg(f.beta), segment: f.segment, cycle: f.cycle }
    }
}

#[derive(Serialize)]
pub struct SummaryOut {
    pub cycles: usize,
    pub distance_mm: f64,
    pub net_turn_deg: f64,
}

#[derive(Serialize)]
pub struct SimulationOut<'a> {
    pub design: &'a Design,
    pub options: &'a ModelOptions,
    pub model_version: &'static str,
    pub cycles: Vec<CycleOut>,
    pub summary: SummaryOut,
    pub failure: Option<FailureOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<Vec<StepOut>>,
}

impl<'a> SimulationOut<'a> {
    pub fn new(design: &'a Design, options: &'a ModelOptions, run: &Run, with_steps: bool) -> Self {
        SimulationOut {
            design,
            options,
            model_version: crate::options::MODEL_VERSION,
            cycles: run.cycles.iter().map(CycleOut::from).collect(),
            summary: SummaryOut {
                cycles: run.cycles.len(),
                distance_mm: run.cycles.iter().fold(0.0, |acc, c| acc + c.step_mm),
                net_turn_deg: deg(run.cycles.iter().fold(0.0, |acc, c| acc + c.turn)),
            },
            failure: run.failure.as_ref().map(FailureOut::from),
            steps: with_steps.then(|| run.steps.iter().map(StepOut::from).collect()),
        }
    }
}
