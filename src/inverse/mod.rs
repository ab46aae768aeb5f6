//! Inverse design: from a target path to a sheet and an actuation schedule that follows it.
//!
//! [`optimise`] runs rounds of a geometry [`search`] (each design's motion [`primitives`] from
//! one analysis per friction ratio of the job's [`robust`] scenarios, the [`planner`] stringing
//! them along the target, each plan scored by its worst scenario) and checks the best plans
//! with the exact model in every scenario and at a fine step ([`refine`]) until one holds in
//! all of them or the budget is spent.
//! Pure computation: the caller brings any stored designs to start from, and keeps the result.
//!
//! ```no_run
//! use origami_crawl::inverse::{Job, optimise};
//! use std::sync::atomic::AtomicBool;
//! let job = Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0);
//! let outcome = optimise(&job, &[], &|p| eprintln!("{} evaluations", p.evaluations), &AtomicBool::new(false)).unwrap();
//! println!("{:?} within {} mm: {}", outcome.verified.design, job.tolerance_mm, outcome.met);
//! ```

pub mod atlas;
pub mod budget;
pub mod capability;
pub mod job;
pub mod planner;
pub mod primitives;
pub mod refine;
pub mod replan;
pub mod robust;
pub mod search;
pub mod target;
pub mod track;
pub mod turns;

pub use capability::Capability;
pub use job::{Bounds, Budget, Fabrication, Job, Judge, SheetMeasures, StartHeading, Target, Uncertainty};
pub use refine::Verified;
pub use robust::Scenario;
pub use target::PathError;

use crate::api_names::api_names;
use crate::error::FieldError;
use crate::model::design::Design;
use budget::{Meter, Stop};
use refine::verify;
use search::{Archive, Context, Effort, Pause};
use serde::Serialize;
use std::collections::HashSet;
use std::sync::atomic::AtomicBool;
use target::{HAUSDORFF_STEP_MM, Polyline};

/// How the search is going, reported after every round and every checked answer. A closed-loop
/// run's counts its looks instead: `evaluations` its re-plans, `cycles_done` the world's cycles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Progress {
    pub evaluations: u64,
    /// The best exactly checked answer's score so far, mm: its worst scenario, fine step
    /// included (met when within the tolerance).
    pub best_error_mm: Option<f64>,
    pub elapsed_s: f64,
    /// A closed-loop run's: the cycles its world has run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles_done: Option<u64>,
}

/// Why the search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// An answer within the tolerance.
    Met,
    /// The evaluation budget is spent.
    Evaluations,
    /// The time budget is spent.
    Time,
    Cancelled,
    /// Nothing is left to try: every design the bounds allow was checked (all fixed).
    Exhausted,
}

api_names!(Ending(self) { Met => "met", Evaluations => "evaluations", Time => "time", Cancelled => "cancelled", Exhausted => "exhausted" });

impl From<Stop> for Ending {
    fn from(s: Stop) -> Ending {
        Unanswered::from(s).into()
    }
}

/// Why a search ended before it checked any answer: every [`Ending`] but `Met`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unanswered {
    Evaluations,
    Time,
    Cancelled,
    Exhausted,
}

impl From<Stop> for Unanswered {
    fn from(s: Stop) -> Unanswered {
        match s {
            Stop::Evaluations => Unanswered::Evaluations,
            Stop::Time => Unanswered::Time,
            Stop::Cancelled => Unanswered::Cancelled,
        }
    }
}

impl From<Unanswered> for Ending {
    fn from(u: Unanswered) -> Ending {
        match u {
            Unanswered::Evaluations => Ending::Evaluations,
            Unanswered::Time => Ending::Time,
            Unanswered::Cancelled => Ending::Cancelled,
            Unanswered::Exhausted => Ending::Exhausted,
        }
    }
}

/// What the search found: the best answer checked by the exact model.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub verified: Verified,
    pub met: bool,
    pub ending: Ending,
    pub evaluations: u64,
    pub seconds: f64,
    pub seed: u64,
    /// What the answer would take ([`capability::assess`]); None for a cancelled search and a
    /// re-plan.
    pub capability: Option<Capability>,
}

impl Outcome {
    /// The answer's verdict in one sentence, as the CLI, the page and the JUnit report say it.
    pub fn verdict(&self, job: &Job) -> String {
        verdict(job, &self.verified)
    }
}

/// Says plainly whether an answer holds: robust, met at nominal only (and by how much the worst
/// scenario misses), or not met, and why.
pub fn verdict(job: &Job, v: &Verified) -> String {
    let said = judged(job, v);
    match job.tolerance_warning() {
        Some(w) => format!("{said}; {w}"),
        None => said,
    }
}

fn judged(job: &Job, v: &Verified) -> String {
    let tol = job.tolerance_mm;
    let nominal = v.scenarios.first().map_or(f64::INFINITY, |c| c.judged(job.judge));
    let worst = &v.scenarios[v.worst];
    let conv = v.convergence;
    let over = |e: f64| {
        if e.is_finite() {
            format!("misses by {:.2} mm ({:.2} mm against a tolerance of {} mm)", e - tol, e, crate::error::num(tol))
        } else {
            "cannot run the schedule".into()
        }
    };
    if v.score <= tol {
        if v.scenarios.len() > 1 {
            format!(
                "Robust within tolerance: worst {:.2} mm of {} mm over {} scenarios, fine step checked",
                v.worst_mm,
                crate::error::num(tol),
                v.scenarios.len()
            )
        } else {
            format!(
                "Within tolerance at nominal ({:.2} mm of {} mm; no uncertainty asked), fine step checked",
                v.worst_mm,
                crate::error::num(tol)
            )
        }
    } else if nominal > tol {
        format!("Not met: {} at nominal", over(nominal))
    } else if v.worst_mm > tol {
        format!("Met at nominal only: {} at {}", over(v.worst_mm), worst.scenario.label())
    } else {
        match (conv.error_mm, conv.target_mm) {
            (Some(c), Some(_)) if c / refine::CONVERGENCE_SHARE > tol => format!(
                "Not met: the path depends on the β step; at {}° it lies {:.2} mm from the reported path (more than {}% of the tolerance)",
                crate::error::num(conv.step_deg),
                c,
                crate::error::num(100.0 * refine::CONVERGENCE_SHARE)
            ),
            (Some(_), Some(t)) => {
                format!("Not met at the fine step: {} at {}°", over(t), crate::error::num(conv.step_deg))
            }
            _ => {
                format!("Not met: the schedule does not run at the fine step of {}°", crate::error::num(conv.step_deg))
            }
        }
    }
}

/// Why no answer came back.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InverseError {
    #[error("{0}")]
    Invalid(#[from] FieldError),
    /// Cancelled, or out of budget, before any answer was checked.
    #[error("the search ended ({0:?}) before any schedule was checked")]
    NoAnswer(Unanswered),
}

/// The search's version, part of the result cache's key beside the model's: raised when the
/// answer the search gives a job changes, so that a cached answer is never an older search's.
/// 2: a met answer's segments merged into either neighbour while it stays met. 3: a design
/// scored by the most robust of its best few finished plans. 4: `met` also asks the path to end
/// within the tolerance of the target's end, and the last segment's count is chosen for it.
/// 5: for a straight target the screen holds symmetric designs, which go straight in every
/// scenario; a merge that leaves the absorbing segment last has its count chosen again.
/// 6: every answer carries its capability, out of a share of the budget.
/// 7: the search starts from a matching atlas's designs, and windows are composed from cached
/// rotations (the same turns, steps that may differ in the last bits, so other answers).
/// 8: the verdict warns of a tolerance over a tenth of the target's length.
pub const SEARCH_VERSION: u32 = 8;

/// Stored designs used to start the search, at most this many.
pub const MAX_SEEDS: usize = 64;
/// Answers checked exactly after each round of the search.
const CHECKED_PER_ROUND: usize = 3;

/// Searches for a design and schedule whose exact predicted path follows the job's target.
/// `seeds` are designs to start from (a stored sweep's, say; those outside the bounds are
/// ignored). `progress` hears after every round and check; setting `cancel` ends the search
/// within 100 ms with the best answer so far.
pub fn optimise(
    job: &Job,
    seeds: &[Design],
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Outcome, InverseError> {
    job.validate()?;
    let cx = Context::new(job);
    let tol = job.tolerance_mm;
    let points: Vec<_> = job.target.points.iter().map(|p| nalgebra::Vector2::new(p[0], p[1])).collect();
    let fine = Polyline::new(points).resampled(HAUSDORFF_STEP_MM);
    // The answer's capability is owed a share of the budget: evaluations and a tenth of any time cap.
    let seconds = job.budget.seconds_or(job::MAX_SECONDS);
    let owed = capability::reserve(job.budget.evaluations);
    let meter = Meter::new(job.budget.evaluations - owed, job.budget.seconds.map_or(seconds, |s| 0.9 * s), cancel);
    let archive = Archive::new(64);
    let effort = Effort::default();
    let mut starts: Vec<Vec<f64>> = seeds.iter().filter_map(|d| cx.bounds.position(d)).take(MAX_SEEDS).collect();
    let mut checked: HashSet<Vec<u64>> = HashSet::new();
    let mut best: Option<Verified> = None;
    let report = |best: &Option<Verified>| {
        progress(&Progress {
            evaluations: meter.used(),
            best_error_mm: best.as_ref().map(|b| b.score),
            elapsed_s: meter.seconds(),
            cycles_done: None,
        })
    };
    let mut ending = Ending::Evaluations;
    // After each stage: the best few plans not yet checked, checked exactly.
    let mut checkpoint = || {
        let candidates: Vec<_> = archive
            .top(4 * CHECKED_PER_ROUND)
            .into_iter()
            .filter(|s| s.plan.is_some() && !checked.contains(&key(&s.x)))
            .take(CHECKED_PER_ROUND)
            .collect();
        for cand in candidates {
            checked.insert(key(&cand.x));
            match check(&cx, &fine, &cand.design, cand.plan.as_ref(), &meter) {
                Ok(Some(v)) => {
                    if best.as_ref().is_none_or(|b| better(&v, b)) {
                        best = Some(v);
                    }
                    report(&best);
                    if best.as_ref().is_some_and(|b| b.score <= tol) {
                        ending = Ending::Met;
                        return Pause::Halt;
                    }
                }
                Ok(None) => {}
                Err(stop) => {
                    ending = stop.into();
                    return Pause::Halt;
                }
            }
        }
        report(&best);
        Pause::Go
    };
    for r in 0.. {
        match search::round(&cx, &meter, &archive, &starts, effort, search::stream(job.seed, r), &mut checkpoint) {
            Ok(Pause::Halt) => break,
            Ok(Pause::Go) => {}
            Err(stop) => {
                // The search's share is spent: check what it found with the rest.
                if checkpoint() == Pause::Go {
                    ending = stop.into();
                }
                break;
            }
        }
        if cx.bounds.dimensions() == 0 {
            ending = Ending::Exhausted;
            break;
        }
        // The next round starts from the best so far, and new random designs.
        starts = archive.top(8).into_iter().map(|s| s.x).collect();
    }
    let Some(verified) = best else {
        let why = match ending {
            Ending::Evaluations => Unanswered::Evaluations,
            Ending::Time => Unanswered::Time,
            Ending::Cancelled => Unanswered::Cancelled,
            // Met only ever follows an answer.
            Ending::Exhausted | Ending::Met => Unanswered::Exhausted,
        };
        return Err(InverseError::NoAnswer(why));
    };
    let capability = (ending != Ending::Cancelled).then(|| {
        let owed = Meter::new(owed, (seconds - meter.seconds()).max(0.0), cancel);
        let c = capability::assess(&cx, &fine, &verified, &owed);
        meter.add(owed.used());
        c
    });
    let met = verified.score <= tol;
    Ok(Outcome {
        met,
        ending,
        evaluations: meter.used(),
        seconds: meter.seconds(),
        seed: job.seed,
        verified,
        capability,
    })
}

/// Whether answer `a` beats `b`: the lower score (worst case, fine step), then at equal score
/// (within a hundredth of a millimetre) fewer segments, then fewer cycles.
fn better(a: &Verified, b: &Verified) -> bool {
    let key = |v: &Verified| (v.schedule.segments.len(), v.schedule.cycles());
    if (a.score - b.score).abs() > 0.01 { a.score < b.score } else { key(a) < key(b) }
}

/// A position's bits, to remember which designs were checked.
fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Plans a candidate again with a wider beam and checks the better plan exactly (with `quick`
/// None: a re-plan's new plan for its sheet).
fn check(
    cx: &Context,
    fine: &Polyline,
    design: &Design,
    quick: Option<&planner::Plan>,
    meter: &Meter,
) -> Result<Option<Verified>, Stop> {
    let most = cx.max_analyses();
    meter.reserve_final(most)?;
    let (libraries, runs) = cx.libraries(design);
    meter.refund(most - runs.min(most));
    let Some(libraries) = libraries else { return Ok(None) };
    let library = &libraries.nominal;
    let wide =
        planner::plans(library, &cx.coarse, &cx.spec(&libraries, 16, 24, true), &|| meter.interrupted().is_some());
    // Of both plannings' plans, the one judged best in the scenarios.
    let Some((_, plan)) = cx.plan_to_run(&libraries, wide.into_iter().chain(quick.cloned())) else { return Ok(None) };
    verify(cx, fine, design, library, &plan, meter)
}
