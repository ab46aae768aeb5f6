//! Every answer checked by the exact model: a plan becomes a schedule, the schedule is
//! simulated, the start heading is turned to fit (the model is the same in every direction, so
//! turning the start turns the whole path about it, exactly), and the cycle counts are mended one
//! at a time against exact simulations.

use super::planner::Plan;
use super::primitives::Library;
use super::search::{Context, Meter, Stop};
use super::target::{PathError, Polyline, path_error};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Run, Runner, Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;

/// A schedule checked by the exact model.
#[derive(Clone, Debug)]
pub struct Verified {
    pub design: Design,
    pub schedule: Schedule,
    pub run: Run,
    pub error: PathError,
}

/// The predicted path of a run: the start COM, then every cycle's end.
pub fn path_of(run: &Run) -> Vec<Vector2<f64>> {
    std::iter::once(run.start_com).chain(run.cycles.iter().map(|c| c.com)).collect()
}

/// The schedule a plan stands for, starting from the target's first point.
pub fn schedule_of(library: &Library, plan: &Plan, start: Vector2<f64>) -> Schedule {
    Schedule {
        start: Some(Start { com: [start.x, start.y], heading_deg: plan.heading.to_degrees() }),
        segments: plan
            .segments
            .iter()
            .map(|s| Segment { beta_min: library.windows()[s.window].beta_min, beta_max: library.beta_max(s.window), cycles: s.cycles })
            .collect(),
    }
}

/// Simulates a schedule exactly, one evaluation, checking the cancel flag every cycle. Err when
/// the budget is out or the job was cancelled.
pub fn simulate(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule, meter: &Meter) -> Result<Run, Stop> {
    meter.reserve_final(1)?;
    let mut runner = Runner::new(sheet, options, schedule.start_pose(sheet, options), false);
    for segment in &schedule.segments {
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
        }
        if runner.run().failure.is_some() {
            break;
        }
    }
    Ok(runner.into_run())
}

/// The rotation about `centre` (radians) that brings `path` closest to the target, within
/// ±`span`: a grid of one degree, then golden sections about its best. The search measures
/// against the coarse target without resampling the path (each try is cheap); the error
/// returned is measured in full at the rotation found.
fn best_turn(coarse: &Polyline, fine: &Polyline, path: &[Vector2<f64>], centre: Vector2<f64>, span: f64) -> (f64, PathError) {
    let turned = |t: f64| -> Vec<Vector2<f64>> {
        let (s, c) = t.sin_cos();
        path.iter().map(|p| {
            let d = p - centre;
            centre + Vector2::new(c * d.x - s * d.y, s * d.x + c * d.y)
        }).collect()
    };
    let rough = |t: f64| {
        let pts = turned(t);
        let line = Polyline::new(pts.clone());
        let there = pts.iter().map(|p| coarse.nearest(*p).distance).fold(0.0, f64::max);
        let back = coarse.points().iter().map(|q| line.nearest(*q).distance).fold(0.0, f64::max);
        there.max(back)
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
    let t = if rough(mid) < best { mid } else { best_t };
    (t, path_error(fine, &turned(t)))
}

/// Checks a plan exactly and mends it. `fine` is the target at 0.5 mm.
pub fn verify(cx: &Context, fine: &Polyline, design: &Design, library: &Library, plan: &Plan, meter: &Meter) -> Result<Option<Verified>, Stop> {
    let Ok(sheet) = FlatSheet::new(design) else { return Ok(None) };
    let options = &cx.job.options;
    let free_heading = cx.job.start.is_none();
    let tol = cx.job.tolerance_mm;
    // One exact run, then (heading free) the best start heading by turning its path.
    let evaluate = |schedule: &Schedule| -> Result<Option<(Schedule, PathError)>, Stop> {
        let run = simulate(&sheet, options, schedule, meter)?;
        if run.failure.is_some() {
            return Ok(None);
        }
        let path = path_of(&run);
        let mut schedule = schedule.clone();
        let error = if free_heading {
            let (turn, e) = best_turn(&cx.coarse, fine, &path, run.start_com, 15f64.to_radians());
            if let Some(start) = schedule.start.as_mut() {
                start.heading_deg += turn.to_degrees();
            }
            e
        } else {
            path_error(fine, &path)
        };
        Ok(Some((schedule, error)))
    };
    let Some((mut schedule, mut error)) = evaluate(&schedule_of(library, plan, fine.start()))? else { return Ok(None) };
    // Mend the cycle counts: each segment one more or one fewer, kept when the exact path is
    // closer, until nothing helps or the tolerance is met.
    for _ in 0..2 {
        let mut improved = false;
        for i in 0..schedule.segments.len() {
            for delta in [1i64, -1] {
                if error.hausdorff_mm <= tol {
                    break;
                }
                let cycles = schedule.segments[i].cycles as i64 + delta;
                let total = schedule.cycles() as i64 + delta;
                if cycles < 1 || total > cx.job.max_cycles as i64 {
                    continue;
                }
                let mut trial = schedule.clone();
                trial.segments[i].cycles = cycles as u32;
                if let Some((t, e)) = evaluate(&trial)?
                    && e.hausdorff_mm < error.hausdorff_mm - 1e-9
                {
                    (schedule, error) = (t, e);
                    improved = true;
                }
            }
        }
        if !improved || error.hausdorff_mm <= tol {
            break;
        }
    }
    // The answer is what a fresh simulation of the final schedule predicts.
    let run = simulate(&sheet, options, &schedule, meter)?;
    if run.failure.is_some() {
        return Ok(None);
    }
    let error = path_error(fine, &path_of(&run));
    Ok(Some(Verified { design: *design, schedule, run, error }))
}
