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
    /// Stored designs within the job's bounds, which the warm run started from.
    pub seeds: usize,
    /// The search's seed these runs used (the job's `seed`).
    pub search_seed: u64,
}

/// The robust runs from nothing of one search seed (or all, `search_seed` None), summed up.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub search_seed: Option<u64>,
    pub runs: usize,
    pub met: usize,
    /// The mean over runs of the tolerance needed over the tolerance, each counted at most
    /// [`NEEDED_CAP`] (a search that found nothing counts as the cap): below 1 all is met.
    pub mean_needed: f64,
}

/// A run's tolerance needed over its tolerance counts at most this in a [`Summary`], so that
/// one far miss does not hide every other run's change.
pub const NEEDED_CAP: f64 = 3.0;

/// One summary per search seed, in the order first seen, then one of all runs.
pub fn summaries(report: &[JobBench]) -> Vec<Summary> {
    let mut seeds: Vec<u64> = Vec::new();
    for r in report {
        if !seeds.contains(&r.search_seed) {
            seeds.push(r.search_seed);
        }
    }
    let of = |search_seed: Option<u64>| {
        let runs: Vec<&JobBench> = report.iter().filter(|r| search_seed.is_none_or(|s| r.search_seed == s)).collect();
        let needed = |r: &JobBench| {
            r.cold.as_ref().map_or(NEEDED_CAP, |c| (c.tolerance_needed_mm / c.tolerance_mm).min(NEEDED_CAP))
        };
        let total: f64 = runs.iter().map(|r| needed(r)).sum();
        Summary {
            search_seed,
            runs: runs.len(),
            met: runs.iter().filter(|r| r.cold.as_ref().is_some_and(|c| c.met)).count(),
            mean_needed: if runs.is_empty() { 0.0 } else { total / runs.len() as f64 },
        }
    };
    seeds.iter().map(|&s| of(Some(s))).chain(std::iter::once(of(None))).collect()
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

/// Runs every job cold, robust and nominal, then (with `seeds`) robust warm; each `repeat`
/// times, under the job's search seed and the ones after it. A search is chaotic (one other
/// choice early changes every later one), so a change to it is judged over several seeds.
pub fn run(jobs: &[(String, Job)], seeds: Option<&[Vec<Design>]>, repeat: u64) -> Vec<JobBench> {
    (0..repeat.max(1))
        .flat_map(|k| {
            jobs.iter().enumerate().map(move |(i, (name, job))| {
                (name, Job { seed: job.seed.wrapping_add(k), ..job.clone() }, seeds.map(|s| s[i].as_slice()))
            })
        })
        .map(|(name, job, seeds)| {
            let job = &job;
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
                search_seed: job.seed,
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
                let uncertainty =
                    Some(Uncertainty { friction_ratio: [1.0 - friction_share, 1.0 + friction_share], beta_error_deg });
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

#[cfg(test)]
mod tests {
    use super::*;

    fn bench(search_seed: u64, needed_over_tolerance: Option<f64>) -> JobBench {
        let cold = needed_over_tolerance.map(|r| JobRun {
            met: r <= 1.0,
            verdict: String::new(),
            worst_mm: 8.0 * r,
            tolerance_needed_mm: 8.0 * r,
            hausdorff_mm: 1.0,
            tolerance_mm: 8.0,
            error_fraction: 0.01,
            evaluations: 1,
            seconds: 1.0,
            segments: 1,
            cycles: 1,
            ending: "met".into(),
        });
        JobBench {
            job: "j".into(),
            length_mm: 100.0,
            cold,
            nominal: None,
            time_ratio: None,
            warm: None,
            seeds: 0,
            search_seed,
        }
    }

    #[test]
    fn summaries_count_each_seed_then_all_and_cap_a_far_miss() {
        let report = [bench(4, Some(0.5)), bench(5, Some(12.0)), bench(4, Some(1.5)), bench(5, None)];
        let s = summaries(&report);
        assert_eq!(
            s.iter().map(|s| (s.search_seed, s.runs, s.met)).collect::<Vec<_>>(),
            vec![(Some(4), 2, 1), (Some(5), 2, 0), (None, 4, 1)]
        );
        assert!((s[0].mean_needed - 1.0).abs() < 1e-12);
        assert!((s[1].mean_needed - NEEDED_CAP).abs() < 1e-12);
        assert!((s[2].mean_needed - (0.5 + 1.5 + 2.0 * NEEDED_CAP) / 4.0).abs() < 1e-12);
    }
}
