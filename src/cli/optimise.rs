//! `optimise`: inverse-design jobs from files, for a terminal or a CI system. Each answer's
//! document goes to stdout (one line per job), its files to `--out DIR/<job>/`, a JUnit test
//! case per job to `--junit`; the exit status says whether every job was met.

use super::{CliError, load};
use crate::inverse::{Job, Progress};
use crate::io::artifacts::Answer;
use crate::jobs::inverse;
use crate::store::Store;
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct OptimiseArgs {
    /// An inverse-design job file (repeat for several): {"target":{"points":[[x, y], …]},
    /// "tolerance_mm":t} and optional start, budget, seed, bounds, beta_range, max_segments,
    /// max_cycles, options.
    #[arg(long = "job", required = true)]
    pub jobs: Vec<PathBuf>,
    /// SQLite database for the result cache and the stored sweep's designs (default:
    /// $ORIGAMI_CRAWL_DB, else origami-crawl.db; created if missing).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Write each job's result.json, path.svg, pattern.svg and design.fold to DIR/NAME/, NAME the job file's stem.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a JUnit XML report, one test case per job (a failure when not met).
    #[arg(long)]
    pub junit: Option<PathBuf>,
}

/// One job's outcome, for the report.
struct Done {
    name: String,
    met: bool,
    seconds: f64,
    summary: String,
}

fn job_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().to_string()).filter(|s| !s.is_empty()).unwrap_or_else(|| "job".into())
}

fn write_file(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text).map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))
}

pub fn run(args: OptimiseArgs, out: &mut dyn Write) -> Result<(), CliError> {
    // Every job is checked before any runs: bad input stops everything with status 2.
    let jobs: Vec<(String, Job)> = args.jobs.iter().map(|p| Ok((job_name(p), load(p, Job::validate)?))).collect::<Result<_, CliError>>()?;
    let db = super::sweep::db_path(args.db.as_deref());
    let runtime = super::sweep::runtime()?;
    let store = runtime.block_on(Store::open(&db)).map_err(|e| super::sweep::store_error(&db, e))?;
    let mut done = Vec::new();
    for (name, job) in &jobs {
        let t0 = Instant::now();
        let cached = runtime.block_on(inverse::cached(&store, job)).map_err(|e| super::sweep::store_error(&db, e))?;
        let doc = match cached {
            Some(doc) => doc,
            None => {
                let seeds = runtime.block_on(inverse::seeds(&store, job)).map_err(|e| super::sweep::store_error(&db, e))?;
                let progress = progress_reporter(name);
                let doc = inverse::solve(job, &seeds, &progress, &AtomicBool::new(false)).map_err(|e| CliError::Failed(format!("{name}: {e}")))?;
                runtime.block_on(inverse::keep(&store, job, &doc)).map_err(|e| super::sweep::store_error(&db, e))?;
                doc
            }
        };
        let answer = Answer::of(&doc).map_err(CliError::Failed)?;
        serde_json::to_writer(&mut *out, &doc)?;
        writeln!(out)?;
        if let Some(dir) = &args.out {
            let dir = dir.join(name);
            std::fs::create_dir_all(&dir).map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
            write_file(&dir.join("result.json"), &serde_json::to_string_pretty(&doc)?)?;
            write_file(&dir.join("path.svg"), &answer.path_svg(job))?;
            write_file(&dir.join("pattern.svg"), &answer.pattern_svg())?;
            write_file(&dir.join("design.fold"), &answer.fold_json())?;
        }
        let e = &answer.error;
        done.push(Done {
            name: name.clone(),
            met: answer.met,
            seconds: t0.elapsed().as_secs_f64(),
            summary: format!("Hausdorff {:.3} mm (tolerance {} mm), mean {:.3} mm, end {:.3} mm", e.hausdorff_mm, job.tolerance_mm, e.mean_mm, e.final_mm),
        });
    }
    runtime.block_on(store.close());
    if let Some(path) = &args.junit {
        write_file(path, &junit(&done))?;
    }
    let missed: Vec<&str> = done.iter().filter(|d| !d.met).map(|d| d.name.as_str()).collect();
    if missed.is_empty() {
        Ok(())
    } else {
        Err(CliError::NotMet(format!("not met: {}", missed.join(", "))))
    }
}

/// Progress on stderr: a line at most every two seconds (a terminal or a CI log alike).
fn progress_reporter(name: &str) -> impl Fn(&Progress) + Sync + '_ {
    let last = std::sync::Mutex::new(None::<Instant>);
    move |p: &Progress| {
        let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_some_and(|t| t.elapsed().as_secs_f64() < 2.0) {
            return;
        }
        *last = Some(Instant::now());
        let best = p.best_error_mm.map_or("none yet".to_string(), |e| format!("{e:.2} mm"));
        let _ = writeln!(std::io::stderr(), "{name}: {} evaluations, best {best}, {:.1} s", p.evaluations, p.elapsed_s);
    }
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A JUnit XML report: one suite, a test case per job, a failure where it was not met.
fn junit(done: &[Done]) -> String {
    let failures = done.iter().filter(|d| !d.met).count();
    let total: f64 = done.iter().map(|d| d.seconds).sum();
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuite name=\"origami-crawl optimise\" tests=\"{}\" failures=\"{failures}\" errors=\"0\" time=\"{total:.3}\">\n",
        done.len()
    );
    for d in done {
        s += &format!("  <testcase classname=\"optimise\" name=\"{}\" time=\"{:.3}\">", xml(&d.name), d.seconds);
        if d.met {
            s += &format!("<system-out>{}</system-out>", xml(&d.summary));
        } else {
            s += &format!("<failure message=\"not met\">{}</failure>", xml(&d.summary));
        }
        s += "</testcase>\n";
    }
    s + "</testsuite>\n"
}
