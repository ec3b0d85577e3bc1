//! Running the `rollsweep` binary that cargo built for these tests.

use std::process::{Command, Output};

/// The `rollsweep` binary, ready for arguments.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rollsweep"))
}

/// Runs `rollsweep args` to the end.
pub fn rollsweep(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
