//! The fit of the table's friction ratio and the pouch's β offset to the poses seen: least
//! squares against the exact model, a grid, lines and Nelder–Mead, thinned so that a long run
//! costs the fit no more than the β steps it is allowed.

use super::log::{after_cycles, first_cycles, seen_start};
use super::{BETA_OFFSET_RANGE_DEG, FRICTION_RATIO_RANGE, MAX_REPLAN_SECONDS, Observation, RunLog};
use crate::inverse::budget::{Meter, Stop};
use crate::inverse::robust::scaled_friction;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Runner, Schedule, Segment};
use crate::model::sheet::FlatSheet;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::Vector2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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
pub(super) fn fit_at_most(
    sheet: &FlatSheet,
    base: &ModelOptions,
    log: &RunLog,
    meter: &Meter,
    most: usize,
) -> Result<Fit, Stop> {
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
