//! A closed-loop run asked of the service (`POST /v1/jobs/{id}/track`): the world a job's answer
//! is run in, and how the controller looks at it. The run itself is [`inverse::track::track`];
//! the queue runs it as a job of its own, so that it shows progress, can be cancelled and
//! survives a restart.

use crate::error::{FieldError, in_range, num};
use crate::inverse::Job;
use crate::inverse::replan::{BETA_OFFSET_RANGE_DEG, FRICTION_RATIO_RANGE};
use crate::inverse::robust::scaled_friction;
use crate::inverse::track::MIN_REPLAN_SECONDS;
use crate::inverse::track::TrackSpec;
use crate::jobs::queue::{MAX_SERVICE_REPLAN_SECONDS, SERVICE_REPLAN_SECONDS};
use crate::model::options::{MAX_BETA_OFFSET_DEG, ModelOptions};
use crate::{inverse, model};
use serde::{Deserialize, Serialize};

/// A closed-loop run of a job's answer in a world that differs from the job's model: the world
/// is the model under the job's options with friction and pouch changed; the controller sees
/// its cycle-end poses every `every` cycles and re-plans.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackRequest {
    /// The world's μ90/μ0 as a multiple of the job's, μ at 0° kept (0.5–2, default 1).
    #[serde(default = "one")]
    pub friction_ratio: f64,
    /// The world's pouch error, added to the job's `beta_offset_deg`, degrees (−3 to 3,
    /// default 0).
    #[serde(default)]
    pub beta_offset_deg: f64,
    /// Cycles between looks (K, default 5).
    #[serde(default = "five", deserialize_with = "crate::whole_number::u32")]
    pub every: u32,
    /// σ of the noise on each observed COM coordinate, mm (default 0).
    #[serde(default)]
    pub noise_mm: f64,
    /// The noise's seed (default 0): a run repeats for a seed.
    #[serde(default, deserialize_with = "crate::whole_number::u64")]
    pub seed: u64,
    /// Each re-plan's time cap, seconds (0.01 to 10, default 2).
    #[serde(default)]
    pub replan_seconds: Option<f64>,
}

fn one() -> f64 {
    1.0
}

fn five() -> u32 {
    5
}

impl Default for TrackRequest {
    fn default() -> TrackRequest {
        TrackRequest {
            friction_ratio: 1.0,
            beta_offset_deg: 0.0,
            every: 5,
            noise_mm: 0.0,
            seed: 0,
            replan_seconds: None,
        }
    }
}

impl TrackRequest {
    /// The experiment's looks and their noise, its re-plans within `seconds` in all.
    pub fn spec(&self, seconds: f64) -> TrackSpec {
        TrackSpec {
            seconds: Some(seconds),
            every: self.every,
            noise_mm: self.noise_mm,
            seed: self.seed,
            replan_seconds: self.replan_seconds.unwrap_or(SERVICE_REPLAN_SECONDS),
        }
    }

    /// The world's options: the job's, with friction and pouch changed.
    pub fn truth(&self, job: &ModelOptions) -> ModelOptions {
        ModelOptions {
            friction: scaled_friction(&job.friction, self.friction_ratio),
            beta_offset_deg: job.beta_offset_deg + self.beta_offset_deg,
            ..job.clone()
        }
    }

    /// Checks the request against the job it runs, on a server that runs work of at most
    /// `max_seconds`.
    pub fn validate(&self, job: &Job, max_seconds: f64) -> Result<(), FieldError> {
        let (lo, hi) = FRICTION_RATIO_RANGE;
        in_range("friction_ratio", self.friction_ratio, lo, hi, "")?;
        let (lo, hi) = BETA_OFFSET_RANGE_DEG;
        in_range("beta_offset_deg", self.beta_offset_deg, lo, hi, "°")?;
        let world = job.options.beta_offset_deg + self.beta_offset_deg;
        if world.abs() > MAX_BETA_OFFSET_DEG {
            return Err(FieldError::new(
                "beta_offset_deg",
                format!(
                    "with the job's own {}° the world's pouch would be {}° off, beyond ±{}°",
                    num(job.options.beta_offset_deg),
                    num(world),
                    num(MAX_BETA_OFFSET_DEG)
                ),
            ));
        }
        if let Some(seconds) = self.replan_seconds {
            in_range("replan_seconds", seconds, MIN_REPLAN_SECONDS, MAX_SERVICE_REPLAN_SECONDS, " s")?;
        }
        self.spec(max_seconds).validate()
    }
}

/// Runs the experiment on a job's answer (CPU-bound: call from a blocking thread) and returns
/// its document ([`inverse::track::Tracked`]).
pub fn run(
    job: &Job,
    design: &model::design::Design,
    answer: &model::schedule::Schedule,
    request: &TrackRequest,
    seconds: f64,
    progress: &dyn Fn(inverse::track::TrackProgress),
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<serde_json::Value, inverse::InverseError> {
    let truth = request.truth(&job.options);
    let tracked = inverse::track::track(job, design, answer, &truth, &request.spec(seconds), progress, cancel)?;
    Ok(serde_json::to_value(tracked).expect("the track document serialises"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> Job {
        crate::io::parse(include_str!("../../examples/jobs/line.json")).unwrap()
    }

    #[test]
    fn the_world_scales_the_jobs_friction_and_adds_to_its_pouch_error() {
        let mut job = job();
        job.options.beta_offset_deg = 0.5;
        let r = TrackRequest { friction_ratio: 0.9, beta_offset_deg: 0.25, ..TrackRequest::default() };
        let truth = r.truth(&job.options);
        assert_eq!(truth.beta_offset_deg, 0.75);
        assert_eq!(truth.friction, scaled_friction(&job.options.friction, 0.9));
        assert_eq!(TrackRequest::default().truth(&job.options), job.options);
    }

    #[test]
    fn counts_may_be_written_as_whole_floats() {
        let r: TrackRequest = serde_json::from_str(r#"{"every": 978.0, "seed": 3.0}"#).unwrap();
        assert_eq!((r.every, r.seed), (978, 3));
        assert!(serde_json::from_str::<TrackRequest>(r#"{"every": 2.5}"#).is_err());
    }

    #[test]
    fn a_request_names_the_field_it_breaks() {
        let job = job();
        assert_eq!(TrackRequest::default().validate(&job, 600.0), Ok(()));
        assert_eq!(TrackRequest::default().spec(20.0).seconds, Some(20.0));
        for (r, field) in [
            (TrackRequest { friction_ratio: 3.0, ..TrackRequest::default() }, "friction_ratio"),
            (TrackRequest { friction_ratio: f64::NAN, ..TrackRequest::default() }, "friction_ratio"),
            (TrackRequest { beta_offset_deg: -4.0, ..TrackRequest::default() }, "beta_offset_deg"),
            (TrackRequest { replan_seconds: Some(11.0), ..TrackRequest::default() }, "replan_seconds"),
            (TrackRequest { replan_seconds: Some(0.0), ..TrackRequest::default() }, "replan_seconds"),
            (TrackRequest { every: 0, ..TrackRequest::default() }, "every"),
            (TrackRequest { noise_mm: -1.0, ..TrackRequest::default() }, "noise_mm"),
        ] {
            assert_eq!(r.validate(&job, 600.0).map_err(|e| e.path), Err(field.to_string()), "{r:?}");
        }
    }
}
