//! Rare-event mode (`[rare]`): subset simulation on the vehicle against crude Monte
//! Carlo, its outputs, determinism, and the study-file checks.

use std::path::PathBuf;

use rayon::prelude::*;

use crate::common::outputs;
use crate::engine::{err, plan};
use rollsweep_study::job::run_job;
use rollsweep_study::job::validity_name;
use rollsweep_study::risk::counts;
use rollsweep_study::run::execute;
use rollsweep_study::stats::wilson;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Layout, Plan, RunOptions, Silent};

/// Driving straight at 72 km/h over a class-D road for 2 s: the roll the road alone
/// excites. THRESHOLD puts P(max |roll| > THRESHOLD) near 1e-2 (where crude Monte Carlo
/// of a few thousand runs can measure it too).
const THRESHOLD: f64 = 1.75;

fn study(replicates: u64, rare: bool) -> String {
    let mut s = format!(
        r#"
name = "rare-check"
seed = 7
replicates = {replicates}
chunk_size = 250
[base]
duration_s = 2.0
speed_kmh = 72.0
# Unilateral: with the linear spring, wheel hop on class D takes most runs out of the
# model's range (contact tension), and they would count in no event.
contact = "unilateral"
[base.manoeuvre]
kind = "straight"
[base.road]
kind = "iso"
class = "D"
"#
    );
    if rare {
        s += &format!(
            r#"
[rare]
metric = "max_abs_roll_deg"
threshold = {THRESHOLD}
samples_per_level = {replicates}
level_probability = 0.1
max_levels = 6
"#
        );
    }
    s
}

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh("rare", name)
}

fn run_in(p: &Plan, dir: &std::path::Path, threads: usize) {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| execute(p, dir, &RunOptions::default(), &Silent))
        .unwrap();
}

/// Subset simulation (N = 200 per level) and crude Monte Carlo (2500 other roads) of the
/// same cell agree: their 95 % intervals (lognormal with the estimator's CoV; Wilson)
/// overlap. Independent samples (the crude roads are replicates 1000.., not level 0), so
/// two correct 95 % intervals miss each other with probability well under 1 %.
#[test]
fn subset_and_crude_estimates_of_one_cell_agree() {
    let p = plan(&study(200, true));
    let dir = tmp("subset");
    run_in(&p, &dir, 2);
    let cells = read_parquet(&Layout::new(&dir).cells()).unwrap();
    let get = |name: &str| cells[0].f64_col(name).unwrap()[0].unwrap();
    let (ps, lo, hi, cov) = (
        get("rare_p"),
        get("rare_p_lo"),
        get("rare_p_hi"),
        get("rare_cov"),
    );
    let levels = read_parquet(&dir.join("levels.parquet")).unwrap();
    let runs: u64 = levels[0].u64_col("runs").unwrap().iter().sum();
    let rare_runs = cells[0].u64_col("rare_runs").unwrap()[0];
    assert_eq!(runs, rare_runs, "levels' runs add up to rare_runs");
    assert_eq!(
        levels[0].num_rows() as u64,
        cells[0].u64_col("rare_levels").unwrap()[0]
    );
    // The exceedance curve falls level by level and ends at rare_p.
    let curve = levels[0].f64_col("probability").unwrap();
    assert!(curve.windows(2).all(|w| w[1] < w[0]), "{curve:?}");
    assert_eq!(curve.last().copied().flatten(), Some(ps));

    let crude = plan(&study(4000, false));
    let cases = crude.resolve_cells().unwrap();
    let m = 2500;
    let roll = rollsweep_model::figures::figure("max_abs_roll_deg").unwrap();
    let hits: Vec<Option<bool>> = (1000..1000 + m)
        .into_par_iter()
        .map(|j| {
            let row = run_job(&crude, &cases, crude.job(j), None);
            let roll = row.summary.as_ref().and_then(|s| roll.value(s));
            let validity = row.summary.as_ref().map(validity_name);
            counts(Some(&row.status), validity).then(|| roll.is_some_and(|r| r > THRESHOLD))
        })
        .collect();
    let n = hits.iter().flatten().count();
    let k = hits.iter().flatten().filter(|&&h| h).count();
    let w = wilson(k, n);
    let (clo, chi) = (w.lo.unwrap(), w.hi.unwrap());
    assert!(
        k >= 10,
        "the cell must be measurable by crude Monte Carlo: {k} of {n}"
    );
    assert!(
        lo <= chi && clo <= hi,
        "subset {ps:.3e} [{lo:.3e}, {hi:.3e}] (CoV {cov:.2}) vs crude {k}/{n} [{clo:.3e}, {chi:.3e}]"
    );
    // The subset estimate's own precision at p ~ 1e-2 with N = 200: two levels, CoV of
    // order sqrt(2 x 0.9 / 20 x (1 + gamma)) ~ 0.4-0.6; more would mean a broken CoV.
    assert!(cov > 0.1 && cov < 0.8, "CoV {cov}");
}

/// Same bytes (jobs, cells, levels) on one thread and on two.
#[test]
fn a_rare_study_has_the_same_bytes_on_one_and_two_threads() {
    let p = plan(&study(50, true));
    let (a, b) = (tmp("t1"), tmp("t2"));
    run_in(&p, &a, 1);
    run_in(&p, &b, 2);
    // study.json holds the SHA-256 of every output, levels.parquet's too.
    assert_eq!(outputs(&a), outputs(&b));
    let levels = |d: &std::path::Path| std::fs::read(d.join("levels.parquet")).unwrap();
    assert_eq!(levels(&a), levels(&b));
}

/// A study without [rare] serialises as before (no `rare` key: its id is unchanged), and
/// bad [rare] values name the file, the key and the value.
#[test]
fn rare_keys_are_checked_and_absent_ones_change_no_id() {
    let plain = plan(&study(50, false));
    let json = serde_json::to_string(&plain.study).unwrap();
    assert!(!json.contains("\"rare\""), "{json}");
    let bad = [
        (
            "metric = \"max_abs_roll_deg\"",
            "metric = \"roll\"",
            "rare.metric = roll",
        ),
        (
            "level_probability = 0.1",
            "level_probability = 0.7",
            "rare.level_probability = 0.7",
        ),
        (
            "level_probability = 0.1",
            "level_probability = 0.013",
            "rare.level_probability = 0.013",
        ),
        ("max_levels = 6", "max_levels = 0", "rare.max_levels = 0"),
        (
            "samples_per_level = 50",
            "samples_per_level = 60",
            "replicates = 50",
        ),
    ];
    for (from, to, want) in bad {
        let text = study(50, true).replace(from, to);
        let e = err(&text);
        assert!(e.starts_with("bad.toml: ") && e.contains(want), "{to}: {e}");
    }
}
