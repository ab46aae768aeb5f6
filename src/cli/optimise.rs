//! `optimise`: inverse-design jobs from files, for a terminal or a CI system. Each answer's
//! document goes to stdout (one line per job), its files to `--out DIR/<job>/`, a JUnit test
//! case per job to `--junit`; the exit status says whether every job was met.

use super::{CliError, load};
use crate::inverse::refine::CONVERGENCE_SHARE;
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
    tolerance_mm: f64,
    doc: serde_json::Value,
}

pub(super) fn job_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().to_string()).filter(|s| !s.is_empty()).unwrap_or_else(|| "job".into())
}

fn write_file(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text).map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))
}

pub fn run(args: OptimiseArgs, out: &mut dyn Write) -> Result<(), CliError> {
    // Every job is checked before any runs: bad input stops everything with status 2.
    let jobs: Vec<(String, Job)> =
        args.jobs.iter().map(|p| Ok((job_name(p), load(p, Job::validate)?))).collect::<Result<_, CliError>>()?;
    let db = super::sweep::db_path(args.db.as_deref());
    let runtime = super::sweep::runtime()?;
    let store = runtime.block_on(Store::open(&db)).map_err(|e| super::sweep::store_error(&db, e))?;
    let mut done = Vec::new();
    for (name, job) in &jobs {
        let t0 = Instant::now();
        let doc = solved(&runtime, &store, &db, job, name)?;
        let answer = Answer::of(&doc).map_err(CliError::Failed)?;
        serde_json::to_writer(&mut *out, &doc)?;
        writeln!(out)?;
        if let Some(dir) = &args.out {
            let dir = dir.join(name);
            std::fs::create_dir_all(&dir)
                .map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
            write_file(&dir.join("result.json"), &serde_json::to_string_pretty(&doc)?)?;
            write_file(&dir.join("path.svg"), &answer.path_svg(job))?;
            write_file(&dir.join("pattern.svg"), &answer.pattern_svg(job))?;
            write_file(&dir.join("design.fold"), &answer.fold_json())?;
        }
        let e = &answer.error;
        let verdict = doc["verdict"].as_str().unwrap_or_default();
        let capability = capability_lines(&doc);
        let _ = writeln!(std::io::stderr(), "{name}: {verdict}");
        for line in &capability {
            let _ = writeln!(std::io::stderr(), "{name}:   {line}");
        }
        done.push(Done {
            name: name.clone(),
            met: answer.met,
            seconds: t0.elapsed().as_secs_f64(),
            summary: format!(
                "{verdict}. Nominal: Hausdorff {:.3} mm (tolerance {} mm), mean {:.3} mm, end {:.3} mm. {}",
                e.hausdorff_mm,
                job.tolerance_mm,
                e.mean_mm,
                e.final_mm,
                capability.join(". ")
            )
            .trim_end()
            .to_string(),
            tolerance_mm: job.tolerance_mm,
            doc,
        });
    }
    runtime.block_on(store.close());
    if let Some(path) = &args.junit {
        write_file(path, &junit(&done))?;
    }
    let missed: Vec<&str> = done.iter().filter(|d| !d.met).map(|d| d.name.as_str()).collect();
    if missed.is_empty() { Ok(()) } else { Err(CliError::NotMet(format!("not met: {}", missed.join(", ")))) }
}

/// An answer's capability for a person: its summary, then each suggestion (none for an answer
/// without one).
pub(super) fn capability_lines(doc: &serde_json::Value) -> Vec<String> {
    let Ok(Some(c)) = serde_json::from_value::<Option<crate::inverse::Capability>>(doc["capability"].clone()) else {
        return Vec::new();
    };
    std::iter::once(c.summary()).chain(c.suggestions).collect()
}

/// One job's answer: from the cache in `db`, else searched and kept there.
pub(super) fn answer_of(job: &Job, db: Option<&Path>, name: &str) -> Result<serde_json::Value, CliError> {
    let db = super::sweep::db_path(db);
    let runtime = super::sweep::runtime()?;
    let store = runtime.block_on(Store::open(&db)).map_err(|e| super::sweep::store_error(&db, e))?;
    let doc = solved(&runtime, &store, &db, job, name);
    runtime.block_on(store.close());
    doc
}

fn solved(
    runtime: &tokio::runtime::Runtime,
    store: &Store,
    db: &Path,
    job: &Job,
    name: &str,
) -> Result<serde_json::Value, CliError> {
    if let Some(doc) = runtime.block_on(inverse::cached(store, job)).map_err(|e| super::sweep::store_error(db, e))? {
        return Ok(doc);
    }
    let seeds = runtime.block_on(inverse::seeds(store, job)).map_err(|e| super::sweep::store_error(db, e))?;
    let reach = runtime.block_on(inverse::reach(store, job)).map_err(|e| super::sweep::store_error(db, e))?;
    let progress = progress_reporter(name);
    let doc = inverse::solve(job, &seeds, reach.as_ref(), &progress, &AtomicBool::new(false))
        .map_err(|e| CliError::Failed(format!("{name}: {e}")))?;
    runtime.block_on(inverse::keep(store, job, &doc)).map_err(|e| super::sweep::store_error(db, e))?;
    Ok(doc)
}

/// The JUnit report of one answer document.
pub(super) fn junit_of(name: &str, met: bool, verdict: &str, tolerance_mm: f64, doc: &serde_json::Value) -> String {
    junit(&[Done {
        name: name.into(),
        met,
        seconds: doc["seconds"].as_f64().unwrap_or(0.0),
        summary: verdict.into(),
        tolerance_mm,
        doc: doc.clone(),
    }])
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

/// One JUnit test case: a check of a job's answer, passed or failed with a message.
struct Case {
    name: String,
    passed: bool,
    text: String,
}

/// The checks of one answer: the whole job, then each scenario, the fine step and the sheet.
fn cases(d: &Done) -> Vec<Case> {
    let doc = &d.doc;
    let mm = |v: &serde_json::Value| v.as_f64().map_or("—".to_string(), |e| format!("{e:.3} mm"));
    let mut out = vec![Case { name: d.name.clone(), passed: d.met, text: d.summary.clone() }];
    for s in doc["robust"]["scenarios"].as_array().into_iter().flatten() {
        let label = s["label"].as_str().unwrap_or("scenario");
        let text = match s["failure"]["failure"].as_str() {
            Some(f) => format!("cannot run the schedule: {f}"),
            None => format!(
                "Hausdorff {} at cycle ends, {} swept",
                mm(&s["error"]["hausdorff_mm"]),
                mm(&s["swept_hausdorff_mm"])
            ),
        };
        out.push(Case { name: format!("{} / {label}", d.name), passed: s["met"].as_bool() == Some(true), text });
    }
    let c = &doc["convergence"];
    let within = |v: &serde_json::Value, share: f64| v.as_f64().is_some_and(|e| e <= share * d.tolerance_mm);
    out.push(Case {
        name: format!("{} / fine step {}°", d.name, c["step_deg"]),
        passed: within(&c["error_mm"], CONVERGENCE_SHARE) && within(&c["target_mm"], 1.0),
        text: format!("{} from the reported path, {} from the target", mm(&c["error_mm"]), mm(&c["target_mm"])),
    });
    let f = &doc["fabrication"];
    out.push(Case {
        name: format!("{} / fabrication", d.name),
        passed: f["met"].as_bool() == Some(true),
        text: format!(
            "shortest crease {}, vertex {} from an edge, smallest sector {:.1}°",
            mm(&f["shortest_crease_mm"]),
            mm(&f["vertex_margin_mm"]),
            f["smallest_sector_deg"].as_f64().unwrap_or(f64::NAN)
        ),
    });
    out
}

/// A JUnit XML report: one suite; for each job a test case for the whole job, one for each
/// scenario, one for the fine step and one for the sheet, a failure where one does not hold.
fn junit(done: &[Done]) -> String {
    let all: Vec<(f64, Case)> = done
        .iter()
        .flat_map(|d| cases(d).into_iter().enumerate().map(|(i, c)| (if i == 0 { d.seconds } else { 0.0 }, c)))
        .collect();
    let failures = all.iter().filter(|(_, c)| !c.passed).count();
    let total: f64 = done.iter().map(|d| d.seconds).sum();
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuite name=\"origami-crawl optimise\" tests=\"{}\" failures=\"{failures}\" errors=\"0\" time=\"{total:.3}\">\n",
        all.len()
    );
    for (seconds, c) in &all {
        s += &format!("  <testcase classname=\"optimise\" name=\"{}\" time=\"{seconds:.3}\">", xml(&c.name));
        if c.passed {
            s += &format!("<system-out>{}</system-out>", xml(&c.text));
        } else {
            s += &format!("<failure message=\"not met: {}\">{}</failure>", xml(&c.text), xml(&c.text));
        }
        s += "</testcase>\n";
    }
    s + "</testsuite>\n"
}
