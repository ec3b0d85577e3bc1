//! Outside readers: pyarrow and DuckDB read jobs.parquet and cells.parquet and check
//! their schema and row counts against study.json (scripts/check_parquet.py).
//!
//! Needs a Python with pyarrow and duckdb: ROLLSWEEP_PYTHON=/path/to/python. Without it
//! the test says so loudly and passes, unless ROLLSWEEP_REQUIRE_EXTERNAL=1 (set by
//! .ci/run, which installs both), where a missing reader is a failure.

use std::process::Command;

#[test]
fn pyarrow_and_duckdb_read_the_outputs() {
    let Ok(python) = std::env::var("ROLLSWEEP_PYTHON") else {
        let required = std::env::var("ROLLSWEEP_REQUIRE_EXTERNAL").is_ok_and(|v| v == "1");
        eprintln!(
            "\n*** SKIPPED: ROLLSWEEP_PYTHON is not set, so pyarrow/DuckDB were not run. ***\n*** .ci/run installs them; run it, or set ROLLSWEEP_PYTHON to a python with pyarrow and duckdb. ***\n"
        );
        assert!(
            !required,
            "ROLLSWEEP_REQUIRE_EXTERNAL=1 but ROLLSWEEP_PYTHON is not set"
        );
        return;
    };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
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
        .expect("python runs");
    println!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(
        o.status.success(),
        "check_parquet.py failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
