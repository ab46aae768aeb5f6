//! Inverse design over example jobs: each run robust (the job's uncertainty) and nominal
//! (`"uncertainty": null`) from nothing, and robust again started from a stored sweep's designs;
//! and the frontier: the best worst case against the width of the uncertainty box. The cache is
//! not used: every run searches.

use crate::inverse::{Job, Uncertainty, optimise};
use crate::model::design::Design;
use serde::Serialize;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// One job's run.
#[derive(Clone, Debug, Serialize)]
pub struct JobRun {
    pub met: bool,
    pub verdict: String,
    /// The worst scenario's error, mm.
    pub worst_mm: f64,
    /// The tolerance this answer would need to be met (worst case, fine step), mm.
    pub tolerance_needed_mm: f64,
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
    /// Robust, from nothing.
    pub cold: Option<JobRun>,
    /// The nominal search, from nothing, and the robust search's time over its time.
    pub nominal: Option<JobRun>,
    pub time_ratio: Option<f64>,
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
        verdict: out.verdict(job),
        worst_mm: out.verified.worst_mm,
        tolerance_needed_mm: out.verified.score,
        hausdorff_mm: e,
        tolerance_mm: job.tolerance_mm,
        error_fraction: e / job.target_length(),
        evaluations: out.evaluations,
        seconds: t0.elapsed().as_secs_f64(),
        segments: out.verified.schedule.segments.len(),
        cycles: out.verified.schedule.cycles(),
        ending: out.ending.name().to_string(),
    })
}

/// Runs every job cold, robust and nominal, then (with `seeds`) robust warm.
pub fn run(jobs: &[(String, Job)], seeds: Option<&[Design]>) -> Vec<JobBench> {
    jobs.iter()
        .map(|(name, job)| {
            let cold = run_once(job, &[]);
            let nominal = run_once(&Job { uncertainty: None, ..job.clone() }, &[]);
            let time_ratio = cold.as_ref().zip(nominal.as_ref()).map(|(r, n)| r.seconds / n.seconds.max(1e-9));
            JobBench {
                job: name.clone(),
                length_mm: job.target_length(),
                cold,
                nominal,
                time_ratio,
                warm: seeds.and_then(|s| run_once(job, s)),
                seeds: seeds.map_or(0, |s| s.iter().filter(|d| job.bounds.position(d).is_some()).count()),
            }
        })
        .collect()
}

/// One point of the frontier: the box's half-widths and the best worst case found.
#[derive(Clone, Debug, Serialize)]
pub struct FrontierPoint {
    pub job: String,
    /// Friction ratio ± this share; β ± this, degrees.
    pub friction_share: f64,
    pub beta_error_deg: f64,
    pub worst_mm: Option<f64>,
    pub met: Option<bool>,
    pub seconds: f64,
}

/// The frontier: each job searched under boxes of friction ±0, 2.5, 5 and 10 % and β ±0, 0.25
/// and 0.5°.
pub fn frontier(jobs: &[(String, Job)]) -> Vec<FrontierPoint> {
    let mut out = Vec::new();
    for (name, job) in jobs {
        for friction_share in [0.0, 0.025, 0.05, 0.1] {
            for beta_error_deg in [0.0, 0.25, 0.5] {
                let uncertainty = Some(Uncertainty { friction_ratio: [1.0 - friction_share, 1.0 + friction_share], beta_error_deg });
                let t0 = Instant::now();
                let found = optimise(&Job { uncertainty, ..job.clone() }, &[], &|_| {}, &AtomicBool::new(false)).ok();
                out.push(FrontierPoint {
                    job: name.clone(),
                    friction_share,
                    beta_error_deg,
                    worst_mm: found.as_ref().map(|o| o.verified.score),
                    met: found.as_ref().map(|o| o.met),
                    seconds: t0.elapsed().as_secs_f64(),
                });
            }
        }
    }
    out
}
