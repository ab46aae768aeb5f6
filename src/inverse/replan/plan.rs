//! The re-plan itself: the request checked, the fit, where the sheet joins the target, and the
//! choice among the plans it could follow from there, each step within its share of the call's
//! time so that a control loop always gets an answer.

use super::fit::{fit, fit_at_most};
use super::log::{after_cycles, seen_start, validate};
use super::{Fit, MAX_REPLAN_SECONDS, Observation, Replan, RunLog};
use crate::error::{FieldError, num};
use crate::inverse::budget::{Meter, Stop};
use crate::inverse::job::{Job, Judge, StartHeading, Target};
use crate::inverse::refine::{self, Verified};
use crate::inverse::search::Context;
use crate::inverse::target::{HAUSDORFF_STEP_MM, Polyline};
use crate::inverse::{Budget, InverseError, Unanswered, check};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Runner, Schedule, Start};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Re-fits, re-plans and checks: see the module. `seconds` caps the whole call (fit and plan);
/// setting `cancel` ends it. Errors name the field of `log` that is wrong.
pub fn replan(
    job: &Job,
    design: &Design,
    log: &RunLog,
    seconds: f64,
    cancel: &AtomicBool,
) -> Result<Replan, InverseError> {
    let sheet = checked(job, design, log, seconds)?;
    let time = Clock::start(seconds, job.budget.evaluations, cancel);
    // The fit may take up to 40% of the time; planning runs to 85%; what is left answers with
    // the plan in hand or with standing still, so that a control loop always gets an answer.
    let fit_meter = time.meter(FIT_SHARE);
    let fit = fitted(&sheet, job, log, &fit_meter, &time)?;
    let meter = time.meter(PLAN_SHARE);
    let last = *log.observed.last().expect("validated: at least one observation");
    let points: Vec<_> = job.target.points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let target = Polyline::new(points);
    let start_com = sheet_start(&sheet, &job.options, &log.executed);
    let joins_at_mm = join(&target, start_com, &log.observed, job.tolerance_mm);
    let rest = rest_of(&target, joins_at_mm, Vector2::new(last.com[0], last.com[1]));
    let start = seen_start(&log.executed, &last);
    let remaining = target.length() - joins_at_mm;
    let derived = rest_job(job, rest.clone(), last.heading_deg, fit.options.clone(), last.cycles_done, seconds);
    let candidates = Candidates::new(job, design, &derived, &rest, start, &sheet, &time);
    let reached_end = remaining <= 0.5 * job.tolerance_mm;
    let (verified, kept) = if reached_end {
        // At the end, standing still is judged, whatever the plan's meter has left.
        (candidates.stand_still(time.left(1.0))?, false)
    } else {
        candidates.choose(in_hand(log, &last, start), &meter)?
    };
    let met = verified.score <= job.tolerance_mm;
    Ok(Replan {
        fit,
        joins_at_mm,
        cycles_done: last.cycles_done,
        target: rest,
        reached_end,
        kept,
        met,
        evaluations: fit_meter.used() + meter.used(),
        seconds: time.elapsed(),
        verified,
    })
}

/// Checks what a re-plan is asked: the job, the call's `seconds`, the run log against the
/// design, and the plan in hand against the job's cap. Returns the sheet.
fn checked(job: &Job, design: &Design, log: &RunLog, seconds: f64) -> Result<FlatSheet, InverseError> {
    job.validate()?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_REPLAN_SECONDS) {
        return Err(FieldError::new(
            "seconds",
            format!("must lie in (0, {}] s (got {})", num(MAX_REPLAN_SECONDS), num(seconds)),
        )
        .into());
    }
    let sheet = validate(log, design, &job.options)?;
    if let Some(f) = &log.following {
        // A plan in hand is one of this job's plans: no longer than the job lets a plan run
        // (its max_cycles, or what its target needs when that is more).
        let cap = u64::from(job.cycle_cap().max(Job { max_cycles: None, ..job.clone() }.cycle_cap()));
        let to = u64::from(f.from_cycle) + f.schedule.cycles();
        if to > cap {
            return Err(FieldError::new(
                "following.schedule",
                format!(
                    "runs to cycle {to} (from_cycle {} and {} cycles), past this job's cap of {cap} cycles (its max_cycles, or twice its target's length in mm and at least 200)",
                    f.from_cycle,
                    f.schedule.cycles()
                ),
            )
            .into());
        }
    }
    Ok(sheet)
}

/// A re-plan's clock and the meters it hands out: shares of the call's `seconds` from its
/// start, and what an answer is owed.
struct Clock<'a> {
    started: Instant,
    seconds: f64,
    /// The job's evaluations.
    evaluations: u64,
    cancel: &'a AtomicBool,
}

impl<'a> Clock<'a> {
    fn start(seconds: f64, evaluations: u64, cancel: &'a AtomicBool) -> Clock<'a> {
        Clock { started: Instant::now(), seconds, evaluations, cancel }
    }

    /// The time left until `share` of the call's, seconds (at least 0.01).
    fn left(&self, share: f64) -> f64 {
        (share * self.seconds - self.elapsed()).max(0.01)
    }

    fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The job's evaluations, until `share` of the call's time.
    fn meter(&self, share: f64) -> Meter<'a> {
        Meter::new(self.evaluations, self.left(share), self.cancel)
    }

    /// What an answer is owed, past the cap and the job's evaluations if need be.
    fn fallback_meter(&self, seconds: f64) -> Meter<'a> {
        Meter::new(self.evaluations.max(OWED_EVALUATIONS), seconds.max(FALLBACK_S), self.cancel)
    }
}

fn no_answer(s: Stop) -> InverseError {
    InverseError::NoAnswer(s.into())
}

/// The fit to the poses seen, within `meter`; when that runs out of its share of the time, the
/// job's options. Warned of where the poses lie farther from it than the job's tolerance.
fn fitted(sheet: &FlatSheet, job: &Job, log: &RunLog, meter: &Meter, time: &Clock) -> Result<Fit, InverseError> {
    let mut fit = match fit(sheet, &job.options, log, meter) {
        Ok(f) => f,
        Err(Stop::Cancelled) => return Err(InverseError::NoAnswer(Unanswered::Cancelled)),
        Err(_) => {
            // Nothing fitted: the job's options, their residual measured (one run).
            let mut f = fit_at_most(sheet, &job.options, log, &time.fallback_meter(MAX_REPLAN_SECONDS), 0)
                .map_err(no_answer)?;
            f.note = Some("the fit ran out of its share of the time: the job's options are used".into());
            f
        }
    };
    if fit.residual_mm > job.tolerance_mm {
        fit.warning = Some(format!(
            "the poses lie {:.1} mm (RMS) from the best fit, more than the tolerance of {} mm: they may not be this sheet's run, or executed not what was run",
            fit.residual_mm,
            num(job.tolerance_mm)
        ));
    }
    Ok(fit)
}

/// The job re-planned from the rest of the target, with the fitted options and the heading
/// fixed to the one seen: the derived job of a re-plan.
fn rest_job(
    job: &Job,
    target: Vec<[f64; 2]>,
    heading_deg: f64,
    options: ModelOptions,
    cycles_done: u32,
    seconds: f64,
) -> Job {
    let cap = job.cycle_cap().saturating_sub(cycles_done).max(1);
    Job {
        target: Target { points: target },
        start: Some(StartHeading { heading_deg }),
        max_cycles: Some(cap),
        options,
        budget: Budget { seconds: Some(seconds), ..job.budget },
        ..job.clone()
    }
}

/// The plan in hand, from the last pose seen: what is left of it there (None when nothing is,
/// or there is no plan in hand).
fn in_hand(log: &RunLog, last: &Observation, start: Start) -> Option<Schedule> {
    log.following
        .as_ref()
        .map(|f| after_cycles(&f.schedule, u64::from(last.cycles_done.saturating_sub(f.from_cycle)), start))
        .filter(|s| !s.segments.is_empty())
}

/// Where on the target the last pose seen joins it (arc length, mm): the nearest point within
/// a window about the distance travelled, so that a path that crosses itself joins at the
/// crossing it has reached.
fn join(target: &Polyline, start: Vector2<f64>, observed: &[Observation], tolerance: f64) -> f64 {
    let mut travelled = 0.0;
    let mut at = start;
    for o in observed {
        let p = Vector2::new(o.com[0], o.com[1]);
        travelled += (p - at).norm();
        at = p;
    }
    let window = 2.0 * tolerance + 0.25 * travelled + 10.0;
    target.nearest_between(at, (travelled - window).max(0.0), (travelled + window).min(target.length())).s
}

/// The rest of the target from arc length `s`, starting at the pose seen.
fn rest_of(target: &Polyline, s: f64, from: Vector2<f64>) -> Vec<[f64; 2]> {
    let mut out = vec![[from.x, from.y]];
    let on = target.at(s);
    if (on - from).norm() > 0.5 {
        out.push([on.x, on.y]);
    }
    let mut acc = 0.0;
    for w in target.points().windows(2) {
        acc += (w[1] - w[0]).norm();
        if acc > s + 0.5 {
            out.push([w[1].x, w[1].y]);
        }
    }
    if out.len() == 1 {
        let end = target.end();
        out.push([end.x, end.y]);
    }
    out
}

/// How a candidate plan stands, best first (see [`Candidates::best`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Standing {
    /// Within the tolerance in every scenario and at the fine step.
    Holds,
    /// Within the tolerance at the fit, and the sheet runs it at the fit, under the job's own
    /// options and in every scenario.
    HoldsAtFit,
    /// The sheet runs it at the fit and under the job's own options, but it misses at the fit
    /// or fails in a scenario.
    Runs,
    /// The sheet cannot run it at the fit or under the job's own options: never the answer.
    CannotRun,
}

/// What decides between candidates of one standing, mm: the worst case while they hold at the
/// fit, else the error at the fit.
fn measure(standing: Standing, v: &Verified, judge: Judge) -> f64 {
    if standing < Standing::Runs { v.score } else { at_fit_mm(v, judge) }
}

/// The plans a re-plan may answer with, judged alike: in the derived job's scenarios (centred on
/// the fit) against the rest of the target at the fine step, from where the sheet was seen.
struct Candidates<'a> {
    job: &'a Job,
    design: &'a Design,
    /// The job of the rest of the target ([`rest_job`]).
    derived: &'a Job,
    cx: Context,
    fine: Polyline,
    sheet: &'a FlatSheet,
    /// Standing still where the sheet was seen.
    stay: Schedule,
    time: &'a Clock<'a>,
}

impl<'a> Candidates<'a> {
    fn new(
        job: &'a Job,
        design: &'a Design,
        derived: &'a Job,
        rest: &[[f64; 2]],
        start: Start,
        sheet: &'a FlatSheet,
        time: &'a Clock<'a>,
    ) -> Candidates<'a> {
        let mut cx = Context::new(derived);
        cx.start_beta_deg = start.beta_deg;
        let fine = Polyline::new(rest.iter().map(|p| Vector2::new(p[0], p[1])).collect()).resampled(HAUSDORFF_STEP_MM);
        let stay = Schedule { start: Some(start), segments: vec![] };
        Candidates { job, design, derived, cx, fine, sheet, stay, time }
    }

    /// `schedule` judged in every scenario and at the fine step.
    fn judged(&self, schedule: Schedule, meter: &Meter) -> Result<Verified, Stop> {
        refine::judge(&self.cx, &self.fine, self.sheet, schedule, meter)
    }

    /// Standing still, judged on a meter of its own of at least `seconds` (which says how far
    /// off the rest of the target is).
    fn stand_still(&self, seconds: f64) -> Result<Verified, InverseError> {
        self.judged(self.stay.clone(), &self.time.fallback_meter(seconds)).map_err(no_answer)
    }

    /// The plan to follow from here, and whether it is the plan in hand (`in_hand`, from here):
    /// that plan if it still holds; else the [`Candidates::best`] of it, a fresh plan and the
    /// plan best at the fit, or standing still if the sheet cannot run the best; else, when
    /// nothing was checked in time, what an answer is owed ([`Candidates::owed`]).
    fn choose(&self, in_hand: Option<Schedule>, meter: &Meter) -> Result<(Verified, bool), InverseError> {
        let tol = self.job.tolerance_mm;
        // The plan in hand, from here, kept as it is if it still holds.
        let kept = in_hand.clone().and_then(|rest| self.judged(rest, meter).ok());
        if let Some(k) = kept.as_ref().filter(|k| k.score <= tol) {
            return Ok((k.clone(), true));
        }
        let fresh = check(&self.cx, &self.fine, self.design, None, meter).ok().flatten();
        // Nothing holds in every scenario: also the plan best at the fit alone, judged in
        // every scenario. A plan that misses its worst scenario misses anyway, and the fit
        // is the best estimate of the table there is.
        let at_fit =
            if [&kept, &fresh].into_iter().flatten().any(|v| v.score <= tol) { None } else { self.best_at_fit(meter) };
        let candidates = [kept.map(|k| (k, true)), fresh.map(|v| (v, false)), at_fit.map(|v| (v, false))];
        match self.best(candidates.into_iter().flatten()) {
            Some((standing, v, k)) if standing < Standing::CannotRun => Ok((v, k)),
            Some(_) => Ok((self.stand_still(0.0)?, false)),
            None => self.owed(in_hand),
        }
    }

    /// The plan best at the fit alone (the derived job without its scenarios), judged in every
    /// scenario.
    fn best_at_fit(&self, meter: &Meter) -> Option<Verified> {
        let mut nominal = Context::new(&Job { uncertainty: None, ..self.derived.clone() });
        nominal.start_beta_deg = self.cx.start_beta_deg;
        check(&nominal, &self.fine, self.design, None, meter)
            .ok()
            .flatten()
            .and_then(|v| self.judged(v.schedule, meter).ok())
    }

    /// The candidate to answer with, of `candidates` in order (each with whether it is the plan
    /// in hand): the best [`Standing`], and within one the least [`measure`], a later candidate
    /// winning only by more than a hundredth of a mm.
    ///
    /// Robust first, then the plans the sheet runs at the fit and under the job's own
    /// options (the next re-plan's check of `executed`) that hold at the fit and run in
    /// every scenario, the least worst case winning in both. Then the rest, the least
    /// error at the fit winning: the fit is the best estimate of the table there is, and
    /// a worst case ruled by the box's far corner steered an S-curve's world at ×0.85
    /// into plans of tiny steps that ran out of cycles 58 mm short. A plan the sheet
    /// cannot run so is never the answer: standing still is. A new plan replaces the one
    /// in hand only if it is better by a hundredth of a mm.
    fn best(&self, candidates: impl Iterator<Item = (Verified, bool)>) -> Option<(Standing, Verified, bool)> {
        let judge = self.job.judge;
        candidates.map(|(v, k)| (self.standing(&v), v, k)).reduce(|a, b| {
            if b.0 < a.0 || (b.0 == a.0 && measure(b.0, &b.1, judge) < measure(a.0, &a.1, judge) - 0.01) {
                b
            } else {
                a
            }
        })
    }

    /// How `v` stands among the candidates.
    fn standing(&self, v: &Verified) -> Standing {
        let tol = self.job.tolerance_mm;
        if v.score <= tol {
            Standing::Holds
        } else if !self.runs(v) {
            Standing::CannotRun
        } else if holds_at_fit(v, self.job.judge, tol) && v.scenarios.iter().all(|c| c.failure.is_none()) {
            Standing::HoldsAtFit
        } else {
            Standing::Runs
        }
    }

    /// Whether the sheet runs `v` at the fit and under the job's own options (the next
    /// re-plan's check of `executed`). Within the re-plan's own time, as every other run here
    /// is: the plan may be long.
    fn runs(&self, v: &Verified) -> bool {
        v.scenarios.first().is_some_and(|c| c.failure.is_none())
            && at_fit_mm(v, self.job.judge).is_finite()
            && refine::simulate(
                self.sheet,
                &self.job.options,
                &v.schedule,
                &self.time.fallback_meter(self.time.left(1.0)),
            )
            .is_ok_and(|r| r.failure.is_none())
    }

    /// Nothing was checked in time: the plan in hand, judged in what time is left, if the sheet
    /// runs it; else standing still, which says how far off that is.
    fn owed(&self, in_hand: Option<Schedule>) -> Result<(Verified, bool), InverseError> {
        // At least FALLBACK_S each, past the cap and the job's evaluations if need be: an
        // answer is owed. Standing still gets a meter of its own, since the plan in hand may
        // have spent the first.
        match in_hand
            .and_then(|rest| self.judged(rest, &self.time.fallback_meter(self.time.left(1.0))).ok())
            .filter(|k| self.runs(k))
        {
            Some(k) => Ok((k, true)),
            None => Ok((self.stand_still(0.0)?, false)),
        }
    }
}

/// Whether a checked plan holds at the fit itself: its nominal scenario and its fine-step check
/// within the tolerance (as [`crate::inverse::verdict`] reads them).
fn holds_at_fit(v: &Verified, judge: Judge, tol: f64) -> bool {
    at_fit_mm(v, judge) <= tol
}

/// A checked plan's error at the fit itself: its nominal scenario's, or its fine-step check's
/// if larger.
fn at_fit_mm(v: &Verified, judge: Judge) -> f64 {
    v.scenarios.first().map_or(f64::INFINITY, |c| c.judged(judge)).max(v.convergence.score_mm())
}

/// The shares of a re-plan's time the fit, then the fit and the plan, may take.
const FIT_SHARE: f64 = 0.4;
/// The least time the last answer (the plan in hand, or standing still) is given, seconds.
const FALLBACK_S: f64 = 0.5;
/// Evaluations an owed answer may take even when the job's budget is smaller: judging a plan in
/// every scenario and at the fine step takes a few.
const OWED_EVALUATIONS: u64 = 64;
const PLAN_SHARE: f64 = 0.85;

/// The sheet's COM at the start of `schedule`, before its first step.
fn sheet_start(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule) -> Vector2<f64> {
    Runner::starting(sheet, options, schedule, false).run().start_com
}
