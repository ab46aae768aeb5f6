//! The JSON documents the interfaces print and serve (degrees and mm).

use crate::model::analysis::{Analysis, Report};
use crate::model::crawl::{Anchor, Phase, Step, beta_deg};
use crate::model::design::{Design, PointId};
use crate::model::options::{MODEL_VERSION, ModelOptions};
use crate::model::schedule::{CycleResult, FailureAt, Run};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector3;
use serde::Serialize;

pub fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct CycleOut {
    pub segment: usize,
    pub cycle: u32,
    pub com: [f64; 2],
    pub heading_deg: f64,
    pub step_mm: f64,
    pub turn_deg: f64,
    pub tangent_change_deg: f64,
    /// The unfold's anchors in order: a point's name, or a resting edge's names joined by `-`
    /// (`E_C-K_BR`), as a step's `anchor`.
    pub anchors: Vec<String>,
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
            anchors: c.anchors.iter().map(|a| a.names().join("-")).collect(),
            contacts: c.contacts.names(),
        }
    }
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct PoseOut {
    pub x: f64,
    pub y: f64,
    pub heading_deg: f64,
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ContactOut {
    pub point: &'static str,
    #[serde(rename = "N_mN")]
    pub n_mn: f64,
    pub mu: f64,
    pub psi_deg: f64,
}

/// The nine points of one step in world coordinates, mm ([x, y, z], z above the table).
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
#[allow(non_snake_case)]
pub struct PointsOut {
    pub V: [f64; 3],
    pub E_A: [f64; 3],
    pub E_B: [f64; 3],
    pub E_C: [f64; 3],
    pub E_D: [f64; 3],
    pub K_BL: [f64; 3],
    pub K_BR: [f64; 3],
    pub K_TR: [f64; 3],
    pub K_TL: [f64; 3],
}

impl From<&[Vector3<f64>; 9]> for PointsOut {
    fn from(p: &[Vector3<f64>; 9]) -> Self {
        let at = |id: PointId| {
            let v = p[id.index()];
            [v.x, v.y, v.z]
        };
        PointsOut {
            V: at(PointId::V),
            E_A: at(PointId::EA),
            E_B: at(PointId::EB),
            E_C: at(PointId::EC),
            E_D: at(PointId::ED),
            K_BL: at(PointId::KBL),
            K_BR: at(PointId::KBR),
            K_TR: at(PointId::KTR),
            K_TL: at(PointId::KTL),
        }
    }
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct StepOut {
    pub phase: Phase,
    pub beta: f64,
    pub pose: PoseOut,
    pub com: [f64; 2],
    pub contacts: Vec<ContactOut>,
    /// The sticking contact, if one stuck: a point, or a resting edge's points joined by "-".
    pub anchor: Option<String>,
    /// stick, slipping (no anchor), transition (facet change) or inertial (fast step).
    pub hold: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<PointsOut>,
}

impl StepOut {
    pub fn new(s: &Step, points: Option<&[Vector3<f64>; 9]>) -> Self {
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
                    ContactOut { point: p.name(), n_mn: s.normal[i], mu: s.mu[i], psi_deg: deg(s.psi(p)) }
                })
                .collect(),
            anchor: s.anchor.anchored().then(|| s.anchor.points().names().join("-")),
            hold: match s.anchor {
                Anchor::Point(_) | Anchor::Body(_) => "stick",
                Anchor::Slipping => "slipping",
                Anchor::Transition => "transition",
                Anchor::Inertial => "inertial",
            },
            points: points.map(PointsOut::from),
        }
    }
}

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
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

#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct SummaryOut {
    pub cycles: usize,
    pub distance_mm: f64,
    pub net_turn_deg: f64,
}

/// Where the flat sheet started: COM and heading.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct StartOut {
    pub com: [f64; 2],
    pub heading_deg: f64,
}

/// What `simulate` prints and `POST /v1/simulate` answers.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct SimulationOut<'a> {
    pub design: &'a Design,
    pub options: &'a ModelOptions,
    pub model_version: &'static str,
    pub start: StartOut,
    pub cycles: Vec<CycleOut>,
    pub summary: SummaryOut,
    pub failure: Option<FailureOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<Vec<StepOut>>,
    /// With `points`: the flat sheet's four panels P1..P4, each a polygon of the steps' point
    /// names, counter-clockwise from V (V, a crease end, the corners on the panel, the next
    /// crease end), so a client can draw the sheet from each step's points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub panels: Option<Vec<Vec<&'static str>>>,
}

impl<'a> SimulationOut<'a> {
    /// `with_points` adds each recorded step's nine world points, and the panels they bound.
    pub fn new(design: &'a Design, options: &'a ModelOptions, run: &Run, with_steps: bool, with_points: bool) -> Self {
        SimulationOut {
            design,
            options,
            model_version: MODEL_VERSION,
            start: StartOut { com: [run.start_com.x, run.start_com.y], heading_deg: deg(run.start_heading) },
            cycles: run.cycles.iter().map(CycleOut::from).collect(),
            summary: SummaryOut {
                cycles: run.cycles.len(),
                distance_mm: run.cycles.iter().fold(0.0, |acc, c| acc + c.step_mm),
                net_turn_deg: deg(run.cycles.iter().fold(0.0, |acc, c| acc + c.turn)),
            },
            failure: run.failure.as_ref().map(FailureOut::from),
            steps: with_steps.then(|| {
                run.steps
                    .iter()
                    .enumerate()
                    .map(|(i, s)| StepOut::new(s, if with_points { run.points.get(i) } else { None }))
                    .collect()
            }),
            panels: (with_steps && with_points)
                .then(|| FlatSheet::new(design).ok())
                .flatten()
                .map(|sheet| sheet.panels().iter().map(|p| p.polygon.iter().map(|q| q.name()).collect()).collect()),
        }
    }
}

/// What `analyze` prints and `POST /v1/analyze` answers: the report with what made it.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct AnalysisOut<'a> {
    pub design: &'a Design,
    pub options: &'a ModelOptions,
    pub model_version: &'static str,
    #[serde(flatten)]
    pub report: &'a Report,
}

impl<'a> AnalysisOut<'a> {
    pub fn new(design: &'a Design, options: &'a ModelOptions, analysis: &'a Analysis) -> Self {
        AnalysisOut { design, options, model_version: MODEL_VERSION, report: &analysis.report }
    }
}

/// An inverse-design answer's predicted path.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct PredictedOut {
    /// The start COM, then the COM at the end of every cycle, exactly as `simulate` reports it.
    pub path: Vec<[f64; 2]>,
    pub cycles: Vec<CycleOut>,
}

/// One scenario's run of an answer.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ScenarioOut {
    pub perturbation: crate::inverse::Scenario,
    pub label: String,
    /// Cycle-end errors; None when the crawler cannot run the schedule there.
    pub error: Option<crate::inverse::PathError>,
    /// Hausdorff error of the COM at every step, mm.
    pub swept_hausdorff_mm: Option<f64>,
    pub met: bool,
    pub failure: Option<FailureOut>,
}

/// How the answer holds up under the job's uncertainty.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct RobustOut {
    /// The worst scenario's error under the job's judge, mm; null when a scenario cannot run the
    /// schedule at all (it is then the worst).
    pub worst_mm: Option<f64>,
    /// The index of the worst scenario in `scenarios`, and its label.
    pub worst_scenario: usize,
    pub worst_label: String,
    /// The worst scenario's path: the start, then every cycle's end.
    pub worst_path: Vec<[f64; 2]>,
    /// Nominal first, then the corners of the uncertainty box.
    pub scenarios: Vec<ScenarioOut>,
}

/// The sheet's measures against the job's fabrication limits.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct FabricationOut {
    #[serde(flatten)]
    pub measures: crate::inverse::SheetMeasures,
    pub met: bool,
}

fn xy(p: &[nalgebra::Vector2<f64>]) -> Vec<[f64; 2]> {
    p.iter().map(|p| [p.x, p.y]).collect()
}

/// What `optimise` prints and a finished job holds. The cache keeps it as JSON and answers
/// with `cached` set.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct InverseOut<'a> {
    pub design: &'a Design,
    pub schedule: &'a crate::model::schedule::Schedule,
    pub predicted: PredictedOut,
    /// The nominal path's cycle-end errors.
    pub error: crate::inverse::PathError,
    /// The nominal path's error over the COM at every step, mm; null when the nominal run fails.
    pub swept_hausdorff_mm: Option<f64>,
    /// Every scenario and the fine-step check within the tolerance, under the job's judge.
    pub met: bool,
    /// The same in one sentence: robust, met at nominal only (by how much the worst scenario
    /// misses), or not met and why.
    pub verdict: String,
    pub judge: crate::inverse::Judge,
    pub robust: RobustOut,
    pub convergence: crate::inverse::refine::Convergence,
    pub fabrication: FabricationOut,
    /// What the answer would take: the radius the target asks for and the sheets' tightest
    /// robust turns, the tolerance and the box it is robust in, and suggestions. Null for a
    /// cancelled search and a re-plan.
    pub capability: Option<CapabilityOut>,
    /// Why the search ended: met, evaluations, time or cancelled.
    pub ending: crate::inverse::Ending,
    pub evaluations: u64,
    pub seconds: f64,
    pub seed: u64,
    pub model_version: &'static str,
    /// Answered from the result cache.
    pub cached: bool,
}

/// An answer's capability, with its figures said in one sentence (`Capability::summary`), so
/// that a page or a report shows the service's words rather than composing its own.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct CapabilityOut {
    #[serde(flatten)]
    pub capability: crate::inverse::Capability,
    /// The figures for a person: what the target asks, what the sheets turn, the tolerance and
    /// box the answer holds in.
    pub summary: String,
}

impl From<crate::inverse::Capability> for CapabilityOut {
    fn from(capability: crate::inverse::Capability) -> CapabilityOut {
        CapabilityOut { summary: capability.summary(), capability }
    }
}

impl<'a> InverseOut<'a> {
    pub fn new(job: &crate::inverse::Job, o: &'a crate::inverse::Outcome) -> InverseOut<'a> {
        let v = &o.verified;
        let run = &v.run;
        let tol = job.tolerance_mm;
        let scenarios = v
            .scenarios
            .iter()
            .map(|c| ScenarioOut {
                perturbation: c.scenario,
                label: c.scenario.label(),
                error: c.error,
                swept_hausdorff_mm: c.swept_mm,
                met: c.judged(job.judge) <= tol,
                failure: c.failure.as_ref().map(FailureOut::from),
            })
            .collect();
        let worst = &v.scenarios[v.worst];
        let measures = crate::model::sheet::FlatSheet::new(&v.design)
            .map(|s| crate::inverse::SheetMeasures::of(&s))
            .expect("answers are valid designs");
        InverseOut {
            design: &v.design,
            schedule: &v.schedule,
            predicted: PredictedOut {
                path: xy(&crate::inverse::refine::path_of(run)),
                cycles: run.cycles.iter().map(CycleOut::from).collect(),
            },
            error: v.error,
            swept_hausdorff_mm: crate::math::finite(v.swept_mm),
            met: o.met,
            verdict: o.verdict(job),
            judge: job.judge,
            robust: RobustOut {
                worst_mm: crate::math::finite(v.worst_mm),
                worst_scenario: v.worst,
                worst_label: worst.scenario.label(),
                worst_path: xy(&worst.path),
                scenarios,
            },
            convergence: v.convergence,
            fabrication: FabricationOut { met: job.fabrication.shortfall(&measures) <= 1e-9, measures },
            capability: o.capability.clone().map(CapabilityOut::from),
            ending: o.ending,
            evaluations: o.evaluations,
            seconds: o.seconds,
            seed: o.seed,
            model_version: MODEL_VERSION,
            cached: false,
        }
    }
}

/// The model fitted by a re-plan, and where its plan joins the target.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct FittedOut {
    #[serde(flatten)]
    pub fit: crate::inverse::replan::Fit,
    /// The target's arc length at the last pose seen, where the new plan joins it, mm.
    pub joins_at_mm: f64,
    /// The cycles of `executed` done at the last pose seen.
    pub cycles_done: u32,
    /// The rest of the target the plan is judged against: the last pose seen, then the target
    /// from `joins_at_mm` on.
    pub target: Vec<[f64; 2]>,
    /// The target's end is reached: the schedule has no segments.
    pub reached_end: bool,
    /// The plan in hand (`following`) still holds and was kept as it is.
    pub kept: bool,
    /// The plan in hand the new plan was compared against: the request's `following`, or the
    /// job's answer when the request names none; null for none (a fresh plan).
    pub plan_in_hand: Option<PlanInHand>,
}

/// Where a re-plan's plan in hand came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlanInHand {
    /// The request's `following`.
    Following,
    /// The job's own answer, from its first cycle.
    Answer,
}

/// What `replan` prints and `POST /v1/jobs/{id}/replan` answers: a result of the same shape as
/// `optimise`'s, from the last pose seen, with the fit.
#[derive(Clone, Debug, Serialize, utoipa::ToSchema)]
pub struct ReplanOut<'a> {
    #[serde(flatten)]
    pub answer: InverseOut<'a>,
    pub fitted: FittedOut,
}

impl<'a> ReplanOut<'a> {
    /// `outcome` wraps the re-plan's checked plan ([`crate::inverse::replan::Replan::outcome`]);
    /// `plan_in_hand` says where the run log's `following` came from.
    pub fn new(
        job: &crate::inverse::Job,
        r: &crate::inverse::replan::Replan,
        outcome: &'a crate::inverse::Outcome,
        plan_in_hand: Option<PlanInHand>,
    ) -> ReplanOut<'a> {
        let mut answer = InverseOut::new(job, outcome);
        if r.reached_end {
            let end = job.target.points.last().map_or([0.0, 0.0], |p| *p);
            let at = outcome.verified.run.start_com;
            answer.verdict = format!(
                "The target's end is reached: no cycles to go, {:.2} mm from its end",
                (at - nalgebra::Vector2::new(end[0], end[1])).norm()
            );
        } else if r.kept && r.met {
            answer.verdict = format!("The plan in hand still holds and is kept. {}", answer.verdict);
        } else if r.kept {
            answer.verdict =
                format!("No new plan does better than the plan in hand, which is kept. {}", answer.verdict);
        }
        if let Some(w) = &r.fit.warning {
            answer.verdict = format!("Warning: {w}. {}", answer.verdict);
        }
        ReplanOut {
            answer,
            fitted: FittedOut {
                fit: r.fit.clone(),
                joins_at_mm: r.joins_at_mm,
                cycles_done: r.cycles_done,
                target: r.target.clone(),
                reached_end: r.reached_end,
                kept: r.kept,
                plan_in_hand,
            },
        }
    }
}
