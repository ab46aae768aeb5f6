//! `calibrate`: reads a measurement file, fits, prints the calibration as JSON.

use super::{CliError, load, load_options};
use crate::calibrate::{self, Observations, Parameter};
use crate::error::{FieldError, quote};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The measurement file (see examples/calibration/paper.json), or - for standard input.
    #[arg(long)]
    pub data: PathBuf,
    /// Continuous options to fit, comma-separated, each once: friction, pouch_mass,
    /// pouch_position, step.
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Options to start from (default: the model's defaults).
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// Seed of the restarts' random starting points.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Nelder–Mead runs per alternative (the first from the base options), 1 to 100.
    #[arg(long, default_value_t = 3)]
    pub restarts: usize,
}

pub fn run(args: CalibrateArgs, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    let obs: Observations = load(&args.data, Observations::validate)?;
    let params = args
        .fit
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| Parameter::parse(s).ok_or_else(|| CliError::input("--fit", FieldError::new("", format!("unknown parameter {} (friction, pouch_mass, pouch_position, step)", quote(s))))))
        .collect::<Result<Vec<_>, _>>()?;
    let base = load_options(args.options.as_deref())?;
    let bar = super::progress_bar(calibrate::ALTERNATIVES as u64, "fitting alternatives");
    let result = calibrate::calibrate(&obs, &base, &params, args.restarts, args.seed, &|| bar.inc(1));
    bar.finish_and_clear();
    let result = result.map_err(|e| match e.path.as_str() {
        "fit" => CliError::input("--fit", FieldError::new("", e.rule)),
        "restarts" => CliError::input("--restarts", FieldError::new("", e.rule)),
        _ => CliError::input(args.data.display().to_string(), e),
    })?;
    serde_json::to_writer(&mut *out, &result)?;
    writeln!(out)?;
    Ok(())
}
