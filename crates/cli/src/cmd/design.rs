//! `rollsweep design export`: a study's sample matrix for outside tools (SALib, a
//! colleague's script), and the file format `[design] file` reads back.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};

use rollsweep_study::Plan;

use crate::exit::{CmdResult, Failure};

/// `design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// What to do with the design.
    #[command(subcommand)]
    pub command: DesignCommand,
}

/// `design` subcommands.
#[derive(Debug, Subcommand)]
pub enum DesignCommand {
    /// Write the drawn values of one cell in job order (a Sobol' design in SALib's
    /// calc_second_order=False order: per base row A, AB_1..AB_k, B), physical units.
    Export(ExportArgs),
}

/// `design export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The study file.
    pub study: PathBuf,
    /// Output file (.csv or .parquet).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Override the file's replicate count (base rows of a Sobol' design).
    #[arg(long)]
    pub replicates: Option<u64>,
}

/// Runs `design`.
pub fn run(args: &DesignArgs) -> CmdResult {
    match &args.command {
        DesignCommand::Export(a) => export(a),
    }
}

fn export(args: &ExportArgs) -> CmdResult {
    rollsweep_study::table::check_table_path(&args.out, "--out")?;
    let plan = Plan::read(&args.study, args.replicates)?;
    let Some(draws) = &plan.draws else {
        return Err(Failure::Input(format!(
            "{}: the study draws no parameters ([[uncertain]] or [design] file); there is no design to export",
            args.study.display()
        )));
    };
    let table = draws.table();
    table.write(&args.out)?;
    println!(
        "wrote {} ({} rows: {}{})",
        args.out.display(),
        table.rows(),
        draws.paths.join(", "),
        if draws.road_group {
            ", seed (the road group)"
        } else {
            ""
        }
    );
    Ok(ExitCode::SUCCESS)
}
