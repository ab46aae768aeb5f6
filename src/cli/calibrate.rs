//! `calibrate`: reads a measurement file, fits, prints the calibration as JSON.

use super::{CliError, load_options};
use crate::calibrate::{self, Observations, Parameter};
use crate::output::{self, InputError};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The measurement file (see examples/calibration/paper.json).
    #[arg(long)]
    pub data: PathBuf,
    /// Continuous options to fit, comma-separated: friction, pouch_mass, pouch_position, step.
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Options to start from (default: the model's defaults).
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// Seed of the restarts' random starting points.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Nelder–Mead runs per alternative (the first from the base options).
    #[arg(long, default_value_t = 3)]
    pub restarts: usize,
}

pub fn run(args: CalibrateArgs, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    let name = args.data.display().to_string();
    let text = std::fs::read_to_string(&args.data).map_err(|e| InputError::new(&name, "(file)", format!("cannot read: {e}")))?;
    let obs: Observations = output::parse(&text, &name)?;
    obs.validate().map_err(|e| InputError::new(&name, e.field, e.rule))?;
    let params = args
        .fit
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| Parameter::parse(s).ok_or_else(|| InputError::new("--fit", s.as_str(), "unknown parameter (friction, pouch_mass, pouch_position, step)")))
        .collect::<Result<Vec<_>, _>>()?;
    if args.restarts == 0 || args.restarts > 100 {
        return Err(InputError::new("--restarts", "restarts", "must lie in 1..=100").into());
    }
    let base = load_options(args.options.as_deref())?;
    let bar = super::progress_bar(calibrate::ALTERNATIVES as u64, "fitting alternatives");
    let result = calibrate::calibrate(&obs, &base, &params, args.restarts, args.seed, &|| bar.inc(1));
    bar.finish_and_clear();
    serde_json::to_writer(&mut *out, &result).map_err(anyhow::Error::from)?;
    writeln!(out).map_err(anyhow::Error::from)?;
    Ok(())
}
