//! Helpers shared by the test binaries (one per crate: tests/model, tests/study,
//! tests/analysis, tests/cli, crates/road/tests/road): fresh temporary folders, paths as
//! text, and the `rollsweep` binary. Each binary includes this file as `mod common;`
//! and uses a part of it.

#![allow(dead_code)] // every binary uses a different part
#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh folder path for one test: `$TMPDIR/rollsweep-{tag}-{pid}-{name}`, removed if
/// an earlier run left it, and not created (so a study can be run into it).
pub fn fresh(tag: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rollsweep-{tag}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A file path `name` inside this process's folder for `tag` (created).
pub fn tmp_file(tag: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rollsweep-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The `rollsweep` binary, ready for arguments (cli tests only: cargo sets the path for
/// the binary's own package).
pub fn bin() -> Command {
    Command::new(
        option_env!("CARGO_BIN_EXE_rollsweep")
            .expect("only the rollsweep package's tests run the binary"),
    )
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
