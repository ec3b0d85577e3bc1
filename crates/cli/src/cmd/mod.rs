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

/// The name a value has in study files and on flags (its serde name, e.g. `left`,
/// `adams4`), for the summaries: printing Rust's `Left` would show a word the flags
/// refuse.
pub fn input_name<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(e) => format!("({e})"),
    }
}
