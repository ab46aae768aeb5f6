//! `bench`: the forward model's benchmark, and `bench inverse` over example jobs.

use super::{CliError, flag_error, load};
use crate::inverse::Job;
use crate::jobs::inverse::seeds;
use crate::store::Store;
use clap::{Args, Subcommand};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: Option<BenchWhat>,
    /// Designs drawn from the paper's grid, 1 to 1000000.
    #[arg(long, default_value_t = 2000, allow_hyphen_values = true)]
    pub designs: usize,
    /// Seed of the random draw of designs.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
}

#[derive(Subcommand, Debug)]
pub enum BenchWhat {
    /// The HTTP service on loopback: POST /v1/simulate (Design III, 157°–163° × 10 cycles) and
    /// lookups of a finished job, beside the same simulate request in process.
    Http {
        /// Seconds of load per phase (after a second of warm-up).
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Keep-alive client connections.
        #[arg(long, default_value_t = 16)]
        connections: usize,
    },
    /// Inverse design over jobs: each run from nothing, then from a stored sweep's designs.
    Inverse {
        /// A job file (repeat for several; default: examples/jobs/*.json).
        #[arg(long = "job")]
        jobs: Vec<PathBuf>,
        /// A database holding a sweep, whose designs start the second run of each job.
        #[arg(long)]
        db: Option<PathBuf>,
        /// Instead: the frontier, each job searched under twelve widths of the uncertainty box.
        #[arg(long)]
        frontier: bool,
        /// Run every job under this many search seeds: the job's, then the next ones. Prints a
        /// summary per seed on stderr.
        #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
        repeat: u64,
    },
    /// Closed-loop tracking: each job's answer (optimised, or from the cache in --db) in truth
    /// worlds μ90/μ0 ×0.8, ×0.9, ×1.1, ×1.2 with the pouch 0.75° off, noise 0 and 0.5 mm.
    Track {
        /// A job file (repeat for several; default: examples/jobs/*.json).
        #[arg(long = "job")]
        jobs: Vec<PathBuf>,
        /// The result cache the open-loop answers come from (and are kept in).
        #[arg(long)]
        db: Option<PathBuf>,
        /// Observe every K cycles.
        #[arg(long, default_value_t = 5)]
        every: u32,
    },
}

pub fn run(args: BenchArgs, out: &mut dyn Write) -> Result<(), CliError> {
    match args.what {
        None => {
            let report = crate::bench::run(args.designs, args.seed).map_err(|e| flag_error("--designs", e.rule))?;
            serde_json::to_writer_pretty(&mut *out, &report)?;
        }
        Some(BenchWhat::Http { seconds, connections }) => {
            if !(seconds.is_finite() && (0.1..=3600.0).contains(&seconds)) {
                return Err(flag_error("--seconds", format!("must lie in [0.1, 3600] (got {seconds})")));
            }
            if !(1..=1024).contains(&connections) {
                return Err(flag_error("--connections", format!("must lie in 1..=1024 (got {connections})")));
            }
            let report = crate::bench::http::run(seconds, connections).map_err(CliError::Failed)?;
            serde_json::to_writer_pretty(&mut *out, &report)?;
        }
        Some(BenchWhat::Track { jobs, db, every }) => {
            let jobs = named_jobs(jobs)?;
            let mut answered = Vec::new();
            for (name, job) in jobs {
                // A job the search could not answer is left out, and said so.
                match super::optimise::answer_of(&job, db.as_deref(), &name)
                    .and_then(|doc| crate::io::artifacts::Answer::of(&doc).map_err(CliError::Failed))
                {
                    Ok(answer) => answered.push((name, job, answer.design, answer.schedule)),
                    Err(e) => {
                        let _ = writeln!(std::io::stderr(), "{name}: left out, no answer: {e}");
                    }
                }
            }
            let report = crate::bench::track::run(&answered, every, &|r| {
                let mm = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.2}"));
                let _ = writeln!(
                    std::io::stderr(),
                    "{} ×{} β {:+}°{} noise {}: open {} closed {} mm (before the first look {}), {} re-plans",
                    r.job,
                    r.truth_friction_ratio,
                    r.truth_beta_offset_deg,
                    if r.outside { " (outside)" } else { "" },
                    r.noise_mm,
                    mm(r.open_mm),
                    mm(r.closed_mm),
                    mm(r.before_first_look_mm),
                    r.replans
                );
            });
            serde_json::to_writer_pretty(&mut *out, &report)?;
        }
        Some(BenchWhat::Inverse { jobs, db, frontier, repeat }) => {
            if !(1..=MAX_REPEAT).contains(&repeat) {
                return Err(flag_error("--repeat", format!("must lie in 1..={MAX_REPEAT} (got {repeat})")));
            }
            if frontier && repeat > 1 {
                return Err(flag_error("--repeat", "the frontier runs each box under the job's seed only"));
            }
            let jobs = named_jobs(jobs)?;
            if frontier {
                serde_json::to_writer_pretty(&mut *out, &crate::bench::inverse::frontier(&jobs))?;
                writeln!(out)?;
                return Ok(());
            }
            let stored = match &db {
                None => None,
                Some(path) => {
                    let runtime = super::sweep::runtime()?;
                    let designs = runtime.block_on(async {
                        let store = Store::open(path).await.map_err(|e| super::sweep::store_error(path, e))?;
                        // Each job's own, as the service would start it: from its atlas, or the sweep.
                        let mut all = Vec::new();
                        for (_, job) in &jobs {
                            all.push(seeds(&store, job).await.map_err(|e| super::sweep::store_error(path, e))?);
                        }
                        store.close().await;
                        Ok::<_, CliError>(all)
                    })?;
                    Some(designs)
                }
            };
            let report = crate::bench::inverse::run(&jobs, stored.as_deref(), repeat);
            for s in crate::bench::inverse::summaries(&report) {
                let seed = s.search_seed.map_or("all seeds".into(), |v| format!("seed {v}"));
                let _ = writeln!(
                    std::io::stderr(),
                    "{seed}: robust-met {} of {}, mean tolerance needed ÷ tolerance {:.3}",
                    s.met,
                    s.runs,
                    s.mean_needed
                );
            }
            serde_json::to_writer_pretty(&mut *out, &report)?;
        }
    }
    writeln!(out)?;
    Ok(())
}

/// Most search seeds `bench inverse --repeat` runs every job under.
const MAX_REPEAT: u64 = 100;

/// The jobs named, or every example job, each with its file's stem.
fn named_jobs(paths: Vec<PathBuf>) -> Result<Vec<(String, Job)>, CliError> {
    let paths = if paths.is_empty() { example_jobs()? } else { paths };
    paths.iter().map(|p| Ok((super::optimise::job_name(p), load(p, Job::validate)?))).collect()
}

fn example_jobs() -> Result<Vec<PathBuf>, CliError> {
    let dir = PathBuf::from("examples/jobs");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| flag_error("--job", format!("none given, and examples/jobs cannot be read ({e})")))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    Ok(paths)
}
