//! The mending of a checked plan: its start heading turned to fit the worst case, its cycle
//! counts mended one at a time, segments that add nothing merged, and the last count chosen
//! again, each schedule tried against the coarse target before the final judgement.

use super::Verified;
use super::{Starts, judge, path_of, resumed, shared_segments};
use crate::inverse::budget::{Meter, Stop};
use crate::inverse::planner::Plan;
use crate::inverse::primitives::Library;
use crate::inverse::search::{Context, PLAN_STEP_MM};
use crate::inverse::target::{Polyline, judged_of};
use crate::model::design::Design;
use crate::model::schedule::{Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;

/// Schedules whose worst case is within this many tolerances are mended cycle by cycle.
const MENDABLE: f64 = 3.0;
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
