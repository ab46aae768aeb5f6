//! The command line: thin adapters from files and flags to the library, and back to JSON.
//! One submodule per group of commands; this file holds the shared parsing and dispatch.

pub mod bench;
pub mod calibrate;
pub mod optimise;
pub mod replan;
pub mod serve;
pub mod sweep;

use crate::error::{FieldError, quote};
use crate::io::documents::{AnalysisOut, SimulationOut};
use crate::model::analysis;
use crate::model::design::Design;
use crate::model::options::ModelOptions;
use crate::model::schedule::{self, Schedule};
use crate::model::sheet::FlatSheet;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

/// The exit status and error form: one table for every command, in each one's help.
macro_rules! exit_status_help {
    () => {
        "Exit status (the same for every command):\n  \
         0  done; optimise, replan and track: every job met\n  \
         1  optimise, replan and track: answered, but not met\n  \
         2  bad input, with one line on stderr: error: <file, --flag or database>: <field>: <rule>\n  \
         3  the work itself failed: no answer found, the database or the address failed, a bug"
    };
}

/// The design and options formats, shared by the commands that read them.
macro_rules! design_help {
    () => {
        "  design   {\"b\":90,\"h\":135,\"theta1\":140,\"theta2\":100,\"theta3\":60,\"theta_v\":60,\"x_v\":27,\"y_v\":36}\n"
    };
}
macro_rules! options_help {
    () => {
        "  options  {\"anchor_rule\":\"max_friction\",\"pouch_mass_g\":0.5}  (ModelOptions; every field optional)\n"
    };
}
macro_rules! stdin_help {
    () => {
        "All JSON, in mm and degrees; unknown fields are rejected. A file given as - is read from\n\
         standard input (one file at most).\n"
    };
}

#[derive(Parser, Debug)]
#[command(
    name = "origami-crawl",
    version,
    about = "Predict, sweep and design single-vertex origami crawlers",
    after_help = concat!("Run `origami-crawl <COMMAND> --help` for a command's files and an example.\n\n", exit_status_help!())
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The HTTP service: simulate, analyze, inverse-design jobs and sweeps over the database.
    #[command(after_help = concat!(
        "Serves the API described by GET /openapi.json (also api/openapi.json), and the web page at GET /,\n",
        "until SIGTERM or ctrl-c (--open opens the page in the desktop's browser).\n",
        "The database is --db, else $ORIGAMI_CRAWL_DB, else ./origami-crawl.db (created if missing); jobs\n",
        "left queued or running by a stopped server run again, an unfinished sweep resumes. It listens on\n",
        "loopback unless --addr says otherwise, which then needs a token (--token or $ORIGAMI_CRAWL_TOKEN)\n",
        "that every request to /v1 and /metrics must carry as `Authorization: Bearer <token>`. Prints one line,\n",
        "`origami-crawl: listening on http://ADDR`, then logs one line per request on stderr.\n\n",
        "Example:\n  origami-crawl serve --db my.db --addr 127.0.0.1:8080 --workers 2 --queue 64\n\n",
        exit_status_help!()
    ))]
    Serve(serve::ServeArgs),
    /// Run an actuation schedule on a design; prints the cycles (and steps) as JSON.
    #[command(after_help = concat!(
        "Reads:\n", design_help!(),
        "  schedule {\"segments\":[{\"beta_min\":157,\"beta_max\":163,\"cycles\":14}]}\n", options_help!(), stdin_help!(),
        "\nPrints {\"design\",\"options\",\"model_version\",\"start\",\"cycles\":[…],\"summary\",\"failure\"} (and \"steps\").\n\n",
        "Example:\n  origami-crawl simulate --design examples/design-iii.json --schedule examples/schedule-iii.json\n\n",
        exit_status_help!()
    ))]
    Simulate {
        /// The design JSON file.
        #[arg(long)]
        design: PathBuf,
        /// The actuation schedule JSON file: β windows and their cycles.
        #[arg(long)]
        schedule: PathBuf,
        /// Model options JSON file (default: the model's documented defaults).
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
    #[command(after_help = concat!(
        "Reads:\n", design_help!(), options_help!(), stdin_help!(),
        "\nPrints the report with the design, options and model_version it came from.\n\n",
        "Example:\n  origami-crawl analyze --design examples/design-ii.json\n\n",
        exit_status_help!()
    ))]
    Analyze {
        /// The design JSON file.
        #[arg(long)]
        design: PathBuf,
        /// Model options JSON file (default: the model's documented defaults).
        #[arg(long)]
        options: Option<PathBuf>,
    },
    /// A design's crease pattern as a FOLD file, its creases folded as they are at --beta.
    #[command(after_help = concat!(
        "Reads:\n",
        "  design  a design, or a result document (its design is read)\n",
        "\nWrites the FOLD 1.2 file (for Origami Simulator or the FOLD library) to --out, else prints it:\n",
        "the flat sheet in mm, the creases with their mountain or valley fold angles at --beta, the\n",
        "outline with none (null), the β in frame_title and origami_crawl:beta_deg.\n\n",
        "Example:\n  origami-crawl fold --design examples/design-iii.json --beta 150 --out design-iii.fold\n\n",
        exit_status_help!()
    ))]
    Fold {
        /// The design JSON file, or a result document.
        #[arg(long)]
        design: PathBuf,
        /// The pouch's fold angle β to fold the creases as at, degrees, in (0, 180].
        #[arg(long, allow_hyphen_values = true)]
        beta: String,
        /// Write the file here rather than to stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Time the forward model (per step, per analysed design) over many designs; `bench
    /// inverse` runs inverse design over example jobs.
    #[command(after_help = concat!(
        "Reads no file (bench inverse: job files, default examples/jobs/*.json, and --db a\n",
        "database with a sweep). Prints the medians and ratios, or each job's runs, as JSON.\n\n",
        "Example:\n  origami-crawl bench --designs 500 --seed 2\n\n",
        exit_status_help!()
    ))]
    Bench(bench::BenchArgs),
    /// Fit the model's open options to measured trajectories.
    #[command(after_help = concat!(
        "Reads:\n",
        "  measurements {\"observations\":[{\"name\":\"II\",\"design\":{…},\"schedule\":{…},\"step_mm\":{\"value\":15,\"sigma\":3}}]}\n",
        "               (see examples/calibration/paper.json)\n",
        options_help!(), stdin_help!(),
        "\nPrints the adopted candidate and its options, and every candidate's fit in sample and\n",
        "cross-validated (leave one design out), with residuals, as JSON.\n\n",
        "Example:\n  origami-crawl calibrate --data examples/calibration/paper.json --fit friction,pouch_mass\n\n",
        exit_status_help!()
    ))]
    Calibrate(calibrate::CalibrateArgs),
    /// Analyse every design of a grid in parallel and store the results in SQLite.
    #[command(after_help = concat!(
        "Reads:\n",
        "  grid     {\"b\":[90],\"h\":[90,135],\"theta1\":[20,30],\"theta2\":[40],\"theta3\":[60],\"theta_v\":[10,30],\"x_v\":[27],\"y_v\":[36]}\n",
        "           (or the word paper: the paper's 2,211,840 designs)\n",
        options_help!(), stdin_help!(),
        "\nThe database is --db, else $ORIGAMI_CRAWL_DB, else ./origami-crawl.db (created if missing).\n",
        "Running the same command again resumes the sweep. Prints the sweep's id and counts as JSON.\n\n",
        "Example:\n  origami-crawl sweep --grid my-grid.json --db my.db --threads 2\n\n",
        exit_status_help!()
    ))]
    Sweep(sweep::SweepArgs),
    /// Join sweep databases (for example shards run on several machines).
    #[command(after_help = concat!(
        "Reads sweep databases written by `origami-crawl sweep` and checks them all before --into is\n",
        "touched. Sweeps of one grid, options and model version join one whole-grid sweep.\n",
        "Prints {\"into\",\"sweeps\":[{\"sweep_id\",\"status\",\"added\",\"counts\"}]}.\n\n",
        "Example:\n  origami-crawl merge shard1.db shard2.db --into all.db\n\n",
        exit_status_help!()
    ))]
    Merge(sweep::MergeArgs),
    /// Query a stored sweep; prints JSON lines, one design per line.
    #[command(after_help = concat!(
        "The database is --db, else $ORIGAMI_CRAWL_DB, else ./origami-crawl.db; it is opened\n",
        "read-only. The latest sweep in it is read unless --sweep names another; one line on\n",
        "stderr says which (--quiet leaves it out). Prints one JSON line per design: its id,\n",
        "sweep_id, index, design and the analysis (valid, failure, class, n_change, L_mm, …).\n\n",
        "Example:\n  origami-crawl query --class straight_only --order L --desc --limit 10\n\n",
        exit_status_help!()
    ))]
    Query(sweep::QueryArgs),
    /// Inverse design: find a sheet and a schedule whose predicted path follows a target.
    #[command(after_help = concat!(
        "Reads:\n",
        "  job      {\"target\":{\"points\":[[0,0],[400,0]]},\"tolerance_mm\":8}  (and optional start, budget,\n",
        "           seed, bounds, beta_range, max_segments, max_cycles, options; see examples/jobs/)\n",
        stdin_help!(),
        "\nThe database (--db, else $ORIGAMI_CRAWL_DB, else ./origami-crawl.db, created if missing)\n",
        "caches answers, and a stored sweep's designs start the search. Progress goes to stderr, one\n",
        "result document per job to stdout; --out writes result.json, path.svg, pattern.svg and\n",
        "design.fold per job, --junit one test case per job.\n\n",
        "Example:\n  origami-crawl optimise --job examples/jobs/arc.json --out results --junit results/junit.xml\n\n",
        "Met means robust: every scenario of the job's uncertainty (nominal and the corners of the\n",
        "friction and β box) and the fine-step check within the tolerance, on a sheet that can be made.\n\n",
        exit_status_help!()
    ))]
    Optimise(optimise::OptimiseArgs),
    /// Closed loop: re-fit the model to a cut sheet's observed poses and plan the rest.
    #[command(after_help = concat!(
        "Reads:\n",
        "  job     the original inverse-design job\n",
        "  design  the cut sheet: a design, or a result document (its design is read)\n",
        "  run     {\"executed\": SCHEDULE, \"observed\": [{\"cycles_done\":5,\"com\":[x,y],\"heading_deg\":h}, …]}\n",
        "          and optionally \"following\": {\"schedule\": …, \"from_cycle\": c}, the plan in hand\n\n",
        "Fits μ90/μ0 and the pouch's β offset to the poses seen (least squares against the model run\n",
        "of `executed`), then plans the rest of the target from the last pose seen, robust about the\n",
        "fit. Prints a result document like optimise's, with \"fitted\"; --out writes result.json,\n",
        "path.svg, pattern.svg and design.fold.\n\n",
        "Example:\n  origami-crawl replan --job examples/jobs/line.json --design result.json --run run.json --out next\n\n",
        exit_status_help!()
    ))]
    Replan(replan::ReplanArgs),
    /// A simulated closed-loop experiment: a world under --truth, observed every K cycles, re-planned.
    #[command(after_help = concat!(
        "The world is the model under the truth's options (its beta_offset_deg is the pouch's error);\n",
        "the controller sees its cycle-end poses every --every cycles with Gaussian noise (--noise-mm on\n",
        "each COM coordinate, the same at the sheet's half-diagonal on the heading), re-plans, and runs\n",
        "the first K cycles of each plan. Prints open and closed loop side by side; writes track.json\n",
        "and path.svg to --out.\n\n",
        "Example:\n  origami-crawl track --job examples/jobs/arc.json --truth examples/options/world-0.8-offset-0.75.json --every 5\n\n",
        exit_status_help!()
    ))]
    Track(replan::TrackArgs),
}

/// What went wrong, and the exit status it maps to. Displayed as one line:
/// `where: field: rule` for bad input (where is a file, `--flag` or a database).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit status 2.
    #[error("{place}: {error}")]
    Input { place: String, error: FieldError },
    /// The work could not be done (no answer, the store, a bug): exit status 3.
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
        CliError::Input { place: shorten_place(&place.into()), error }
    }
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input { .. } => 2,
            CliError::NotMet(_) => 1,
            CliError::Failed(_) | CliError::Output(_) => 3,
        }
    }
    /// Output stopped because its reader went away (`… | head`): not an error to report.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, CliError::Output(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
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

/// Bad input given by a flag itself (not a file it names).
pub(crate) fn flag_error(flag: &str, rule: impl Into<String>) -> CliError {
    CliError::input(flag, FieldError::new("", rule))
}

/// Longest place (a file or database path) an error line repeats, in characters.
const PLACE_CHARS: usize = 64;

/// A place as an error line names it: a long path keeps its end, where the file name is.
fn shorten_place(place: &str) -> String {
    let n = place.chars().count();
    if n <= PLACE_CHARS {
        return place.to_string();
    }
    let tail: String = place.chars().skip(n - (PLACE_CHARS - 1)).collect();
    format!("…{}", tail.escape_debug())
}

/// A file as messages name it: `-` is standard input.
pub(crate) fn shown(path: &Path) -> String {
    if path == Path::new("-") { "standard input".to_string() } else { shorten_place(&path.display().to_string()) }
}

/// Standard input can be read only once: at most one of a command's files may be `-`.
pub(crate) fn one_standard_input(files: &[(&str, Option<&Path>)]) -> Result<(), CliError> {
    let mut readers = files.iter().filter(|(_, p)| *p == Some(Path::new("-"))).map(|(flag, _)| *flag);
    match (readers.next(), readers.next()) {
        (Some(first), Some(second)) => {
            Err(flag_error(second, format!("standard input is already read by {first}; give a file")))
        }
        _ => Ok(()),
    }
}

/// Largest input file read, in bytes: documents are small, and `/dev/zero` must not fill memory.
const MAX_INPUT_BYTES: u64 = 64 << 20;

fn read(path: &Path) -> Result<String, CliError> {
    use std::io::Read;
    let fail = |rule: String| CliError::input(shown(path), FieldError::new("", rule));
    let source: Box<dyn Read> = if path == Path::new("-") {
        Box::new(std::io::stdin())
    } else {
        if path.is_dir() {
            return Err(fail("cannot read: is a directory".into()));
        }
        Box::new(std::fs::File::open(path).map_err(|e| fail(format!("cannot read: {}", crate::error::io_message(&e))))?)
    };
    let mut bytes = Vec::new();
    source
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(format!("cannot read: {}", crate::error::io_message(&e))))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(fail(format!("is larger than {} MiB", MAX_INPUT_BYTES >> 20)));
    }
    String::from_utf8(bytes).map_err(|e| fail(format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

/// Reads and parses a JSON file, then checks it; errors name the file and the field.
fn load<T: serde::de::DeserializeOwned + serde::Serialize>(
    path: &Path,
    check: impl FnOnce(&T) -> Result<(), FieldError>,
) -> Result<T, CliError> {
    // As the service reads a body: an array where an object belongs is refused.
    let value: T = crate::io::parse_strict(read(path)?.as_bytes()).map_err(|e| CliError::input(shown(path), e))?;
    check(&value).map_err(|e| CliError::input(shown(path), e))?;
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

/// A progress bar on stderr, drawn only when stderr is a terminal. (indicatif ignores write
/// errors, so a terminal that goes away cannot fail the work.)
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
        Command::Simulate { design, schedule, options, steps, points } => {
            simulate(&design, &schedule, options.as_deref(), steps, points, out)?
        }
        Command::Analyze { design, options } => analyze(&design, options.as_deref(), out)?,
        Command::Fold { design, beta, out: file } => return fold(&design, &beta, file.as_deref(), out),
        Command::Serve(args) => return serve::run(args, out),
        Command::Bench(args) => return bench::run(args, out),
        Command::Calibrate(args) => return calibrate::run(args, out),
        Command::Sweep(args) => return sweep::run_sweep(args, out),
        Command::Merge(args) => return sweep::run_merge(args, out),
        Command::Query(args) => return sweep::run_query(args, out),
        Command::Optimise(args) => return optimise::run(args, out),
        Command::Replan(args) => return replan::run_replan(args, out),
        Command::Track(args) => return replan::run_track(args, out),
    }
    writeln!(out)?;
    Ok(())
}

fn simulate(
    design_path: &Path,
    schedule_path: &Path,
    options: Option<&Path>,
    steps: bool,
    points: bool,
    out: &mut dyn std::io::Write,
) -> Result<(), CliError> {
    one_standard_input(&[
        ("--design", Some(design_path)),
        ("--schedule", Some(schedule_path)),
        ("--options", options),
    ])?;
    let design = load_design(design_path)?;
    let schedule = load_schedule(schedule_path)?;
    let options = load_options(options)?;
    let sheet = FlatSheet::new(&design).map_err(|e| CliError::input(shown(design_path), e.into()))?;
    let run = schedule::run_schedule(&sheet, &options, &schedule, steps)
        .map_err(|e| CliError::input(shown(schedule_path), e))?;
    serde_json::to_writer(&mut *out, &SimulationOut::new(&design, &options, &run, steps, points))?;
    Ok(())
}

fn analyze(design_path: &Path, options: Option<&Path>, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    one_standard_input(&[("--design", Some(design_path)), ("--options", options)])?;
    let design = load_design(design_path)?;
    let options = load_options(options)?;
    let analysis = analysis::analyze(&design, &options).map_err(|e| CliError::input(shown(design_path), e))?;
    serde_json::to_writer(&mut *out, &AnalysisOut::new(&design, &options, &analysis))?;
    Ok(())
}

fn fold(design_path: &Path, beta: &str, file: Option<&Path>, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    let beta_deg: f64 =
        beta.trim().parse().ok().filter(|b: &f64| b.is_finite() && *b > 0.0 && *b <= 180.0).ok_or_else(|| {
            flag_error("--beta", format!("must be a number of degrees in (0, 180] (got {})", quote(beta)))
        })?;
    let design = replan::load_cut_design(design_path)?;
    let sheet = FlatSheet::new(&design).map_err(|e| CliError::input(shown(design_path), e.into()))?;
    let text = serde_json::to_string_pretty(&crate::io::fold::fold_file(&sheet, beta_deg))?;
    match file {
        Some(path) => replan::write_file(path, &(text + "\n")),
        None => Ok(writeln!(out, "{text}")?),
    }
}

/// Reports a command-line parse failure clap found, in the one error form, and returns the exit
/// status: 0 after `--help` or `--version` (printed as clap renders them), 2 otherwise.
pub fn report_usage(e: clap::Error) -> i32 {
    use clap::error::ErrorKind;
    use std::io::Write;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        // A closed stdout (`--help | head`) is not an error either.
        let _ = write!(std::io::stdout(), "{}", e.render());
        return 0;
    }
    let _ = writeln!(std::io::stderr(), "error: {}", usage_line(&e));
    2
}

/// The commands, as `a, b or c`, from clap's own list (so that a new one is never left out).
fn command_names() -> String {
    use clap::CommandFactory;
    let names: Vec<String> =
        Cli::command().get_subcommands().map(|c| c.get_name().to_string()).filter(|n| n != "help").collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}

/// A clap error as `place: rule`, one line.
fn usage_line(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let strings = |kind: ContextKind| match e.get(kind) {
        Some(ContextValue::String(s)) => vec![s.clone()],
        Some(ContextValue::Strings(v)) => v.clone(),
        _ => Vec::new(),
    };
    let first = |kind: ContextKind| strings(kind).into_iter().next();
    // Arguments as the user writes them, without clap's value placeholder ("--design <DESIGN>").
    let args: Vec<String> = strings(ContextKind::InvalidArg).iter().map(|a| arg_name(a)).collect();
    let arg = args.first().cloned();
    match (e.kind(), arg) {
        (ErrorKind::MissingSubcommand | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand, _) => {
            format!("command: is required ({}); see --help", command_names())
        }
        (ErrorKind::MissingRequiredArgument, Some(arg)) => {
            let others = if args.len() > 1 { format!(" (and {})", args[1..].join(", ")) } else { String::new() };
            format!("{arg}: is required{others}; see --help")
        }
        (ErrorKind::UnknownArgument, Some(arg)) => {
            let hint = first(ContextKind::SuggestedArg)
                .map(|s| format!(" (did you mean {}?)", arg_name(&s)))
                .unwrap_or_default();
            let what = if arg.starts_with('-') { "an option" } else { "an argument" };
            format!("{arg}: is not {what} of this command{hint}; see --help")
        }
        (ErrorKind::InvalidValue | ErrorKind::ValueValidation, Some(arg)) => match first(ContextKind::InvalidValue) {
            Some(v) if v.is_empty() => format!("{arg}: needs a value"),
            Some(v) => {
                let reason =
                    std::error::Error::source(e).map(|r| format!(" ({})", shorten(&r.to_string()))).unwrap_or_default();
                format!("{arg}: invalid value {}{reason}", quote(&v))
            }
            None => format!("{arg}: needs a value"),
        },
        (ErrorKind::InvalidSubcommand, _) => {
            let sub = first(ContextKind::InvalidSubcommand).unwrap_or_default();
            let hint =
                first(ContextKind::SuggestedSubcommand).map(|s| format!(" (did you mean {s}?)")).unwrap_or_default();
            format!("{}: is not a command{hint}; see --help", unquoted(&sub))
        }
        (ErrorKind::ArgumentConflict, Some(arg)) => match first(ContextKind::PriorArg).map(|p| arg_name(&p)) {
            Some(prior) if prior == arg => format!("{arg}: is given more than once"),
            Some(prior) => format!("{arg}: cannot be used with {prior}"),
            None => format!("{arg}: cannot be used with the other options given"),
        },
        (_, arg) => {
            // Anything else: clap's own first line, kept short.
            let rendered = e.render().to_string();
            let line =
                rendered.lines().next().unwrap_or("bad arguments").trim_start_matches("error: ").replace('\'', "");
            match arg {
                Some(arg) => format!("{arg}: {}", shorten(&line)),
                None => format!("command line: {}", shorten(&line)),
            }
        }
    }
}

/// `--design <DESIGN>` → `--design`; a positional `<DB>...` → `DB`; long names cut short.
fn arg_name(arg: &str) -> String {
    let name = arg.split(' ').next().unwrap_or_default();
    let name = if name.starts_with('<') {
        name.trim_start_matches('<').trim_end_matches('.').trim_end_matches('>')
    } else {
        name
    };
    unquoted(name)
}

/// User text as a place: one line, a short prefix, no quotes around it.
fn unquoted(text: &str) -> String {
    let q = quote(text);
    q[1..q.len() - 1].to_string()
}

fn shorten(text: &str) -> String {
    crate::io::shorten_to(text, 160)
}
