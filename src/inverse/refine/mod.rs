//! Every answer checked by the exact model, under every scenario of the job's uncertainty and
//! at a fine β step: a plan becomes a schedule, the schedule is simulated in each scenario, the
//! start heading is turned to fit the worst case (the model is the same in every direction, so
//! turning the start turns every path about it, exactly), the cycle counts are mended one at a
//! time, segments that add nothing are merged, and the result is judged by its worst case.

mod judgement;
mod mend;

pub use judgement::{
    CONVERGENCE_SHARE, Checked, Convergence, FINE_STEP_DEG, MAX_TRACED_STEPS, Verified, judge, judged_in,
};
pub use mend::{schedule_of, verify};

use super::budget::{Meter, Stop};
use super::search::Context;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Run, Runner, Schedule, Segment};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rayon::prelude::*;
use std::sync::Arc;

/// The predicted path of a run: the start COM, then every cycle's end.
pub fn path_of(run: &Run) -> Vec<Vector2<f64>> {
    std::iter::once(run.start_com).chain(run.cycles.iter().map(|c| c.com)).collect()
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
#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::job::Job;
    use crate::model::design::Design;
    use crate::model::schedule::Start;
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
