//! `calibrate`: an adapter over [`crate::calibrate`]. (Placeholder until issue 3 lands.)

use super::CliError;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    #[arg(long)]
    pub data: PathBuf,
}

pub fn run(_: CalibrateArgs, _: &mut dyn std::io::Write) -> Result<(), CliError> {
    Err(CliError::Other(anyhow::anyhow!("calibrate is not built yet (issue 3)")))
}
