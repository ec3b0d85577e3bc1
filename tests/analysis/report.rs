//! The paper studies in small: each runs, reports and plots; the report's numbers are
//! the statistics of jobs.parquet; the no-road rows equal a single simulation.

use std::path::{Path, PathBuf};

use rollsweep_analysis::Finished;
use rollsweep_analysis::report::{table_rows, write_report};
use rollsweep_study::run::execute;
use rollsweep_study::spec::report::TableKind;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Plan, RunOptions, Scenario, Silent, StudyFile};

const STUDIES: [&str; 5] = ["table6", "table7", "table8", "tyres", "periodic"];

fn study_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../studies/paper/{name}.toml"))
}

/// Runs a paper study with `replicates` realisations (and, to keep CI quick, a coarser
/// periodic sweep) into a fresh folder.
pub(crate) fn run_small(name: &str, replicates: u64) -> PathBuf {
    let mut study = StudyFile::read(&study_path(name)).unwrap();
    if name == "periodic" {
        for a in &mut study.axes {
            a.values.truncate(3);
        }
    }
    let plan = Plan::new(study, name, Some(replicates)).unwrap();
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = crate::common::fresh("report", &format!("{name}-{k}"));
    execute(&plan, &dir, &RunOptions::default(), &Silent).unwrap();
    dir
}

#[test]
fn every_paper_study_reports_with_well_formed_plots() {
    for name in STUDIES {
        let dir = run_small(name, 6);
        let md = write_report(&dir).unwrap();
        assert!(md.len() > 500 && md.contains("## "), "{name}: {md}");
        let svgs: Vec<PathBuf> = std::fs::read_dir(dir.join("plots"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert!(!svgs.is_empty(), "{name}: no plots");
        for svg in &svgs {
            let text = std::fs::read_to_string(svg).unwrap();
            let doc = roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
            assert_eq!(doc.root_element().tag_name().name(), "svg");
            let drawn = doc
                .descendants()
                .filter(|n| matches!(n.tag_name().name(), "polyline" | "rect" | "polygon"))
                .count();
            assert!(drawn > 2, "{}: nothing drawn", svg.display());
            assert!(
                md.contains(&svg.file_name().unwrap().to_string_lossy().to_string()),
                "{name}: plot not linked"
            );
        }
    }
}

#[test]
fn report_numbers_are_the_statistics_of_jobs_parquet() {
    // 1201 jobs: more than one 1024-row reader batch, so columns must line up across batches.
    let dir = run_small("table6", 300);
    let f = Finished::load(&dir).unwrap();
    let jobs = read_parquet(&dir.join("jobs.parquet")).unwrap();
    let mut by_label: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for b in &jobs {
        let (labels, status, peak) = (
            b.str_col("label").unwrap(),
            b.str_col("status").unwrap(),
            b.f64_col("peak_rcf1n").unwrap(),
        );
        for i in 0..b.num_rows() {
            if status[i].as_deref() == Some("ok") {
                by_label
                    .entry(labels[i].clone().unwrap())
                    .or_default()
                    .push(peak[i].unwrap());
            }
        }
    }
    let t = &f.spec.table[0];
    assert_eq!(t.kind, TableKind::Value);
    let baseline = by_label["without road"][0];
    for row in table_rows(&f, t) {
        let mut v = by_label[&row.row].clone();
        v.sort_by(f64::total_cmp);
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        assert!(
            (row.stats.mean.unwrap() - mean).abs() < 1e-12,
            "{}",
            row.row
        );
        let q = |p: f64| {
            let h = (n - 1.0) * p;
            let k = h.floor() as usize;
            v[k] + (h - k as f64) * (v[(k + 1).min(v.len() - 1)] - v[k])
        };
        assert!(
            (row.stats.p05.unwrap() - q(0.05)).abs() < 1e-12
                && (row.stats.p95.unwrap() - q(0.95)).abs() < 1e-12
        );
        if let (Some(paper), Some(pct)) = (row.paper, row.paper_percentile) {
            let below = v.iter().filter(|x| **x < paper).count() as f64;
            assert!(
                (pct - 100.0 * below / n).abs() < 1e-9,
                "{}: ties aside, the share below",
                row.row
            );
        }
        let rel: f64 = v.iter().map(|x| 100.0 * (x / baseline - 1.0)).sum::<f64>() / n;
        assert!(
            (row.rel_change.unwrap().mean.unwrap() - rel).abs() < 1e-9,
            "{}",
            row.row
        );
        assert!(!row.verdict.is_empty());
    }
}

#[test]
fn no_road_rows_are_deterministic_and_equal_simulate() {
    let dir = run_small("table6", 4);
    let f = Finished::load(&dir).unwrap();
    let rows = table_rows(&f, &f.spec.table[0]);
    let flat = rows.iter().find(|r| r.row == "without road").unwrap();
    let mut scenario = StudyFile::read(&study_path("table6")).unwrap().base;
    scenario.road = Scenario::default().road;
    let single = scenario.resolve().unwrap().run(&mut ()).summary.peak_rcf1n;
    assert_eq!(
        flat.deterministic,
        Some(single),
        "bit-identical to one simulate run"
    );
    assert_eq!(flat.stats.n, 1);
    assert!(flat.verdict.starts_with("matches"), "{}", flat.verdict);
    // The same again from a second folder: deterministic across runs.
    let again = table_rows(
        &Finished::load(&run_small("table6", 4)).unwrap(),
        &f.spec.table[0],
    );
    assert_eq!(again[0].deterministic, flat.deterministic);
}

/// Runs a study given as text into a fresh folder and writes its report.
fn report_of(name: &str, text: &str) -> (PathBuf, String) {
    let study = StudyFile::from_toml(text, name).unwrap();
    let plan = Plan::new(study, name, None).unwrap();
    let dir = crate::common::fresh("report", name);
    execute(&plan, &dir, &RunOptions::default(), &Silent).unwrap();
    let md = write_report(&dir).unwrap();
    (dir, md)
}

fn svgs(dir: &Path, part: &str) -> Vec<String> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains(part))
        .collect();
    v.sort();
    v.iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

#[test]
fn sensitivity_indices_are_drawn_as_bars_with_their_intervals() {
    // Two drawn vehicle parameters and the road, 8 base rows: a Sobol' study.
    let text = r#"
name = "sens-report"
seed = 3
replicates = 8
design = "sobol"
[base]
duration_s = 2.0
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
class = "C"
[[uncertain]]
path = "vehicle.cg_height_m"
dist = "uniform"
lo = 0.48
hi = 0.53
[[uncertain]]
path = "vehicle.sprung_mass_kg"
dist = "uniform"
lo = 1340.0
hi = 1460.0
[sensitivity]
method = "sobol"
metrics = ["peak_rcf1n"]
bootstrap = 40
"#;
    let (dir, md) = report_of("sens-report", text);
    assert!(
        md.contains("### Sensitivity") && md.contains("S1 [95 %]"),
        "{md}"
    );
    let charts = svgs(&dir, "-sensitivity-");
    assert_eq!(charts.len(), 1, "one chart per cell and metric");
    // Three groups (two parameters and the road) x two indices: six bars, one
    // whisker each where the bootstrap gave an interval.
    let bars = charts[0].matches("<rect class=\"data\"").count();
    assert_eq!(bars, 6, "{}", charts[0]);
    assert!(charts[0].matches("<path class=\"data\"").count() >= 1);
    assert!(charts[0].contains(">road<"), "the road is one of the bars");
}

#[test]
fn paired_critical_values_are_scattered_against_their_reference() {
    let text = r#"
name = "paired-report"
seed = 7
replicates = 3
[base]
duration_s = 6.0
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
class = "D"
[[axis]]
path = "tyre"
values = ["A", "B"]
[critical]
parameter = "speed_kmh"
bracket = [30.0, 120.0]
event = "two_wheel_lift"
tolerance = 1.0
scan = 7
[paired]
axis = "tyre"
reference = "B"
"#;
    let (dir, md) = report_of("paired-report", text);
    assert!(md.contains("### Same roads, A vs B"), "{md}");
    let jobs = read_parquet(&dir.join("jobs.parquet")).unwrap();
    let (cell, value): (Vec<u64>, Vec<Option<f64>>) = (
        jobs.iter()
            .flat_map(|b| b.u64_col("cell").unwrap())
            .collect(),
        jobs.iter()
            .flat_map(|b| b.f64_col("critical_value").unwrap())
            .collect(),
    );
    // Replicate r of cell 0 (tyre A) pairs with replicate r of cell 1 (tyre B).
    let of = |c: u64| -> Vec<Option<f64>> {
        (0..cell.len())
            .filter(|&i| cell[i] == c)
            .map(|i| value[i])
            .collect()
    };
    let pairs = of(0)
        .iter()
        .zip(of(1))
        .filter(|(a, b)| a.is_some() && b.is_some())
        .count();
    let charts = svgs(&dir, "-same-roads-");
    if pairs == 0 {
        assert!(charts.is_empty());
    } else {
        assert_eq!(charts.len(), 1, "tyre A against its reference B");
        assert_eq!(charts[0].matches("<circle class=\"data\"").count(), pairs);
    }
}

#[test]
fn a_paired_study_without_a_search_compares_peak_rcf1n_on_the_same_roads() {
    let text = r#"
name = "paired-only"
seed = 9
replicates = 4
[base]
duration_s = 3.0
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "tyre"
values = ["A", "B"]
[paired]
axis = "tyre"
reference = "B"
"#;
    let (dir, md) = report_of("paired-only", text);
    assert!(
        md.contains("### Same roads, A vs B") && md.contains("peak RCF1n diff"),
        "{md}"
    );
    let charts = svgs(&dir, "-same-roads-");
    assert_eq!(charts.len(), 1, "tyre A against its reference B");
    // Every replicate ran: one point per road.
    assert_eq!(charts[0].matches("<circle class=\"data\"").count(), 4);
}

/// The report reads its results: the summary opens it, the no-road rows are calibration
/// targets and every other published row a prediction, a cell outside the model's range
/// shows no mean and is not judged, and each table gets its reading; the peak-2 row is
/// the jobs' second local maximum, paired against the no-road run's peak 1.
#[test]
fn the_report_separates_targets_from_predictions_and_judges_only_in_range_cells() {
    use rollsweep_analysis::fidelity::{Role, summary_lines};
    let dir = run_small("table6", 40);
    let f = Finished::load(&dir).unwrap();
    let md = write_report(&dir).unwrap();
    let summary = md.find("## Summary").expect("the summary");
    let first_table = md.find("**Peak RCF1n per row").expect("the table");
    assert!(summary < first_table, "the summary opens the report");
    assert!(
        md.contains("Verdicts: a deterministic row"),
        "the rules are stated"
    );
    assert!(
        md.matches("**Reading.**").count() >= 2,
        "one reading per table"
    );
    let lines = summary_lines(&f);
    let role = |row: &str, figure: &str| {
        lines
            .iter()
            .find(|l| l.row == row && l.table == figure)
            .unwrap_or_else(|| panic!("{row} {figure}"))
            .role
    };
    assert_eq!(role("without road", "peak_rcf1n"), Role::CalibrationTarget);
    assert_eq!(role("coh3, class B", "peak_rcf1n"), Role::Prediction);
    // Class D: a linear tyre spring in tension in most runs, so outside the range.
    let rows = table_rows(&f, &f.spec.table[0]);
    let d = rows.iter().find(|r| r.row == "coh3, class D").unwrap();
    assert!(
        d.outside_range && d.verdict.starts_with("not judged"),
        "{}",
        d.verdict
    );
    let d_line = md
        .lines()
        .find(|l| l.starts_with("| coh3, class D †"))
        .unwrap();
    let cells: Vec<&str> = d_line.split('|').map(str::trim).collect();
    assert_eq!(
        cells[4], "†",
        "no mean for a cell outside the range: {d_line}"
    );
    // Peak 2: below peak 1 in every job that has one, its change taken against the
    // no-road peak 1 (the paper's +23.94 % is 0.8957 / 0.7227 - 1).
    let peak2 = f
        .spec
        .table
        .iter()
        .find(|t| t.metric == "peak2_rcf1n")
        .unwrap();
    assert_eq!(peak2.rel_change_against.as_deref(), Some("peak_rcf1n"));
    let c = f
        .plan
        .cells
        .iter()
        .position(|c| c.label.as_deref() == Some("coh3, class D"))
        .unwrap();
    let (p1, p2) = (f.values("peak_rcf1n", c), f.values("peak2_rcf1n", c));
    assert!(p2.iter().flatten().count() > 0);
    for (a, b) in p1.iter().zip(&p2) {
        if let (Some(a), Some(b)) = (a, b) {
            assert!(b <= a, "peak 2 {b} above peak 1 {a}");
        }
    }
    let base = f.values("peak_rcf1n", f.plan.baseline.unwrap())[0].unwrap();
    let rows2 = table_rows(&f, peak2);
    let mean_change = rows2[c].rel_change.as_ref().unwrap().mean.unwrap();
    let direct: Vec<f64> = p2
        .iter()
        .flatten()
        .map(|b| 100.0 * (b / base - 1.0))
        .collect();
    let want = direct.iter().sum::<f64>() / direct.len() as f64;
    assert!((mean_change - want).abs() < 1e-9, "{mean_change} vs {want}");
}
