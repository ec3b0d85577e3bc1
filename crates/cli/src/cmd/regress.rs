//! `rollsweep regress` (being built: issue 7).

use std::path::PathBuf;

use clap::Args;

use crate::exit::{CmdResult, Failure};

/// `regress`.
#[derive(Debug, Args)]
pub struct RegressArgs {
    /// A finished study folder.
    pub dir: PathBuf,
    /// Baseline: a previous output folder or a committed summary file.
    #[arg(long)]
    pub baseline: PathBuf,
}

pub fn run(_args: &RegressArgs) -> CmdResult {
    Err(Failure::Input("regress: not built yet".into()))
}
