//! Inverse design: from a target path to a sheet and an actuation schedule that follows it.
//!
//! [`optimise`] runs rounds of a geometry [`search`] (each design's motion [`primitives`] from
//! one analysis, the [`planner`] stringing them along the target) and checks the best plans
//! with the exact model ([`refine`]) until one is within the tolerance or the budget is spent.
//! Pure computation: the caller brings any stored designs to start from, and keeps the result.
//!
//! ```no_run
//! use origami_crawl::inverse::{Job, optimise};
//! use std::sync::atomic::AtomicBool;
//! let job = Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0);
//! let outcome = optimise(&job, &[], &|p| eprintln!("{} evaluations", p.evaluations), &AtomicBool::new(false)).unwrap();
//! println!("{:?} within {} mm: {}", outcome.verified.design, job.tolerance_mm, outcome.met);
//! ```

pub mod job;
pub mod planner;
pub mod primitives;
pub mod refine;
pub mod search;
pub mod target;

pub use job::{Bounds, Budget, Job, StartHeading, Target};
pub use refine::Verified;
pub use target::PathError;

use crate::error::FieldError;
use crate::model::design::Design;
use crate::model::friction::FrictionLaw;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use refine::{path_of, simulate, verify};
use search::{Archive, Context, Effort, Meter, Pause, Stop};
use serde::Serialize;
use std::collections::HashSet;
use std::sync::atomic::AtomicBool;
use target::{HAUSDORFF_STEP_MM, Polyline, path_error};

/// How the search is going, reported after every round and every checked answer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Progress {
    pub evaluations: u64,
    /// The best exactly checked Hausdorff error so far, mm.
    pub best_error_mm: Option<f64>,
    pub elapsed_s: f64,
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

impl From<Stop> for Ending {
    fn from(s: Stop) -> Ending {
        match s {
            Stop::Evaluations => Ending::Evaluations,
            Stop::Time => Ending::Time,
            Stop::Cancelled => Ending::Cancelled,
        }
    }
}

/// The answer's error when the table is not the model's: the friction ratio μ90/μ0 moved.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Perturbed {
    pub friction_ratio: f64,
    /// None when the crawler cannot run the schedule on that table.
    pub error: Option<PathError>,
    pub met: bool,
    pub failure: Option<&'static str>,
}

/// How the answer holds up when μ90/μ0 moves by ±[`SENSITIVITY_RATIO`].
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Sensitivity {
    pub friction_ratio: f64,
    pub lower: Option<Perturbed>,
    pub upper: Option<Perturbed>,
}

/// The friction ratio's perturbation for [`Sensitivity`].
pub const SENSITIVITY_RATIO: f64 = 0.1;

/// What the search found: the best answer checked by the exact model.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub verified: Verified,
    pub met: bool,
    pub ending: Ending,
    pub evaluations: u64,
    pub seconds: f64,
    pub seed: u64,
    pub sensitivity: Sensitivity,
}

/// Why no answer came back.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InverseError {
    #[error("{0}")]
    Invalid(#[from] FieldError),
    /// Cancelled, or out of budget, before any answer was checked.
    #[error("the search ended ({0:?}) before any schedule was checked")]
    NoAnswer(Ending),
}

/// Stored designs used to start the search, at most this many.
pub const MAX_SEEDS: usize = 64;
/// Answers checked exactly after each round of the search.
const CHECKED_PER_ROUND: usize = 3;

/// Searches for a design and schedule whose exact predicted path follows the job's target.
/// `seeds` are designs to start from (a stored sweep's, say; those outside the bounds are
/// ignored). `progress` hears after every round and check; setting `cancel` ends the search
/// within 100 ms with the best answer so far.
pub fn optimise(job: &Job, seeds: &[Design], progress: &(dyn Fn(&Progress) + Sync), cancel: &AtomicBool) -> Result<Outcome, InverseError> {
    job.validate()?;
    let cx = Context::new(job);
    let points: Vec<_> = job.target.points.iter().map(|p| nalgebra::Vector2::new(p[0], p[1])).collect();
    let fine = Polyline::new(points).resampled(HAUSDORFF_STEP_MM);
    let meter = Meter::new(job.budget.evaluations, job.budget.seconds, cancel);
    let archive = Archive::new(64);
    let effort = Effort::default();
    let mut starts: Vec<Vec<f64>> = seeds.iter().filter_map(|d| job.bounds.position(d)).take(MAX_SEEDS).collect();
    let mut checked: HashSet<Vec<u64>> = HashSet::new();
    let mut best: Option<Verified> = None;
    let report = |best: &Option<Verified>| {
        progress(&Progress { evaluations: meter.used(), best_error_mm: best.as_ref().map(|b| b.error.hausdorff_mm), elapsed_s: meter.seconds() })
    };
    let mut ending = Ending::Evaluations;
    // After each stage: the best few plans not yet checked, checked exactly.
    let mut checkpoint = || {
        let candidates: Vec<_> =
            archive.top(4 * CHECKED_PER_ROUND).into_iter().filter(|s| s.plan.is_some() && !checked.contains(&key(&s.x))).take(CHECKED_PER_ROUND).collect();
        for cand in candidates {
            checked.insert(key(&cand.x));
            match check(&cx, &fine, &cand.design, cand.plan.as_ref(), &meter) {
                Ok(Some(v)) => {
                    if best.as_ref().is_none_or(|b| v.error.hausdorff_mm < b.error.hausdorff_mm) {
                        best = Some(v);
                    }
                    report(&best);
                    if best.as_ref().is_some_and(|b| b.error.hausdorff_mm <= job.tolerance_mm) {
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
        match search::round(&cx, &meter, &archive, &starts, effort, job.seed, r, &mut checkpoint) {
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
        if job.bounds.dimensions() == 0 {
            ending = Ending::Exhausted;
            break;
        }
        // The next round starts from the best so far, and new random designs.
        starts = archive.top(8).into_iter().map(|s| s.x).collect();
    }
    let verified = best.ok_or(InverseError::NoAnswer(ending))?;
    let met = verified.error.hausdorff_mm <= job.tolerance_mm;
    let sensitivity = sensitivity(job, &fine, &verified);
    Ok(Outcome { met, ending, evaluations: meter.used() + 2, seconds: meter.seconds(), seed: job.seed, sensitivity, verified })
}

/// A position's bits, to remember which designs were checked.
fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Plans a candidate again with a wider beam and checks the better plan exactly.
fn check(cx: &Context, fine: &Polyline, design: &Design, quick: Option<&planner::Plan>, meter: &Meter) -> Result<Option<Verified>, Stop> {
    meter.reserve_final(2)?;
    let (library, runs) = cx.library(design);
    meter.refund(2 - runs.min(2));
    let Some(library) = library else { return Ok(None) };
    let wide = planner::plan(&library, &cx.coarse, &cx.spec(&library, 16, 24, true), &|| meter.interrupted().is_some());
    let plan = match (wide, quick) {
        (Some(w), Some(q)) => if w.error_mm <= q.error_mm { w } else { q.clone() },
        (Some(w), None) => w,
        (None, Some(q)) => q.clone(),
        (None, None) => return Ok(None),
    };
    verify(cx, fine, design, &library, &plan, meter)
}

/// The friction law with μ90/μ0 = `ratio` and the same μ0; None for a table (it has no ratio).
fn with_ratio(law: &FrictionLaw, ratio: f64) -> Option<FrictionLaw> {
    match law {
        FrictionLaw::Constant { mu } => Some(FrictionLaw::Sine { mu0: *mu, mu90: mu * ratio }),
        FrictionLaw::Sine { mu0, .. } => Some(FrictionLaw::Sine { mu0: *mu0, mu90: mu0 * ratio }),
        FrictionLaw::Table { .. } => None,
    }
}

/// The answer's schedule on tables whose friction ratio is ±0.1 from the model's (two exact
/// runs, outside the budget: every answer carries them).
fn sensitivity(job: &Job, fine: &Polyline, v: &Verified) -> Sensitivity {
    let law = &job.options.friction;
    let ratio = match law {
        FrictionLaw::Sine { mu0, mu90 } => mu90 / mu0,
        _ => 1.0,
    };
    let never = AtomicBool::new(false);
    let unlimited = Meter::new(u64::MAX, 3600.0, &never);
    let perturbed = |r: f64| -> Option<Perturbed> {
        let friction = with_ratio(law, r)?;
        let options = ModelOptions { friction, ..job.options.clone() };
        options.validate().ok()?;
        let sheet = FlatSheet::new(&v.design).ok()?;
        let run = simulate(&sheet, &options, &v.schedule, &unlimited).ok()?;
        let error = run.failure.is_none().then(|| path_error(fine, &path_of(&run)));
        Some(Perturbed { friction_ratio: r, met: error.is_some_and(|e| e.hausdorff_mm <= job.tolerance_mm), error, failure: run.failure.map(|f| f.failure.name()) })
    };
    Sensitivity { friction_ratio: ratio, lower: perturbed(ratio - SENSITIVITY_RATIO), upper: perturbed(ratio + SENSITIVITY_RATIO) }
}
