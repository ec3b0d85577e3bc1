//! Monte Carlo risk studies (`[risk]`): the interval code against published values, a
//! cell whose outcome is known exactly, studies without `[risk]` keep their bytes, and
//! adaptive replicates stop where the rule says, the same at 1 and 2 threads and across
//! an interrupted run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::common::outputs;
use arrow_array::RecordBatch;
use rollsweep_study::risk::{Stop, boundaries, stopping_point};
use rollsweep_study::run::execute;
use rollsweep_study::stats::wilson;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Plan, Progress, RunOptions, Silent, StudyFile};

/// z of the two-sided 95 % interval.
const Z: f64 = 1.959963984540054;

fn plan(text: &str) -> Plan {
    Plan::new(
        StudyFile::from_toml(text, "mc.toml").unwrap(),
        "mc.toml",
        None,
    )
    .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh("mc", name)
}

fn run(p: &Plan, dir: &Path, threads: usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| execute(p, dir, &RunOptions::default(), &Silent))
        .unwrap();
}

fn read(path: &Path) -> Vec<RecordBatch> {
    read_parquet(path).unwrap()
}

fn f64s(b: &[RecordBatch], c: &str) -> Vec<Option<f64>> {
    b.iter().flat_map(|x| x.f64_col(c).unwrap()).collect()
}

fn u64s(b: &[RecordBatch], c: &str) -> Vec<u64> {
    b.iter().flat_map(|x| x.u64_col(c).unwrap()).collect()
}

fn strs(b: &[RecordBatch], c: &str) -> Vec<Option<String>> {
    b.iter().flat_map(|x| x.str_col(c).unwrap()).collect()
}

fn bools(b: &[RecordBatch], c: &str) -> Vec<Option<bool>> {
    b.iter().flat_map(|x| x.bool_col(c).unwrap()).collect()
}

fn columns(b: &[RecordBatch]) -> Vec<String> {
    b[0].schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect()
}

#[test]
fn wilson_against_published_values_and_the_ends() {
    // Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no correction).
    for (k, n, lo, hi) in [
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ] {
        let w = wilson(k, n);
        assert!(
            (w.lo.unwrap() - lo).abs() < 6e-5 && (w.hi.unwrap() - hi).abs() < 6e-5,
            "{k}/{n}: {w:?}"
        );
    }
    // The ends are exact: 0 of n gives [0, z^2 / (n + z^2)], n of n [n / (n + z^2), 1].
    for n in [1usize, 2, 7, 50, 500, 5000] {
        let nf = n as f64;
        let zero = wilson(0, n);
        assert_eq!((zero.p, zero.lo), (Some(0.0), Some(0.0)));
        assert!(
            (zero.hi.unwrap() - Z * Z / (nf + Z * Z)).abs() < 1e-14,
            "0 of {n}"
        );
        let all = wilson(n, n);
        assert_eq!((all.p, all.hi), (Some(1.0), Some(1.0)));
        assert!(
            (all.lo.unwrap() - nf / (nf + Z * Z)).abs() < 1e-14,
            "{n} of {n}"
        );
    }
    assert_eq!(wilson(0, 0).lo, None);
}

const NO_ROAD: &str = r#"
name = "certain"
seed = 7
replicates = 12
[base]
duration_s = 3.0
tyre = "A"
speed_kmh = 54.0
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
class = "A"
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
[[cell]]
label = "class A"
set = { "road.class" = "A" }
"#;

#[test]
fn a_certain_outcome_has_probability_0_or_1_and_the_exact_wilson_interval() {
    // The flat cell is deterministic: find its peak, then put thresholds just below and
    // just above it. On the ISO cell, thresholds no peak can miss (-1) or reach (100).
    let dir0 = tmp("certain-probe");
    run(&plan(NO_ROAD), &dir0, 2);
    let peak = f64s(&read(&dir0.join("cells.parquet")), "peak_rcf1n_mean")[0].unwrap();
    let text = format!(
        "{NO_ROAD}\n[risk]\nthresholds = [-1.0, {}, {}, 100.0]\n",
        peak - 0.01,
        peak + 0.01
    );
    let dir = tmp("certain");
    let p = plan(&text);
    run(&p, &dir, 2);
    let cells = read(&dir.join("cells.parquet"));
    let col = |t: f64, s: &str| {
        f64s(
            &cells,
            &format!(
                "{}{s}",
                rollsweep_study::spec::risk::probability_column("peak_rcf1n", t)
            ),
        )
    };
    let n_iso = 12.0;
    let z2 = Z * Z;
    // Flat cell, n = 1: above its peak never, below always.
    assert_eq!(col(peak + 0.01, "")[0], Some(0.0));
    assert_eq!(col(peak + 0.01, "_ci95_lo")[0], Some(0.0));
    assert!((col(peak + 0.01, "_ci95_hi")[0].unwrap() - z2 / (1.0 + z2)).abs() < 1e-14);
    assert_eq!(col(peak - 0.01, "")[0], Some(1.0));
    assert!((col(peak - 0.01, "_ci95_lo")[0].unwrap() - 1.0 / (1.0 + z2)).abs() < 1e-14);
    // ISO cell, n = 12.
    assert_eq!(
        (col(100.0, "")[1], col(100.0, "_ci95_lo")[1]),
        (Some(0.0), Some(0.0))
    );
    assert!((col(100.0, "_ci95_hi")[1].unwrap() - z2 / (n_iso + z2)).abs() < 1e-14);
    assert_eq!(
        (col(-1.0, "")[1], col(-1.0, "_ci95_hi")[1]),
        (Some(1.0), Some(1.0))
    );
    assert!((col(-1.0, "_ci95_lo")[1].unwrap() - n_iso / (n_iso + z2)).abs() < 1e-14);
    assert_eq!(u64s(&cells, "n_peak_rcf1n_gt_100"), [0, 0]);
    assert_eq!(u64s(&cells, "n_peak_rcf1n_gt_m1"), [1, 12]);
    // The tail quantiles bracket the median.
    let (p01, p50, p99) = (
        f64s(&cells, "peak_rcf1n_p01")[1].unwrap(),
        f64s(&cells, "peak_rcf1n_p50")[1].unwrap(),
        f64s(&cells, "peak_rcf1n_p99")[1].unwrap(),
    );
    assert!(p01 <= p50 && p50 <= p99);

    // Without [risk] nothing changes: same jobs, and cells.parquet is the risk one
    // without its appended columns.
    let before = columns(&read(&dir0.join("cells.parquet")));
    let after = columns(&cells);
    assert_eq!(after[..before.len()], before[..]);
    assert!(
        after[before.len()..]
            .iter()
            .all(|c| c.contains("_p01") || c.contains("_p99") || c.contains("_gt_"))
    );
    assert_eq!(
        std::fs::read(dir0.join("jobs.parquet")).unwrap(),
        std::fs::read(dir.join("jobs.parquet")).unwrap()
    );
    assert!(!plan(NO_ROAD).study_id.is_empty() && plan(NO_ROAD).study_id != p.study_id);
    // The report has its risk section.
    let md = rollsweep_analysis::report::write_report(&dir).unwrap();
    assert!(
        md.contains("### Rollover risk") && md.contains("Where the risk starts"),
        "{md}"
    );
}

/// Two rough cells and a flat one; `{T}` is the threshold of the target.
const ADAPTIVE: &str = r#"
name = "adaptive"
seed = 11
replicates = REPS
chunk_size = 7
[base]
duration_s = 3.0
tyre = "A"
speed_kmh = 60.0
# Wheels leave the road on class D: with the linear spring most runs would leave
# the model's range (contact tension) and not count.
contact = "unilateral"
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
coherence = "coh1"
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
[[cell]]
label = "smooth"
set = { "road.class" = "A" }
[[cell]]
label = "rough"
set = { "road.class" = "C" }
[risk]
thresholds = [T]
"#;

const MAX: u64 = 60;

/// Independent recomputation of the rule: the first boundary 10, 15, ..., 60 at which
/// the Wilson half-width of the events seen is below 0.1.
const ROUGH: &str = r#"
name = "outside"
seed = 5
replicates = 12
[base]
duration_s = 3.0
tyre = "A"
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
[[axis]]
path = "road.class"
values = ["A", "E"]
[[axis]]
path = "speed_kmh"
values = [54.0, 72.0]
[risk]
thresholds = [0.9]
"#;

#[test]
fn jobs_outside_the_models_range_are_counted_apart_and_marked() {
    let dir = tmp("outside");
    run(&plan(ROUGH), &dir, 2);
    let jobs = read(&dir.join("jobs.parquet"));
    let (cell, status, validity, t_invalid, lift) = (
        u64s(&jobs, "cell"),
        strs(&jobs, "status"),
        strs(&jobs, "validity"),
        f64s(&jobs, "t_invalid_s"),
        bools(&jobs, "two_wheel_lift"),
    );
    let known = ["ok", "contact_tension", "small_angle_roll", "vertical_load"];
    for i in 0..cell.len() {
        let v = validity[i].as_deref().unwrap();
        assert!(known.contains(&v), "{v}");
        assert_eq!(t_invalid[i].is_some(), v != "ok", "job {i}");
    }
    let cells = read(&dir.join("cells.parquet"));
    let (n_jobs, n_valid, n_invalid, n_div, n_failed, n_lift) = (
        u64s(&cells, "n_jobs"),
        u64s(&cells, "n_valid"),
        u64s(&cells, "n_invalid"),
        u64s(&cells, "n_diverged"),
        u64s(&cells, "n_failed"),
        u64s(&cells, "n_two_wheel_lift"),
    );
    let (marked, p_lift) = (
        bools(&cells, "outside_range"),
        f64s(&cells, "p_two_wheel_lift"),
    );
    for c in 0..n_jobs.len() {
        let mine: Vec<usize> = (0..cell.len()).filter(|&i| cell[i] == c as u64).collect();
        let ran = |i: &&usize| status[**i].as_deref() == Some("ok");
        let valid: Vec<usize> = mine
            .iter()
            .filter(ran)
            .filter(|&&i| validity[i].as_deref() == Some("ok"))
            .copied()
            .collect();
        assert_eq!(n_valid[c], valid.len() as u64, "cell {c}");
        assert_eq!(
            n_valid[c] + n_invalid[c] + n_div[c] + n_failed[c],
            n_jobs[c]
        );
        let lifted = valid.iter().filter(|&&i| lift[i] == Some(true)).count() as u64;
        assert_eq!(n_lift[c], lifted);
        let want = (!valid.is_empty()).then(|| lifted as f64 / valid.len() as f64);
        assert_eq!(p_lift[c], want, "cell {c}");
        let outside = (n_invalid[c] + n_div[c]) as f64 / (n_jobs[c] - n_failed[c]) as f64;
        assert_eq!(marked[c], Some(outside > 0.05), "cell {c}: {outside}");
    }
    // Class E at 54 and 72 km/h: wheel hop on most realisations, the linear spring
    // pulling them back. Class A: none.
    assert_eq!(marked, [Some(false), Some(false), Some(true), Some(true)]);

    let md = rollsweep_analysis::report::write_report(&dir).unwrap();
    assert!(md.contains("Outside the model's range (†)"), "{md}");
    assert!(
        md.contains("road.class=E") && md.contains("contact_tension"),
        "{md}"
    );
    assert!(
        md.contains("| E †"),
        "the risk tables mark the class E rows: {md}"
    );
    let heat: Vec<String> = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("-heat-"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    assert!(!heat.is_empty());
    for svg in &heat {
        // One hatched cell per marked cell (two: class E at both speeds).
        assert_eq!(svg.matches("class=\"hatched\"").count(), 2);
    }
}

/// The stopping rule written out: batches of 5 after the first 10, the Wilson interval
/// over the jobs that count (`None`: outside the model's range), `rule(lo, hi, k, n)`
/// says when to stop and why.
fn expected_stop(
    events: &[Option<bool>],
    rule: impl Fn(f64, f64, usize, usize) -> Option<Stop>,
) -> (u64, Stop) {
    let mut n = 10;
    loop {
        let seen: Vec<bool> = events[..n].iter().flatten().copied().collect();
        let k = seen.iter().filter(|e| **e).count();
        let w = wilson(k, seen.len());
        if let (Some(lo), Some(hi)) = (w.lo, w.hi)
            && let Some(stop) = rule(lo, hi, k, seen.len())
        {
            return (n as u64, stop);
        }
        if n as u64 == MAX {
            return (MAX, Stop::Budget);
        }
        n += 5;
    }
}

fn narrow(lo: f64, hi: f64, _: usize, _: usize) -> Option<Stop> {
    ((hi - lo) / 2.0 < 0.1).then_some(Stop::Precise)
}

/// Fails the run once `limit` jobs are done (a crash half way).
struct Bomb {
    done: AtomicU64,
    limit: u64,
}

impl Progress for Bomb {
    fn start(&self, _: u64, _: u64) {}
    fn advance(&self, n: u64) {
        if self.done.fetch_add(n, Ordering::SeqCst) + n >= self.limit {
            panic!("simulated crash");
        }
    }
    fn finish(&self) {}
}

#[test]
fn adaptive_replicates_stop_at_the_first_narrow_batch_and_are_deterministic() {
    // Reference: every replicate of every cell (common random numbers: the adaptive
    // run's jobs are the first n of these).
    let reference = ADAPTIVE.replace("REPS", &MAX.to_string());
    let dir_ref = tmp("adaptive-ref");
    run(&plan(&reference.replace("[T]", "[0.5]")), &dir_ref, 2);
    let jobs_ref = read(&dir_ref.join("jobs.parquet"));
    let (cell_ref, peak_ref) = (u64s(&jobs_ref, "cell"), f64s(&jobs_ref, "peak_rcf1n"));
    let valid_ref: Vec<bool> = strs(&jobs_ref, "validity")
        .iter()
        .map(|v| v.as_deref() == Some("ok"))
        .collect();
    // Threshold: the median peak of the rough cell, so its probability is near 1/2 and
    // needs far more than 60 realisations, while the smooth cell's is near 0 or 1.
    let mut rough: Vec<f64> = (0..cell_ref.len())
        .filter(|&i| cell_ref[i] == 2 && valid_ref[i])
        .map(|i| peak_ref[i].unwrap())
        .collect();
    rough.sort_by(f64::total_cmp);
    assert!(
        rough.len() >= 50,
        "most rough jobs stay in range: {}",
        rough.len()
    );
    let t = 0.5 * (rough[rough.len() / 2 - 1] + rough[rough.len() / 2]);
    let text = format!(
        "{}adaptive = {{ target = \"peak_rcf1n_gt_{t}\", half_width = 0.1, batch = 5, max_replicates = {MAX} }}\n",
        ADAPTIVE
            .replace("REPS", "10")
            .replace("[T]", &format!("[{t}]"))
    );
    let p = plan(&text);
    assert_eq!(p.total_jobs, 1 + 2 * MAX, "planned at the budget");
    let a = p.adaptive().unwrap().clone();
    assert_eq!(
        boundaries(10, &a),
        [10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60]
    );

    let one = tmp("adaptive-1");
    run(&p, &one, 1);
    let cells = read(&one.join("cells.parquet"));
    let (used, hit) = (u64s(&cells, "n_replicates"), bools(&cells, "hit_budget"));
    let jobs = read(&one.join("jobs.parquet"));
    let (cell_a, rep_a, peak_a) = (
        u64s(&jobs, "cell"),
        u64s(&jobs, "replicate"),
        f64s(&jobs, "peak_rcf1n"),
    );
    assert_eq!(used[0], 1, "the flat cell runs once");
    assert_eq!(hit[0], Some(false));
    let events_of = |c: u64| -> Vec<Option<bool>> {
        (0..cell_ref.len())
            .filter(|&i| cell_ref[i] == c)
            .map(|i| valid_ref[i].then(|| peak_ref[i].unwrap() > t))
            .collect()
    };
    for c in 1..3u64 {
        let events = events_of(c);
        let want = expected_stop(&events, narrow);
        assert_eq!(
            (used[c as usize], hit[c as usize]),
            (want.0, Some(want.1 == Stop::Budget)),
            "cell {c}"
        );
        assert_eq!(
            stopping_point(&events, 10, &a),
            want,
            "the library's rule, cell {c}"
        );
        // The adaptive run's jobs are the reference's first `used` jobs, bit for bit.
        let mine: Vec<(u64, Option<f64>)> = (0..cell_a.len())
            .filter(|&i| cell_a[i] == c)
            .map(|i| (rep_a[i], peak_a[i]))
            .collect();
        let theirs: Vec<(u64, Option<f64>)> = (0..cell_ref.len())
            .filter(|&i| cell_ref[i] == c)
            .map(|i| (i as u64 - (1 + (c - 1) * MAX), peak_ref[i]))
            .take(want.0 as usize)
            .collect();
        assert_eq!(mine, theirs, "cell {c}");
    }
    assert!(used[1] < MAX, "the smooth cell stops early: {used:?}");
    assert_eq!(
        hit[2],
        Some(true),
        "the rough cell (p ~ 1/2) hits the budget: {used:?}"
    );
    let hw = f64s(&cells, "target_half_width");
    assert!(hw[1].unwrap() < 0.1 && hw[2].unwrap() >= 0.1, "{hw:?}");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("study.json")).unwrap()).unwrap();
    assert_eq!(manifest["jobs"].as_u64(), Some(used.iter().sum::<u64>()));

    // Same bytes at 2 threads, and after a crash half way and --resume.
    let two = tmp("adaptive-2");
    run(&p, &two, 2);
    assert_eq!(outputs(&one), outputs(&two));
    let crashed = tmp("adaptive-crash");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let bomb = Bomb {
        done: AtomicU64::new(0),
        limit: 40,
    };
    let crash = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pool.install(|| execute(&p, &crashed, &RunOptions::default(), &bomb))
    }));
    assert!(crash.is_err(), "the bomb went off");
    assert!(!crashed.join("study.json").exists());
    let resume = RunOptions {
        resume: true,
        shard: None,
    };
    pool.install(|| execute(&p, &crashed, &resume, &Silent))
        .unwrap();
    assert_eq!(outputs(&one), outputs(&crashed));

    // Shards are refused; the report lists the cell that hit the budget.
    let shard = RunOptions {
        resume: false,
        shard: Some(rollsweep_study::Shard { index: 0, count: 2 }),
    };
    let e = execute(&p, &tmp("adaptive-shard"), &shard, &Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--shard") && e.contains("adaptive"), "{e}");
    let md = rollsweep_analysis::report::write_report(&one).unwrap();
    assert!(
        md.contains("1 cell(s) hit the budget") && md.contains("label=rough"),
        "{md}"
    );

    // The two other rules on the same outcomes, against the rule written out: a
    // decision at 30 % (the smooth cell is settled below it, the rough one, near 1/2,
    // above), and 30 % relative precision.
    let rule = |r: &str| {
        let text = format!(
            "{}adaptive = {{ target = \"peak_rcf1n_gt_{t}\", {r}, batch = 5, max_replicates = {MAX} }}\n",
            ADAPTIVE
                .replace("REPS", "10")
                .replace("[T]", &format!("[{t}]"))
        );
        plan(&text).adaptive().unwrap().clone()
    };
    let decide = rule("decide_below = 0.3");
    let relative = rule("relative_half_width = 0.3");
    for c in 1..3u64 {
        let events = events_of(c);
        let below = expected_stop(&events, |lo, hi, _, _| {
            if hi < 0.3 {
                Some(Stop::Below)
            } else if lo > 0.3 {
                Some(Stop::Above)
            } else {
                None
            }
        });
        assert_eq!(stopping_point(&events, 10, &decide), below, "cell {c}");
        let rel = expected_stop(&events, |lo, hi, k, n| {
            (k > 0 && (hi - lo) / 2.0 < 0.3 * k as f64 / n as f64).then_some(Stop::Precise)
        });
        assert_eq!(stopping_point(&events, 10, &relative), rel, "cell {c}");
    }
    assert_eq!(
        stopping_point(&events_of(2), 10, &decide).1,
        Stop::Above,
        "p ~ 1/2 is settled above 30 %"
    );
}

/// A `[rare]` study's report has the rare-event section: a row per stochastic cell with
/// the estimate of cells.parquet, nothing for the deterministic one, and the exceedance
/// curve's SVG, whose points are levels.parquet's.
#[test]
fn report_of_a_rare_study_shows_each_cell_and_the_exceedance_curve() {
    let text = r#"
name = "rare-report"
seed = 3
replicates = 40
[base]
duration_s = 1.5
speed_kmh = 72.0
[base.manoeuvre]
kind = "straight"
[base.road]
kind = "iso"
class = "D"
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
[[cell]]
label = "rough"
[rare]
metric = "max_abs_roll_deg"
threshold = 1.5
samples_per_level = 40
level_probability = 0.1
max_levels = 4
"#;
    let dir = tmp("rare-report");
    run(&plan(text), &dir, 2);
    let md = rollsweep_analysis::report::write_report(&dir).unwrap();
    let section = md
        .split("### Rare events: P(max_abs_roll_deg > 1.5)")
        .nth(1)
        .expect("rare section");
    let cells = read(&dir.join("cells.parquet"));
    let p = f64s(&cells, "rare_p");
    assert_eq!(p[0], None, "the flat cell is deterministic");
    let rough = format!("| `label=rough` | {:.3e} |", p[1].unwrap());
    assert!(section.contains(&rough), "{rough} not in\n{section}");
    assert!(!section.contains("`label=flat`"), "{section}");
    let svg = std::fs::read_to_string(dir.join("plots/rare-report-rare-exceedance.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("label=rough"), "{svg}");
    let levels = read(&dir.join("levels.parquet"));
    assert_eq!(
        u64s(&levels, "level").len() as u64,
        u64s(&cells, "rare_levels")[1]
    );
}
