//! Closed-loop re-planning: observe the crawler, re-fit the model, plan the rest.
//!
//! A cut sheet cannot change, but its schedule can. [`replan`] takes what was run
//! (`executed`, exactly as run from its start) and the poses seen at some cycle ends; it fits
//! the table's friction ratio and the pouch's β offset to them by least squares against the
//! exact model ([`fit`]), then plans the rest of the target from the last pose seen, under
//! the fitted options and the job's scenarios centred on them, and checks the plan as
//! [`super::optimise`] checks its answers. Pure computation; stateless.
//!
//! ```no_run
//! use origami_crawl::inverse::replan::{Observation, RunLog, replan};
//! use origami_crawl::inverse::Job;
//! use origami_crawl::{Design, Schedule};
//! use std::sync::atomic::AtomicBool;
//! let job = Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0);
//! let design = Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 };
//! let executed = Schedule::single(150.0, 180.0, 5);
//! let log = RunLog { executed, observed: vec![Observation { cycles_done: 5, com: [80.0, 64.0], heading_deg: 0.4 }], following: None };
//! let answer = replan(&job, &design, &log, 2.0, &AtomicBool::new(false)).unwrap();
//! println!("μ90/μ0 ×{:.3}, {} segments to go", answer.fit.friction_ratio, answer.verified.schedule.segments.len());
//! ```

use super::budget::{Meter, Stop};
use super::job::{Job, Judge, StartHeading, Target};
use super::refine::{self, Verified};
use super::robust::scaled_friction;
use super::search::Context;
use super::target::{HAUSDORFF_STEP_MM, Polyline};
use super::{Ending, InverseError, Unanswered};
use crate::error::{FieldError, in_range, num};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Runner, Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::Vector2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// One pose seen on the table: after `cycles_done` cycles of `executed`, the COM (mm) and the
/// heading of the sheet's x axis (degrees CCW from world x, continuous from the start).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    #[serde(deserialize_with = "crate::whole_number::u32")]
    pub cycles_done: u32,
    pub com: [f64; 2],
    pub heading_deg: f64,
}

/// The plan being followed, to keep when it still holds: its schedule (from the pose it was
/// made at) and the cycle of `executed` at which it began.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Following {
    pub schedule: Schedule,
    #[serde(deserialize_with = "crate::whole_number::u32")]
    pub from_cycle: u32,
}

/// What was run and what was seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RunLog {
    /// The schedule as run so far, with its start.
    pub executed: Schedule,
    /// Poses seen, in order of `cycles_done`.
    pub observed: Vec<Observation>,
    /// The plan in hand; without it every re-plan starts afresh.
    #[serde(default)]
    pub following: Option<Following>,
}

/// The friction ratio's factor a fit may reach (on the job's μ90/μ0).
pub const FRICTION_RATIO_RANGE: (f64, f64) = (0.5, 2.0);
/// The β offset a fit may reach, degrees.
pub const BETA_OFFSET_RANGE_DEG: (f64, f64) = (-3.0, 3.0);
/// Most observations one call takes.
pub const MAX_OBSERVATIONS: usize = 10_000;
/// The longest `executed` a re-plan takes, in β steps: the fit simulates it many times.
pub const MAX_EXECUTED_STEPS: u64 = 2_000_000;
/// Most seconds one call may take (the CLI's `--seconds`; the service allows less,
/// `jobs::queue::MAX_SERVICE_REPLAN_SECONDS`).
pub const MAX_REPLAN_SECONDS: f64 = 60.0;

/// A parameter the fit can move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FitParameter {
    /// The factor on the job's μ90/μ0 ([`scaled_friction`]).
    FrictionRatio,
    /// The pouch's calibration error ([`ModelOptions::beta_offset_deg`]).
    BetaOffsetDeg,
}

impl FitParameter {
    /// The fit's coarse grid of this parameter, nearest the job's options (`base`) first;
    /// `wide` when the fit can afford more points.
    fn grid(self, wide: bool, base: &ModelOptions) -> Vec<f64> {
        let own = base.beta_offset_deg;
        match self {
            FitParameter::FrictionRatio if wide => vec![1.0, 0.9, 1.1, 0.8, 1.25, 0.67, 1.5, 0.55, 1.8],
            FitParameter::FrictionRatio => vec![1.0, 0.9, 1.1, 0.8, 1.25, 0.67, 1.5],
            FitParameter::BetaOffsetDeg if wide => {
                (0..=12).map(|k| own + if k % 2 == 0 { -0.25 * k as f64 } else { 0.25 * (k + 1) as f64 }).collect()
            }
            FitParameter::BetaOffsetDeg => [0.0, -0.5, 0.5, -1.0, 1.0, -2.0, 2.0].iter().map(|b| own + b).collect(),
        }
    }

    /// The job's own value of this parameter, which the fit keeps where the poses cannot tell
    /// another from it.
    fn prior(self, base: &ModelOptions) -> f64 {
        match self {
            FitParameter::FrictionRatio => 1.0,
            FitParameter::BetaOffsetDeg => base.beta_offset_deg,
        }
    }

    /// The change of this parameter that a pinned-down fit must see in the poses.
    fn resolution(self) -> f64 {
        match self {
            FitParameter::FrictionRatio => 0.05,
            FitParameter::BetaOffsetDeg => 0.25,
        }
    }

    /// The step of the fine lines through the grid's best points, and how many steps they go
    /// either way.
    fn line(self) -> (f64, i32) {
        match self {
            FitParameter::FrictionRatio => (0.01, 12),
            FitParameter::BetaOffsetDeg => (0.05, 8),
        }
    }
}

/// The model fitted to the observations.
#[derive(Clone, Debug, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Fit {
    /// The job's options with the fitted friction and β offset: the options the plan is made
    /// under (and the centre of its scenarios).
    pub options: ModelOptions,
    /// The factor on the job's μ90/μ0.
    pub friction_ratio: f64,
    /// μ(90°)/μ(0°) of the fitted law.
    pub mu90_over_mu0: f64,
    pub beta_offset_deg: f64,
    /// The parameters fitted: none without an observation after a cycle, with one the one
    /// that fits it better alone, both with two or more (or one alone, where it fits the poses
    /// better than the search over both found).
    pub fitted: Vec<FitParameter>,
    /// The fitted parameters the observations do not pin down: moving one by its resolution
    /// (0.05 on the friction ratio, 0.25° on the offset) either way moves the poses by less
    /// than 0.1 mm RMS. Such a value is the job's own wherever that predicts the poses as well
    /// (to that resolution), and another would predict this run as well.
    pub undetermined: Vec<FitParameter>,
    /// Root mean square of the pose residuals at the fit, mm: the COM's miss and the heading's
    /// miss as an arc at the sheet's half-diagonal.
    pub residual_mm: f64,
    /// The observations after at least one cycle, the ones the fit uses.
    pub observations: usize,
    /// Why nothing was fitted, when that is not for want of observations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Said when the residual is above the job's tolerance: no table and pouch the fit can
    /// reach make this sheet run as the poses say, so they may be another run's, or `executed`
    /// may not be what was run. The plan made from them is not to be trusted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

/// A re-plan: the fit, where on the target the new plan joins, and the plan checked.
#[derive(Clone, Debug)]
pub struct Replan {
    pub fit: Fit,
    /// The target's arc length at the last pose seen, mm.
    pub joins_at_mm: f64,
    /// The cycles of `executed` done at the last pose seen.
    pub cycles_done: u32,
    /// The rest of the target, from the last pose seen: what the plan is judged against.
    pub target: Vec<[f64; 2]>,
    /// The plan: no segments when the target's end is reached.
    pub verified: Verified,
    pub reached_end: bool,
    /// The plan in hand was kept (it still holds), rather than a new one made.
    pub kept: bool,
    pub met: bool,
    pub evaluations: u64,
    pub seconds: f64,
}

impl Replan {
    /// The plan as an [`super::Outcome`], for the result document.
    pub fn outcome(&self, seed: u64) -> super::Outcome {
        super::Outcome {
            verified: self.verified.clone(),
            met: self.met,
            ending: if self.met { Ending::Met } else { Ending::Exhausted },
            evaluations: self.evaluations,
            seconds: self.seconds,
            seed,
            capability: None,
        }
    }
}

/// The job re-planned from the rest of the target, with the fitted options and the heading
/// fixed to the one seen: the derived job of a re-plan.
fn rest_job(
    job: &Job,
    target: Vec<[f64; 2]>,
    heading_deg: f64,
    options: ModelOptions,
    cycles_done: u32,
    seconds: f64,
) -> Job {
    let cap = job.cycle_cap().saturating_sub(cycles_done).max(1);
    Job {
        target: Target { points: target },
        start: Some(StartHeading { heading_deg }),
        max_cycles: Some(cap),
        options,
        budget: super::Budget { seconds: Some(seconds), ..job.budget },
        ..job.clone()
    }
}

/// Checks a run log against the design: the schedule runs, observations are in order and within
/// it. The path names the field.
pub fn validate(log: &RunLog, design: &Design, options: &ModelOptions) -> Result<FlatSheet, FieldError> {
    let sheet = FlatSheet::new(design).map_err(|e| FieldError::new("design", e.to_string()))?;
    log.executed.validate().map_err(|e| e.within("executed"))?;
    if log.executed.steps(options) > MAX_EXECUTED_STEPS {
        return Err(FieldError::new(
            "executed.segments",
            format!(
                "a re-plan takes runs of at most {MAX_EXECUTED_STEPS} steps of step_deg (this one takes {})",
                log.executed.steps(options)
            ),
        ));
    }
    if log.observed.is_empty() || log.observed.len() > MAX_OBSERVATIONS {
        return Err(FieldError::new(
            "observed",
            format!("needs 1 to {MAX_OBSERVATIONS} observations (got {})", log.observed.len()),
        ));
    }
    let total = log.executed.cycles();
    let mut last: Option<u32> = None;
    for (i, o) in log.observed.iter().enumerate() {
        let at = |f: &str| format!("observed[{i}].{f}");
        if u64::from(o.cycles_done) > total {
            return Err(FieldError::new(
                at("cycles_done"),
                format!("is beyond executed, which runs {total} cycles (got {})", o.cycles_done),
            ));
        }
        if last.is_some_and(|l| o.cycles_done <= l) {
            return Err(FieldError::new(
                at("cycles_done"),
                format!(
                    "observations must be in increasing order of cycles_done (got {} after {})",
                    o.cycles_done,
                    last.unwrap_or(0)
                ),
            ));
        }
        last = Some(o.cycles_done);
        for (k, v) in o.com.iter().enumerate() {
            in_range(
                &format!("observed[{i}].com[{k}]"),
                *v,
                -crate::model::schedule::MAX_START_MM,
                crate::model::schedule::MAX_START_MM,
                " mm",
            )?;
        }
        in_range(&at("heading_deg"), o.heading_deg, -3600.0, 3600.0, "°")?;
    }
    if let Some(f) = &log.following {
        f.schedule.validate().map_err(|e| e.within("following.schedule"))?;
        if u64::from(f.from_cycle) > total {
            return Err(FieldError::new(
                "following.from_cycle",
                format!("is beyond executed, which runs {total} cycles (got {})", f.from_cycle),
            ));
        }
    }
    // The design must run what was executed, up to the last pose seen.
    let upto = log.observed.last().map_or(0, |o| o.cycles_done);
    let run = run_upto(&sheet, options, &log.executed, upto);
    if let Some(f) = run.failure {
        return Err(FieldError::new(
            "executed",
            format!(
                "the design cannot run it: {} at β = {}° (segment {}, cycle {})",
                f.failure.name(),
                num(crate::model::crawl::beta_deg(f.beta)),
                f.segment.map_or(0, |s| s),
                f.cycle.map_or(0, |c| c)
            ),
        ));
    }
    Ok(sheet)
}

/// `schedule` from its start until `cycles` cycles are done (its first cycles).
pub fn first_cycles(schedule: &Schedule, cycles: u64) -> Schedule {
    let mut left = cycles;
    let mut segments = Vec::new();
    for s in &schedule.segments {
        if left == 0 {
            break;
        }
        let n = u64::from(s.cycles).min(left);
        segments.push(Segment { cycles: n as u32, ..*s });
        left -= n;
    }
    Schedule { start: schedule.start, segments }
}

/// `schedule` without its first `cycles` cycles, from `start`.
pub fn after_cycles(schedule: &Schedule, cycles: u64, start: Start) -> Schedule {
    let mut skip = cycles;
    let mut segments = Vec::new();
    for s in &schedule.segments {
        let n = u64::from(s.cycles);
        if skip >= n {
            skip -= n;
            continue;
        }
        segments.push(Segment { cycles: (n - skip) as u32, ..*s });
        skip = 0;
    }
    Schedule { start: Some(start), segments }
}

/// The sheet as `o` saw it: at its COM and heading, folded at the β_max of the window whose
/// cycle of `executed` had just ended (flat before the first cycle, and in a window to 180°).
fn seen_start(executed: &Schedule, o: &Observation) -> Start {
    let mut ended = 0;
    let held = executed.segments.iter().find(|s| {
        ended += u64::from(s.cycles);
        ended >= u64::from(o.cycles_done)
    });
    let beta_deg = held.map(|s| s.beta_max).filter(|&b| o.cycles_done > 0 && b < 180.0);
    Start { com: o.com, heading_deg: o.heading_deg, beta_deg }
}

fn run_upto(
    sheet: &FlatSheet,
    options: &ModelOptions,
    schedule: &Schedule,
    cycles: u32,
) -> crate::model::schedule::Run {
    let cut = first_cycles(schedule, u64::from(cycles));
    Runner::starting(sheet, options, &cut, false).repeating_cycles().run_segments(&cut.segments)
}

/// The options of a fit's parameters.
fn fitted_options(base: &ModelOptions, friction_ratio: f64, beta_offset_deg: f64) -> ModelOptions {
    ModelOptions { friction: scaled_friction(&base.friction, friction_ratio), beta_offset_deg, ..base.clone() }
}

/// The least-squares problem of a fit: the observed poses against `executed` simulated.
struct Problem<'a> {
    sheet: &'a FlatSheet,
    base: &'a ModelOptions,
    executed: Schedule,
    observed: Vec<Observation>,
    params: Vec<FitParameter>,
    /// The heading's miss is weighed as an arc of this radius, mm.
    radius: f64,
    meter: &'a Meter<'a>,
}

/// Points the fit polishes, and the Nelder–Mead iterations each gets.
const POLISHED_STARTS: usize = 2;
/// Grid points the fine lines go through.
const LINED_STARTS: usize = 3;
const POLISH_ITERS: u64 = 30;

/// How far a fit's search goes: the wide grid or the narrow one, the grid points it runs fine
/// lines through, the points it polishes and the polish's iterations.
#[derive(Clone, Copy)]
struct Thinned {
    wide: bool,
    lined: usize,
    polished: usize,
    iters: u64,
}

impl Thinned {
    /// The simulations this search of `params` makes: its grid, the fine lines through its best
    /// points along each parameter, and the polish.
    fn runs(&self, params: &[FitParameter], base: &ModelOptions) -> u64 {
        let grid: usize = params.iter().map(|p| p.grid(self.wide, base).len()).product();
        let line: usize = params.iter().map(|p| 2 * p.line().1 as usize).sum();
        (grid + self.lined * line) as u64 + self.polished as u64 * self.iters
    }
}

/// The thinnest search with lines, which a fit of both parameters is given a stretch of the
/// run for ([`window`]).
const LINED: Thinned = Thinned { wide: false, lined: 1, polished: 1, iters: 10 };
/// The thinnest search, for a stretch that cannot afford even [`LINED`].
const LEAST: Thinned = Thinned { wide: false, lined: 0, polished: 1, iters: 10 };

/// The searches a fit may make, the whole one first: a run too long for one takes the next it
/// can afford. The lines go before the polish's iterations: the cost is rugged, and a line
/// steps across what Nelder–Mead from the narrow grid's best point stops short of.
const THINNED: [Thinned; 5] = [
    Thinned { wide: true, lined: LINED_STARTS, polished: POLISHED_STARTS, iters: POLISH_ITERS },
    Thinned { wide: true, lined: 1, polished: 1, iters: POLISH_ITERS },
    Thinned { wide: false, lined: 1, polished: 1, iters: POLISH_ITERS },
    LINED,
    LEAST,
];

/// A parameter is pinned down when its resolution moves the poses by this much RMS, mm.
const RESOLVED_MM: f64 = 0.1;

/// Costs closer than this (mm²) are equal: the fit keeps the values nearer the job's options.
const NEGLIGIBLE_MM2: f64 = 1e-6;

/// The cost of a simulation that fails or is cut off: worse than any pose.
const FAILED: f64 = 1e12;

impl Problem<'_> {
    fn values(&self, x: &[f64]) -> (f64, f64) {
        let mut v = (FitParameter::FrictionRatio.prior(self.base), FitParameter::BetaOffsetDeg.prior(self.base));
        for (p, x) in self.params.iter().zip(x) {
            match p {
                FitParameter::FrictionRatio => v.0 = x.clamp(FRICTION_RATIO_RANGE.0, FRICTION_RATIO_RANGE.1),
                FitParameter::BetaOffsetDeg => v.1 = x.clamp(BETA_OFFSET_RANGE_DEG.0, BETA_OFFSET_RANGE_DEG.1),
            }
        }
        v
    }

    /// Sum of squared residuals (mm²), and the observations it covered.
    fn sum_sq(&self, x: &[f64]) -> f64 {
        let (f, b) = self.values(x);
        let options = fitted_options(self.base, f, b);
        let mut runner = Runner::starting(self.sheet, &options, &self.executed, false).repeating_cycles();
        let mut sum = 0.0;
        let mut done: u32 = 0;
        let mut next = 0;
        let at = |runner: &Runner, done: u32, next: &mut usize, sum: &mut f64| {
            while *next < self.observed.len() && self.observed[*next].cycles_done == done {
                let o = &self.observed[*next];
                let (com, heading) = match runner.run().cycles.last() {
                    Some(c) => (c.com, c.heading),
                    None => (runner.run().start_com, runner.run().start_heading),
                };
                let d = com - Vector2::new(o.com[0], o.com[1]);
                let h = (heading - o.heading_deg.to_radians()) * self.radius;
                *sum += d.norm_squared() + h * h;
                *next += 1;
            }
        };
        at(&runner, 0, &mut next, &mut sum);
        for s in &self.executed.segments {
            if next >= self.observed.len() {
                break;
            }
            if !runner.begin(s.beta_max) {
                return FAILED;
            }
            for _ in 0..s.cycles {
                if next >= self.observed.len() {
                    break;
                }
                if self.meter.interrupted().is_some() || !runner.cycle(s) {
                    return FAILED;
                }
                done += 1;
                at(&runner, done, &mut next, &mut sum);
            }
        }
        sum
    }
}

// By reference: the grid and the polish share one problem.
impl CostFunction for &Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.sum_sq(x))
    }
}

/// The β steps the fit may spend in all, over every simulation of the run (about 0.4 s of one
/// core, so that the fit keeps within its share of a 2 s re-plan on a loaded machine).
const FIT_STEPS: u64 = 250_000;

/// The β steps one simulation of `schedule` takes with its repeating cycles composed: each
/// segment's move to its β_max and its first three cycles.
fn steps_per_run(schedule: &Schedule, options: &ModelOptions) -> u64 {
    let short = Schedule {
        start: schedule.start,
        segments: schedule.segments.iter().map(|s| Segment { cycles: s.cycles.min(3), ..*s }).collect(),
    };
    short.steps(options)
}

/// The cost at every point, in parallel (an evaluation each).
fn evaluate(problem: &Problem, points: &[Vec<f64>], meter: &Meter) -> Result<Vec<f64>, Stop> {
    meter.reserve_final(points.len() as u64)?;
    let costs: Vec<f64> = points.par_iter().map(|x| problem.sum_sq(x)).collect();
    match meter.interrupted() {
        Some(stop) => Err(stop),
        None => Ok(costs),
    }
}

/// The indices of the `n` least costs: first the earliest of those within [`NEGLIGIBLE_MM2`]
/// of the least (ties keep the job's options), then the others by cost.
fn best_of(costs: &[f64], n: usize) -> Vec<usize> {
    let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let first = (0..costs.len()).find(|&i| costs[i] <= least + NEGLIGIBLE_MM2).unwrap_or(0);
    let mut order: Vec<usize> = (0..costs.len()).filter(|&i| i != first).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    std::iter::once(first).chain(order).take(n).collect()
}

/// Fits the friction ratio and the β offset (as many as the observations allow) to the poses
/// seen: a grid over the bounds, in parallel, then Nelder–Mead (argmin) from its best point.
/// Where the observations cannot tell values apart the grid keeps the one nearest the job's
/// own options (it is searched outward from them).
pub fn fit(sheet: &FlatSheet, base: &ModelOptions, log: &RunLog, meter: &Meter) -> Result<Fit, Stop> {
    fit_at_most(sheet, base, log, meter, 2)
}

/// The stretch of the run a fit looks at, the observations in it (cycles counted from its
/// start) and the cycle it starts at. All of the run while a fit of both parameters can afford
/// a search with lines ([`LINED`]) on it; else the latest stretch it can afford that for (at
/// least the last observation), restarted from the pose seen where it begins. Without the
/// lines a long run's fit could stop in a wrong basin for tens of cycles: the figure-eight's
/// pouch fitted 0.5° off from cycle 30 to 90 (the truth 0.75°, the fit's residual 1–3 mm).
fn window(executed: &Schedule, informative: &[Observation], base: &ModelOptions) -> (Schedule, Vec<Observation>, u32) {
    let upto = informative.last().map_or(0, |o| o.cycles_done);
    let whole = first_cycles(executed, u64::from(upto));
    let budget = FIT_STEPS / LINED.runs(&[FitParameter::FrictionRatio, FitParameter::BetaOffsetDeg], base);
    if informative.len() < 2 || steps_per_run(&whole, base) <= budget {
        return (whole, informative.to_vec(), 0);
    }
    let from = |o: &Observation| after_cycles(&whole, u64::from(o.cycles_done), seen_start(&whole, o));
    // Later starts make shorter stretches: the first affordable one, by bisection.
    let starts = &informative[..informative.len() - 1];
    let i = starts.partition_point(|o| steps_per_run(&from(o), base) > budget).min(starts.len() - 1);
    let o = starts[i];
    let seen = informative[i + 1..]
        .iter()
        .filter(|p| p.cycles_done > o.cycles_done)
        .map(|p| Observation { cycles_done: p.cycles_done - o.cycles_done, ..*p })
        .collect();
    (from(&o), seen, o.cycles_done)
}

/// [`fit`] of at most `most` parameters (0: the residual of `base`). One observation fits one
/// parameter: the β offset where it fits better than the friction ratio by more than
/// [`RESOLVED_MM`] RMS, else the ratio. Two or more fit both; where that leaves more than
/// [`RESOLVED_MM`], each alone is tried too and kept if better by as much.
fn fit_at_most(sheet: &FlatSheet, base: &ModelOptions, log: &RunLog, meter: &Meter, most: usize) -> Result<Fit, Stop> {
    let informative: Vec<Observation> = log.observed.iter().copied().filter(|o| o.cycles_done > 0).collect();
    let (executed, seen, from_cycle) = window(&log.executed, &informative, base);
    let fit = |params: Vec<FitParameter>| fit_of(sheet, base, executed.clone(), &seen, from_cycle, params, meter);
    match seen.len().min(most) {
        0 => fit(vec![]),
        1 => {
            let ratio = fit(vec![FitParameter::FrictionRatio])?;
            // The ratio's fit stands if the offset's runs out of time: the second is a choice,
            // not what the answer needs.
            let offset = match fit(vec![FitParameter::BetaOffsetDeg]) {
                Ok(offset) => offset,
                Err(Stop::Cancelled) => return Err(Stop::Cancelled),
                Err(_) => return Ok(ratio),
            };
            // The offset must fit better by the fit's resolution: within it, noise decides.
            Ok(if offset.residual_mm < ratio.residual_mm - RESOLVED_MM { offset } else { ratio })
        }
        _ => {
            let both = fit(vec![FitParameter::FrictionRatio, FitParameter::BetaOffsetDeg])?;
            if both.residual_mm <= RESOLVED_MM {
                return Ok(both);
            }
            // The cost over both is rugged and a basin can be a few hundredths of the ratio
            // wide: the grid of two can miss one that a search along one parameter finds (an
            // S-curve's world at ×0.85 was fitted ×1.0 and −2.1°, 5.3 mm off, where the ratio
            // alone fits it exactly). The other then keeps the job's value.
            let mut best = both;
            for one in [FitParameter::FrictionRatio, FitParameter::BetaOffsetDeg] {
                match fit(vec![one]) {
                    Ok(f) if f.residual_mm < best.residual_mm - RESOLVED_MM => best = f,
                    Err(Stop::Cancelled) => return Err(Stop::Cancelled),
                    _ => {}
                }
            }
            Ok(best)
        }
    }
}

/// The fit of `params` to the observations `seen` of `executed` (a stretch of the run that
/// starts at cycle `from_cycle`).
fn fit_of(
    sheet: &FlatSheet,
    base: &ModelOptions,
    executed: Schedule,
    seen: &[Observation],
    from_cycle: u32,
    params: Vec<FitParameter>,
    meter: &Meter,
) -> Result<Fit, Stop> {
    let d = sheet.design();
    let mut problem = Problem {
        sheet,
        base,
        executed,
        observed: seen.to_vec(),
        params: params.clone(),
        radius: 0.5 * d.b.hypot(d.h),
        meter,
    };
    let n = seen.len().max(1) as f64;
    let mut notes = Vec::new();
    if from_cycle > 0 {
        notes.push(format!(
            "the fit looked at cycles {from_cycle}–{} only, from the pose seen at cycle {from_cycle}: all of the run costs too much to simulate for each candidate",
            from_cycle + seen.last().map_or(0, |o| o.cycles_done)
        ));
    }
    let x = if params.is_empty() {
        vec![]
    } else {
        let mut best = None;
        match search(&problem, &mut best) {
            Ok(()) => {}
            Err(Stop::Cancelled) => return Err(Stop::Cancelled),
            Err(stop) => match &best {
                Some(_) => {
                    notes.push("the fit ran out of its share of the time: the best point it had tried is used".into())
                }
                None => return Err(stop),
            },
        }
        best.map(|(_, x)| x).unwrap_or_default()
    };
    // Its checks run to the end (a few simulations, of a stretch the fit can afford).
    let finish = meter.extended(MAX_REPLAN_SECONDS);
    problem.meter = &finish;
    let mut x = x;
    let least = if seen.is_empty() { 0.0 } else { problem.sum_sq(&x) };
    let mut residual = least;
    // What the poses cannot tell from the job's own value is the job's value: along a flat
    // direction the polish wanders, and a value it stopped at by chance would steer the plan.
    let resolved = n * RESOLVED_MM * RESOLVED_MM;
    for (k, p) in params.iter().enumerate() {
        let mut y = x.clone();
        y[k] = p.prior(base);
        let cost = problem.sum_sq(&y);
        if y[k] != x[k] && cost - least < resolved {
            (x, residual) = (y, cost);
        }
    }
    if let Some(stop) = finish.interrupted() {
        return Err(stop);
    }
    let (friction_ratio, beta_offset_deg) = problem.values(&x);
    let undetermined: Vec<FitParameter> = params
        .iter()
        .enumerate()
        .filter(|&(k, p)| {
            let moved = |sign: f64| {
                let mut y = x.clone();
                y[k] += sign * p.resolution();
                problem.sum_sq(&y)
            };
            moved(1.0).min(moved(-1.0)) - residual < resolved
        })
        .map(|(_, p)| *p)
        .collect();
    let options = fitted_options(base, friction_ratio, beta_offset_deg);
    let mu0 = options.friction.mu(0.0);
    Ok(Fit {
        mu90_over_mu0: options.friction.mu(std::f64::consts::FRAC_PI_2) / mu0,
        options,
        friction_ratio,
        beta_offset_deg,
        fitted: params,
        undetermined,
        residual_mm: (residual / n).sqrt(),
        observations: seen.len(),
        note: if notes.is_empty() { None } else { Some(notes.join("; ")) },
        warning: None,
    })
}

/// The search of a fit, keeping in `best` the least cost it has found and where (so that a
/// search cut short still has an answer once its grid is done).
///
/// A coarse grid, nearest the job's options first so that ties keep them; then lines through
/// its best points along each parameter at a finer step (the cost is rugged: a contact that
/// starts or stops sticking moves every pose, and the basin about the truth can be a few
/// hundredths of the ratio wide); then Nelder–Mead from the best. A long run with many windows
/// costs more a simulation: the search is thinned so that the fit's work (in β steps, so the
/// same run always gets the same fit) stays bounded.
fn search(problem: &Problem, best: &mut Option<(f64, Vec<f64>)>) -> Result<(), Stop> {
    let (base, meter) = (problem.base, problem.meter);
    let affordable = FIT_STEPS / steps_per_run(&problem.executed, base).max(1);
    let Thinned { wide, lined, polished: polished_starts, iters } =
        THINNED.into_iter().find(|t| t.runs(&problem.params, base) <= affordable).unwrap_or(LEAST);
    // Every combination of the parameters' grids, the first parameter changing fastest.
    let mut points: Vec<Vec<f64>> = vec![vec![]];
    for p in &problem.params {
        points = p
            .grid(wide, base)
            .into_iter()
            .flat_map(|v| points.iter().map(move |e| [e.as_slice(), &[v]].concat()))
            .collect();
    }
    let mut costs = evaluate(problem, &points, meter)?;
    let least = |costs: &[f64], points: &[Vec<f64>]| {
        let i = best_of(costs, 1)[0];
        (costs[i], points[i].clone())
    };
    *best = Some(least(&costs, &points));
    let lines: Vec<Vec<f64>> = best_of(&costs, lined)
        .into_iter()
        .flat_map(|i| {
            let at = points[i].clone();
            problem.params.iter().enumerate().flat_map(move |(p, param)| {
                let (step, n) = param.line();
                let at = at.clone();
                (-n..=n).filter(|&k| k != 0).map(move |k| {
                    let mut y = at.clone();
                    y[p] += step * f64::from(k);
                    y
                })
            })
        })
        .collect();
    costs.extend(evaluate(problem, &lines, meter)?);
    points.extend(lines);
    *best = Some(least(&costs, &points));
    let starts = best_of(&costs, polished_starts);
    meter.reserve_final((starts.len() * iters as usize) as u64)?;
    let polished: Vec<(f64, Vec<f64>)> = starts
        .par_iter()
        .map(|&i| {
            let start = points[i].clone();
            let mut simplex = vec![start.clone()];
            for (k, p) in problem.params.iter().enumerate() {
                let mut v = start.clone();
                v[k] += p.line().0;
                simplex.push(v);
            }
            let found: Option<Vec<f64>> = NelderMead::new(simplex)
                .with_sd_tolerance(1e-9)
                .ok()
                .and_then(|solver| Executor::new(problem, solver).configure(|s| s.max_iters(iters)).run().ok())
                .and_then(|r| r.state().get_best_param().cloned());
            match found {
                Some(p) => {
                    let c = problem.sum_sq(&p);
                    if c < costs[i] - NEGLIGIBLE_MM2 { (c, p) } else { (costs[i], start) }
                }
                None => (costs[i], start),
            }
        })
        .collect();
    if let Some(stop) = meter.interrupted() {
        return Err(stop);
    }
    if let Some(p) = polished.into_iter().reduce(|a, b| if b.0 < a.0 - NEGLIGIBLE_MM2 { b } else { a }) {
        *best = Some(p);
    }
    Ok(())
}

/// Where on the target the last pose seen joins it (arc length, mm): the nearest point within
/// a window about the distance travelled, so that a path that crosses itself joins at the
/// crossing it has reached.
fn join(target: &Polyline, start: Vector2<f64>, observed: &[Observation], tolerance: f64) -> f64 {
    let mut travelled = 0.0;
    let mut at = start;
    for o in observed {
        let p = Vector2::new(o.com[0], o.com[1]);
        travelled += (p - at).norm();
        at = p;
    }
    let window = 2.0 * tolerance + 0.25 * travelled + 10.0;
    target.nearest_between(at, (travelled - window).max(0.0), (travelled + window).min(target.length())).s
}

/// The rest of the target from arc length `s`, starting at the pose seen.
fn rest_of(target: &Polyline, s: f64, from: Vector2<f64>) -> Vec<[f64; 2]> {
    let mut out = vec![[from.x, from.y]];
    let on = target.at(s);
    if (on - from).norm() > 0.5 {
        out.push([on.x, on.y]);
    }
    let mut acc = 0.0;
    for w in target.points().windows(2) {
        acc += (w[1] - w[0]).norm();
        if acc > s + 0.5 {
            out.push([w[1].x, w[1].y]);
        }
    }
    if out.len() == 1 {
        let end = target.end();
        out.push([end.x, end.y]);
    }
    out
}

/// Re-fits, re-plans and checks: see the module. `seconds` caps the whole call (fit and plan);
/// setting `cancel` ends it. Errors name the field of `log` that is wrong.
pub fn replan(
    job: &Job,
    design: &Design,
    log: &RunLog,
    seconds: f64,
    cancel: &AtomicBool,
) -> Result<Replan, InverseError> {
    job.validate()?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_REPLAN_SECONDS) {
        return Err(FieldError::new(
            "seconds",
            format!("must lie in (0, {}] s (got {})", num(MAX_REPLAN_SECONDS), num(seconds)),
        )
        .into());
    }
    let sheet = validate(log, design, &job.options)?;
    if let Some(f) = &log.following {
        // A plan in hand is one of this job's plans: no longer than the job lets a plan run
        // (its max_cycles, or what its target needs when that is more).
        let cap = u64::from(job.cycle_cap().max(Job { max_cycles: None, ..job.clone() }.cycle_cap()));
        let to = u64::from(f.from_cycle) + f.schedule.cycles();
        if to > cap {
            return Err(FieldError::new(
                "following.schedule",
                format!(
                    "runs to cycle {to} (from_cycle {} and {} cycles), past this job's cap of {cap} cycles (its max_cycles, or twice its target's length in mm and at least 200)",
                    f.from_cycle,
                    f.schedule.cycles()
                ),
            )
            .into());
        }
    }
    let clock = std::time::Instant::now();
    let left = |share: f64| (share * seconds - clock.elapsed().as_secs_f64()).max(0.01);
    // The fit may take up to 40% of the time; planning runs to 85%; what is left answers with
    // the plan in hand or with standing still, so that a control loop always gets an answer.
    let evaluations = job.budget.evaluations;
    // What an answer is owed, past the cap and the job's evaluations if need be.
    let fallback_meter = |seconds: f64| Meter::new(evaluations.max(OWED_EVALUATIONS), seconds.max(FALLBACK_S), cancel);
    let fit_meter = Meter::new(evaluations, left(FIT_SHARE), cancel);
    let mut fit = match fit(&sheet, &job.options, log, &fit_meter) {
        Ok(f) => f,
        Err(Stop::Cancelled) => return Err(InverseError::NoAnswer(Unanswered::Cancelled)),
        Err(_) => {
            // Nothing fitted: the job's options, their residual measured (one run).
            let mut f = fit_at_most(&sheet, &job.options, log, &fallback_meter(MAX_REPLAN_SECONDS), 0)
                .map_err(|s| InverseError::NoAnswer(s.into()))?;
            f.note = Some("the fit ran out of its share of the time: the job's options are used".into());
            f
        }
    };
    if fit.residual_mm > job.tolerance_mm {
        fit.warning = Some(format!(
            "the poses lie {:.1} mm (RMS) from the best fit, more than the tolerance of {} mm: they may not be this sheet's run, or executed not what was run",
            fit.residual_mm,
            num(job.tolerance_mm)
        ));
    }
    let meter = Meter::new(evaluations, left(PLAN_SHARE), cancel);
    let no_answer = |s: Stop| InverseError::NoAnswer(s.into());
    let last = *log.observed.last().expect("validated: at least one observation");
    let from = Vector2::new(last.com[0], last.com[1]);
    let points: Vec<_> = job.target.points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let target = Polyline::new(points);
    let start_com = sheet_start(&sheet, &job.options, &log.executed);
    let joins_at_mm = join(&target, start_com, &log.observed, job.tolerance_mm);
    let rest = rest_of(&target, joins_at_mm, from);
    let start = seen_start(&log.executed, &last);
    let remaining = target.length() - joins_at_mm;
    let derived = rest_job(job, rest.clone(), last.heading_deg, fit.options.clone(), last.cycles_done, seconds);
    let mut cx = Context::new(&derived);
    cx.start_beta_deg = start.beta_deg;
    let fine = Polyline::new(rest.iter().map(|p| Vector2::new(p[0], p[1])).collect()).resampled(HAUSDORFF_STEP_MM);
    let tol = job.tolerance_mm;
    let stay = Schedule { start: Some(start), segments: vec![] };
    let reached_end = remaining <= 0.5 * tol;
    // At the end, standing still is judged, whatever the plan's meter has left.
    let (verified, kept) = if reached_end {
        (refine::judge(&cx, &fine, &sheet, stay, &fallback_meter(left(1.0))).map_err(no_answer)?, false)
    } else {
        // The plan in hand, from here, kept as it is if it still holds.
        let in_hand = log
            .following
            .as_ref()
            .map(|f| after_cycles(&f.schedule, u64::from(last.cycles_done.saturating_sub(f.from_cycle)), start))
            .filter(|s| !s.segments.is_empty());
        let kept = in_hand.clone().and_then(|rest| refine::judge(&cx, &fine, &sheet, rest, &meter).ok());
        if let Some(k) = kept.as_ref().filter(|k| k.score <= tol) {
            (k.clone(), true)
        } else {
            let fresh = super::check(&cx, &fine, design, None, &meter).ok().flatten();
            // Nothing holds in every scenario: also the plan best at the fit alone, judged in
            // every scenario. A plan that misses its worst scenario misses anyway, and the fit
            // is the best estimate of the table there is.
            let at_fit = if [&kept, &fresh].into_iter().flatten().any(|v| v.score <= tol) {
                None
            } else {
                let mut nominal = Context::new(&Job { uncertainty: None, ..derived.clone() });
                nominal.start_beta_deg = start.beta_deg;
                super::check(&nominal, &fine, design, None, &meter)
                    .ok()
                    .flatten()
                    .and_then(|v| refine::judge(&cx, &fine, &sheet, v.schedule, &meter).ok())
            };
            // Robust first, then the plans the sheet runs at the fit and under the job's own
            // options (the next re-plan's check of `executed`) that hold at the fit and run in
            // every scenario, the least worst case winning in both. Then the rest, the least
            // error at the fit winning: the fit is the best estimate of the table there is, and
            // a worst case ruled by the box's far corner steered an S-curve's world at ×0.85
            // into plans of tiny steps that ran out of cycles 58 mm short. A plan the sheet
            // cannot run so is never the answer: standing still is. A new plan replaces the one
            // in hand only if it is better by a hundredth of a mm.
            // Within the re-plan's own time, as every other run here is: the plan may be long.
            let runs = |v: &Verified| {
                v.scenarios.first().is_some_and(|c| c.failure.is_none())
                    && at_fit_mm(v, job.judge).is_finite()
                    && refine::simulate(&sheet, &job.options, &v.schedule, &fallback_meter(left(1.0)))
                        .is_ok_and(|r| r.failure.is_none())
            };
            let rank = |v: &Verified| {
                if v.score <= tol {
                    0
                } else if !runs(v) {
                    3
                } else if holds_at_fit(v, job.judge, tol) && v.scenarios.iter().all(|c| c.failure.is_none()) {
                    1
                } else {
                    2
                }
            };
            let measure = |rank: u8, v: &Verified| if rank < 2 { v.score } else { at_fit_mm(v, job.judge) };
            let ranked = [kept.map(|k| (k, true)), fresh.map(|v| (v, false)), at_fit.map(|v| (v, false))]
                .into_iter()
                .flatten()
                .map(|(v, k)| (rank(&v), v, k));
            let best = ranked.reduce(|a, b| {
                if b.0 < a.0 || (b.0 == a.0 && measure(b.0, &b.1) < measure(a.0, &a.1) - 0.01) { b } else { a }
            });
            let stand = || refine::judge(&cx, &fine, &sheet, stay.clone(), &fallback_meter(0.0)).map_err(no_answer);
            match best {
                Some((rank, v, k)) if rank < 3 => (v, k),
                Some(_) => (stand()?, false),
                // Nothing was checked in time: the plan in hand, judged in what time is left,
                // if the sheet runs it; else standing still, which says how far off that is.
                None => {
                    // At least FALLBACK_S each, past the cap and the job's evaluations if need
                    // be: an answer is owed. Standing still gets a meter of its own, since the
                    // plan in hand may have spent the first.
                    match in_hand
                        .and_then(|rest| refine::judge(&cx, &fine, &sheet, rest, &fallback_meter(left(1.0))).ok())
                        .filter(|k| runs(k))
                    {
                        Some(k) => (k, true),
                        None => (stand()?, false),
                    }
                }
            }
        }
    };
    let met = verified.score <= tol;
    Ok(Replan {
        fit,
        joins_at_mm,
        cycles_done: last.cycles_done,
        target: rest,
        reached_end,
        kept,
        met,
        evaluations: fit_meter.used() + meter.used(),
        seconds: clock.elapsed().as_secs_f64(),
        verified,
    })
}

/// Whether a checked plan holds at the fit itself: its nominal scenario and its fine-step check
/// within the tolerance (as [`super::verdict`] reads them).
fn holds_at_fit(v: &Verified, judge: Judge, tol: f64) -> bool {
    at_fit_mm(v, judge) <= tol
}

/// A checked plan's error at the fit itself: its nominal scenario's, or its fine-step check's
/// if larger.
fn at_fit_mm(v: &Verified, judge: Judge) -> f64 {
    v.scenarios.first().map_or(f64::INFINITY, |c| c.judged(judge)).max(v.convergence.score_mm())
}

/// The shares of a re-plan's time the fit, then the fit and the plan, may take.
const FIT_SHARE: f64 = 0.4;
/// The least time the last answer (the plan in hand, or standing still) is given, seconds.
const FALLBACK_S: f64 = 0.5;
/// Evaluations an owed answer may take even when the job's budget is smaller: judging a plan in
/// every scenario and at the fine step takes a few.
const OWED_EVALUATIONS: u64 = 64;
const PLAN_SHARE: f64 = 0.85;

/// The sheet's COM at the start of `schedule`, before its first step.
fn sheet_start(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule) -> Vector2<f64> {
    Runner::starting(sheet, options, schedule, false).run().start_com
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycles_are_cut_and_skipped_across_segments() {
        let s = Schedule {
            start: None,
            segments: vec![
                Segment { beta_min: 150.0, beta_max: 170.0, cycles: 3 },
                Segment { beta_min: 140.0, beta_max: 175.0, cycles: 4 },
            ],
        };
        let head = first_cycles(&s, 5);
        assert_eq!(head.segments.iter().map(|s| s.cycles).collect::<Vec<_>>(), vec![3, 2]);
        let start = Start::flat([1.0, 2.0], 3.0);
        let tail = after_cycles(&s, 5, start);
        assert_eq!(tail.segments, vec![Segment { beta_min: 140.0, beta_max: 175.0, cycles: 2 }]);
        assert_eq!(head.cycles() + tail.cycles(), s.cycles());
        assert!(after_cycles(&s, 7, start).segments.is_empty());
    }
}
