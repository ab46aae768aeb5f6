//! Every answer checked by the exact model, under every scenario of the job's uncertainty and
//! at a fine β step: a plan becomes a schedule, the schedule is simulated in each scenario, the
//! start heading is turned to fit the worst case (the model is the same in every direction, so
//! turning the start turns every path about it, exactly), the cycle counts are mended one at a
//! time, segments that add nothing are merged, and the result is judged by its worst case.

use super::budget::{Meter, Stop};
use super::job::Judge;
use super::planner::Plan;
use super::primitives::Library;
use super::robust::Scenario;
use super::search::{Context, PLAN_STEP_MM};
use super::target::{HAUSDORFF_STEP_MM, PathError, Polyline, judged_of, path_error_until};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{FailureAt, MAX_STEPS, Run, Runner, Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;
use std::sync::Arc;

/// The step of the convergence check, degrees (or half the job's step, if that is finer).
pub const FINE_STEP_DEG: f64 = 0.05;
/// The fine-step path may differ from the reported one by this share of the tolerance.
pub const CONVERGENCE_SHARE: f64 = 0.1;

/// Schedules whose worst case is within this many tolerances are mended cycle by cycle.
const MENDABLE: f64 = 3.0;

/// One scenario's run of the answer.
#[derive(Clone, Debug)]
pub struct Checked {
    pub scenario: Scenario,
    /// None when the crawler cannot run the schedule in this scenario.
    pub error: Option<PathError>,
    /// Hausdorff error of the COM at every step, mm.
    pub swept_mm: Option<f64>,
    pub failure: Option<FailureAt>,
    /// The start, then every cycle's end.
    pub path: Vec<Vector2<f64>>,
}

impl Checked {
    /// The error that decides `met` under `judge`, mm (infinite when the run failed).
    pub fn judged(&self, judge: Judge) -> f64 {
        match (judge, self.error, self.swept_mm) {
            (_, None, _) => f64::INFINITY,
            (Judge::CycleEnds, Some(e), _) => e.judged_mm(),
            (Judge::Swept, Some(e), Some(s)) => s.max(e.final_mm),
            (Judge::Swept, Some(e), None) => e.judged_mm(),
        }
    }
}

/// The nominal schedule again at a fine β step.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, utoipa::ToSchema)]
pub struct Convergence {
    pub step_deg: f64,
    /// Hausdorff distance between the fine-step path and the reported one (under the job's
    /// judge), mm; None when the fine run failed or would take too many steps.
    pub error_mm: Option<f64>,
    /// The fine-step path's error against the target (judge's measure), mm.
    pub target_mm: Option<f64>,
}

impl Convergence {
    /// The fine step's part of an answer's score, mm: the fine-step path's error against the
    /// target, and the convergence error over its share (infinite when the fine run failed).
    pub fn score_mm(&self) -> f64 {
        self.target_mm.unwrap_or(f64::INFINITY).max(self.error_mm.map_or(f64::INFINITY, |e| e / CONVERGENCE_SHARE))
    }
}

/// A schedule checked by the exact model in every scenario.
#[derive(Clone, Debug)]
pub struct Verified {
    pub design: Design,
    pub schedule: Schedule,
    /// The nominal run, and its errors.
    pub run: Run,
    pub error: PathError,
    pub swept_mm: f64,
    /// Nominal first, as [`super::robust::scenarios`] lists them.
    pub scenarios: Vec<Checked>,
    /// Index of the worst scenario, and its error under the judge.
    pub worst: usize,
    pub worst_mm: f64,
    pub convergence: Convergence,
    /// One figure that is within the tolerance exactly when the answer is met: the worst
    /// scenario, the fine-step path's error, and the convergence error over its share.
    pub score: f64,
}

/// The predicted path of a run: the start COM, then every cycle's end.
pub fn path_of(run: &Run) -> Vec<Vector2<f64>> {
    std::iter::once(run.start_com).chain(run.cycles.iter().map(|c| c.com)).collect()
}

/// The schedule a plan stands for, starting from the target's first point (folded at
/// `start_beta_deg`, if given). The library's windows are the β the sheet reaches; the
/// schedule asks for them less the pouch's calibration error (`options.beta_offset_deg`).
pub fn schedule_of(
    library: &Library,
    plan: &Plan,
    start: Vector2<f64>,
    start_beta_deg: Option<f64>,
    beta_offset_deg: f64,
) -> Schedule {
    let asked = |beta: f64| (beta - beta_offset_deg).clamp(0.0, 180.0);
    Schedule {
        start: Some(Start {
            com: [start.x, start.y],
            heading_deg: plan.heading.to_degrees(),
            beta_deg: start_beta_deg,
        }),
        segments: plan
            .segments
            .iter()
            .map(|s| Segment {
                beta_min: asked(library.windows()[s.window].beta_min),
                beta_max: asked(library.beta_max(s.window)),
                cycles: s.cycles,
            })
            .collect(),
    }
}

/// Runs a schedule exactly, checking the cancel flag and the clock every cycle (the budget's
/// evaluations are reserved by the caller). `trace` keeps every step's COM. Err when the time
/// is up or the job was cancelled.
fn execute(
    sheet: &FlatSheet,
    options: &ModelOptions,
    schedule: &Schedule,
    meter: &Meter,
    trace: bool,
) -> Result<Run, Stop> {
    execute_while(sheet, options, schedule, meter, trace, &|_| true)
}

/// [`execute`], ended early where `keep_on`, asked after every cycle, says no.
fn execute_while(
    sheet: &FlatSheet,
    options: &ModelOptions,
    schedule: &Schedule,
    meter: &Meter,
    trace: bool,
    keep_on: &dyn Fn(&Runner) -> bool,
) -> Result<Run, Stop> {
    let runner = Runner::starting(sheet, options, schedule, false).repeating_cycles();
    let runner = if trace { runner.tracing_com() } else { runner };
    Ok(go_on(runner, &schedule.segments, 0, meter, None, keep_on)?.into_run())
}

/// Runs `segments[from..]` on from `runner`, which stands at the start of segment `from`.
/// `starts`, if given, gets the runner as it stands at the start of each segment begun. The run
/// ends early where `keep_on`, asked after every cycle, says no.
fn go_on<'a>(
    mut runner: Runner<'a>,
    segments: &[Segment],
    from: usize,
    meter: &Meter,
    mut starts: Option<&mut Vec<Arc<Runner<'a>>>>,
    keep_on: &dyn Fn(&Runner) -> bool,
) -> Result<Runner<'a>, Stop> {
    for segment in &segments[from.min(segments.len())..] {
        if let Some(starts) = starts.as_mut() {
            starts.push(Arc::new(runner.clone()));
        }
        if !runner.begin(segment.beta_max) {
            break;
        }
        for _ in 0..segment.cycles {
            if let Some(stop) = meter.interrupted() {
                return Err(stop);
            }
            if !runner.cycle(segment) {
                break;
            }
            if !keep_on(&runner) {
                return Ok(runner);
            }
        }
        if runner.run().failure.is_some() {
            break;
        }
    }
    Ok(runner)
}

/// Simulates a schedule exactly: one evaluation.
pub fn simulate(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule, meter: &Meter) -> Result<Run, Stop> {
    meter.reserve_final(1)?;
    execute(sheet, options, schedule, meter, false)
}

/// Each scenario's runner at the start of every segment of one schedule: a schedule that
/// shares its first segments goes on from there instead of running them again (the runner is
/// the whole state, so the run is the same to the bit).
type Starts<'a> = Vec<Vec<Arc<Runner<'a>>>>;

/// How many leading segments two schedules of the same start share (0 for different starts).
fn shared_segments(a: &Schedule, b: &Schedule) -> usize {
    if a.start != b.start {
        return 0;
    }
    a.segments.iter().zip(&b.segments).take_while(|(x, y)| x == y).count()
}

/// The schedule in every scenario, in parallel (one evaluation each), going on from `from`'s
/// runners where the two schedules begin alike; with the new schedule's starts.
fn resumed<'a>(
    cx: &'a Context,
    sheet: &'a FlatSheet,
    schedule: &Schedule,
    from: Option<(&Schedule, &Starts<'a>)>,
    meter: &Meter,
) -> Result<(Vec<Run>, Starts<'a>), Stop> {
    meter.reserve_final(cx.scenarios.len() as u64)?;
    let shared = from.map_or(0, |(base, _)| shared_segments(base, schedule));
    let done: Vec<(Run, Vec<Arc<Runner<'a>>>)> = cx
        .scenarios
        .par_iter()
        .enumerate()
        .map(|(i, (s, options))| {
            let moved = s.schedule(schedule);
            // A base run that failed holds the starts of the segments it began: go on from its last.
            let (runner, at, mut starts) = match from.map(|(_, starts)| &starts[i]).filter(|_| shared > 0) {
                Some(base) if !base.is_empty() => {
                    let at = shared.min(base.len() - 1);
                    ((*base[at]).clone(), at, base[..at].to_vec())
                }
                _ => (Runner::starting(sheet, options, &moved, false).repeating_cycles(), 0, Vec::new()),
            };
            let runner = go_on(runner, &moved.segments, at, meter, Some(&mut starts), &|_| true)?;
            Ok((runner.into_run(), starts))
        })
        .collect::<Result<_, Stop>>()?;
    Ok(done.into_iter().unzip())
}

/// `path` turned by `t` radians about `centre`.
fn turned(path: &[Vector2<f64>], centre: Vector2<f64>, t: f64) -> Vec<Vector2<f64>> {
    let (s, c) = t.sin_cos();
    path.iter()
        .map(|p| {
            let d = p - centre;
            centre + Vector2::new(c * d.x - s * d.y, s * d.x + c * d.y)
        })
        .collect()
}

/// The rotation about `centre` (radians) that brings the worst of `paths` closest to the
/// target, within ±`span`: a grid of one degree, then golden sections about its best. The
/// search measures against the coarse target without resampling the paths (each try is
/// cheap).
fn best_turn(coarse: &Polyline, paths: &[&[Vector2<f64>]], centre: Vector2<f64>, span: f64) -> f64 {
    let rough = |t: f64| {
        paths
            .iter()
            .map(|path| {
                let pts = turned(path, centre, t);
                let line = Polyline::new(pts.clone());
                let there = pts.iter().map(|p| coarse.nearest(*p).distance).fold(0.0, f64::max);
                let back = coarse.points().iter().map(|q| line.nearest(*q).distance).fold(0.0, f64::max);
                there.max(back)
            })
            .fold(0.0, f64::max)
    };
    let step = 1f64.to_radians();
    let n = (span / step).round() as i64;
    let (mut best_t, mut best) = (0.0, rough(0.0));
    for k in -n..=n {
        let t = k as f64 * step;
        let e = rough(t);
        if e < best {
            (best_t, best) = (t, e);
        }
    }
    let (mut a, mut b) = (best_t - step, best_t + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..20 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if rough(c) < rough(d) { b = d } else { a = c }
    }
    let mid = 0.5 * (a + b);
    if rough(mid) < best { mid } else { best_t }
}

/// A schedule tried in every scenario: the schedule (its heading fitted when free) and each
/// scenario's cycle-end error (infinite when it cannot run), the worst last.
struct Trial<'a> {
    schedule: Schedule,
    errors: Vec<f64>,
    worst: f64,
    /// The runs' starts, when they are the schedule's own (not when its heading was turned after).
    starts: Option<Starts<'a>>,
}

impl<'a> Trial<'a> {
    /// The trial's schedule and its runs' starts, to go on from, if it has them.
    fn from(&self) -> Option<(&Schedule, &Starts<'a>)> {
        self.starts.as_ref().map(|s| (&self.schedule, s))
    }

    /// Tries `schedule`, going on from this trial's runs where the two begin alike. The runs
    /// are made once for their starts (one evaluation a scenario) if the trial has none: the
    /// mending tries many schedules against one.
    fn then(
        &mut self,
        cx: &'a Context,
        sheet: &'a FlatSheet,
        schedule: &Schedule,
        meter: &Meter,
    ) -> Result<Option<Trial<'a>>, Stop> {
        let alike = shared_segments(&self.schedule, schedule) > 0;
        if alike && self.starts.is_none() {
            self.starts = Some(resumed(cx, sheet, &self.schedule, None, meter)?.1);
        }
        trial(cx, sheet, schedule, meter, false, if alike { self.from() } else { None })
    }
}

fn worst_of(errors: &[f64]) -> f64 {
    errors.iter().copied().fold(0.0, f64::max)
}

/// Tries a schedule, going on from `from`'s runs where they begin alike and turning its start
/// heading to fit when `fit` (and the job leaves it free); None when it cannot run at nominal.
fn trial<'a>(
    cx: &'a Context,
    sheet: &'a FlatSheet,
    schedule: &Schedule,
    meter: &Meter,
    fit: bool,
    from: Option<(&Schedule, &Starts<'a>)>,
) -> Result<Option<Trial<'a>>, Stop> {
    let (runs, starts) = resumed(cx, sheet, schedule, from, meter)?;
    if runs[0].failure.is_some() {
        return Ok(None);
    }
    let paths: Vec<Option<Vec<Vector2<f64>>>> = runs.iter().map(|r| r.failure.is_none().then(|| path_of(r))).collect();
    let mut schedule = schedule.clone();
    let mut turn = 0.0;
    if fit && cx.job.start.is_none() {
        let ok: Vec<&[Vector2<f64>]> = paths.iter().flatten().map(|p| p.as_slice()).collect();
        turn = best_turn(&cx.coarse, &ok, runs[0].start_com, 15f64.to_radians());
        if let Some(start) = schedule.start.as_mut() {
            start.heading_deg += turn.to_degrees();
        }
    }
    // Against the coarse target: trials only rank schedules; the final judgement is fine.
    let errors: Vec<f64> = paths
        .par_iter()
        .map(|p| {
            p.as_ref().map_or(f64::INFINITY, |p| {
                judged_of(&cx.coarse, &Polyline::new(turned(p, runs[0].start_com, turn)), PLAN_STEP_MM)
            })
        })
        .collect();
    Ok(Some(Trial { worst: worst_of(&errors), schedule, errors, starts: (turn == 0.0).then_some(starts) }))
}

/// The last segment's cycle count, from one to twice what it is (within the job's cap), whose
/// worst case is least: where the sheet stops is what that count decides, and the mending's
/// cycle or two each way does not reach a stop a loop's worth of cycles off. One run in each
/// scenario of the longest count gives every shorter one (its cycle ends are theirs). None
/// when no count is better.
fn last_count<'a>(
    cx: &'a Context,
    sheet: &'a FlatSheet,
    best: &Trial<'a>,
    meter: &Meter,
) -> Result<Option<Trial<'a>>, Stop> {
    let Some(last) = best.schedule.segments.last() else { return Ok(None) };
    let before = (best.schedule.cycles() - u64::from(last.cycles)) as usize;
    let room = u64::from(cx.job.cycle_cap()).saturating_sub(best.schedule.cycles()).min(u64::from(last.cycles)) as u32;
    let mut longest = best.schedule.clone();
    if let Some(l) = longest.segments.last_mut() {
        l.cycles += room;
    }
    let runs = resumed(cx, sheet, &longest, best.from(), meter)?.0;
    let paths: Vec<Vec<Vector2<f64>>> = runs.iter().map(path_of).collect();
    let target_end = cx.coarse.end();
    let mut found: Option<Trial> = None;
    for count in 1..=last.cycles + room {
        // A run that failed holds the cycles it made: a shorter count that ends before is whole.
        let end = before + count as usize;
        let to_beat = found.as_ref().map_or(best.worst - 1e-9, |f| f.worst);
        // The end's distance is a floor under each error: a count whose ends are already as far
        // off as the best needs no Hausdorff distance.
        let floor =
            paths.iter().map(|p| p.get(end).map_or(f64::INFINITY, |e| (e - target_end).norm())).fold(0.0, f64::max);
        if floor >= to_beat {
            continue;
        }
        let errors: Vec<f64> = paths
            .iter()
            .map(|p| {
                p.get(..=end).map_or(f64::INFINITY, |q| judged_of(&cx.coarse, &Polyline::new(q.to_vec()), PLAN_STEP_MM))
            })
            .collect();
        let worst = worst_of(&errors);
        if worst < to_beat {
            let mut schedule = best.schedule.clone();
            if let Some(l) = schedule.segments.last_mut() {
                l.cycles = count;
            }
            found = Some(Trial { schedule, errors, worst, starts: None });
        }
    }
    Ok(found)
}

/// Checks a plan exactly and mends it. `fine` is the target at 0.5 mm.
pub fn verify(
    cx: &Context,
    fine: &Polyline,
    design: &Design,
    library: &Library,
    plan: &Plan,
    meter: &Meter,
) -> Result<Option<Verified>, Stop> {
    let Ok(sheet) = FlatSheet::new(design) else { return Ok(None) };
    let tol = cx.job.tolerance_mm;
    let cap = cx.job.cycle_cap() as i64;
    let Some(mut best) = trial(
        cx,
        &sheet,
        &schedule_of(library, plan, fine.start(), cx.start_beta_deg, cx.job.options.beta_offset_deg),
        meter,
        true,
        None,
    )?
    else {
        return Ok(None);
    };
    // Mend the cycle counts: each segment one more or one fewer, kept when the worst case is
    // closer, until nothing helps or the tolerance is met. Not when it is far off: a cycle
    // more or less does not make up for a design that cannot follow the target.
    for _ in 0..if best.worst <= MENDABLE * tol { 2 } else { 0 } {
        let mut improved = false;
        for i in 0..best.schedule.segments.len() {
            for delta in [1i64, -1] {
                if best.worst <= tol {
                    break;
                }
                let cycles = best.schedule.segments[i].cycles as i64 + delta;
                let total = best.schedule.cycles() as i64 + delta;
                if cycles < 1 || total > cap {
                    continue;
                }
                let mut schedule = best.schedule.clone();
                schedule.segments[i].cycles = cycles as u32;
                if let Some(t) = best.then(cx, &sheet, &schedule, meter)?
                    && t.worst < best.worst - 1e-9
                {
                    best = t;
                    improved = true;
                }
            }
        }
        if !improved || best.worst <= tol {
            break;
        }
    }
    // Fewer segments at equal robustness: a segment whose cycles, given to a neighbour, leave a
    // met answer met in every scenario; or, for a miss, leave its worst case within a twentieth
    // of the tolerance of what it was (the neighbour before it only: a miss's time is better
    // spent on the search).
    let unmerged = best.schedule.clone();
    let was_met = best.worst <= tol;
    let mut i = usize::from(!was_met);
    while i < best.schedule.segments.len() {
        let within = if was_met { tol } else { best.worst + 0.05 * tol };
        let equal = |t: &Trial| t.worst <= within;
        let neighbours = [i.checked_sub(1), Some(i + 1).filter(|_| was_met)];
        let mut merged_one = false;
        let count = best.schedule.segments.len();
        for into in neighbours.into_iter().flatten().filter(|&j| j < count) {
            let mut merged = best.schedule.clone();
            merged.segments[into].cycles += merged.segments[i].cycles;
            merged.segments.remove(i);
            // A segment that ends the schedule once merged gets its count chosen again: a
            // neighbour's cycles, given to it, rarely cover the same ground.
            let ends = into.max(i) == count - 1;
            let Some(mut t) = best.then(cx, &sheet, &merged, meter)? else { continue };
            if ends && let Some(l) = last_count(cx, &sheet, &t, meter)? {
                t = l;
            }
            if equal(&t) {
                best = t;
                merged_one = true;
                break;
            }
        }
        if !merged_one {
            i += 1;
        }
    }
    if let Some(t) = last_count(cx, &sheet, &best, meter)? {
        best = t;
    }
    debug_assert_eq!(best.errors.len(), cx.scenarios.len());
    // The heading fitted again to the mended schedule, if that helps.
    if cx.job.start.is_none()
        && let Some(t) = trial(cx, &sheet, &best.schedule, meter, true, best.from())?
        && t.worst < best.worst
    {
        best = t;
    }
    let merged = best.schedule.segments.len() < unmerged.segments.len();
    let verified = judge(cx, fine, &sheet, best.schedule, meter)?;
    // A met answer merged into one that the fine judgement misses: the unmerged one, if better.
    if merged && was_met && verified.score > tol {
        let before = judge(cx, fine, &sheet, unmerged, meter)?;
        if before.score < verified.score {
            return Ok(Some(before));
        }
    }
    Ok(Some(verified))
}

/// One scenario's run judged against the target (`fine`, at 0.5 mm); Err when the meter stops
/// it (a swept path of millions of steps takes seconds).
fn checked(fine: &Polyline, scenario: Scenario, run: &Run, traced: bool, meter: &Meter) -> Result<Checked, Stop> {
    let path = path_of(run);
    let ok = run.failure.is_none();
    // A schedule of no segments sweeps nothing: the sheet stays at its start, which `path` holds.
    let at = if run.swept.is_empty() { &path } else { &run.swept };
    let swept_mm = if ok && traced && !at.is_empty() { Some(measured(fine, at, meter)?.hausdorff_mm) } else { None };
    let error = if ok { Some(measured(fine, &path, meter)?) } else { None };
    Ok(Checked { scenario, error, swept_mm, failure: run.failure, path })
}

/// [`super::target::path_error`] on the meter's clock: Err when the time is up or the job was
/// cancelled part way (a path of millions of steps takes seconds to measure).
fn measured(target: &Polyline, path: &[Vector2<f64>], meter: &Meter) -> Result<PathError, Stop> {
    path_error_until(target, path, &|| meter.interrupted().is_some())
        .ok_or_else(|| meter.interrupted().unwrap_or(Stop::Time))
}

/// The most β steps of a run whose COM at every step is kept to judge it, when the job's judge
/// does not ask for it (`swept_hausdorff_mm` is then null): memory stays bounded by a plan's
/// length, not by what a request may ask.
pub const MAX_TRACED_STEPS: u64 = 250_000;

/// A schedule's error in one scenario under the job's judge, mm, from an exact run (the
/// evaluation reserved by the caller): infinite where it cannot run, or once a cycle ends
/// farther than `give_up_mm` from the target (the error can only be larger).
pub fn judged_in(
    cx: &Context,
    fine: &Polyline,
    sheet: &FlatSheet,
    scenario: &Scenario,
    schedule: &Schedule,
    give_up_mm: f64,
    meter: &Meter,
) -> Result<f64, Stop> {
    let swept = cx.job.judge == Judge::Swept;
    let strayed = std::cell::Cell::new(false);
    let keep_on = |r: &Runner| {
        let far = r.run().cycles.last().is_some_and(|c| cx.coarse.nearest(c.com).distance > give_up_mm);
        strayed.set(far);
        !far
    };
    let run =
        execute_while(sheet, &scenario.options(&cx.job.options), &scenario.schedule(schedule), meter, swept, &keep_on)?;
    Ok(if strayed.get() { f64::INFINITY } else { checked(fine, *scenario, &run, swept, meter)?.judged(cx.job.judge) })
}

/// The final check of a schedule: every scenario with the COM traced at every step, and the
/// nominal schedule again at the fine step.
pub fn judge(
    cx: &Context,
    fine: &Polyline,
    sheet: &FlatSheet,
    schedule: Schedule,
    meter: &Meter,
) -> Result<Verified, Stop> {
    let judge = cx.job.judge;
    let step = cx.job.options.step_deg;
    let fine_step =
        if step > FINE_STEP_DEG { FINE_STEP_DEG } else { (step / 2.0).max(crate::model::options::STEP_DEG_RANGE.0) };
    let options = ModelOptions { step_deg: fine_step, ..cx.job.options.clone() };
    let fine_runs = schedule.steps(&options) <= MAX_STEPS;
    meter.reserve_final(cx.scenarios.len() as u64)?;
    if fine_runs {
        meter.reserve_final((step / fine_step).ceil() as u64)?;
    }
    // Every step's COM where the judge asks for it, or the run is short enough to report it.
    let swept = judge == Judge::Swept;
    let traced = swept || schedule.steps(&cx.job.options) <= MAX_TRACED_STEPS;
    // The fine-step run is the longest: it runs beside the scenarios.
    let (runs, fine_run) = rayon::join(
        || {
            cx.scenarios
                .par_iter()
                .map(|(s, options)| execute(sheet, options, &s.schedule(&schedule), meter, traced))
                .collect::<Result<Vec<Run>, Stop>>()
        },
        || fine_runs.then(|| execute(sheet, &options, &schedule, meter, swept)).transpose(),
    );
    let (runs, fine_run) = (runs?, fine_run?);
    let scenarios: Vec<Checked> = cx
        .scenarios
        .par_iter()
        .zip(&runs)
        .map(|((scenario, _), run)| checked(fine, *scenario, run, traced, meter))
        .collect::<Result<_, Stop>>()?;
    let (worst, worst_mm) = scenarios
        .iter()
        .map(|c| c.judged(judge))
        .enumerate()
        .fold((0, 0.0), |(bi, be), (i, e)| if e > be { (i, e) } else { (bi, be) });
    // The fine step: the nominal schedule again, compared with the path reported.
    let nominal = &runs[0];
    let pick = |run: &Run| if judge == Judge::Swept { run.swept.clone() } else { path_of(run) };
    let convergence = match fine_run {
        Some(run) if run.failure.is_none() && nominal.failure.is_none() => {
            let reported = Polyline::new(pick(nominal)).resampled(HAUSDORFF_STEP_MM);
            let there = pick(&run);
            Convergence {
                step_deg: fine_step,
                error_mm: Some(measured(&reported, &there, meter)?.hausdorff_mm),
                target_mm: Some(measured(fine, &there, meter)?.judged_mm()),
            }
        }
        _ => Convergence { step_deg: fine_step, error_mm: None, target_mm: None },
    };
    let score = worst_mm.max(convergence.score_mm());
    let error = scenarios[0].error.unwrap_or(PathError {
        hausdorff_mm: f64::INFINITY,
        mean_mm: f64::INFINITY,
        final_mm: f64::INFINITY,
    });
    let swept_mm = scenarios[0].swept_mm.unwrap_or(f64::INFINITY);
    Ok(Verified {
        design: *sheet.design(),
        schedule,
        run: runs.into_iter().next().unwrap_or_default(),
        error,
        swept_mm,
        scenarios,
        worst,
        worst_mm,
        convergence,
        score,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::job::Job;
    use std::sync::atomic::AtomicBool;

    /// A schedule that goes on from another's runs where the two begin alike runs to the bit as
    /// it does from the start, in every scenario: after a changed count, a removed segment, a
    /// longer last segment, the same schedule, and from a base that failed part way.
    #[test]
    fn going_on_from_a_base_run_is_the_run_from_the_start() {
        let design = Design {
            b: 90.0,
            h: 135.0,
            theta1: 50.0,
            theta2: 40.0,
            theta3: 120.0,
            theta_v: 110.0,
            x_v: 27.0,
            y_v: 108.0,
        };
        let sheet = FlatSheet::new(&design).unwrap();
        let cx = Context::new(&Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 8.0));
        let cancel = AtomicBool::new(false);
        let meter = Meter::new(u64::MAX / 4, 600.0, &cancel);
        let segment = |beta_min: f64, beta_max: f64, cycles: u32| Segment { beta_min, beta_max, cycles };
        let base = Schedule {
            start: Some(Start::flat([0.0, 0.0], 0.0)),
            segments: vec![
                segment(130.0, 160.0, 4),
                segment(140.0, 170.0, 3),
                segment(150.0, 180.0, 3),
                segment(135.0, 165.0, 2),
            ],
        };
        let (_, starts) = resumed(&cx, &sheet, &base, None, &meter).unwrap();
        assert!(starts.iter().all(|s| s.len() == base.segments.len()));
        let mut variants = vec![base.clone()];
        for (i, delta) in [(1, 1i32), (2, -1), (3, 2)] {
            let mut v = base.clone();
            v.segments[i].cycles = (v.segments[i].cycles as i32 + delta) as u32;
            variants.push(v);
        }
        let mut merged = base.clone();
        merged.segments[1].cycles += merged.segments[2].cycles;
        merged.segments.remove(2);
        variants.push(merged);
        let mut other_start = base.clone();
        other_start.start = Some(Start::flat([0.0, 0.0], 10.0));
        variants.push(other_start);
        let paths = |runs: &[Run]| runs.iter().map(|r| (path_of(r), r.failure.is_some())).collect::<Vec<_>>();
        for v in &variants {
            let (fresh, _) = resumed(&cx, &sheet, v, None, &meter).unwrap();
            let (on, on_starts) = resumed(&cx, &sheet, v, Some((&base, &starts)), &meter).unwrap();
            assert_eq!(paths(&on), paths(&fresh), "{v:?}");
            assert!(on_starts.iter().all(|s| s.len() == v.segments.len()));
        }
        // A base whose runs fail part way: a fold deeper than the sheet can take.
        let mut failing = base.clone();
        failing.segments[1] = segment(1.0, 170.0, 3);
        let (failed, failed_starts) = resumed(&cx, &sheet, &failing, None, &meter).unwrap();
        assert!(failed.iter().all(|r| r.failure.is_some()));
        let mut after = failing.clone();
        after.segments[2].cycles += 1;
        assert_eq!(
            paths(&resumed(&cx, &sheet, &after, Some((&failing, &failed_starts)), &meter).unwrap().0),
            paths(&resumed(&cx, &sheet, &after, None, &meter).unwrap().0)
        );
    }
}
