//! A simulated experiment of closed-loop tracking. The world is the exact model under the
//! truth's options, running what was executed so far; the controller sees only the world's
//! cycle-end poses every K cycles, with Gaussian noise, calls [`replan`] and runs the first K
//! cycles of each new plan, until the target's end. Beside it, the open loop: the first
//! answer run in the same world. Deterministic for a given seed (and replans that finish
//! within their time).

use super::refine::path_of;
use super::replan::{Following, Observation, RunLog, after_cycles, first_cycles, replan};
use super::target::{HAUSDORFF_STEP_MM, PathError, Polyline, farthest_from, path_error};
use super::{InverseError, Job};
use crate::error::{FieldError, in_range, num};
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{Runner, Schedule, Segment, Start};
use crate::model::sheet::FlatSheet;
use nalgebra::Vector2;
use rand::{Rng, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// The most cycles between looks.
pub const MAX_EVERY: u32 = 10_000;
/// The shortest time cap a look's re-plan may have, seconds.
pub const MIN_REPLAN_SECONDS: f64 = 0.01;
/// The largest observation noise, mm.
pub const MAX_NOISE_MM: f64 = 100.0;

/// How the experiment runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    /// Cycles between observations (K).
    pub every: u32,
    /// σ of the Gaussian noise on each observed COM coordinate, mm. The heading's noise is the
    /// same displacement at the sheet's half-diagonal: σ/r radians, as a camera that tracks two
    /// marks at opposite corners would see it.
    #[serde(default)]
    pub noise_mm: f64,
    #[serde(default)]
    pub seed: u64,
    /// Each re-plan's time cap, seconds.
    #[serde(default = "default_replan_seconds")]
    pub replan_seconds: f64,
    /// The whole run's time for its re-plans, seconds (none: no bound). Past it the plan in
    /// hand runs on without re-plans, each look counted out of time.
    #[serde(default)]
    pub seconds: Option<f64>,
}

fn default_replan_seconds() -> f64 {
    2.0
}

impl TrackSpec {
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.every == 0 || self.every > MAX_EVERY {
            return Err(FieldError::new("every", format!("must lie in 1..={MAX_EVERY} cycles (got {})", self.every)));
        }
        in_range("noise_mm", self.noise_mm, 0.0, MAX_NOISE_MM, " mm")?;
        in_range("replan_seconds", self.replan_seconds, MIN_REPLAN_SECONDS, super::replan::MAX_REPLAN_SECONDS, " s")?;
        match self.seconds {
            Some(s) => in_range("seconds", s, 0.0, super::job::MAX_SECONDS, " s"),
            None => Ok(()),
        }
    }
}

/// One re-plan of the experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ReplanPoint {
    pub cycles_done: u32,
    /// The pose the controller saw (noise included).
    pub observed: Observation,
    pub friction_ratio: f64,
    pub beta_offset_deg: f64,
    /// The observations do not pin the friction ratio down (see [`super::replan::Fit::undetermined`]).
    pub ratio_undetermined: bool,
    pub residual_mm: f64,
    pub kept: bool,
    /// The plan's score, mm (met when within the tolerance).
    pub score_mm: f64,
    pub seconds: f64,
}

/// What the experiment saw.
#[derive(Clone, Debug, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Tracked {
    /// The first answer run in the world: the start, then every cycle's end.
    pub open_loop: Vec<[f64; 2]>,
    pub open_loop_error: Option<PathError>,
    /// What the controller ran, in the world.
    pub closed_loop: Vec<[f64; 2]>,
    pub closed_loop_error: Option<PathError>,
    /// The farthest the world's path strays from the target before the controller's first
    /// look (the start to the first observed cycle's end), mm. No re-plan can undo it: above
    /// the tolerance, no controller that runs the first answer's first K cycles meets it.
    /// None when nothing was observed.
    pub before_first_look_mm: Option<f64>,
    pub executed: Schedule,
    pub replans: Vec<ReplanPoint>,
    /// Re-plans that found nothing to run within their time (the plan in hand ran on).
    pub replans_out_of_time: usize,
    /// Where the world failed to run the schedule, if it did.
    pub failure: Option<String>,
    pub open_met: bool,
    pub closed_met: bool,
    /// Cancelled: the closed loop stops where the world was (at a look), short of the end.
    #[serde(default)]
    pub cancelled: bool,
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn xy(p: &[Vector2<f64>]) -> Vec<[f64; 2]> {
    p.iter().map(|p| [p.x, p.y]).collect()
}

/// How far the experiment has got, reported at every look.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackProgress {
    /// Cycles the world has run.
    pub cycles_done: u64,
    /// Re-plans made (out of time or not).
    pub replans: usize,
}

/// Runs the experiment: `answer` is the open-loop schedule (its start the job's), `truth` the
/// world's options. `progress` hears of every look; `cancel` ends it within a re-plan's poll,
/// with the paths so far ([`Tracked::cancelled`]).
pub fn track(
    job: &Job,
    design: &Design,
    answer: &Schedule,
    truth: &ModelOptions,
    spec: &TrackSpec,
    progress: &dyn Fn(TrackProgress),
    cancel: &AtomicBool,
) -> Result<Tracked, InverseError> {
    job.validate()?;
    spec.validate()?;
    truth.validate().map_err(|e| e.within("truth"))?;
    answer.validate().map_err(|e| e.within("answer"))?;
    let sheet = FlatSheet::new(design).map_err(|e| FieldError::new("design", e.to_string()))?;
    let tol = job.tolerance_mm;
    let points: Vec<_> = job.target.points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    let fine = Polyline::new(points).resampled(HAUSDORFF_STEP_MM);
    let judged = |run: &crate::model::schedule::Run| run.failure.is_none().then(|| path_error(&fine, &path_of(run)));

    let open = Runner::starting(&sheet, truth, answer, false).run_segments(&answer.segments);

    let mut rng = StdRng::seed_from_u64(spec.seed);
    let radius = 0.5 * design.b.hypot(design.h);
    let mut world = Runner::starting(&sheet, truth, answer, false);
    let mut executed = Schedule { start: answer.start, segments: vec![] };
    let mut following = Following { schedule: answer.clone(), from_cycle: 0 };
    let mut observed: Vec<Observation> = Vec::new();
    let mut replans = Vec::new();
    let cap = u64::from(job.cycle_cap());
    let any = Start::flat([0.0, 0.0], 0.0);
    let mut failure = None;
    let mut missed = 0;
    let mut cancelled = false;
    let clock = std::time::Instant::now();
    while executed.cycles() < cap {
        let done = executed.cycles();
        let rest = after_cycles(&following.schedule, done - u64::from(following.from_cycle), any);
        let chunk = first_cycles(&rest, u64::from(spec.every).min(cap - done));
        if chunk.segments.is_empty() {
            break;
        }
        // The world runs the chunk as a continuation: a segment that goes on in the same
        // window is the same segment.
        for s in &chunk.segments {
            let same = executed.segments.last().is_some_and(|l| l.beta_min == s.beta_min && l.beta_max == s.beta_max);
            let ok = if same { (0..s.cycles).all(|_| world.cycle(s)) } else { world.segment(s) };
            if same && let Some(l) = executed.segments.last_mut() {
                l.cycles += s.cycles;
            } else {
                executed.segments.push(Segment { ..*s });
            }
            if !ok {
                break;
            }
        }
        if let Some(f) = world.run().failure {
            failure = Some(format!("{} at β = {}°", f.failure.name(), num(crate::model::crawl::beta_deg(f.beta))));
            break;
        }
        let Some(last) = world.run().cycles.last() else { break };
        let seen = Observation {
            cycles_done: executed.cycles() as u32,
            com: [last.com.x + spec.noise_mm * normal(&mut rng), last.com.y + spec.noise_mm * normal(&mut rng)],
            heading_deg: (last.heading + spec.noise_mm / radius * normal(&mut rng)).to_degrees(),
        };
        observed.push(seen);
        progress(TrackProgress { cycles_done: executed.cycles(), replans: replans.len() + missed });
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            cancelled = true;
            break;
        }
        if executed.cycles() >= cap {
            break;
        }
        let log = RunLog { executed: executed.clone(), observed: observed.clone(), following: Some(following.clone()) };
        // A re-plan that finds nothing in time leaves the controller with the plan in hand.
        let left = spec.seconds.map_or(spec.replan_seconds, |s| s - clock.elapsed().as_secs_f64());
        if left < MIN_REPLAN_SECONDS {
            missed += 1;
            continue;
        }
        let r = match replan(job, design, &log, spec.replan_seconds.min(left), cancel) {
            Ok(r) => r,
            Err(InverseError::NoAnswer(super::Unanswered::Time)) => {
                missed += 1;
                continue;
            }
            Err(InverseError::NoAnswer(super::Unanswered::Cancelled)) => {
                cancelled = true;
                break;
            }
            Err(e) => return Err(e),
        };
        replans.push(ReplanPoint {
            cycles_done: seen.cycles_done,
            observed: seen,
            friction_ratio: r.fit.friction_ratio,
            beta_offset_deg: r.fit.beta_offset_deg,
            ratio_undetermined: r.fit.undetermined.contains(&super::replan::FitParameter::FrictionRatio),
            residual_mm: r.fit.residual_mm,
            kept: r.kept,
            score_mm: r.verified.score,
            seconds: r.seconds,
        });
        if r.reached_end {
            break;
        }
        // Standing still is no plan to run: the plan in hand runs on.
        if r.verified.schedule.segments.is_empty() {
            missed += 1;
            continue;
        }
        following = Following { schedule: r.verified.schedule, from_cycle: seen.cycles_done };
    }
    let closed = world.into_run();
    let (open_loop_error, closed_loop_error) = (judged(&open), judged(&closed));
    let closed_path = path_of(&closed);
    let before_first_look_mm = observed
        .first()
        .map(|o| farthest_from(&fine, &closed_path[..=(o.cycles_done as usize).min(closed_path.len() - 1)]));
    Ok(Tracked {
        open_loop: xy(&path_of(&open)),
        open_met: open_loop_error.is_some_and(|e| e.judged_mm() <= tol),
        open_loop_error,
        closed_loop: xy(&closed_path),
        closed_met: closed_loop_error.is_some_and(|e| e.judged_mm() <= tol),
        closed_loop_error,
        before_first_look_mm,
        executed,
        replans,
        replans_out_of_time: missed,
        failure,
        cancelled,
    })
}
