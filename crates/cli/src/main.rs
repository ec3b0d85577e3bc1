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
    quiet_on_closed_stdout();
    let args = cli::Cli::parse();
    match cmd::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", e.message());
            e.code()
        }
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
