//! `rollsweep`: parse, run, map to exit codes (0 ok, 1 a run failed or drift, 2 bad input).

// The argument docs are clap's `--help` text, where unit brackets like `[s]` must stay
// unescaped; rustdoc would read them as links.
#![allow(rustdoc::broken_intra_doc_links)]

use std::process::ExitCode;

use clap::Parser;

mod cli;
mod cmd;
mod exit;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cmd::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", e.message());
            e.code()
        }
    }
}
