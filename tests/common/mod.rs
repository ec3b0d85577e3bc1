//! Helpers shared by the test binaries (one per crate: tests/model, tests/study,
//! tests/analysis, tests/cli, crates/road/tests/road): fresh temporary folders and paths
//! as text. Each binary includes this file as `mod common;` and uses a part of it; the
//! helpers that run the binary are tests/cli/bin.rs (only that package's tests know
//! where cargo put it).

#![allow(dead_code)] // every binary uses a different part
#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

use std::path::{Path, PathBuf};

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

/// Writes `text` as `study.toml` in a fresh folder (see [`fresh`]) and returns its path.
pub fn study_file(tag: &str, name: &str, text: &str) -> PathBuf {
    let d = fresh(tag, name);
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The bytes of a finished study's outputs (jobs.parquet, cells.parquet, study.json):
/// what determinism tests compare.
pub fn outputs(dir: &Path) -> [Vec<u8>; 3] {
    ["jobs.parquet", "cells.parquet", "study.json"].map(|f| std::fs::read(dir.join(f)).unwrap())
}
