//! What every evaluation of the search shares: the target resampled for planning, the job's
//! scenarios, and a design's primitives under each scenario's friction, on which its plans are
//! replayed and the one to run chosen.

use crate::inverse::job::{Bounds, Job};
use crate::inverse::planner::{Plan, PlanSpec};
use crate::inverse::primitives::{Grid, Library, curvatures_needed, representatives};
use crate::inverse::robust::{Scenario, scenarios};
use crate::inverse::target::{Polyline, hausdorff_of};
use crate::inverse::turns::{Seen, Turn, Turns, radius_of};
use crate::model::analysis::analyze_validated;
use crate::model::crawl::{Crawler, Failure};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;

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
#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::planner::{plan, plans};
    use crate::inverse::search::invalidity;
    use rand::{Rng, SeedableRng, rngs::StdRng};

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
