//! `rollsweep slurm` and `rollsweep status` (being built: issue 8).

use std::path::PathBuf;

use clap::Args;

use crate::exit::{CmdResult, Failure};

/// `slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The study file.
    pub study: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of shards (array tasks).
    #[arg(long)]
    pub shards: u64,
}

/// `status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// A study output folder.
    pub dir: PathBuf,
}

pub fn slurm(_args: &SlurmArgs) -> CmdResult {
    Err(Failure::Input("slurm: not built yet".into()))
}

pub fn status(_args: &StatusArgs) -> CmdResult {
    Err(Failure::Input("status: not built yet".into()))
}
