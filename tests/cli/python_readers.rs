//! Outside readers: pyarrow and DuckDB read jobs.parquet and cells.parquet and check
//! their schema and row counts against study.json (scripts/check_parquet.py).
//!
//! Needs a Python with pyarrow and duckdb, so the test is `#[ignore]`d: `cargo test`
//! lists it as "ignored" instead of passing it unseen. Run it with
//! `cargo test --workspace --test cli -- --ignored external_` (.ci/run does); it takes
//! ROLLSWEEP_PYTHON, else the README's `.venv/bin/python`, and fails when neither runs.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root: where the README's commands run (the tests run in crates/cli).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The Python a `ROLLSWEEP_PYTHON` value names: a path with a folder in it
/// (`.venv/bin/python`) is taken from the workspace root when relative, as the README's
/// commands are typed there; a bare name (`python3`) stays a name for PATH to find.
/// Without a value, the README's venv.
pub fn python_from(value: Option<&str>, root: &Path) -> PathBuf {
    match value {
        Some(v) if !v.contains('/') => PathBuf::from(v),
        Some(v) => root.join(v),
        None => root.join(".venv/bin/python"),
    }
}

#[test]
fn rollsweep_python_is_found_from_the_workspace_root() {
    let root = Path::new("/ws");
    assert_eq!(
        python_from(Some(".venv/bin/python"), root),
        Path::new("/ws/.venv/bin/python")
    );
    assert_eq!(
        python_from(Some("/opt/py/bin/python"), root),
        Path::new("/opt/py/bin/python")
    );
    assert_eq!(python_from(Some("python3"), root), Path::new("python3"));
    assert_eq!(python_from(None, root), Path::new("/ws/.venv/bin/python"));
}

#[test]
#[ignore = "needs a Python with pyarrow and duckdb (README set-up 2): cargo test --workspace --test cli -- --ignored external_"]
fn external_pyarrow_and_duckdb_read_the_outputs() {
    let root = workspace_root();
    let python = python_from(std::env::var("ROLLSWEEP_PYTHON").ok().as_deref(), &root);
    let out = std::env::temp_dir().join(format!("rollsweep-py-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let study = root.join("studies/paper/table6.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_rollsweep"))
        .args([
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--replicates",
            "8",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(&python)
        .arg(root.join("scripts/check_parquet.py"))
        .arg(&out)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; set ROLLSWEEP_PYTHON to a python with pyarrow and duckdb (README set-up 2)",
                python.display()
            )
        });
    println!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(
        o.status.success(),
        "check_parquet.py failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
