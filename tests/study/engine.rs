//! The study engine: plan expansion and validation, determinism across threads, resume
//! and shards, common random numbers, and the aggregates.

use std::path::{Path, PathBuf};

use crate::common::outputs;
use rollsweep_model::figures::CELL_FIGURES;
use rollsweep_study::job::run_job;
use rollsweep_study::run::{execute, merge, run_chunks};
use rollsweep_study::stats::describe;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Layout, Plan, RunOptions, Shard, Silent, StudyError, StudyFile};

const SMALL: &str = r#"
name = "small"
seed = 42
replicates = 6
chunk_size = 4
baseline = { label = "flat", tyre = "A" }
[base]
duration_s = 4.0
dt_s = 0.002
[base.road]
kind = "iso"
class = "C"
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
[[cell]]
label = "rough"
set = { "road.class" = "D" }
[[axis]]
path = "tyre"
values = ["A", "B"]
"#;

/// Plans `text` (as `small.toml`), which must be valid.
pub(crate) fn plan(text: &str) -> Plan {
    Plan::new(
        StudyFile::from_toml(text, "small.toml").unwrap(),
        "small.toml",
        None,
    )
    .unwrap()
}

/// The error of planning and resolving `text` (as `bad.toml`); panics when accepted.
pub(crate) fn err(text: &str) -> String {
    let planned =
        StudyFile::from_toml(text, "bad.toml").and_then(|s| Plan::new(s, "bad.toml", None));
    match planned.and_then(|p| p.resolve_cells().map(|_| p)) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh("study", name)
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

fn run_in(p: &Plan, dir: &Path, threads: usize) {
    pool(threads)
        .install(|| execute(p, dir, &RunOptions::default(), &Silent))
        .unwrap();
}

#[test]
fn expansion_counts_order_and_keys() {
    let p = plan(SMALL);
    // 2 explicit cells x 2 tyres; the flat cells run once, the rough ones 6 times.
    let keys: Vec<&str> = p.cells.iter().map(|c| c.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "label=flat; tyre=A",
            "label=flat; tyre=B",
            "label=rough; tyre=A",
            "label=rough; tyre=B"
        ]
    );
    assert_eq!(
        p.cells.iter().map(|c| c.jobs).collect::<Vec<_>>(),
        [1, 1, 6, 6]
    );
    assert_eq!(p.total_jobs, 14);
    assert_eq!(p.chunks(), 4);
    assert_eq!(p.param_paths, ["road", "road.class", "tyre"]);
    assert_eq!(p.baseline, None.or(Some(0)));
    // Job numbering is cell-major.
    let j = p.job(9);
    assert_eq!((j.cell, j.replicate), (3, 1));
    // Axis values reach the scenario; the last axis varies fastest.
    let grid = plan(
        "name = \"g\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = [36.0, 54.0]\n[[axis]]\npath = \"vehicle.cg_height_m\"\nvalues = [0.5, 0.6, 0.7]\n",
    );
    assert_eq!(grid.cells.len(), 6);
    assert_eq!(grid.cells[1].scenario.case.vehicle.cg_height_m, 0.6);
    assert_eq!(grid.cells[3].scenario.case.speed_kmh, 54.0);
    assert_eq!(grid.cells[3].key, "speed_kmh=54.0; vehicle.cg_height_m=0.5");
}

/// ISO cells resolve to the rough-road integration, flat cells to plain steps, and a
/// cell can override it; a bad value is a validation error naming the key.
#[test]
fn iso_cells_take_the_rough_road_settings() {
    let p = plan(SMALL);
    let cases = p.resolve_cells().unwrap();
    for (cell, case) in p.cells.iter().zip(&cases) {
        let rough = cell.scenario.road.is_rough();
        let i = case.integration;
        assert_eq!(
            (i.peak_samples, i.road_response),
            if rough { (4, true) } else { (1, false) },
            "{}",
            cell.key
        );
    }
    let plain = plan(&SMALL.replace(
        "dt_s = 0.002",
        "dt_s = 0.002\npeak_samples = 1\nroad_response = false",
    ));
    for case in plain.resolve_cells().unwrap() {
        assert_eq!(
            (
                case.integration.peak_samples,
                case.integration.road_response
            ),
            (1, false)
        );
    }
    let e = err(&SMALL.replace("dt_s = 0.002", "dt_s = 0.002\npeak_samples = 3"));
    assert!(
        e.contains("peak_samples") && e.contains('3') && e.contains("bad.toml"),
        "{e}"
    );
}

#[test]
fn every_validation_error_names_file_key_and_value() {
    let cases: &[(&str, &[&str])] = &[
        ("name = \"x\"\nbogus = 1", &["bad.toml", "bogus"]),
        (
            "name = \"x\"\nreplicates = \"many\"",
            &["bad.toml", "replicates"],
        ),
        ("name = \"x\"\nreplicates = -3", &["bad.toml", "replicates"]),
        (
            "name = \"x\"\nreplicates = 0",
            &["bad.toml", "replicates", "0"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = []",
            &["bad.toml", "axis[0].values", "empty"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = [-54.0]",
            &["bad.toml", "speed_kmh", "-54"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"tyre\"\nvalues = [\"Z\"]",
            &["bad.toml", "tyre", "Z"],
        ),
        (
            "name = \"x\"\n[base.road]\nkind = \"iso\"\n[[axis]]\npath = \"road.class\"\nvalues = [\"Q\"]",
            &["bad.toml", "road.class", "Q"],
        ),
        (
            "name = \"x\"\n[base.road]\nkind = \"iso\"\n[[axis]]\npath = \"road.coherence\"\nvalues = [\"coh9\"]",
            &["bad.toml", "road.coherence", "coh9"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"vehicle.wheelbase\"\nvalues = [3.0]",
            &["bad.toml", "vehicle.wheelbase"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"seed\"\nvalues = [1]",
            &["bad.toml", "seed"],
        ),
        (
            "name = \"x\"\nmax_jobs = 10\nreplicates = 5\n[base.road]\nkind = \"iso\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = [40.0, 50.0, 60.0]",
            &["bad.toml", "max_jobs", "10", "15 jobs"],
        ),
        (
            "name = \"x\"\nbaseline = \"nope\"",
            &["bad.toml", "baseline", "nope"],
        ),
        (
            "name = \"x\"\n[[cell]]\nlabel = \"a\"\n[[cell]]\nlabel = \"a\"",
            &["bad.toml", "label", "duplicate"],
        ),
        ("name = \"\"", &["bad.toml", "name"]),
        // A wrong type in [base] names the key, also inside a nested table.
        (
            "name = \"x\"\n[base]\nspeed_kmh = \"fast\"",
            &["bad.toml", "speed_kmh", "fast"],
        ),
        (
            "name = \"x\"\n[base.vehicle]\ncg_height_m = \"high\"",
            &["bad.toml", "vehicle.cg_height_m", "high"],
        ),
        // [report] is checked when the study is read, not only by `rollsweep report`.
        (
            "name = \"x\"\n[report]\nplots = [\"rcf1n\", \"bogus\"]",
            &["bad.toml", "report.plots[1]", "bogus"],
        ),
        (
            "name = \"x\"\n[[report.table]]\nmetric = \"peak_bogus\"",
            &["bad.toml", "report.table[0].metric", "peak_bogus"],
        ),
        (
            "name = \"x\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = [40.0]\n[[report.sweep]]\nmetric = \"peak_rcf1n\"\nx = \"road.phase_deg\"",
            &["bad.toml", "report.sweep[0].x", "road.phase_deg"],
        ),
        // A refused base is blamed on [base], not on whichever cell failed first.
        (
            "name = \"x\"\n[base]\nspeed_kmh = -54.0\n[[axis]]\npath = \"tyre\"\nvalues = [\"A\", \"B\"]",
            &["bad.toml", "[base]", "speed_kmh", "-54"],
        ),
        // A cell with a fault of its own is named, though the base it overrides is faulty.
        (
            "name = \"x\"\n[base]\nspeed_kmh = -54.0\n[[cell]]\nlabel = \"bad step\"\nset = { speed_kmh = 40.0, dt_s = -1.0 }",
            &["bad.toml", "cell label=bad step", "dt_s"],
        ),
        // A cell that alone is refused is named.
        (
            "name = \"x\"\n[[cell]]\nlabel = \"ok\"\n[[cell]]\nlabel = \"slow\"\nset = { speed_kmh = -5.0 }",
            &["bad.toml", "cell label=slow", "speed_kmh", "-5"],
        ),
    ];
    for (text, needles) in cases {
        let e = err(text);
        for n in *needles {
            assert!(e.contains(n), "{text}\n=> {e}\n(lacks {n})");
        }
    }
    // A year-long grid (10^8 cells) is refused before anything is expanded.
    let paths = [
        "speed_kmh",
        "vehicle.a_m",
        "vehicle.b_m",
        "vehicle.cg_height_m",
        "vehicle.roll_arm_m",
        "vehicle.gravity_mps2",
        "manoeuvre.steering_ratio",
        "tyre_grip_scale",
    ];
    let values = (1..=10)
        .map(|k| format!("{k}.0"))
        .collect::<Vec<_>>()
        .join(", ");
    let huge = paths.iter().fold("name = \"x\"\n".to_string(), |t, p| {
        t + &format!("[[axis]]\npath = \"{p}\"\nvalues = [{values}]\n")
    });
    let e = err(&huge);
    assert!(
        e.contains("100000000") && e.contains("cells: a plan holds at most 1000000"),
        "{e}"
    );
}

#[test]
fn same_bytes_on_one_and_two_threads() {
    let p = plan(SMALL);
    let (a, b) = (tmp("t1"), tmp("t2"));
    run_in(&p, &a, 1);
    run_in(&p, &b, 2);
    assert_eq!(outputs(&a), outputs(&b));
}

/// Cancels once `after` jobs are reported done (the Python module's Ctrl-C).
struct CancelAfter {
    after: u64,
    done: std::sync::atomic::AtomicU64,
}

impl rollsweep_study::Progress for CancelAfter {
    fn start(&self, _: u64, _: u64) {}
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, std::sync::atomic::Ordering::SeqCst);
    }
    fn finish(&self) {}
    fn cancelled(&self) -> bool {
        self.done.load(std::sync::atomic::Ordering::SeqCst) >= self.after
    }
}

#[test]
fn a_cancelled_run_stops_keeps_whole_chunks_and_resumes_to_the_same_bytes() {
    let p = plan(SMALL);
    let clean = tmp("clean-cancel");
    run_in(&p, &clean, 1);
    let cancelled = tmp("cancelled");
    let stop = CancelAfter {
        after: 1,
        done: 0.into(),
    };
    // One thread: the first chunk is written, then no job starts.
    let e = pool(1)
        .install(|| execute(&p, &cancelled, &RunOptions::default(), &stop))
        .unwrap_err();
    assert!(matches!(e, StudyError::Interrupted { .. }), "{e}");
    assert!(e.to_string().contains("resume"), "{e}");
    let layout = Layout::new(&cancelled);
    assert!(!layout.is_finished());
    // Chunk files (each has a record `chunk-K.json` beside it).
    let written = std::fs::read_dir(layout.chunks_dir())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
        })
        .count() as u64;
    assert_eq!(written, 1, "one chunk, whole");
    let (stats, _) = execute(
        &p,
        &cancelled,
        &RunOptions {
            resume: true,
            shard: None,
        },
        &Silent,
    )
    .unwrap();
    assert_eq!(stats.chunks_reused, 1);
    assert_eq!(stats.chunks_run, p.chunks() - 1);
    assert_eq!(outputs(&clean), outputs(&cancelled));
}

#[test]
fn resume_after_a_crash_gives_the_same_bytes() {
    let p = plan(SMALL);
    let clean = tmp("clean");
    run_in(&p, &clean, 2);
    // A crash: some chunks written, one half-written temporary file, no outputs.
    let crashed = tmp("crashed");
    rollsweep_study::run::prepare(&p, &crashed, &RunOptions::default()).unwrap();
    run_chunks(
        &p,
        &p.resolve_cells().unwrap(),
        &crashed,
        &RunOptions::default(),
        &Silent,
    )
    .unwrap();
    std::fs::remove_file(Layout::new(&crashed).chunk(1)).unwrap();
    std::fs::remove_file(Layout::new(&crashed).chunk(3)).unwrap();
    std::fs::write(
        crashed.join("chunks/chunk-00000001.parquet.tmp"),
        b"PAR1 truncated",
    )
    .unwrap();
    // Without --resume the folder is refused (nothing overwritten)...
    let e = execute(&p, &crashed, &RunOptions::default(), &Silent).unwrap_err();
    assert!(
        matches!(e, StudyError::Invalid { .. }) && e.to_string().contains("--resume"),
        "{e}"
    );
    // ...with it, only the missing chunks run.
    let (stats, _) = execute(
        &p,
        &crashed,
        &RunOptions {
            resume: true,
            shard: None,
        },
        &Silent,
    )
    .unwrap();
    assert_eq!((stats.chunks_run, stats.chunks_reused), (2, 2));
    assert_eq!(outputs(&clean), outputs(&crashed));
    // A folder of another study is refused.
    let other = plan(&SMALL.replace("seed = 42", "seed = 43"));
    let e = execute(
        &other,
        &crashed,
        &RunOptions {
            resume: true,
            shard: None,
        },
        &Silent,
    )
    .unwrap_err();
    assert!(e.to_string().contains("another study"), "{e}");
}

#[test]
fn three_shards_merge_to_the_same_bytes_and_bad_merges_are_refused() {
    let p = plan(SMALL);
    let whole = tmp("whole");
    run_in(&p, &whole, 2);
    let shards: Vec<PathBuf> = (0..3)
        .map(|k| {
            let d = tmp(&format!("shard{k}"));
            let opt = RunOptions {
                resume: false,
                shard: Some(Shard { index: k, count: 3 }),
            };
            execute(&p, &d, &opt, &Silent).unwrap();
            d
        })
        .collect();
    let merged = tmp("merged");
    merge(&shards, &merged).unwrap();
    assert_eq!(outputs(&whole), outputs(&merged));
    // Missing, duplicate and foreign shards.
    let e = merge(&shards[..2], &tmp("m1")).unwrap_err();
    assert!(
        matches!(e, StudyError::Invalid { .. }) && e.to_string().contains("missing"),
        "{e}"
    );
    let e = merge(
        &[
            shards[0].clone(),
            shards[1].clone(),
            shards[2].clone(),
            shards[1].clone(),
        ],
        &tmp("m2"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("duplicate"), "{e}");
    let other = plan(&SMALL.replace("seed = 42", "seed = 7"));
    let foreign = tmp("foreign");
    execute(
        &other,
        &foreign,
        &RunOptions {
            resume: false,
            shard: Some(Shard { index: 2, count: 3 }),
        },
        &Silent,
    )
    .unwrap();
    let e = merge(&[shards[0].clone(), shards[1].clone(), foreign], &tmp("m3")).unwrap_err();
    assert!(e.to_string().contains("belongs to study"), "{e}");
    assert!(
        Shard::parse("3/3").is_err() && Shard::parse("x").is_err() && Shard::parse("1/0").is_err()
    );
}

#[test]
fn replicate_r_sees_the_same_road_in_every_cell() {
    // Two cells that differ in tyre share replicate r's road; replicates differ.
    let p = plan(SMALL);
    let cases = p.resolve_cells().unwrap();
    let dir = tmp("crn");
    std::fs::create_dir_all(&dir).unwrap();
    let trace = |cell: usize, r: u64| {
        let job = p.job(p.cells[cell].first_job + r);
        run_job(&p, &cases, job, Some(&dir));
        let b = &read_parquet(&dir.join(rollsweep_study::Layout::trace_name(cell, r))).unwrap()[0];
        (
            b.f64_col("zg1_m").unwrap(),
            b.f64_col("zg4_m").unwrap(),
            b.f64_col("phi_rad").unwrap(),
        )
    };
    let (a0, b0) = (trace(2, 0), trace(3, 0));
    assert_eq!(
        (&a0.0, &a0.1),
        (&b0.0, &b0.1),
        "same road in both tyre cells"
    );
    assert_ne!(a0.2, b0.2, "different tyres respond differently");
    let a1 = trace(2, 1);
    assert_ne!(a0.0, a1.0, "replicates see different roads");
    // Adding a value to an axis changes no existing job.
    let wider = plan(&SMALL.replace(
        "values = [\"A\", \"B\"]",
        "values = [\"A\", \"A-table2\", \"B\"]",
    ));
    let (old, new) = (
        p.job(p.cells[3].first_job + 4),
        wider.job(wider.cells[5].first_job + 4),
    );
    assert_eq!(old.seed, new.seed);
}

#[test]
fn cell_aggregates_equal_statistics_recomputed_from_jobs() {
    let p = plan(SMALL);
    let dir = tmp("agg");
    run_in(&p, &dir, 2);
    let jobs = &read_parquet(&dir.join("jobs.parquet")).unwrap();
    let cells = &read_parquet(&dir.join("cells.parquet")).unwrap()[0];
    assert_eq!(jobs.iter().map(|b| b.num_rows()).sum::<usize>(), 14);
    assert_eq!(cells.num_rows(), 4);
    let mut by_cell: Vec<Vec<(u64, Vec<f64>)>> = vec![Vec::new(); 4];
    for b in jobs {
        let (c, r) = (b.u64_col("cell").unwrap(), b.u64_col("replicate").unwrap());
        let cols: Vec<_> = CELL_FIGURES.iter().map(|m| b.f64_col(m).unwrap()).collect();
        for i in 0..b.num_rows() {
            by_cell[c[i] as usize].push((r[i], cols.iter().map(|col| col[i].unwrap()).collect()));
        }
    }
    for (m, name) in CELL_FIGURES.iter().enumerate() {
        let mean = cells.f64_col(&format!("{name}_mean")).unwrap();
        let p95 = cells.f64_col(&format!("{name}_p95")).unwrap();
        let lo = cells.f64_col(&format!("{name}_ci95_lo")).unwrap();
        let rel = cells.f64_col(&format!("{name}_rel_change_pct")).unwrap();
        for c in 0..4 {
            let v: Vec<f64> = by_cell[c].iter().map(|x| x.1[m]).collect();
            let n = v.len() as f64;
            let want = v.iter().sum::<f64>() / n;
            assert!(
                (mean[c].unwrap() - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{name} cell {c}"
            );
            let mut s = v.clone();
            s.sort_by(f64::total_cmp);
            let h = (n - 1.0) * 0.95;
            let q = s[h.floor() as usize]
                + (h - h.floor())
                    * (s[(h.floor() as usize + 1).min(s.len() - 1)] - s[h.floor() as usize]);
            assert!((p95[c].unwrap() - q).abs() <= 1e-12 * q.abs().max(1.0));
            if v.len() > 1 {
                let sd = (v.iter().map(|x| (x - want).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                // t(0.975, 5) = 2.570582
                assert!(
                    (lo[c].unwrap() - (want - 2.570582 * sd / n.sqrt())).abs()
                        < 1e-9 * want.abs().max(1.0)
                );
            } else {
                assert!(lo[c].is_none(), "no interval from one value");
            }
            // Paired against the flat baseline of tyre A (cell 0): mean of x_r / x_b - 1.
            let base = by_cell[0][0].1[m];
            if base != 0.0 {
                let d: Vec<f64> = v.iter().map(|x| 100.0 * (x / base - 1.0)).collect();
                let want_rel = describe(&d).mean.unwrap();
                assert!(
                    (rel[c].unwrap() - want_rel).abs() < 1e-9 * want_rel.abs().max(1.0),
                    "{name} cell {c}"
                );
            }
        }
    }
    let n_ok = cells.u64_col("n_ok").unwrap();
    assert_eq!(n_ok, [1, 1, 6, 6]);
}

#[test]
fn a_diverging_cell_does_not_stop_the_study() {
    let text = SMALL
        .replace("baseline = { label = \"flat\", tyre = \"A\" }\n", "")
        .replace(
            "[[axis]]\npath = \"tyre\"\nvalues = [\"A\", \"B\"]",
            "[[axis]]\npath = \"vehicle.suspension_stiffness_n_per_m\"\nvalues = [20000.0, 300.0]",
        )
        // A 300 N/m spring is outside the model's range: asked for on purpose.
        .replace("[base]\n", "[base]\nallow_out_of_range = true\n");
    let p = plan(&text);
    let dir = tmp("diverge");
    let (_, manifest) = pool(2)
        .install(|| execute(&p, &dir, &RunOptions::default(), &Silent))
        .unwrap();
    let m = manifest.unwrap();
    // The soft-suspension cells (1 and 3) roll past the model's range in every job.
    assert_eq!(m.jobs_not_ok, 7);
    let jobs = read_parquet(&dir.join("jobs.parquet")).unwrap();
    let status: Vec<String> = jobs
        .iter()
        .flat_map(|b| b.str_col("status").unwrap())
        .flatten()
        .collect();
    assert_eq!(status.iter().filter(|s| *s == "diverged").count(), 7);
    assert_eq!(status.iter().filter(|s| *s == "ok").count(), 7);
    let reasons: Vec<Option<String>> = jobs
        .iter()
        .flat_map(|b| b.str_col("reason").unwrap())
        .collect();
    assert!(reasons.iter().flatten().all(|r| r.contains("roll angle")));
}

/// Jobs in SIMD lanes change no byte: a study whose cells take each of the three lane
/// kernels (ISO roads on plain RK4, the Adams default, RK4 on the quarter-step grid)
/// and a flat cell, with chunks that cut the cells' batches, gives the same
/// jobs.parquet, cells.parquet and study.json with lanes on and off, at 1 and 2 threads.
#[test]
fn lanes_on_and_off_give_the_same_bytes_at_any_thread_count() {
    use rollsweep_study::job::set_lanes;
    const LANES: &str = r#"
name = "lanes"
seed = 11
replicates = 21
chunk_size = 10
[base]
duration_s = 3.0
stop_at_two_wheel_lift = true
[base.road]
kind = "iso"
class = "D"
[[cell]]
label = "iso-plain"
set = { scheme = "rk4", peak_samples = 1, road_response = false, dt_s = 0.005 }
[[cell]]
label = "iso-adams"
[[cell]]
label = "iso-quarter"
set = { scheme = "rk4" }
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
"#;
    let p = plan(LANES);
    let cases = p.resolve_cells().unwrap();
    use rollsweep_model::simulate::{SteppingLoop, stepping_loop};
    let loops: Vec<_> = cases
        .iter()
        .map(|c| stepping_loop(&c.integration))
        .collect();
    assert_eq!(
        loops[..3],
        [
            SteppingLoop::Rk4Plain,
            SteppingLoop::Adams4,
            SteppingLoop::Rk4Quarter
        ],
        "the cells cover the lane kernels"
    );
    let mut all = Vec::new();
    for (lanes, threads) in [(true, 1), (true, 2), (false, 1), (false, 2)] {
        set_lanes(lanes);
        let d = tmp(&format!("lanes-{lanes}-{threads}"));
        run_in(&p, &d, threads);
        // The manifest names the seed -> road mapping its roads came from.
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("study.json")).unwrap()).unwrap();
        assert_eq!(
            manifest["road_generator_version"],
            rollsweep_road::ROAD_GENERATOR_VERSION
        );
        all.push(((lanes, threads), outputs(&d)));
    }
    set_lanes(true);
    for (what, o) in &all[1..] {
        assert!(o == &all[0].1, "{what:?} differs from lanes on at 1 thread");
    }
}
