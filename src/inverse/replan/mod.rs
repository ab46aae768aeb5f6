//! Closed-loop re-planning: observe the crawler, re-fit the model, plan the rest.
//!
//! A cut sheet cannot change, but its schedule can. [`replan`] takes what was run
//! (`executed`, exactly as run from its start) and the poses seen at some cycle ends; it fits
//! the table's friction ratio and the pouch's β offset to them by least squares against the
//! exact model ([`fit`](fn@fit)), then plans the rest of the target from the last pose seen,
//! under the fitted options and the job's scenarios centred on them, and checks the plan as
//! [`super::optimise`] checks its answers. Pure computation; stateless.
//!
//! ```no_run
//! use origami_crawl::inverse::replan::{Observation, RunLog, replan};
//! use origami_crawl::inverse::Job;
//! use origami_crawl::{Design, Schedule};
//! use std::sync::atomic::AtomicBool;
//! let job = Job::new(vec![[0.0, 0.0], [300.0, 0.0]], 6.0);
//! let design = Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 };
//! let executed = Schedule::single(150.0, 180.0, 5);
//! let log = RunLog { executed, observed: vec![Observation { cycles_done: 5, com: [80.0, 64.0], heading_deg: 0.4 }], following: None };
//! let answer = replan(&job, &design, &log, 2.0, &AtomicBool::new(false)).unwrap();
//! println!("μ90/μ0 ×{:.3}, {} segments to go", answer.fit.friction_ratio, answer.verified.schedule.segments.len());
//! ```

mod fit;
mod log;
mod plan;

pub use fit::{Fit, FitParameter, fit};
pub use log::{after_cycles, first_cycles, validate};
pub use plan::replan;

use super::Ending;
use super::refine::Verified;
use crate::model::schedule::Schedule;
use serde::{Deserialize, Serialize};

/// One pose seen on the table: after `cycles_done` cycles of `executed`, the COM (mm) and the
/// heading of the sheet's x axis (degrees CCW from world x, continuous from the start).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    #[serde(deserialize_with = "crate::whole_number::u32")]
    pub cycles_done: u32,
    pub com: [f64; 2],
    pub heading_deg: f64,
}

/// The plan being followed, to keep when it still holds: its schedule (from the pose it was
/// made at) and the cycle of `executed` at which it began.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Following {
    pub schedule: Schedule,
    #[serde(deserialize_with = "crate::whole_number::u32")]
    pub from_cycle: u32,
}

/// What was run and what was seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RunLog {
    /// The schedule as run so far, with its start.
    pub executed: Schedule,
    /// Poses seen, in order of `cycles_done`.
    pub observed: Vec<Observation>,
    /// The plan in hand; without it every re-plan starts afresh.
    #[serde(default)]
    pub following: Option<Following>,
}

/// The friction ratio's factor a fit may reach (on the job's μ90/μ0).
pub const FRICTION_RATIO_RANGE: (f64, f64) = (0.5, 2.0);
/// The β offset a fit may reach, degrees.
pub const BETA_OFFSET_RANGE_DEG: (f64, f64) = (-3.0, 3.0);
/// Most observations one call takes.
pub const MAX_OBSERVATIONS: usize = 10_000;
/// The longest `executed` a re-plan takes, in β steps: the fit simulates it many times.
pub const MAX_EXECUTED_STEPS: u64 = 2_000_000;
/// Most seconds one call may take (the CLI's `--seconds`; the service allows less,
/// `jobs::queue::MAX_SERVICE_REPLAN_SECONDS`).
pub const MAX_REPLAN_SECONDS: f64 = 60.0;
/// A re-plan: the fit, where on the target the new plan joins, and the plan checked.
#[derive(Clone, Debug)]
pub struct Replan {
    pub fit: Fit,
    /// The target's arc length at the last pose seen, mm.
    pub joins_at_mm: f64,
    /// The cycles of `executed` done at the last pose seen.
    pub cycles_done: u32,
    /// The rest of the target, from the last pose seen: what the plan is judged against.
    pub target: Vec<[f64; 2]>,
    /// The plan: no segments when the target's end is reached.
    pub verified: Verified,
    pub reached_end: bool,
    /// The plan in hand was kept (it still holds), rather than a new one made.
    pub kept: bool,
    pub met: bool,
    pub evaluations: u64,
    pub seconds: f64,
}

impl Replan {
    /// The plan as an [`super::Outcome`], for the result document.
    pub fn outcome(&self, seed: u64) -> super::Outcome {
        super::Outcome {
            verified: self.verified.clone(),
            met: self.met,
            ending: if self.met { Ending::Met } else { Ending::Exhausted },
            evaluations: self.evaluations,
            seconds: self.seconds,
            seed,
            capability: None,
        }
    }
}
