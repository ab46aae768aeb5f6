//! The final judgement of a schedule: every scenario run with the COM traced, the nominal run
//! again at a fine β step, and one score that is within the tolerance exactly when the answer
//! is met.

use super::{execute, execute_while, path_of};
use crate::inverse::budget::{Meter, Stop};
use crate::inverse::job::Judge;
use crate::inverse::robust::Scenario;
use crate::inverse::search::Context;
use crate::inverse::target::{HAUSDORFF_STEP_MM, PathError, Polyline, path_error_until};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{FailureAt, MAX_STEPS, Run, Runner, Schedule};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;

/// The step of the convergence check, degrees (or half the job's step, if that is finer).
pub const FINE_STEP_DEG: f64 = 0.05;
/// The fine-step path may differ from the reported one by this share of the tolerance.
pub const CONVERGENCE_SHARE: f64 = 0.1;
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
    /// Nominal first, as [`crate::inverse::robust::scenarios`] lists them.
    pub scenarios: Vec<Checked>,
    /// Index of the worst scenario, and its error under the judge.
    pub worst: usize,
    pub worst_mm: f64,
    pub convergence: Convergence,
    /// One figure that is within the tolerance exactly when the answer is met: the worst
    /// scenario, the fine-step path's error, and the convergence error over its share.
    pub score: f64,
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

/// [`crate::inverse::target::path_error`] on the meter's clock: Err when the time is up or the
/// job was cancelled part way (a path of millions of steps takes seconds to measure).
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
