//! The geometry search: which sheet to cut. Every candidate design is analysed once, its
//! primitives planned against the target, and scored by the planner's estimate of the
//! Hausdorff error (mm). A seeded screen of random designs (and any stored ones) starts a particle swarm
//! (argmin), Nelder–Mead polishes the best. The work is metered in evaluations, reserved a batch
//! at a time so that the same seed and budget give the same answer on any number of threads.

mod context;

pub use context::{Context, Libraries, PLAN_STEP_MM};

use super::budget::{Meter, Stop};
use super::job::{Fabrication, SheetMeasures};
use super::planner::{Plan, plans};
use crate::model::design::Design;
use crate::model::sheet::FlatSheet;
use argmin::core::PopulationState;
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::{Particle, ParticleSwarm};
use rand::{Rng, SeedableRng, rngs::StdRng};
use rayon::prelude::*;
use std::sync::Mutex;

/// One scored design: its place in the search box, the design, the planner's error (mm), and
/// the plan.
#[derive(Clone, Debug)]
pub struct Scored {
    pub x: Vec<f64>,
    pub design: Design,
    pub cost: f64,
    pub plan: Option<Plan>,
}

/// How far a design is from valid and buildable (0 when it is both): degrees and mm beyond the
/// limits.
fn invalidity(d: &Design, fabrication: &Fabrication) -> f64 {
    let t4 = d.theta4();
    let over = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
    let invalid = over(t4, 1.0, 179.0)
        + (d.theta2 + d.theta3 - 179.0).max(0.0)
        + over(d.y_v, 0.5, d.h - 0.5)
        + over(d.x_v, 0.5, d.b - 0.5);
    if invalid > 0.0 {
        return invalid + 100.0;
    }
    FlatSheet::new(d).map_or(100.0, |sheet| fabrication.shortfall(&SheetMeasures::of(&sheet)))
}

/// Costs of designs with no plan, above any planned error (mm; a target is at most 10 m long):
/// invalid (plus how far from valid), failing the analysis, making no progress.
const INVALID: f64 = 1e8;
const CANNOT_CRAWL: f64 = 1e7;
const CANNOT_FOLLOW: f64 = 1e6;

/// Scores a design by a quick plan: the planner's estimate of its Hausdorff error, mm. Returns
/// the score and the analyses it ran.
pub fn score(cx: &Context, x: &[f64], beam: usize, stations: usize, stop: &dyn Fn() -> bool) -> (Scored, u64) {
    let design = cx.bounds.design(x);
    let bad = invalidity(&design, &cx.job.fabrication);
    if bad > 0.0 || design.validate().is_err() {
        return (Scored { x: x.to_vec(), design, cost: INVALID + bad, plan: None }, 0);
    }
    let (libraries, runs) = cx.libraries(&design);
    if let Some(libs) = &libraries {
        cx.seen.offer(x, &design, &libs.turns);
    }
    let best = libraries.as_ref().and_then(|libs| {
        cx.plan_to_run(libs, plans(&libs.nominal, &cx.coarse, &cx.spec(libs, beam, stations, false), stop))
    });
    let cost = match (&libraries, &best) {
        (None, _) => CANNOT_CRAWL,
        (Some(_), None) => CANNOT_FOLLOW,
        (Some(_), Some((e, _))) => e.min(CANNOT_FOLLOW / 2.0),
    };
    let plan = best.map(|(_, p)| p);
    (Scored { x: x.to_vec(), design, cost, plan }, runs)
}

/// The best designs seen, kept in a deterministic order (by cost, then position).
pub struct Archive {
    best: Mutex<Vec<Scored>>,
    size: usize,
}

impl Archive {
    pub fn new(size: usize) -> Archive {
        Archive { best: Mutex::new(Vec::new()), size }
    }

    pub fn add(&self, s: Scored) {
        let mut best = self.best.lock().unwrap_or_else(|p| p.into_inner());
        if best.iter().any(|b| b.x == s.x) {
            return;
        }
        best.push(s);
        best.sort_by(|a, b| {
            a.cost.total_cmp(&b.cost).then_with(|| a.x.partial_cmp(&b.x).unwrap_or(std::cmp::Ordering::Equal))
        });
        best.truncate(self.size);
    }

    pub fn top(&self, n: usize) -> Vec<Scored> {
        self.best.lock().unwrap_or_else(|p| p.into_inner()).iter().take(n).cloned().collect()
    }
}

/// The cost of an evaluation the budget refused.
const REFUSED: f64 = 1e12;

/// The objective argmin's solvers call: scores designs and meters the analyses.
struct Objective<'a> {
    cx: &'a Context,
    meter: &'a Meter<'a>,
    archive: &'a Archive,
    beam: usize,
    stations: usize,
    /// Why the objective last refused a batch: the solvers see only an error.
    stop: &'a Mutex<Option<Stop>>,
}

impl Objective<'_> {
    fn evaluate(&self, xs: &[&Vec<f64>]) -> Result<Vec<f64>, Error> {
        // The most analyses a design may take; what is not used is given back.
        let reserved = self.cx.max_analyses() * xs.len() as u64;
        let refuse = |stop: Stop| {
            *self.stop.lock().unwrap_or_else(|p| p.into_inner()) = Some(stop);
            Error::msg(format!("{stop:?}"))
        };
        self.meter.reserve(reserved).map_err(refuse)?;
        // A cancel or the deadline stops the batch within one design's work.
        let scored: Vec<Option<(Scored, u64)>> = xs
            .par_iter()
            .map(|x| {
                self.meter
                    .interrupted()
                    .is_none()
                    .then(|| score(self.cx, x, self.beam, self.stations, &|| self.meter.interrupted().is_some()))
            })
            .collect();
        self.meter.refund(reserved - scored.iter().flatten().map(|s| s.1).sum::<u64>());
        if let Some(stop) = self.meter.interrupted() {
            return Err(refuse(stop));
        }
        Ok(scored
            .into_iter()
            .flatten()
            .map(|(s, _)| {
                let c = s.cost;
                self.archive.add(s);
                c
            })
            .collect())
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    /// Nelder–Mead's calls. Its start-up unwraps the cost, so a refused evaluation is a cost no
    /// design reaches rather than an error; the round sees the refusal in `stop`.
    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        let clamped: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        // Outside the box: the clamped design's cost plus a wall, so Nelder–Mead comes back.
        let wall: f64 = x.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2) * 1e3).sum();
        Ok(self.evaluate(&[&clamped]).map_or(REFUSED, |c| c[0]) + wall)
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: std::borrow::Borrow<Vec<f64>> + argmin::core::SyncAlias,
    {
        let xs: Vec<&Vec<f64>> = params.iter().map(|p| p.borrow()).collect();
        self.evaluate(&xs)
    }
}

/// The search's knobs: sizes of the screen, the swarm and the planner's beam.
#[derive(Clone, Copy, Debug)]
pub struct Effort {
    pub screen: usize,
    pub particles: usize,
    pub iterations: u64,
    pub polish_iterations: u64,
    pub beam: usize,
    pub stations: usize,
}

impl Default for Effort {
    fn default() -> Self {
        Effort { screen: 192, particles: 24, iterations: 25, polish_iterations: 40, beam: 4, stations: 14 }
    }
}

/// Whether the search goes on after a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pause {
    Go,
    Halt,
}

/// For a straight target, one design in this many of a screen's random ones is replaced by its
/// symmetric twin ([`Design::symmetrized`]). Set once, before any measurement, and not tuned.
const SYMMETRIC_EVERY: usize = 8;

/// The random stream of a job's round: each round draws its own.
pub fn stream(seed: u64, round: u64) -> u64 {
    seed ^ round.wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// One round of the search: screen `starts` and random designs, swarm from the best, polish the
/// best. Everything scored goes into `archive`; `checkpoint` runs after the screen and after
/// the swarm (to check the best answers exactly) and may halt the round. `stream` seeds its
/// random stream ([`stream`]).
pub fn round(
    cx: &Context,
    meter: &Meter,
    archive: &Archive,
    starts: &[Vec<f64>],
    effort: Effort,
    stream: u64,
    checkpoint: &mut dyn FnMut() -> Pause,
) -> Result<Pause, Stop> {
    let dims = cx.bounds.dimensions();
    let stop = Mutex::new(None);
    let objective = Objective { cx, meter, archive, beam: effort.beam, stations: effort.stations, stop: &stop };
    let mut rng = StdRng::seed_from_u64(stream);
    // The solvers stop when the objective refuses a batch: the budget, the clock or a cancel.
    let fail = |_: Error| stop.lock().unwrap_or_else(|p| p.into_inner()).unwrap_or(Stop::Evaluations);
    if dims == 0 {
        objective.evaluate(&[&Vec::new()]).map_err(fail)?;
        return Ok(checkpoint());
    }
    // The screen: the starts, then random designs; fewer when the budget is small (each may
    // take two analyses).
    let size = effort.screen.max(starts.len()).min((meter.search_left() / cx.max_analyses()).max(1) as usize);
    let mut screen: Vec<Vec<f64>> = starts.iter().take(size).cloned().collect();
    // For a straight target, some are their symmetric twins where the bounds hold them: a sheet
    // that is its own mirror image goes straight in every scenario (and can do nothing else).
    let twins = cx.straight();
    while screen.len() < size {
        let x: Vec<f64> = (0..dims).map(|_| rng.random::<f64>()).collect();
        let twin = if twins && screen.len().is_multiple_of(SYMMETRIC_EVERY) {
            cx.bounds.position(&cx.bounds.design(&x).symmetrized())
        } else {
            None
        };
        screen.push(twin.unwrap_or(x));
    }
    let refs: Vec<&Vec<f64>> = screen.iter().collect();
    let costs = objective.evaluate(&refs).map_err(fail)?;
    let mut ranked: Vec<(f64, Vec<f64>)> = costs.into_iter().zip(screen).collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal)));
    if checkpoint() == Pause::Halt {
        return Ok(Pause::Halt);
    }

    // The swarm starts from the best of the screen, with random velocities.
    let population: Vec<Particle<Vec<f64>, f64>> = ranked
        .iter()
        .take(effort.particles)
        .map(|(c, x)| Particle::new(x.clone(), *c, (0..dims).map(|_| rng.random_range(-0.1..0.1)).collect()))
        .collect();
    let particles = population.len();
    let swarm = ParticleSwarm::new((vec![0.0; dims], vec![1.0; dims]), particles)
        .with_rng_generator(StdRng::seed_from_u64(rng.random()));
    let result = Executor::new(objective, swarm)
        .configure(|state: PopulationState<Particle<Vec<f64>, f64>, f64>| {
            state.population(population).max_iters(effort.iterations)
        })
        .run();
    result.map_err(fail)?;
    if checkpoint() == Pause::Halt {
        return Ok(Pause::Halt);
    }

    // Nelder–Mead from the best so far, a simplex of a tenth of the box.
    let Some(best) = archive.top(1).into_iter().next() else { return Ok(Pause::Go) };
    let mut simplex = vec![best.x.clone()];
    for i in 0..dims {
        let mut v = best.x.clone();
        v[i] = if v[i] + 0.1 <= 1.0 { v[i] + 0.1 } else { v[i] - 0.1 };
        simplex.push(v);
    }
    let objective = Objective { cx, meter, archive, beam: effort.beam, stations: effort.stations, stop: &stop };
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-4).map_err(fail)?;
    Executor::new(objective, solver).configure(|s| s.max_iters(effort.polish_iterations)).run().map_err(fail)?;
    if let Some(refused) = *stop.lock().unwrap_or_else(|p| p.into_inner()) {
        return Err(refused);
    }
    Ok(checkpoint())
}
