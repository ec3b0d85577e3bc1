//! Structure-aware fuzzing of the inputs (stable toolchain, proptest): every study file in
//! studies/ and the case files in tests/fuzz/ are parsed to a TOML tree, mutated at
//! random keys (extreme and non-finite numbers, wrong types, deleted and unknown keys,
//! huge or duplicated arrays, strings with path separators, newlines and other case)
//! and fed through the parsers, the planner and the cells' resolution; a case that
//! plans is run for its first job when that is short. Every input must end in `Ok` or
//! an error that names where it came from: never a panic, and never a hang (each case
//! must finish within [`HANG_S`], a detector of unbounded loops, not a speed test).
//!
//! `cargo test` runs [`DEFAULT_CASES`] cases per target. A longer run, with a time
//! budget (docs/fuzzing.md):
//!
//! ```text
//! ROLLSWEEP_FUZZ_CASES=1000000 ROLLSWEEP_FUZZ_SECONDS=600 \
//!   cargo test --release -p rollsweep-study --test study fuzz -- --nocapture
//! ```
//!
//! A failure prints the mutated file; proptest shrinks it to the fewest mutations.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

use rollsweep_study::{Plan, Scenario, StudyFile};

/// Cases per target in `cargo test`.
const DEFAULT_CASES: u32 = 1500;
/// Longest a single case may take before it counts as a hang \[s\].
const HANG_S: f64 = 20.0;
/// The first job of a planned case is run when it takes at most this many steps.
const RUN_STEPS: f64 = 20_000.0;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The seed files of one target: (name, text) of every file that parses unmutated.
fn corpus(study: bool) -> Vec<(String, toml::Value)> {
    let dir = workspace().join(if study { "studies" } else { "tests/fuzz" });
    let mut files = walk(&dir).unwrap_or_default();
    files.sort();
    files
        .into_iter()
        .filter_map(|p| {
            let text = std::fs::read_to_string(&p).ok()?;
            let ok = if study {
                StudyFile::from_toml(&text, "seed").is_ok()
            } else {
                Scenario::from_toml(&text, "seed").is_ok()
            };
            let tree: toml::Value = toml::from_str(&text).ok()?;
            ok.then(|| (p.display().to_string(), tree))
        })
        .collect()
}

fn walk(dir: &Path) -> Option<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).ok()?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    Some(out)
}

/// One mutation: which node (an index into the tree's nodes, modulo their number),
/// what to do, and a parameter.
#[derive(Debug, Clone)]
struct Mutation {
    node: usize,
    op: u8,
    param: u32,
}

fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    prop::collection::vec(
        (any::<usize>(), 0u8..16, any::<u32>()).prop_map(|(node, op, param)| Mutation {
            node,
            op,
            param,
        }),
        1..6,
    )
}

/// Extreme numbers, as TOML writes them.
const NUMBERS: &[f64] = &[
    0.0,
    -1.0,
    1e-9,
    -1e-300,
    1e308,
    -1e308,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    4.611686018427388e18,
    1e6,
    0.5,
    54.0,
    3.0,
    1e9,
    1e-6,
];
const INTEGERS: &[i64] = &[
    0,
    -1,
    1,
    2,
    64,
    1 << 31,
    1 << 62,
    i64::MAX,
    i64::MIN,
    1_000_000,
];
const STRINGS: &[&str] = &[
    "",
    "A",
    "a",
    "../../escape",
    "/abs/path",
    "line\n# injected heading",
    "iso",
    "none",
    "periodic",
    "coh9",
    "Z",
    "é\u{0}\u{7f}",
    "x.y.z",
    "seed",
];

/// The dotted paths of every node of `tree` (tables and array elements included).
fn nodes(tree: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    out.push(at.clone());
    match tree {
        toml::Value::Table(t) => {
            for (k, v) in t {
                at.push(k.clone());
                nodes(v, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                at.push(format!("[{i}]"));
                nodes(v, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'a>(tree: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    path.iter().try_fold(tree, |node, part| match node {
        toml::Value::Table(t) => t.get_mut(part),
        toml::Value::Array(a) => part
            .trim_start_matches('[')
            .trim_end_matches(']')
            .parse::<usize>()
            .ok()
            .and_then(|i| a.get_mut(i)),
        _ => None,
    })
}

fn apply(tree: &mut toml::Value, m: &Mutation) {
    let mut all = Vec::new();
    nodes(tree, &mut Vec::new(), &mut all);
    let path = all[m.node % all.len()].clone();
    let p = m.param as usize;
    let Some(node) = node_mut(tree, &path) else {
        return;
    };
    use toml::Value as V;
    match m.op {
        0..=2 => *node = V::Float(NUMBERS[p % NUMBERS.len()]),
        3 => *node = V::Integer(INTEGERS[p % INTEGERS.len()]),
        4 | 5 => *node = V::String(STRINGS[p % STRINGS.len()].into()),
        6 => *node = V::Boolean(p.is_multiple_of(2)),
        7 => *node = V::Array(vec![node.clone(); 1 + p % 3]),
        8 => {
            // Scale a number (a speed x 1e6, a step / 1e9).
            let f = [1e6, 1e-9, -1.0, 1e300, 0.0][p % 5];
            match node {
                V::Float(x) => *x *= f,
                V::Integer(i) => *node = V::Float(*i as f64 * f),
                _ => {}
            }
        }
        9 => {
            // Delete a key of a table.
            if let V::Table(t) = node
                && let Some(k) = t.keys().nth(p % t.len().max(1)).cloned()
            {
                t.remove(&k);
            }
        }
        10 => {
            if let V::Table(t) = node {
                t.insert(format!("unknown_{}", p % 7), V::Integer(1));
            }
        }
        11 => {
            // Grow an array: duplicates, or a long run of numbers (a large grid).
            if let V::Array(a) = node
                && let Some(first) = a.first().cloned()
            {
                if p.is_multiple_of(2) {
                    a.push(first);
                } else {
                    a.extend((0..(p % 3000)).map(|i| V::Float(10.0 + i as f64 * 0.01)));
                }
            }
        }
        12 => {
            // Change the case of a string, or make an integer of a float.
            match node {
                V::String(s) => *s = s.to_lowercase(),
                V::Float(x) if x.fract() == 0.0 && x.abs() < 1e15 => *node = V::Integer(*x as i64),
                _ => {}
            }
        }
        13 => *node = V::Table(toml::Table::new()),
        14 => {
            // Many axes of two values: a grid whose size overflows.
            if let V::Table(t) = node {
                let axes: Vec<V> = (0..(1 + p % 70))
                    .map(|i| {
                        let mut a = toml::Table::new();
                        a.insert("path".into(), V::String(format!("vehicle.a{i}")));
                        a.insert(
                            "values".into(),
                            V::Array(vec![V::Integer(1), V::Integer(2)]),
                        );
                        V::Table(a)
                    })
                    .collect();
                t.insert("axis".into(), V::Array(axes));
            }
        }
        _ => {
            if let V::Table(t) = node {
                t.insert("allow_out_of_range".into(), V::Boolean(true));
            }
        }
    }
}

/// What one target does with a mutated text; `Err` only for a defect (not for a
/// refusal, which is the expected outcome of most mutations).
fn exercise(study: bool, text: &str) -> Result<&'static str, String> {
    let outcome = std::panic::catch_unwind(|| {
        if study {
            let Ok(file) = StudyFile::from_toml(text, "fuzz.toml") else {
                return "refused: parse";
            };
            let plan = match Plan::new(file, "fuzz.toml", None) {
                Ok(p) => p,
                Err(e) => {
                    assert!(e.to_string().contains("fuzz.toml"), "no origin: {e}");
                    return "refused: plan";
                }
            };
            let Ok(cases) = plan.resolve_cells() else {
                return "refused: resolve";
            };
            let i = cases[0].integration;
            if i.duration_s / i.dt_s <= RUN_STEPS {
                let row = rollsweep_study::job::run_job(&plan, &cases, plan.job(0), None);
                // A job the model or road refuses is "failed" with a reason; one that
                // panicked is a defect.
                let reason = row.reason.clone().unwrap_or_default();
                assert!(!reason.contains("panic"), "job panicked: {reason}");
                let finite = row.summary.as_ref().is_none_or(|s| {
                    rollsweep_model::FIGURES
                        .iter()
                        .all(|f| (f.get)(s).is_none_or(f64::is_finite))
                });
                check_row_status(&row.status, &finite);
            }
            "planned"
        } else {
            let Ok(s) = Scenario::from_toml(text, "fuzz.toml") else {
                return "refused: parse";
            };
            let Ok(r) = s.resolve() else {
                return "refused: resolve";
            };
            let i = r.case.integration;
            if i.duration_s / i.dt_s <= RUN_STEPS {
                let run = r.run(&mut ());
                let report = rollsweep_study::RunReport::new(&run);
                let finite = rollsweep_model::FIGURES
                    .iter()
                    .all(|f| (f.get)(&run.summary).is_none_or(f64::is_finite));
                check_row_status(report.status, &finite);
            }
            "ran"
        }
    });
    outcome.map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}

/// An ok run has finite figures.
fn check_row_status(status: &str, finite: &bool) {
    assert!(
        status != "ok" || *finite,
        "a run with non-finite figures is marked ok"
    );
}

fn budget() -> (u32, Option<Instant>) {
    let cases = std::env::var("ROLLSWEEP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    let deadline = std::env::var("ROLLSWEEP_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    (cases, deadline)
}

fn fuzz(study: bool) {
    let seeds = corpus(study);
    assert!(
        seeds.len() >= 3,
        "fuzz corpus too small: {} files",
        seeds.len()
    );
    let (cases, deadline) = budget();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let tried = AtomicU64::new(0);
    let outcomes = std::sync::Mutex::new(std::collections::BTreeMap::<&str, u64>::new());
    let result = runner.run(&(0..seeds.len(), mutations()), |(i, muts)| {
        if deadline.is_some_and(|d| Instant::now() > d) {
            return Ok(());
        }
        let mut tree = seeds[i].1.clone();
        for m in &muts {
            apply(&mut tree, m);
        }
        let text = toml::to_string(&tree).unwrap_or_default();
        let start = Instant::now();
        let outcome = exercise(study, &text);
        let secs = start.elapsed().as_secs_f64();
        tried.fetch_add(1, Ordering::Relaxed);
        let what = outcome.map_err(|panic| {
            TestCaseError::fail(format!(
                "panic: {panic}\n--- from {} ---\n{text}",
                seeds[i].0
            ))
        })?;
        *outcomes.lock().unwrap().entry(what).or_default() += 1;
        if secs > HANG_S {
            return Err(TestCaseError::fail(format!(
                "took {secs:.1} s (a hang?)\n--- from {} ---\n{text}",
                seeds[i].0
            )));
        }
        Ok(())
    });
    eprintln!(
        "fuzz {}: {} cases over {} seed files: {:?}",
        if study { "study files" } else { "case files" },
        tried.load(Ordering::Relaxed),
        seeds.len(),
        outcomes.lock().unwrap()
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn fuzz_study_files_through_parser_planner_and_resolution() {
    fuzz(true);
}

#[test]
fn fuzz_case_files_through_parser_resolution_and_run() {
    fuzz(false);
}
