//! SALib interop (issue 24): SALib's `sobol.analyze` on the engine's own design and
//! outputs gives the engine's S1 and ST to 1e-9 (scripts/check_salib.py).
//!
//! Needs a Python with SALib and pyarrow, so the test is `#[ignore]`d and named
//! `external_`: `cargo test --workspace --test cli -- --ignored external_` (.ci/run
//! does, with SALib in its venv); it fails when the interpreter or a module is missing.

use std::process::Command;

use crate::python_readers::{python_from, workspace_root};

#[test]
#[ignore = "needs a Python with SALib and pyarrow: cargo test --workspace --test cli -- --ignored external_"]
fn external_salib_reproduces_the_sobol_indices() {
    let root = workspace_root();
    let python = python_from(std::env::var("ROLLSWEEP_PYTHON").ok().as_deref(), &root);
    let tmp = std::env::temp_dir().join(format!("rollsweep-salib-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let (out, design) = (tmp.join("run"), tmp.join("design.csv"));
    let study = root.join("studies/sensitivity/sensitivity.toml");
    let bin = env!("CARGO_BIN_EXE_rollsweep");
    // 16 base rows x 11 = 176 jobs: a few seconds; the check is of the estimator.
    let run = |args: &[&str]| {
        let o = Command::new(bin).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    run(&[
        "run",
        &s(&study),
        "--out",
        &s(&out),
        "--replicates",
        "16",
        "--quiet",
    ]);
    run(&[
        "design",
        "export",
        &s(&study),
        "--out",
        &s(&design),
        "--replicates",
        "16",
    ]);
    let o = Command::new(&python)
        .arg(root.join("scripts/check_salib.py"))
        .arg(&out)
        .arg(&design)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; set ROLLSWEEP_PYTHON to a python with SALib and pyarrow",
                python.display()
            )
        });
    println!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
