//! The command line: thin adapters from files and flags to the library, and back to JSON.
//! One submodule per group of commands; this file holds the shared parsing and dispatch.

pub mod calibrate;
pub mod sweep;

use crate::analysis;
use crate::crawl::{self, Pose, Schedule};
use crate::geometry::{Design, FlatSheet};
use crate::options::ModelOptions;
use crate::output::{self, InputError, SimulationOut};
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
}

/// What went wrong, and the exit status it maps to.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit status 2.
    #[error("{0}")]
    Input(#[from] InputError),
    #[error("{0}")]
    Other(#[from] anyhow::Error),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Other(_) => 1,
        }
    }
}

fn read(path: &Path) -> Result<String, InputError> {
    std::fs::read_to_string(path).map_err(|e| InputError::new(&path.display().to_string(), "(file)", format!("cannot read: {e}")))
}

pub fn load_design(path: &Path) -> Result<Design, InputError> {
    let name = path.display().to_string();
    let design: Design = output::parse(&read(path)?, &name)?;
    design.validate().map_err(|e| {
        let rule = e.to_string();
        let rule = rule.split_once(": ").map(|(_, r)| r.to_string()).unwrap_or(rule);
        InputError::new(&name, e.field(), rule)
    })?;
    Ok(design)
}

pub fn load_options(path: Option<&Path>) -> Result<ModelOptions, InputError> {
    let Some(path) = path else { return Ok(ModelOptions::default()) };
    let name = path.display().to_string();
    let options: ModelOptions = output::parse(&read(path)?, &name)?;
    options.validate().map_err(|e| InputError::new(&name, e.field, e.rule))?;
    Ok(options)
}

pub fn load_schedule(path: &Path) -> Result<Schedule, InputError> {
    let name = path.display().to_string();
    let schedule: Schedule = output::parse(&read(path)?, &name)?;
    schedule.validate().map_err(|e| InputError::new(&name, e.field, e.rule))?;
    Ok(schedule)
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
        Command::Simulate { design, schedule, options, steps } => {
            let design = load_design(&design)?;
            let schedule = load_schedule(&schedule)?;
            let options = load_options(options.as_deref())?;
            let sheet = FlatSheet::new(&design).map_err(|e| anyhow::anyhow!("{e}"))?;
            let run = crawl::run_schedule(&sheet, &options, &schedule, Pose::default(), steps);
            let doc = SimulationOut::new(&design, &options, &run, steps);
            serde_json::to_writer(&mut *out, &doc).map_err(anyhow::Error::from)?;
        }
        Command::Analyze { design, options } => {
            let design = load_design(&design)?;
            let options = load_options(options.as_deref())?;
            let analysis = analysis::analyze(&design, &options).map_err(|e| anyhow::anyhow!("{e}"))?;
            serde_json::to_writer(&mut *out, &analysis.report).map_err(anyhow::Error::from)?;
        }
        Command::Bench { designs, seed } => {
            let report = crate::bench::run(designs, seed);
            serde_json::to_writer_pretty(&mut *out, &report).map_err(anyhow::Error::from)?;
        }
        Command::Calibrate(args) => return calibrate::run(args, out),
        Command::Sweep(args) => return sweep::run_sweep(args, out),
        Command::Merge(args) => return sweep::run_merge(args, out),
        Command::Query(args) => return sweep::run_query(args, out),
    }
    writeln!(out).map_err(anyhow::Error::from)?;
    Ok(())
}
