//! One module per subcommand.

pub mod bench;
mod calibrate;
mod linear;
pub mod regress;
pub mod report;
mod road;
pub mod scenario;
mod simulate;
pub mod slurm;
mod study;

use crate::cli::{Cli, Command};
use crate::exit::CmdResult;

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> CmdResult {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Modal(a) => linear::modal(&a),
        Command::FreqResponse(a) => linear::freq_response(&a),
        Command::Calibrate(a) => calibrate::run(&a),
        Command::Road(a) => road::run(&a),
        Command::Plan(a) => study::plan(&a),
        Command::Run(a) => study::run(&a),
        Command::Merge(a) => study::merge(&a),
        Command::Report(a) => report::report(&a),
        Command::Plot(a) => report::plot(&a),
        Command::Reproduce(a) => report::reproduce(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Regress(a) => regress::run(&a),
        Command::Slurm(a) => slurm::slurm(&a),
        Command::Status(a) => slurm::status(&a),
    }
}
