//! `sweep`, `merge` and `query`: adapters over [`crate::sweep`] and [`crate::store`].
//! (Placeholder until issue 4 lands: every command reports that it is not built yet.)

use super::CliError;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// `paper` or a grid JSON file.
    #[arg(long, default_value = "paper")]
    pub grid: String,
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// I/N: run the I-th of N deterministic slices.
    #[arg(long)]
    pub shard: Option<String>,
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    pub inputs: Vec<PathBuf>,
    #[arg(long)]
    pub into: PathBuf,
}

#[derive(Args, Debug)]
pub struct QueryArgs {
    #[arg(long)]
    pub db: Option<PathBuf>,
}

fn not_built() -> CliError {
    CliError::Other(anyhow::anyhow!("the sweep commands are not built yet (issue 4)"))
}

pub fn run_sweep(_: SweepArgs, _: &mut dyn std::io::Write) -> Result<(), CliError> {
    Err(not_built())
}
pub fn run_merge(_: MergeArgs, _: &mut dyn std::io::Write) -> Result<(), CliError> {
    Err(not_built())
}
pub fn run_query(_: QueryArgs, _: &mut dyn std::io::Write) -> Result<(), CliError> {
    Err(not_built())
}
