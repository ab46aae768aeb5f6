//! The geometry search: which sheet to cut. Every candidate design is analysed once, its
//! primitives planned against the target, and scored by the planner's estimate of the
//! Hausdorff error (mm). A seeded screen of random designs (and any stored ones) starts a particle swarm
//! (argmin), Nelder–Mead polishes the best. The work is metered in evaluations, reserved a batch
//! at a time so that the same seed and budget give the same answer on any number of threads.

use super::budget::{Meter, Stop};
use super::job::{Bounds, Fabrication, Job, SheetMeasures};
use super::planner::{Plan, PlanSpec, plans};
use super::primitives::{Grid, Library, curvatures_needed, representatives};
use super::robust::{Scenario, scenarios};
use super::target::{Polyline, hausdorff_of};
use super::turns::{Seen, Turn, Turns, radius_of};
use crate::model::analysis::analyze_validated;
use crate::model::crawl::{Crawler, Failure};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use argmin::core::PopulationState;
use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::{Particle, ParticleSwarm};
use nalgebra::Vector2;
use rand::{Rng, SeedableRng, rngs::StdRng};
use rayon::prelude::*;
use std::sync::Mutex;

/// What every evaluation shares: the target, the planner's settings, the options.
pub struct Context {
    pub job: Job,
    /// The job's bounds narrowed to what can be made.
    pub bounds: Bounds,
    /// Every scenario an answer is judged in, nominal first, with its options.
    pub scenarios: Vec<(Scenario, ModelOptions)>,
    /// The target resampled for planning, and the curvatures it asks for.
    pub coarse: Polyline,
    pub needs: Vec<f64>,
    /// The options the analyses run with: the job's, analysing down to the bottom of its β range.
    pub options: ModelOptions,
    /// The β the pouch holds at the start, degrees, when the sheet starts folded (a re-plan's
    /// sheet, seen mid-run); None: flat.
    pub start_beta_deg: Option<f64>,
    /// The tightest robust turns of the designs scored so far.
    pub seen: Seen,
}

/// Spacing of the target's points when planning, mm.
pub const PLAN_STEP_MM: f64 = 2.0;

/// Finished plans a planner's pass offers to be judged in the scenarios (chosen among 1, 3, 6
/// and 12 on the example jobs under three seeds, then checked on the held-out jobs:
/// docs/benchmarks.md).
const PLANS_KEPT: usize = 3;

impl Context {
    /// The context of a valid job.
    pub fn new(job: &Job) -> Context {
        let points: Vec<_> = job.target.points.iter().map(|p| nalgebra::Vector2::new(p[0], p[1])).collect();
        let coarse = Polyline::new(points.clone()).resampled(PLAN_STEP_MM);
        let needs = curvatures_needed(&points, (coarse.length() / 20.0).clamp(5.0, 40.0));
        let mut options = job.options.clone();
        options.analysis.beta_min_deg = job.beta_range[0].max(options.step_deg).min(179.0);
        let scenarios = scenarios(job.uncertainty.as_ref()).into_iter().map(|s| (s, s.options(&job.options))).collect();
        let bounds = job.search_bounds().unwrap_or(job.bounds);
        Context {
            job: job.clone(),
            bounds,
            scenarios,
            coarse,
            needs,
            options,
            start_beta_deg: None,
            seen: Seen::default(),
        }
    }

    /// The planner's settings: `beam` nodes kept at each of `stations`, `relax` to keep
    /// straying nodes when nothing else reaches the end.
    pub fn spec(&self, libraries: &Libraries, beam: usize, stations: usize, relax: bool) -> PlanSpec {
        let library = &libraries.nominal;
        let fragility = &libraries.fragility;
        PlanSpec {
            max_segments: self.job.max_segments as usize,
            max_cycles: self.job.cycle_cap(),
            heading: self.job.start.map(|s| s.heading_deg.to_radians()),
            beam,
            stations,
            windows: representatives(library, &self.needs, 50.0, if relax { 3 } else { 1 }, fragility),
            tolerance_mm: self.job.tolerance_mm,
            relax,
            // About 20 ms of planning for a quick score, ten times that for a careful plan.
            work: if relax { 400_000 } else { 40_000 },
            // Only the scenarios tell nearly equal plans apart.
            keep: if self.scenarios.len() > 1 { PLANS_KEPT } else { 1 },
        }
    }

    /// The nominal primitives of a design and the bottom of their analysis: one analysis, or two
    /// when the first meets a facet collision inside the β range (the second stops above it).
    /// Returns them and the analyses run.
    fn nominal_library(&self, design: &Design) -> (Option<(Library, f64)>, u64) {
        let Ok(sheet) = FlatSheet::new(design) else { return (None, 0) };
        let step = self.options.step_deg;
        let mut options = self.options.clone();
        let hi = self.job.beta_range[1];
        for run in 1..=2 {
            let analysis = analyze_validated(&sheet, &options);
            if breaks_symmetry(design, &analysis) {
                return (None, run);
            }
            match analysis.report.failure {
                None | Some(Failure::NoAnchor) => {
                    return (
                        self.library_of(&sheet, &analysis, &options).map(|l| (l, options.analysis.beta_min_deg)),
                        run,
                    );
                }
                Some(_) => {
                    let Some(at) = analysis.report.failure_beta else { return (None, run) };
                    let bottom = ((at + 2.0 * step) / step).ceil() * step;
                    if run == 2 || bottom > hi - 2.0 {
                        return (None, run);
                    }
                    options.analysis.beta_min_deg = bottom;
                }
            }
        }
        (None, 2)
    }

    fn library_of(
        &self,
        sheet: &FlatSheet,
        analysis: &crate::model::analysis::Analysis,
        options: &ModelOptions,
    ) -> Option<Library> {
        let flat = Crawler::new(sheet, options).support().com();
        let step = options.step_deg;
        // Windows lie in the job's β range; the analysis reaches a little below it, where a
        // pouch that overshoots takes them.
        let lo = self.job.beta_range[0].max(options.analysis.beta_min_deg);
        let grid = Grid {
            stride: (1.0 / step).round().max(1.0) as usize,
            beta_range: [lo, self.job.beta_range[1]],
            min_width: self.job.min_window_deg,
        };
        Library::from_analysis(analysis, flat, grid)
    }

    /// The primitives of a design under every scenario's friction: the nominal library, and one
    /// for each other friction ratio the scenarios name (None where that analysis fails).
    pub fn libraries(&self, design: &Design) -> (Option<Libraries>, u64) {
        let (libraries, runs) = self.tables(design);
        let libraries = libraries.map(|mut l| {
            (l.fragility, l.turns) = self.spread(&l);
            l
        });
        (libraries, runs)
    }

    /// [`Context::libraries`] without the windows' spread over the scenarios.
    pub fn tables(&self, design: &Design) -> (Option<Libraries>, u64) {
        let (found, runs) = self.nominal_library(design);
        let Some((nominal, bottom)) = found else { return (None, runs) };
        let Ok(sheet) = FlatSheet::new(design) else { return (None, runs) };
        // In parallel: the polish scores one design at a time.
        let tables: Vec<(f64, Option<Library>)> = self
            .other_frictions()
            .par_iter()
            .map(|&(ratio, options)| {
                let mut options = options.clone();
                options.analysis.beta_min_deg = bottom;
                let analysis = analyze_validated(&sheet, &options);
                let ok = matches!(analysis.report.failure, None | Some(Failure::NoAnchor))
                    && !breaks_symmetry(design, &analysis);
                (ratio, if ok { self.library_of(&sheet, &analysis, &options) } else { None })
            })
            .collect();
        let runs = runs + tables.len() as u64;
        (Some(Libraries { nominal, tables, fragility: Vec::new(), turns: Turns::default() }), runs)
    }

    /// Each nominal window's worst drift over the scenarios, in tolerances (the cycles the
    /// target's length takes at its step, times how far one cycle's step and turn, its turn
    /// over half the target, move in the worst scenario), and the design's tightest robust
    /// turns. Empty fragility with no scenarios.
    fn spread(&self, libraries: &Libraries) -> (Vec<f64>, Turns) {
        let nominal = &libraries.nominal;
        let length = self.coarse.length();
        let tol = self.job.tolerance_mm;
        let mut turns = Turns::default();
        let fragility = nominal
            .windows()
            .iter()
            .enumerate()
            .map(|(w, window)| {
                let cycles = length / window.step.norm().max(1e-3);
                let mut worst = 0.0f64;
                let mut robust = Some(Turn { radius_mm: radius_of(window.step, window.turn), spread: 0.0 });
                for moved in self.moved(libraries, w) {
                    worst = worst.max(moved.map_or(f64::INFINITY, |(step, turn)| {
                        (step - window.step).norm() + (turn - window.turn).abs() * 0.5 * length
                    }));
                    // A turn is robust while it keeps its sense in every scenario.
                    robust = match (robust, moved) {
                        (Some(t), Some((step, turn))) if turn * window.turn > 0.0 => Some(Turn {
                            radius_mm: t.radius_mm.max(radius_of(step, turn)),
                            spread: t.spread.max((turn / window.turn - 1.0).abs()),
                        }),
                        _ => None,
                    };
                }
                if let Some(t) = robust {
                    turns.offer(window.turn, t);
                }
                (cycles * worst / tol).min(1e6)
            })
            .collect();
        (if self.scenarios.len() == 1 { Vec::new() } else { fragility }, turns)
    }

    /// Nominal window `w`'s cycle, step and turn, in each scenario but the nominal: on its
    /// friction's library with its β shifts (None where that scenario cannot run it).
    pub fn moved<'s>(
        &'s self,
        libraries: &'s Libraries,
        w: usize,
    ) -> impl Iterator<Item = Option<(Vector2<f64>, f64)>> + 's {
        let (lo, hi) = (libraries.nominal.windows()[w].beta_min, libraries.nominal.beta_max(w));
        self.scenarios[1..].iter().map(move |(s, _)| {
            libraries
                .get(s.friction_ratio)
                .and_then(|l| l.cycle_between(lo + s.beta_min_deg, (hi + s.beta_max_deg).min(180.0)))
        })
    }

    /// Whether a straight path from the target's start to its end is within the tolerance: the
    /// one kind of target a sheet that cannot turn can follow.
    pub fn straight(&self) -> bool {
        let chord = Polyline::new(vec![self.coarse.start(), self.coarse.end()]);
        hausdorff_of(&self.coarse, &chord, PLAN_STEP_MM) <= self.job.tolerance_mm
    }

    /// The most analyses [`Context::libraries`] runs for one design.
    pub fn max_analyses(&self) -> u64 {
        2 + self.other_frictions().len() as u64
    }

    /// The friction ratios the scenarios name besides the nominal, each once, with the options
    /// of its first scenario.
    fn other_frictions(&self) -> Vec<(f64, &ModelOptions)> {
        let mut ratios: Vec<(f64, &ModelOptions)> = Vec::new();
        for (s, options) in &self.scenarios {
            if s.friction_ratio != 1.0 && !ratios.iter().any(|(f, _)| *f == s.friction_ratio) {
                ratios.push((s.friction_ratio, options));
            }
        }
        ratios
    }

    /// The plan of `plans` to run, and its worst error over the scenarios: of those whose worst
    /// scenario is within the tolerance, the one of fewest segments (a straight line stays one
    /// segment); else the one whose worst scenario is closest to the target. The first of
    /// equals.
    pub fn plan_to_run(&self, libraries: &Libraries, plans: impl IntoIterator<Item = Plan>) -> Option<(f64, Plan)> {
        let tol = self.job.tolerance_mm;
        let rank = |(e, p): &(f64, Plan)| if *e <= tol { (0, p.segments.len(), *e) } else { (1, 0, *e) };
        plans.into_iter().map(|p| (self.robust_error(libraries, &p), p)).min_by(|a, b| {
            let (x, y) = (rank(a), rank(b));
            x.0.cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.total_cmp(&y.2))
        })
    }

    /// A plan's worst error over the scenarios, each replayed on its friction's library with
    /// its β shifts (mm, against the coarse target; infinite where a scenario cannot run).
    pub fn robust_error(&self, libraries: &Libraries, plan: &Plan) -> f64 {
        let segments: Vec<(f64, f64, u32)> = plan
            .segments
            .iter()
            .map(|s| (libraries.nominal.windows()[s.window].beta_min, libraries.nominal.beta_max(s.window), s.cycles))
            .collect();
        let start = self.coarse.start();
        let mut worst = plan.error_mm;
        for (s, _) in self.scenarios.iter().filter(|(s, _)| !s.is_nominal()) {
            let library = libraries.get(s.friction_ratio);
            let moved: Vec<(f64, f64, u32)> = segments
                .iter()
                .map(|&(lo, hi, n)| (lo + s.beta_min_deg, (hi + s.beta_max_deg).min(180.0), n))
                .collect();
            let e = library
                .and_then(|l| l.replay(&moved, start, plan.heading))
                .map_or(f64::INFINITY, |path| hausdorff_of(&self.coarse, &Polyline::new(path), PLAN_STEP_MM));
            worst = worst.max(e);
        }
        worst
    }
}

/// Whether a symmetric design's analysis leaves its mirror line: the model broke a tie between
/// mirror-image contacts, which a real sheet, never cut exactly, breaks either way.
fn breaks_symmetry(design: &Design, analysis: &crate::model::analysis::Analysis) -> bool {
    design.is_symmetric()
        && analysis.steps.iter().any(|s| s.pose.phi.abs() > 1e-9 || (s.com.x - 0.5 * design.b).abs() > 1e-6)
}

/// A design's primitives: the nominal library the planner plans on, and the libraries of the
/// other friction ratios that plans are replayed on.
pub struct Libraries {
    pub nominal: Library,
    tables: Vec<(f64, Option<Library>)>,
    /// Each nominal window's drift over the scenarios ([`Context::spread`]).
    fragility: Vec<f64>,
    /// The robust turns the design makes.
    pub turns: Turns,
}

impl Libraries {
    /// The library of a friction ratio's factor (1: nominal); None where its analysis failed.
    pub fn get(&self, friction_ratio: f64) -> Option<&Library> {
        if friction_ratio == 1.0 {
            Some(&self.nominal)
        } else {
            self.tables.iter().find(|(f, _)| *f == friction_ratio).and_then(|(_, l)| l.as_ref())
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::planner::plan;

    /// Two symmetric sheets: one crawls along its mirror line, anchored on the valley crease's
    /// end; the other's model motion leaves the line (the model anchors one of two mirror-image
    /// edges), so the search does not offer it. Its unsymmetric neighbour is offered.
    #[test]
    fn a_symmetric_sheet_is_offered_only_when_its_motion_is_symmetric() {
        let cx = Context::new(&Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 8.0));
        let sheet = |theta1: f64, h: f64, y_v: f64| Design {
            b: 90.0,
            h,
            theta1,
            theta2: 180.0 - theta1,
            theta3: 180.0 - theta1,
            theta_v: 270.0,
            x_v: 45.0,
            y_v,
        };
        let along = sheet(117.41264789019966, 108.19440296287675, 34.71059465874287);
        let off = sheet(119.37360905298499, 109.34731983305215, 93.81568277797297);
        assert!(along.is_symmetric() && off.is_symmetric());
        let (libraries, _) = cx.libraries(&along);
        let libraries = libraries.expect("the symmetric motion is offered");
        assert!(libraries.nominal.windows().iter().all(|w| w.turn.abs() < 1e-9 && w.step.x.abs() < 1e-6));
        assert!(cx.libraries(&off).0.is_none());
        let nudged = Design { x_v: 45.5, ..off };
        assert!(!nudged.is_symmetric() && cx.libraries(&nudged).0.is_some());
    }

    /// Every symmetric design the search is offered goes straight along its mirror line, in
    /// every window of every friction's library.
    #[test]
    fn offered_symmetric_designs_go_straight_in_every_window() {
        let cx = Context::new(&Job::new(vec![[0.0, 0.0], [400.0, 0.0]], 8.0));
        let mut rng = StdRng::seed_from_u64(11);
        let (mut offered, mut refused) = (0, 0);
        for _ in 0..200 {
            let x: Vec<f64> = (0..cx.bounds.dimensions()).map(|_| rng.random()).collect();
            let design = cx.bounds.design(&x).symmetrized();
            if invalidity(&design, &cx.job.fabrication) > 0.0 || design.validate().is_err() {
                continue;
            }
            let Some(libraries) = cx.libraries(&design).0 else {
                refused += 1;
                continue;
            };
            for library in
                std::iter::once(&libraries.nominal).chain(libraries.tables.iter().filter_map(|(_, l)| l.as_ref()))
            {
                for w in library.windows() {
                    assert!(
                        w.turn.abs() < 1e-9 && w.step.x.abs() < 1e-6,
                        "{design:?}: a window turns {} and steps {}",
                        w.turn,
                        w.step
                    );
                }
            }
            offered += 1;
        }
        assert!(offered >= 5 && refused >= 1, "{offered} offered, {refused} refused");
    }

    /// Judging a pass's finished plans in the scenarios keeps the planner's own best among them
    /// (first), so a design is never judged worse than by that plan alone: a miss no farther
    /// off, a met plan never traded for one of more segments. On some designs another plan
    /// holds up better.
    #[test]
    fn a_design_is_scored_by_the_best_in_the_scenarios_of_its_finished_plans() {
        let job = Job::new(vec![[0.0, 0.0], [150.0, 0.0], [150.0, -150.0]], 8.0);
        let cx = Context::new(&job);
        let mut rng = StdRng::seed_from_u64(7);
        let (mut scored, mut better) = (0, 0);
        while scored < 12 {
            let x: Vec<f64> = (0..cx.bounds.dimensions()).map(|_| rng.random()).collect();
            let design = cx.bounds.design(&x);
            if invalidity(&design, &job.fabrication) > 0.0 {
                continue;
            }
            let (Some(libraries), _) = cx.libraries(&design) else { continue };
            let spec = cx.spec(&libraries, 4, 14, false);
            assert_eq!(spec.keep, PLANS_KEPT);
            let offered = plans(&libraries.nominal, &cx.coarse, &spec, &|| false);
            let Some(first) = plan(&libraries.nominal, &cx.coarse, &PlanSpec { keep: 1, ..spec }, &|| false) else {
                continue;
            };
            assert_eq!(offered[0], first);
            let (e, chosen) = cx.plan_to_run(&libraries, offered.clone()).unwrap();
            let alone = cx.robust_error(&libraries, &first);
            let tol = job.tolerance_mm;
            if alone <= tol {
                assert!(
                    e <= tol && chosen.segments.len() <= first.segments.len(),
                    "{e} in {} segments against {alone} in {}",
                    chosen.segments.len(),
                    first.segments.len()
                );
            } else {
                assert!(e <= alone, "{e} against {alone}");
            }
            assert!(offered.contains(&chosen));
            scored += 1;
            better += usize::from(e < alone);
        }
        assert!(better > 0, "no design's score changed");
    }
}
