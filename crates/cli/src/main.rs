//! `rollsweep`: parse, run, map to exit codes (0 ok; 1 a job failed or drift found; 2 the
//! tool could not do its work: bad input, I/O, a missing outside program).

// The argument docs are clap's `--help` text, where unit brackets like `[s]` must stay
// unescaped; rustdoc would read them as links.
#![allow(rustdoc::broken_intra_doc_links)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;
mod cmd;
mod exit;

fn main() -> ExitCode {
    quiet_on_closed_stdout();
    rollsweep_study::alloc::keep_freed_memory();
    let args = Cli::parse();
    match dispatch(args.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", e.message());
            e.code()
        }
    }
}

/// Parallel batch-study engine for untripped vehicle rollover (Li et al., VSD 51(8), 2013).
#[derive(Debug, Parser)]
#[command(name = "rollsweep", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one case and print its rollover figures.
    Simulate(cli::SimulateArgs),
    /// Undamped natural frequencies and modal energy shares of the ride/roll model.
    Modal(cli::ModalArgs),
    /// Frequency responses of roll and wheel bounce to lateral acceleration and road.
    FreqResponse(cli::FreqArgs),
    /// Re-derive tyre A's grip calibration (Table 6 reference case) and the tyre file.
    Calibrate(cli::CalibrateArgs),
    /// Write a road profile (4 tracks), or check its PSD and coherence over many seeds.
    Road(cli::RoadArgs),
    /// Validate a study file and print its cells, jobs and estimated run time.
    Plan(cli::PlanArgs),
    /// Run a study into an output folder (jobs.parquet, cells.parquet, study.json).
    Run(cli::RunArgs),
    /// Join shard folders of one study into the outputs a single run gives.
    Merge(cli::MergeArgs),
    /// Write report.md and SVG plots for a finished study (paper values vs the engine's).
    Report(cmd::report::ReportArgs),
    /// Draw one of the paper's figures from trace files (SVG).
    Plot(cmd::report::PlotArgs),
    /// The main job: run every paper study (embedded) and write one combined report.
    Reproduce(cmd::report::ReproduceArgs),
    /// Runs per second per core of the reference cases, and the step's convergence error.
    Bench(cmd::bench::BenchArgs),
    /// Compare a finished study with a baseline; exit 1 on drift (nightly regression).
    Regress(cmd::regress::RegressArgs),
    /// Write an sbatch array script (one task per shard) and a dependent merge job.
    Slurm(cmd::slurm::SlurmArgs),
    /// Show which shards of a study folder are done, running, failed or missing.
    Status(cmd::slurm::StatusArgs),
    /// Export a study's sample matrix of uncertain parameters (SALib's layout).
    Design(cmd::design::DesignArgs),
}

/// Runs the parsed command.
fn dispatch(command: Command) -> exit::CmdResult {
    match command {
        Command::Simulate(a) => cmd::simulate::run(&a),
        Command::Modal(a) => cmd::linear::modal(&a),
        Command::FreqResponse(a) => cmd::linear::freq_response(&a),
        Command::Calibrate(a) => cmd::calibrate::run(&a),
        Command::Road(a) => cmd::road::run(&a),
        Command::Plan(a) => cmd::study::plan(&a),
        Command::Run(a) => cmd::study::run(&a),
        Command::Merge(a) => cmd::study::merge(&a),
        Command::Report(a) => cmd::report::report(&a),
        Command::Plot(a) => cmd::report::plot(&a),
        Command::Reproduce(a) => cmd::report::reproduce(&a),
        Command::Bench(a) => cmd::bench::run(&a),
        Command::Regress(a) => cmd::regress::run(&a),
        Command::Slurm(a) => cmd::slurm::slurm(&a),
        Command::Status(a) => cmd::slurm::status(&a),
        Command::Design(a) => cmd::design::run(&a),
    }
}

/// `rollsweep ... | head` closes stdout early; `println!` then panics with "failed
/// printing to stdout: Broken pipe". End quietly with 141 instead, the status of a
/// program stopped by SIGPIPE (as `yes | head` gives), rather than print a panic.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to std") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}
