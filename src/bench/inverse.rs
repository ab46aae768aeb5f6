//! Inverse design over example jobs, each run twice: from nothing, and started from a stored
//! sweep's designs. The cache is not used: every run searches.

use crate::inverse::{Job, optimise};
use crate::model::design::Design;
use serde::Serialize;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// One job's run.
#[derive(Clone, Debug, Serialize)]
pub struct JobRun {
    pub met: bool,
    pub hausdorff_mm: f64,
    pub tolerance_mm: f64,
    /// The error over the target's length.
    pub error_fraction: f64,
    pub evaluations: u64,
    pub seconds: f64,
    pub segments: usize,
    pub cycles: u64,
    pub ending: String,
}

/// One job, with and without the stored designs.
#[derive(Clone, Debug, Serialize)]
pub struct JobBench {
    pub job: String,
    pub length_mm: f64,
    pub cold: Option<JobRun>,
    /// Started from the stored sweep's designs (None without a sweep).
    pub warm: Option<JobRun>,
    pub seeds: usize,
}

fn run_once(job: &Job, seeds: &[Design]) -> Option<JobRun> {
    let t0 = Instant::now();
    let out = optimise(job, seeds, &|_| {}, &AtomicBool::new(false)).ok()?;
    let e = out.verified.error.hausdorff_mm;
    Some(JobRun {
        met: out.met,
        hausdorff_mm: e,
        tolerance_mm: job.tolerance_mm,
        error_fraction: e / job.target_length(),
        evaluations: out.evaluations,
        seconds: t0.elapsed().as_secs_f64(),
        segments: out.verified.schedule.segments.len(),
        cycles: out.verified.schedule.cycles(),
        ending: serde_json::to_value(out.ending).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default(),
    })
}

/// Runs every job cold, then (with `seeds`) warm.
pub fn run(jobs: &[(String, Job)], seeds: Option<&[Design]>) -> Vec<JobBench> {
    jobs.iter()
        .map(|(name, job)| JobBench {
            job: name.clone(),
            length_mm: job.target_length(),
            cold: run_once(job, &[]),
            warm: seeds.and_then(|s| run_once(job, s)),
            seeds: seeds.map_or(0, |s| s.iter().filter(|d| job.bounds.position(d).is_some()).count()),
        })
        .collect()
}
