//! `calibrate`: reads a measurement file, fits, prints the calibration as JSON.

use super::{CliError, flag_error, load, load_options, one_standard_input, shown};
use crate::calibrate::{self, Observations, Parameter};
use crate::error::quote;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The measurement JSON file (see examples/calibration/paper.json).
    #[arg(long)]
    pub data: PathBuf,
    /// Continuous options to fit, comma-separated, each once: friction, pouch_mass,
    /// pouch_position, step.
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Model options JSON file to start from (default: the model's documented defaults).
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// Seed of the restarts' random starting points.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// Nelder–Mead runs per alternative (the first from the base options), 1 to 100.
    #[arg(long, default_value_t = 3, allow_hyphen_values = true)]
    pub restarts: usize,
}

pub fn run(args: CalibrateArgs, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    one_standard_input(&[("--data", Some(&args.data)), ("--options", args.options.as_deref())])?;
    let obs: Observations = load(&args.data, Observations::validate)?;
    let params = parameters(&args.fit)?;
    let base = load_options(args.options.as_deref())?;
    let bar = super::progress_bar(calibrate::cross::fits(&obs, &base, &params) as u64, "fits");
    let result = calibrate::calibrate(&obs, &base, &params, args.restarts, args.seed, &|| bar.inc(1));
    bar.finish_and_clear();
    // The library names its arguments as fields; here they are flags.
    let result = result.map_err(|e| match e.path.as_str() {
        "fit" => flag_error("--fit", e.rule),
        "restarts" => flag_error("--restarts", e.rule),
        _ => CliError::input(shown(&args.data), e),
    })?;
    serde_json::to_writer(&mut *out, &result)?;
    writeln!(out)?;
    Ok(())
}

/// The `--fit` names, each once, as the user spelled them in messages.
fn parameters(names: &[String]) -> Result<Vec<Parameter>, CliError> {
    let mut params: Vec<Parameter> = Vec::new();
    for name in names.iter().filter(|s| !s.is_empty()) {
        let p = Parameter::parse(name).ok_or_else(|| {
            flag_error(
                "--fit",
                format!("unknown parameter {} (friction, pouch_mass, pouch_position, step)", quote(name)),
            )
        })?;
        if params.contains(&p) {
            return Err(flag_error("--fit", format!("names {} twice", quote(name))));
        }
        params.push(p);
    }
    Ok(params)
}
