//! A schedule's run, stepped or a cycle at a time: the runner that inverse design branches, the
//! per-cycle motions it records, and where a run failed.

use super::{MAX_RECORDED_STEPS, MAX_STEPS, Schedule, Segment, Start, reached};
use crate::error::FieldError;
use crate::math::Pose;
use crate::model::analysis::PathGeometry;
use crate::model::crawl::{Crawler, Failure, Phase, Step, ramp};
use crate::model::design::PointSet;
use crate::model::options::ModelOptions;
use crate::model::sheet::FlatSheet;
use nalgebra::{Vector2, Vector3};

/// One cycle's rigid motion.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleResult {
    pub segment: usize,
    pub cycle: u32,
    /// COM ground position at the end of the cycle.
    pub com: Vector2<f64>,
    /// Heading at the end of the cycle, radians, continuous (not wrapped) since the start.
    pub heading: f64,
    pub step_mm: f64,
    /// Heading change over the cycle, radians, CCW positive.
    pub turn: f64,
    /// Net tangent change of the COM path within the cycle (its slow unfold; the fast fold
    /// keeps the COM still), radians. Not the heading change: the path can bend while the
    /// sheet's heading returns.
    pub tangent_change: f64,
    /// The anchors of the cycle's slow unfold, in order of first appearance: each a point, or
    /// the points of a resting edge that stuck as one.
    pub anchors: Vec<PointSet>,
    pub contacts: PointSet,
}

/// Where and why a run stopped early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureAt {
    pub failure: Failure,
    pub beta: f64,
    pub segment: Option<usize>,
    pub cycle: Option<u32>,
}

/// A schedule's run.
#[derive(Clone, Debug, Default)]
pub struct Run {
    /// The COM and heading of the sheet at its start (flat, or folded: [`Start::beta_deg`]),
    /// before the first step.
    pub start_com: Vector2<f64>,
    pub start_heading: f64,
    pub cycles: Vec<CycleResult>,
    /// Every step, when asked for.
    pub steps: Vec<Step>,
    /// With every recorded step, the nine points in world coordinates (mm; z above the table).
    pub points: Vec<[Vector3<f64>; 9]>,
    /// When traced ([`Runner::tracing_com`]): the COM before the first step and after every
    /// step, the path the sheet sweeps within its cycles too.
    pub swept: Vec<Vector2<f64>>,
    pub failure: Option<FailureAt>,
}

/// Runs a schedule from its start (docs/model.md §6), after checking the options, the schedule and
/// the work it asks for ([`MAX_STEPS`]; [`MAX_RECORDED_STEPS`] when `record_steps` keeps every
/// step).
///
/// ```
/// use origami_crawl::{Design, FlatSheet, ModelOptions, Schedule, run_schedule};
/// let d = Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 };
/// let run = run_schedule(&FlatSheet::new(&d).unwrap(), &ModelOptions::default(), &Schedule::single(150.0, 180.0, 3), false).unwrap();
/// assert_eq!(run.cycles.len(), 3);
/// assert!(run.cycles[2].step_mm > 1.0 && run.cycles[2].turn.abs() < 1e-6); // Design II goes straight
/// ```
pub fn run_schedule(
    sheet: &FlatSheet,
    options: &ModelOptions,
    schedule: &Schedule,
    record_steps: bool,
) -> Result<Run, FieldError> {
    options.validate().map_err(|e| e.within("options"))?;
    schedule.validate()?;
    let steps = schedule.steps(options);
    let cap = if record_steps { MAX_RECORDED_STEPS } else { MAX_STEPS };
    if steps > cap {
        let what = if record_steps { "with every step recorded, a run" } else { "a run" };
        return Err(FieldError::new(
            "segments",
            format!("{what} may take at most {cap} steps of step_deg (this one takes {steps})"),
        ));
    }
    Ok(run_validated(sheet, options, schedule, record_steps))
}

fn run_validated(sheet: &FlatSheet, options: &ModelOptions, schedule: &Schedule, record_steps: bool) -> Run {
    Runner::starting(sheet, options, schedule, record_steps).run_segments(&schedule.segments)
}

/// A run in progress, advanced one segment or one cycle at a time: [`run_schedule`] drives one
/// to the end, and inverse design branches from clones of one. Its options must be valid
/// (the public entry points check them).
#[derive(Clone, Debug)]
pub struct Runner<'a> {
    crawler: Crawler<'a>,
    run: Run,
    record_steps: bool,
    trace_com: bool,
    /// Segments begun so far; the index of the current one is this minus one.
    segments: usize,
    /// Cycles run in the current segment.
    cycle: u32,
    /// Repeat a cycle's rigid motion once it repeats ([`Runner::repeating_cycles`]).
    repeat: bool,
    /// In the current segment: the pose at the end of the last cycle, the last cycle's motion
    /// in the sheet's frame, and whether it equalled the one before (the cycle repeats).
    last_pose: Option<Pose>,
    last_motion: Option<Pose>,
    periodic: bool,
    /// Where the last cycle's steps begin in `run.swept`.
    swept_from: usize,
}

/// Two cycles whose motions in the sheet's frame differ by less than this (mm, and radians
/// times a metre) repeat: the state at β_max is the same, so every later cycle is the same.
const REPEAT_TOL: f64 = 1e-9;

impl<'a> Runner<'a> {
    /// The flat sheet with its lower-left corner at `start`. Private: a schedule's start may be
    /// folded, which [`Runner::starting`] alone honours.
    fn new(sheet: &'a FlatSheet, options: &'a ModelOptions, start: Pose, record_steps: bool) -> Runner<'a> {
        let crawler = Crawler::at(sheet, options, start);
        let run = Run { start_com: crawler.com(), start_heading: crawler.pose().phi, ..Run::default() };
        Runner {
            crawler,
            run,
            record_steps,
            trace_com: false,
            segments: 0,
            cycle: 0,
            repeat: false,
            last_pose: None,
            last_motion: None,
            periodic: false,
            swept_from: 0,
        }
    }

    /// A run of `schedule` from its start, flat or folded ([`Start::beta_deg`]), before its
    /// first segment. A folded start that cannot be reached is the run's failure.
    pub fn starting(
        sheet: &'a FlatSheet,
        options: &'a ModelOptions,
        schedule: &Schedule,
        record_steps: bool,
    ) -> Runner<'a> {
        let mut runner = Runner::new(sheet, options, schedule.start_pose(sheet, options), record_steps);
        if let Some(start) = schedule.start
            && let Some(held) = start.beta_deg
        {
            runner.hold(start, held);
        }
        runner
    }

    /// Folds the flat sheet slowly to `held` (degrees) unrecorded, and moves it to `start`.
    fn hold(&mut self, start: Start, held: f64) {
        let record = std::mem::replace(&mut self.record_steps, false);
        let folded = self.go(self.reached(held), Phase::Fold, None, None, None);
        self.record_steps = record;
        if folded {
            let at = Pose::with_rotation_fixing(
                start.heading_deg.to_radians(),
                self.crawler.support().com,
                Vector2::new(start.com[0], start.com[1]),
            );
            self.crawler.moved(&at.compose(&self.crawler.pose().inverse()));
        }
        (self.run.start_com, self.run.start_heading) = (self.crawler.com(), self.crawler.pose().phi);
    }

    /// Once a segment's cycle repeats (two in a row move the sheet the same in its own frame,
    /// to 1e-9 mm), its later cycles are that rigid motion again rather than stepped: the same
    /// run to rounding, at the cost of two or three cycles a segment. Not with recorded steps.
    /// Inverse design and re-planning run this way; `simulate` steps every cycle.
    pub fn repeating_cycles(mut self) -> Self {
        self.repeat = !self.record_steps;
        self
    }

    /// Keeps the COM of every step in [`Run::swept`] (16 bytes a step; no other record).
    pub fn tracing_com(mut self) -> Self {
        self.trace_com = true;
        self.run.swept = vec![self.run.start_com];
        self
    }

    /// Runs a whole segment: the slow move to its β_max, then its cycles. False once the run
    /// has failed (see [`Run::failure`]).
    pub fn segment(&mut self, segment: &Segment) -> bool {
        self.begin(segment.beta_max) && (0..segment.cycles).all(|_| self.cycle(segment))
    }

    /// Starts a segment: β moves slowly to `beta_max` (degrees), from flat or the last segment's.
    pub fn begin(&mut self, beta_max: f64) -> bool {
        self.segments += 1;
        self.cycle = 0;
        (self.last_pose, self.last_motion, self.periodic) = (None, None, false);
        let seg = Some(self.segments - 1);
        self.go(self.reached(beta_max), Phase::Fold, seg, None, None)
    }

    /// One cycle of `segment` (begun with [`Runner::begin`] at its β_max): a fast fold to β_min,
    /// then a slow unfold back to β_max.
    pub fn cycle(&mut self, segment: &Segment) -> bool {
        if self.run.failure.is_some() {
            return false;
        }
        let (si, c) = (self.segments.saturating_sub(1), self.cycle);
        if self.periodic {
            return self.repeat_cycle(c);
        }
        self.swept_from = self.run.swept.len();
        let (com0, phi0) = (self.crawler.com(), self.crawler.pose().phi);
        if !self.go(self.reached(segment.beta_min), Phase::Inflate, Some(si), Some(c), None) {
            return false;
        }
        let mut trace: Trace = (Vec::new(), vec![self.crawler.com()]);
        if !self.go(self.reached(segment.beta_max), Phase::Deflate, Some(si), Some(c), Some(&mut trace)) {
            return false;
        }
        let (anchors, path) = trace;
        let com = self.crawler.com();
        self.run.cycles.push(CycleResult {
            segment: si,
            cycle: c,
            com,
            heading: self.crawler.pose().phi,
            step_mm: (com - com0).norm(),
            turn: self.crawler.pose().phi - phi0,
            tangent_change: PathGeometry::of(path.into_iter()).net_turn(),
            anchors,
            contacts: self.crawler.support().facet().points,
        });
        self.cycle += 1;
        if self.repeat {
            let pose = *self.crawler.pose();
            let motion = self.last_pose.map(|p| p.motion_to(&pose));
            self.periodic = match (self.last_motion, motion) {
                (Some(a), Some(b)) => {
                    (a.x - b.x).abs().max((a.y - b.y).abs()).max((a.phi - b.phi).abs() * 1e3) < REPEAT_TOL
                }
                _ => false,
            };
            (self.last_pose, self.last_motion) = (Some(pose), motion);
        }
        true
    }

    /// The last cycle again, as a rigid motion: the sheet moved as that cycle moved it.
    fn repeat_cycle(&mut self, c: u32) -> bool {
        let (Some(pose), Some(motion), Some(last)) =
            (self.last_pose, self.last_motion, self.run.cycles.last().cloned())
        else {
            return false;
        };
        let next = pose.compose(&motion);
        // The world motion from the last cycle's end to this one's.
        let by = next.compose(&pose.inverse());
        self.crawler.moved(&by);
        if self.trace_com {
            let from = self.swept_from;
            let end = self.run.swept.len();
            self.swept_from = end;
            for i in from..end {
                let p = by.apply(self.run.swept[i]);
                self.run.swept.push(p);
            }
        }
        self.run.cycles.push(CycleResult {
            cycle: c,
            com: by.apply(last.com),
            heading: last.heading + motion.phi,
            ..last
        });
        self.last_pose = Some(next);
        self.cycle += 1;
        true
    }

    fn reached(&self, beta_deg: f64) -> f64 {
        reached(self.crawler.options(), beta_deg)
    }

    pub fn crawler(&self) -> &Crawler<'a> {
        &self.crawler
    }

    /// The run so far.
    pub fn run(&self) -> &Run {
        &self.run
    }

    pub fn into_run(self) -> Run {
        self.run
    }

    /// Runs `segments` one after another until the run fails, and gives the run.
    pub fn run_segments(mut self, segments: &[Segment]) -> Run {
        for segment in segments {
            if !self.segment(segment) {
                break;
            }
        }
        self.run
    }

    /// Steps β to `to` in one phase. `trace` collects the unfold's anchors and COM path.
    fn go(
        &mut self,
        to: f64,
        phase: Phase,
        seg: Option<usize>,
        cyc: Option<u32>,
        mut trace: Option<&mut Trace>,
    ) -> bool {
        if self.run.failure.is_some() {
            return false;
        }
        let step = self.crawler.options().step_deg.to_radians();
        for beta in ramp(self.crawler.beta(), to, step) {
            match self.crawler.step_rad(beta, phase) {
                Ok(s) => {
                    if let Some((anchors, path)) = trace.as_deref_mut() {
                        let held = s.anchor.points();
                        if s.anchor.anchored() && !anchors.contains(&held) {
                            anchors.push(held);
                        }
                        path.push(s.com);
                    }
                    if self.trace_com {
                        self.run.swept.push(s.com);
                    }
                    if self.record_steps {
                        self.run.steps.push(s);
                        self.run.points.push(self.crawler.world_points());
                    }
                }
                Err(failure) => {
                    self.run.failure = Some(FailureAt { failure, beta, segment: seg, cycle: cyc });
                    return false;
                }
            }
        }
        true
    }
}

/// The unfold's anchors, in order of first appearance, and its COM path.
type Trace = (Vec<PointSet>, Vec<Vector2<f64>>);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::design::Design;
    use crate::model::schedule::{MAX_CYCLES, MAX_SEGMENTS};
    use std::f64::consts::PI;

    fn design_ii() -> FlatSheet {
        FlatSheet::new(&Design::PAPER_II).unwrap()
    }

    #[test]
    fn step_count_is_what_a_run_takes() {
        let sheet = design_ii();
        let options = ModelOptions::default();
        let schedule = Schedule {
            start: None,
            segments: vec![
                Segment { beta_min: 170.0, beta_max: 175.0, cycles: 2 },
                Segment { beta_min: 150.5, beta_max: 160.2, cycles: 1 },
            ],
        };
        let run = run_schedule(&sheet, &options, &schedule, true).unwrap();
        assert!(run.failure.is_none());
        assert_eq!(run.steps.len() as u64, schedule.steps(&options));
        assert_eq!(run.points.len(), run.steps.len());
    }

    #[test]
    fn caps_bound_the_work_and_the_memory() {
        let sheet = design_ii();
        let options = ModelOptions::default();
        // 100,000 cycles of 120 steps: under the cap unrecorded, far over it recorded.
        let long = Schedule::single(150.0, 180.0, MAX_CYCLES);
        assert!(long.steps(&ModelOptions::default()) <= MAX_STEPS);
        let e = run_schedule(&sheet, &options, &long, true).unwrap_err();
        assert_eq!(e.path, "segments");
        // Too many segments, too many cycles in all.
        let many = Schedule {
            start: None,
            segments: vec![Segment { beta_min: 150.0, beta_max: 160.0, cycles: 1 }; MAX_SEGMENTS + 1],
        };
        assert_eq!(many.validate().unwrap_err().path, "segments");
        let over = Schedule {
            start: None,
            segments: vec![Segment { beta_min: 150.0, beta_max: 160.0, cycles: MAX_CYCLES / 2 + 1 }; 2],
        };
        assert_eq!(over.validate().unwrap_err().path, "segments[1].cycles");
        // A tiny β step makes even one cycle too long.
        let fine = ModelOptions { step_deg: 1e-6, ..options.clone() };
        assert_eq!(
            run_schedule(&sheet, &fine, &Schedule::single(0.0, 180.0, 1), false).unwrap_err().path,
            "options.step_deg"
        );
    }

    #[test]
    fn the_start_places_the_flat_com_and_heading() {
        let sheet = design_ii();
        let options = ModelOptions::default();
        let schedule = Schedule {
            start: Some(Start::flat([100.0, -50.0], 90.0)),
            segments: vec![Segment { beta_min: 150.0, beta_max: 180.0, cycles: 3 }],
        };
        let moved = run_schedule(&sheet, &options, &schedule, false).unwrap();
        assert!((moved.start_com - Vector2::new(100.0, -50.0)).norm() < 1e-9);
        assert!((moved.start_heading - PI / 2.0).abs() < 1e-12);
        // The same crawl, turned a quarter and shifted: Design II heads along its own +y, so
        // heading 90° sends it along world −x.
        let plain = run_schedule(&sheet, &options, &Schedule { start: None, ..schedule.clone() }, false).unwrap();
        for (a, b) in plain.cycles.iter().zip(&moved.cycles) {
            let d = a.com - plain.start_com;
            let rotated = Vector2::new(-d.y, d.x) + moved.start_com;
            assert!((rotated - b.com).norm() < 1e-6, "{rotated} vs {}", b.com);
        }
        assert!(moved.cycles[2].com.x < 100.0 - 10.0);
    }

    #[test]
    fn a_folded_start_goes_on_as_the_run_it_was_seen_in() {
        // A sheet seen at the end of a cycle, and started there folded, crawls on as the run
        // it was seen in, moved rigidly to where it was seen; started flat there, it does not.
        let sheet = design_ii();
        let options = ModelOptions::default();
        let window = Segment { beta_min: 140.0, beta_max: 165.0, cycles: 6 };
        let whole = run_schedule(&sheet, &options, &Schedule { start: None, segments: vec![window] }, false).unwrap();
        let seen = &whole.cycles[2];
        let rest = |beta_deg| Schedule {
            start: Some(Start { com: [seen.com.x, seen.com.y], heading_deg: seen.heading.to_degrees(), beta_deg }),
            segments: vec![Segment { cycles: 3, ..window }],
        };
        let folded = run_schedule(&sheet, &options, &rest(Some(165.0)), false).unwrap();
        assert!((folded.start_com - seen.com).norm() < 1e-9 && (folded.start_heading - seen.heading).abs() < 1e-12);
        for (a, b) in whole.cycles[3..].iter().zip(&folded.cycles) {
            assert!((a.com - b.com).norm() < 1e-6 && (a.heading - b.heading).abs() < 1e-9, "{} vs {}", a.com, b.com);
        }
        let flat = run_schedule(&sheet, &options, &rest(None), false).unwrap();
        assert!((flat.cycles[2].com - whole.cycles[5].com).norm() > 0.1);
        // β outside [0°, 180°] is refused, by name.
        assert_eq!(rest(Some(180.5)).validate().unwrap_err().path, "start.beta_deg");
    }
}
