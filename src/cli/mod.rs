//! The command line: thin adapters from files and flags to the library, and back to JSON.
//! One submodule per group of commands; this file holds the shared parsing and dispatch.

pub mod calibrate;
pub mod optimise;
pub mod sweep;

use crate::error::FieldError;
use crate::io::documents::{AnalysisOut, SimulationOut};
use crate::model::analysis;
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{self, Schedule};
use crate::model::sheet::FlatSheet;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(name = "origami-crawl", version, about = "Predict, sweep and design single-vertex origami crawlers")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run an actuation schedule on a design; prints the cycles (and steps) as JSON.
    Simulate {
        #[arg(long)]
        design: PathBuf,
        #[arg(long)]
        schedule: PathBuf,
        #[arg(long)]
        options: Option<PathBuf>,
        /// Also print every β step (pose, COM, contacts with N and μ, anchor).
        #[arg(long)]
        steps: bool,
        /// With --steps, also each step's nine points in world coordinates.
        #[arg(long, requires = "steps")]
        points: bool,
    },
    /// The paper's one-design analysis (180° → 120° → 180°) as JSON.
    Analyze {
        #[arg(long)]
        design: PathBuf,
        #[arg(long)]
        options: Option<PathBuf>,
    },
    /// Time the forward model (per step, per analysed design) over many designs.
    Bench {
        /// Designs drawn from the paper's grid.
        #[arg(long, default_value_t = 2000)]
        designs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Fit the model's open options to measured trajectories.
    Calibrate(calibrate::CalibrateArgs),
    /// Analyse every design of a grid in parallel and store the results in SQLite.
    Sweep(sweep::SweepArgs),
    /// Join sweep databases (for example shards run on several machines).
    Merge(sweep::MergeArgs),
    /// Query a stored sweep; prints JSON lines, one design per line.
    Query(sweep::QueryArgs),
    /// Inverse design: find a sheet and a schedule whose predicted path follows a target.
    Optimise(optimise::OptimiseArgs),
}

/// What went wrong, and the exit status it maps to. Displayed as one line:
/// `where: field: rule` for bad input (where is a file, `--flag` or a database).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit status 2.
    #[error("{place}: {error}")]
    Input { place: String, error: FieldError },
    /// The work could not be done: exit status 1.
    #[error("{0}")]
    Failed(String),
    /// An inverse-design job ended without meeting its tolerance: exit status 1.
    #[error("{0}")]
    NotMet(String),
    /// Writing the output failed (a closed pipe ends the program quietly).
    #[error("{0}")]
    Output(#[from] std::io::Error),
}

impl CliError {
    pub fn input(place: impl Into<String>, error: FieldError) -> CliError {
        CliError::Input { place: place.into(), error }
    }
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input { .. } => 2,
            CliError::Failed(_) | CliError::NotMet(_) | CliError::Output(_) => 1,
        }
    }
}

impl From<serde_json::Error> for CliError {
    fn from(e: serde_json::Error) -> CliError {
        match e.io_error_kind() {
            Some(kind) => CliError::Output(kind.into()),
            None => CliError::Failed(e.to_string()),
        }
    }
}

fn read(path: &Path) -> Result<String, CliError> {
    let name = path.display().to_string();
    let text = if path == Path::new("-") {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut s).map(|_| s)
    } else {
        std::fs::read_to_string(path)
    };
    text.map_err(|e| CliError::input(name, FieldError::new("", format!("cannot read: {e}"))))
}

/// Reads and parses a JSON file, then checks it; errors name the file and the field.
fn load<T: serde::de::DeserializeOwned>(path: &Path, check: impl FnOnce(&T) -> Result<(), FieldError>) -> Result<T, CliError> {
    let name = if path == Path::new("-") { "standard input".to_string() } else { path.display().to_string() };
    let value: T = crate::io::parse(&read(path)?).map_err(|e| CliError::input(&name, e))?;
    check(&value).map_err(|e| CliError::input(&name, e))?;
    Ok(value)
}

pub fn load_design(path: &Path) -> Result<Design, CliError> {
    load(path, |d: &Design| d.validate().map_err(FieldError::from))
}

pub fn load_options(path: Option<&Path>) -> Result<ModelOptions, CliError> {
    let Some(path) = path else { return Ok(ModelOptions::default()) };
    load(path, ModelOptions::validate)
}

pub fn load_schedule(path: &Path) -> Result<Schedule, CliError> {
    load(path, Schedule::validate)
}

/// A progress bar on stderr, drawn only when stderr is a terminal.
pub fn progress_bar(len: u64, message: &'static str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message);
    bar
}

/// Runs one command, writing its JSON to `out`.
pub fn run(cli: Cli, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    match cli.command {
        Command::Simulate { design: design_path, schedule: schedule_path, options, steps, points } => {
            let design = load_design(&design_path)?;
            let schedule = load_schedule(&schedule_path)?;
            let options = load_options(options.as_deref())?;
            let sheet = FlatSheet::new(&design).map_err(|e| CliError::input(design_path.display().to_string(), e.into()))?;
            let run = schedule::run_schedule(&sheet, &options, &schedule, steps).map_err(|e| CliError::input(schedule_path.display().to_string(), e))?;
            let doc = SimulationOut::new(&design, &options, &run, steps, points);
            serde_json::to_writer(&mut *out, &doc)?;
        }
        Command::Analyze { design: design_path, options } => {
            let design = load_design(&design_path)?;
            let options = load_options(options.as_deref())?;
            let analysis = analysis::analyze(&design, &options).map_err(|e| CliError::input(design_path.display().to_string(), e))?;
            serde_json::to_writer(&mut *out, &AnalysisOut::new(&design, &options, &analysis))?;
        }
        Command::Bench { designs, seed } => {
            let report = crate::bench::run(designs, seed).map_err(|e| CliError::input("--designs", FieldError::new("", e.rule)))?;
            serde_json::to_writer_pretty(&mut *out, &report)?;
        }
        Command::Calibrate(args) => return calibrate::run(args, out),
        Command::Sweep(args) => return sweep::run_sweep(args, out),
        Command::Merge(args) => return sweep::run_merge(args, out),
        Command::Query(args) => return sweep::run_query(args, out),
        Command::Optimise(args) => return optimise::run(args, out),
    }
    writeln!(out)?;
    Ok(())
}

/// Reports a command-line parse failure clap found, in the one error form, and returns the exit
/// status: 0 after `--help` or `--version` (printed as clap renders them), 2 otherwise.
pub fn report_usage(e: clap::Error) -> i32 {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    use std::io::Write;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand { 2 } else { 0 };
    }
    let context = |kind: ContextKind| match e.get(kind) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        Some(ContextValue::Strings(v)) => Some(v.join(", ")),
        _ => None,
    };
    // The argument as the user wrote it, without clap's value placeholder ("--design <DESIGN>").
    let arg = context(ContextKind::InvalidArg).map(|a| a.split(' ').next().unwrap_or_default().to_string());
    let line = match (e.kind(), arg) {
        (ErrorKind::MissingRequiredArgument, Some(arg)) => format!("{arg}: is required"),
        (ErrorKind::UnknownArgument, Some(arg)) => {
            let hint = context(ContextKind::SuggestedArg).map(|s| format!(" (did you mean {s}?)")).unwrap_or_default();
            format!("{}: is not an option of this command{hint}; see --help", crate::error::quote(&arg).trim_matches('"'))
        }
        (ErrorKind::InvalidValue | ErrorKind::ValueValidation, Some(arg)) => {
            let value = context(ContextKind::InvalidValue).map(|v| format!(" {}", crate::error::quote(&v))).unwrap_or_default();
            format!("{arg}: invalid value{value}")
        }
        (ErrorKind::InvalidSubcommand, _) => {
            let sub = context(ContextKind::InvalidSubcommand).unwrap_or_default();
            format!("{}: is not a command; see --help", crate::error::quote(&sub))
        }
        (ErrorKind::ArgumentConflict, Some(arg)) => format!("{arg}: cannot be used with {}", context(ContextKind::PriorArg).unwrap_or_default()),
        _ => {
            let rendered = e.render().to_string();
            let first = rendered.lines().next().unwrap_or("bad arguments").trim_start_matches("error: ").to_string();
            crate::error::quote(&first).trim_matches('"').to_string()
        }
    };
    let _ = writeln!(std::io::stderr(), "error: {line}");
    2
}
