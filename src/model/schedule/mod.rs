//! Actuation schedules and their runs (docs/model.md §6): segments of β windows, the start pose, the
//! per-cycle rigid motions, and the caps that bound the work one run may do.

mod run;

pub use run::{CycleResult, FailureAt, Run, Runner, run_schedule};

use super::crawl::{Crawler, ramp_len};
use super::options::ModelOptions;
use super::sheet::FlatSheet;
use crate::error::{FieldError, num};
use crate::math::Pose;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One segment of a schedule: `cycles` cycles between `beta_min` and `beta_max` (degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub beta_min: f64,
    pub beta_max: f64,
    #[serde(deserialize_with = "crate::whole_number::u32")]
    pub cycles: u32,
}

/// Where the sheet starts: its COM on the table (mm) and its heading (degrees CCW from world x,
/// the direction of the sheet's own x axis).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Start {
    pub com: [f64; 2],
    pub heading_deg: f64,
    /// The β the pouch holds at the start, degrees; absent: flat (180°). A sheet seen in the
    /// middle of a run, as a re-plan starts, is folded: it starts as the flat sheet folded
    /// slowly to this β, moved rigidly so that its COM is `com` and its heading `heading_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_deg: Option<f64>,
}

impl Start {
    /// A flat start.
    pub fn flat(com: [f64; 2], heading_deg: f64) -> Start {
        Start { com, heading_deg, beta_deg: None }
    }
}

/// An actuation schedule: segments run in order, from `start` (default: the sheet's lower-left
/// corner at the origin, heading 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Start>,
    pub segments: Vec<Segment>,
}

/// Most cycles in one schedule, over all its segments.
pub const MAX_CYCLES: u32 = 100_000;
/// Most segments in one schedule.
pub const MAX_SEGMENTS: usize = 1_000;
/// Most β steps one run may take: about a minute of work on one core.
pub const MAX_STEPS: u64 = 20_000_000;
/// Most steps a run keeps when asked to record them (each is printed as a document).
pub const MAX_RECORDED_STEPS: u64 = 100_000;
/// The start's COM may lie this far from the origin, mm (ten metres).
pub const MAX_START_MM: f64 = 10_000.0;

impl Schedule {
    /// One segment run from the default start.
    pub fn single(beta_min: f64, beta_max: f64, cycles: u32) -> Schedule {
        Schedule { start: None, segments: vec![Segment { beta_min, beta_max, cycles }] }
    }

    /// Checks every segment and the caps: 1 to [`MAX_SEGMENTS`] segments, β in [0°, 180°],
    /// `beta_min < beta_max`, 1 or more cycles, at most [`MAX_CYCLES`] in all.
    ///
    /// ```
    /// use origami_crawl::Schedule;
    /// let bad = Schedule::single(163.0, 157.0, 2);
    /// assert_eq!(bad.validate().unwrap_err().to_string(), "segments[0].beta_min: must be < beta_max (got 163 ≥ 157)");
    /// ```
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.segments.is_empty() || self.segments.len() > MAX_SEGMENTS {
            return Err(FieldError::new(
                "segments",
                format!("needs 1 to {MAX_SEGMENTS} segments (got {})", self.segments.len()),
            ));
        }
        if let Some(start) = &self.start {
            for (i, v) in start.com.iter().enumerate() {
                crate::error::in_range(&format!("start.com[{i}]"), *v, -MAX_START_MM, MAX_START_MM, " mm")?;
            }
            crate::error::in_range("start.heading_deg", start.heading_deg, -3600.0, 3600.0, "°")?;
            if let Some(beta) = start.beta_deg {
                crate::error::in_range("start.beta_deg", beta, 0.0, 180.0, "°")?;
            }
        }
        let mut total: u64 = 0;
        for (i, s) in self.segments.iter().enumerate() {
            let at = |f: &str| format!("segments[{i}].{f}");
            for (f, v) in [("beta_min", s.beta_min), ("beta_max", s.beta_max)] {
                crate::error::in_range(&at(f), v, 0.0, 180.0, "°")?;
            }
            if s.beta_min >= s.beta_max {
                return Err(FieldError::new(
                    at("beta_min"),
                    format!("must be < beta_max (got {} ≥ {})", num(s.beta_min), num(s.beta_max)),
                ));
            }
            if s.cycles == 0 {
                return Err(FieldError::new(at("cycles"), "must be at least 1"));
            }
            total += u64::from(s.cycles);
            if total > u64::from(MAX_CYCLES) {
                return Err(FieldError::new(
                    at("cycles"),
                    format!("the schedule may have at most {MAX_CYCLES} cycles in all"),
                ));
            }
        }
        Ok(())
    }

    /// Cycles over all segments.
    pub fn cycles(&self) -> u64 {
        self.segments.iter().map(|s| u64::from(s.cycles)).sum()
    }

    /// The number of β steps a run of this schedule takes under `options` (its step, and the
    /// pouch's offset on every window), the unrecorded fold to a folded start included.
    pub fn steps(&self, options: &ModelOptions) -> u64 {
        let step = options.step_deg.to_radians();
        let mut beta = PI;
        let mut total: u64 = 0;
        if let Some(held) = self.start.and_then(|s| s.beta_deg) {
            total = ramp_len(beta, reached(options, held), step) as u64;
            beta = reached(options, held);
        }
        for s in &self.segments {
            let (lo, hi) = (reached(options, s.beta_min), reached(options, s.beta_max));
            let cycle = ramp_len(hi, lo, step) as u64 + ramp_len(lo, hi, step) as u64;
            total = total
                .saturating_add(ramp_len(beta, hi, step) as u64)
                .saturating_add(cycle.saturating_mul(u64::from(s.cycles)));
            beta = hi;
        }
        total
    }

    /// The start as a pose of the flat sheet's lower-left corner on `sheet` (see
    /// [`Crawler::at`]); a folded start ([`Start::beta_deg`]) is [`Runner::starting`]'s.
    pub fn start_pose(&self, sheet: &FlatSheet, options: &ModelOptions) -> Pose {
        match &self.start {
            None => Pose::default(),
            Some(s) => Crawler::corner_pose_for(sheet, options, Vector2::new(s.com[0], s.com[1]), s.heading_deg),
        }
    }
}

/// The β (radians) the pouch reaches when asked for `beta_deg`: off by its calibration error,
/// never past flat. A run's steps and their count both go by it.
fn reached(options: &ModelOptions, beta_deg: f64) -> f64 {
    (beta_deg + options.beta_offset_deg).clamp(0.0, 180.0).to_radians()
}
