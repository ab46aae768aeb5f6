//! `replan` and `track`: closed-loop tracking from files. `replan` re-fits a run of a cut sheet
//! and plans the rest of its target; `track` runs the whole loop against a simulated world.

use super::{CliError, load, shown};
use crate::error::FieldError;
use crate::inverse::replan::RunLog;
use crate::inverse::track::{TrackSpec, Tracked, track};
use crate::inverse::{Job, PathError};
use crate::io::artifacts::Answer;
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

#[derive(Args, Debug)]
pub struct ReplanArgs {
    /// The original inverse-design job (target, tolerance, options, fabrication).
    #[arg(long)]
    pub job: PathBuf,
    /// The cut sheet: a design document, or a result document (its `design` is read).
    #[arg(long)]
    pub design: PathBuf,
    /// {"executed": SCHEDULE, "observed": [{"cycles_done", "com": [x, y], "heading_deg"}, …]}
    /// and optionally "following": {"schedule", "from_cycle"}, the plan in hand.
    #[arg(long)]
    pub run: PathBuf,
    /// Most seconds the re-plan may take.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Write result.json, path.svg, pattern.svg and design.fold to DIR.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a JUnit XML report of the plan's checks.
    #[arg(long)]
    pub junit: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct TrackArgs {
    /// The inverse-design job.
    #[arg(long)]
    pub job: PathBuf,
    /// The world's options: a model-options document (its beta_offset_deg the pouch's error).
    #[arg(long)]
    pub truth: PathBuf,
    /// Observe the world every K cycles.
    #[arg(long)]
    pub every: u32,
    /// σ of the noise on each observed COM coordinate, mm.
    #[arg(long, default_value_t = 0.0)]
    pub noise_mm: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The open-loop answer (a result document from `optimise`); without it the job is
    /// optimised first (cached in --db).
    #[arg(long)]
    pub answer: Option<PathBuf>,
    /// SQLite database for the result cache (default: $ORIGAMI_CRAWL_DB, else origami-crawl.db).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Each re-plan's time cap, seconds.
    #[arg(long, default_value_t = 2.0)]
    pub replan_seconds: f64,
    /// Write track.json and path.svg to DIR (default: the current directory).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// A design document, or the `design` of a result document.
pub fn load_cut_design(path: &Path) -> Result<Design, CliError> {
    let doc: serde_json::Value = load(path, |_: &serde_json::Value| Ok(()))?;
    let (at, value) = match doc.get("design") {
        Some(d) if doc.get("schedule").is_some() => ("design.", d.clone()),
        _ => ("", doc),
    };
    let design: Design = serde_json::from_value(value)
        .map_err(|e| CliError::input(shown(path), FieldError::new(at.trim_end_matches('.'), e.to_string())))?;
    design
        .validate()
        .map_err(|e| CliError::input(shown(path), FieldError::from(e).within(at.trim_end_matches('.'))))?;
    Ok(design)
}

pub(super) fn write_file(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text).map_err(|e| CliError::Failed(format!("{}: cannot write: {e}", path.display())))
}

fn out_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))
}

pub fn run_replan(args: ReplanArgs, out: &mut dyn Write) -> Result<(), CliError> {
    super::one_standard_input(&[
        ("--job", Some(&args.job)),
        ("--design", Some(&args.design)),
        ("--run", Some(&args.run)),
    ])?;
    let job: Job = load(&args.job, Job::validate)?;
    let design = load_cut_design(&args.design)?;
    let log: RunLog = load(&args.run, |_: &RunLog| Ok(()))?;
    crate::inverse::replan::validate(&log, &design, &job.options).map_err(|e| CliError::input(shown(&args.run), e))?;
    let in_hand = log.following.as_ref().map(|_| crate::io::documents::PlanInHand::Following);
    let doc = crate::jobs::inverse::replan(&job, &design, &log, in_hand, args.seconds, &AtomicBool::new(false))
        .map_err(|e| match e {
            crate::inverse::InverseError::Invalid(f) if f.path == "seconds" => super::flag_error("--seconds", f.rule),
            crate::inverse::InverseError::Invalid(f) => CliError::input(shown(&args.run), f),
            other => CliError::Failed(other.to_string()),
        })?;
    let answer = Answer::of(&doc).map_err(CliError::Failed)?;
    serde_json::to_writer(&mut *out, &doc)?;
    writeln!(out)?;
    if let Some(dir) = &args.out {
        out_dir(dir)?;
        write_file(&dir.join("result.json"), &serde_json::to_string_pretty(&doc)?)?;
        write_file(&dir.join("path.svg"), &answer.path_svg(&job))?;
        write_file(&dir.join("pattern.svg"), &answer.pattern_svg(&job))?;
        write_file(&dir.join("design.fold"), &answer.fold_json())?;
    }
    let verdict = doc["verdict"].as_str().unwrap_or_default().to_string();
    let fitted = &doc["fitted"];
    let _ = writeln!(
        std::io::stderr(),
        "replan: fit μ90/μ0 ×{:.3}, β offset {:+.2}°, residual {:.2} mm",
        fitted["friction_ratio"].as_f64().unwrap_or(f64::NAN),
        fitted["beta_offset_deg"].as_f64().unwrap_or(f64::NAN),
        fitted["residual_mm"].as_f64().unwrap_or(f64::NAN)
    );
    let _ = writeln!(std::io::stderr(), "replan: {verdict}");
    if let Some(path) = &args.junit {
        let name = super::optimise::job_name(&args.job);
        write_file(path, &super::optimise::junit_of(&name, answer.met, &verdict, job.tolerance_mm, &doc))?;
    }
    // The verdict is said above, once; poses the fit cannot explain are not met whatever the plan.
    if fitted["warning"].is_string() {
        Err(CliError::NotMet("not met: the poses do not fit this sheet's run".into()))
    } else if answer.met {
        Ok(())
    } else {
        Err(CliError::NotMet("not met".into()))
    }
}

pub fn run_track(args: TrackArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let job: Job = load(&args.job, Job::validate)?;
    let truth: ModelOptions = load(&args.truth, ModelOptions::validate)?;
    let spec = TrackSpec {
        every: args.every,
        noise_mm: args.noise_mm,
        seed: args.seed,
        replan_seconds: args.replan_seconds,
        seconds: None,
    };
    spec.validate().map_err(|e| super::flag_error(&format!("--{}", e.path.replace('_', "-")), e.rule))?;
    let doc = match &args.answer {
        Some(path) => load(path, |_: &serde_json::Value| Ok(()))?,
        None => super::optimise::answer_of(&job, args.db.as_deref(), &super::optimise::job_name(&args.job))?,
    };
    let answer = Answer::of(&doc)
        .map_err(|e| CliError::input(args.answer.as_deref().map_or("answer".into(), shown), FieldError::new("", e)))?;
    let tracked = track(&job, &answer.design, &answer.schedule, &truth, &spec, &|_| {}, &AtomicBool::new(false))
        .map_err(|e| match e {
            crate::inverse::InverseError::Invalid(f) => CliError::input(shown(&args.job), f),
            other => CliError::Failed(other.to_string()),
        })?;
    out_dir(&args.out)?;
    write_file(&args.out.join("track.json"), &serde_json::to_string_pretty(&tracked)?)?;
    write_file(&args.out.join("path.svg"), &answer.track_svg(&job, &tracked))?;
    write!(out, "{}", table(&job, &truth, &tracked))?;
    // As optimise does for an answer that is not met: 1.
    if tracked.closed_met {
        Ok(())
    } else {
        Err(CliError::NotMet(format!(
            "not met: the closed loop misses the tolerance of {} mm",
            crate::error::num(job.tolerance_mm)
        )))
    }
}

/// One of a path's errors, or why there is none.
fn mm(e: &Option<PathError>, of: fn(&PathError) -> f64) -> String {
    e.as_ref().map_or("cannot run".to_string(), |e| format!("{:.2} mm", of(e)))
}

/// Open and closed loop side by side, the fit against the truth.
pub fn table(job: &Job, truth: &ModelOptions, t: &Tracked) -> String {
    let row = |name: &str, of: fn(&PathError) -> f64| {
        format!("{name:<26}{:>16}{:>16}\n", mm(&t.open_loop_error, of), mm(&t.closed_loop_error, of))
    };
    let verdict = |met: bool| if met { "within" } else { "misses" };
    let ratio = |o: &ModelOptions| o.friction.mu(std::f64::consts::FRAC_PI_2) / o.friction.mu(0.0);
    let mut s = format!("{:<26}{:>16}{:>16}\n", "", "open loop", "closed loop");
    s += &row("Hausdorff to the target", |e| e.hausdorff_mm);
    s += &row("end to the target's end", |e| e.final_mm);
    s += &format!(
        "{:<26}{:>16}{:>16}\n",
        format!("tolerance {} mm", crate::error::num(job.tolerance_mm)),
        verdict(t.open_met),
        verdict(t.closed_met)
    );
    s += &format!(
        "{:<26}{:>16}{:>16}\n",
        "cycles",
        t.open_loop.len().saturating_sub(1),
        t.closed_loop.len().saturating_sub(1)
    );
    if let Some(d) = t.before_first_look_mm {
        let sealed = if d > job.tolerance_mm { ": no re-plan can meet the tolerance" } else { "" };
        s += &format!("off the target before the first look: {d:.2} mm{sealed}\n");
    }
    let last = t.replans.last();
    let truth_ratio = ratio(truth) / ratio(&job.options);
    s += &format!(
        "re-plans: {} ({} kept the plan in hand)\n",
        t.replans.len(),
        t.replans.iter().filter(|r| r.kept).count()
    );
    s += &format!(
        "fit at the last re-plan: μ90/μ0 ×{} (truth ×{:.3}), β offset {}° (truth {}°), residual {}\n",
        last.map_or("—".into(), |r| format!("{:.3}", r.friction_ratio)),
        truth_ratio,
        last.map_or("—".into(), |r| format!("{:+.2}", r.beta_offset_deg)),
        crate::error::num(truth.beta_offset_deg),
        last.map_or("—".into(), |r| format!("{:.2} mm", r.residual_mm)),
    );
    if let Some(f) = &t.failure {
        s += &format!("the world could not run the schedule: {f}\n");
    }
    s
}
