//! The run log: its checks against the design, and the executed schedule cut at a cycle (what
//! was run up to a pose seen, what is left of a plan from there, how the sheet stood then).

use super::{MAX_EXECUTED_STEPS, MAX_OBSERVATIONS, Observation, RunLog};
use crate::error::{FieldError, in_range, num};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Runner, Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;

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
pub(super) fn seen_start(executed: &Schedule, o: &Observation) -> Start {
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
