//! Uncertain parameters: drawn values and their columns, the radial (Saltelli) and
//! Morris layouts with the road as a group, determinism, an external design rerun,
//! and the refusals of bad tables.

use std::path::Path;

use crate::engine::{err, plan};
use rollsweep_study::run::execute;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Plan, RunOptions, Silent, StudyFile};

/// Two vehicle parameters and the road, a short fishhook: 4 base rows x (3 + 2) jobs.
const SOBOL: &str = r#"
name = "uncertain"
seed = 11
replicates = 4
chunk_size = 7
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
unit = "m"
[[uncertain]]
path = "vehicle.sprung_mass_kg"
dist = "truncated_normal"
mean = 1403.3
sd = 30.0
lo = 1340.0
hi = 1460.0
[sensitivity]
method = "sobol"
metrics = ["peak_rcf1n", "peak_rcf3", "two_wheel_lift"]
bootstrap = 50
"#;

fn tmp(name: &str) -> std::path::PathBuf {
    crate::common::fresh("uncertain", name)
}

fn run_in(p: &Plan, dir: &Path, threads: usize) {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| execute(p, dir, &RunOptions::default(), &Silent))
        .unwrap();
}

fn files(dir: &Path) -> Vec<Vec<u8>> {
    [
        "jobs.parquet",
        "cells.parquet",
        "sensitivity.parquet",
        "study.json",
    ]
    .map(|f| std::fs::read(dir.join(f)).unwrap())
    .to_vec()
}

fn f64s(dir: &Path, file: &str, col: &str) -> Vec<f64> {
    read_parquet(&dir.join(file))
        .unwrap()
        .iter()
        .flat_map(|b| b.f64_col(col).unwrap())
        .map(|v| v.unwrap_or(f64::NAN))
        .collect()
}

fn strs(dir: &Path, file: &str, col: &str) -> Vec<String> {
    read_parquet(&dir.join(file))
        .unwrap()
        .iter()
        .flat_map(|b| b.str_col(col).unwrap())
        .map(Option::unwrap_or_default)
        .collect()
}

/// The radial design in SALib's order: per base row A, AB_cg, AB_mass, AB_road, B; an
/// AB_i row is A but for column i, which is B's; the road (its seed) is A's except in
/// AB_road and B. cg height enters only the criteria, so AB_cg keeps A's SIS
/// amplitude, tyre loads and RCF3; the sensitivity file has S1 and ST per group and
/// metric; the same bytes on one and two threads.
#[test]
fn radial_design_layout_road_group_and_determinism() {
    let p = plan(SOBOL);
    let d = p.draws.as_ref().unwrap();
    assert_eq!(
        d.groups(),
        ["vehicle.cg_height_m", "vehicle.sprung_mass_kg", "road"]
    );
    assert_eq!(p.total_jobs, 4 * 5);
    let (a, b) = (tmp("t1"), tmp("t2"));
    run_in(&p, &a, 1);
    run_in(&p, &b, 2);
    assert_eq!(files(&a), files(&b));
    let cg = f64s(&a, "jobs.parquet", "vehicle_cg_height_m");
    let mass = f64s(&a, "jobs.parquet", "vehicle_sprung_mass_kg");
    let amp = f64s(&a, "jobs.parquet", "amplitude_deg");
    let rcf3 = f64s(&a, "jobs.parquet", "peak_rcf3");
    let seeds: Vec<u64> = read_parquet(&a.join("jobs.parquet"))
        .unwrap()
        .iter()
        .flat_map(|b| b.u64_col("seed").unwrap())
        .collect();
    let matrix = strs(&a, "jobs.parquet", "design_matrix");
    for j in 0..4 {
        let r = |m: usize| 5 * j + m;
        let names: Vec<&str> = (0..5).map(|m| matrix[r(m)].as_str()).collect();
        assert_eq!(
            names,
            [
                "A",
                "AB_vehicle.cg_height_m",
                "AB_vehicle.sprung_mass_kg",
                "AB_road",
                "B"
            ]
        );
        let (ra, rb) = (r(0), r(4));
        assert!((0.48..=0.53).contains(&cg[ra]) && (1340.0..=1460.0).contains(&mass[ra]));
        assert_eq!(
            (cg[r(1)], mass[r(1)], seeds[r(1)]),
            (cg[rb], mass[ra], seeds[ra])
        );
        assert_eq!(
            (cg[r(2)], mass[r(2)], seeds[r(2)]),
            (cg[ra], mass[rb], seeds[ra])
        );
        assert_eq!(
            (cg[r(3)], mass[r(3)], seeds[r(3)]),
            (cg[ra], mass[ra], seeds[rb])
        );
        assert_ne!(seeds[ra], seeds[rb]);
        // Only the criteria see cg height: A and AB_cg share amplitude and RCF3.
        assert_eq!(amp[r(1)].to_bits(), amp[ra].to_bits());
        assert_eq!(rcf3[r(1)].to_bits(), rcf3[ra].to_bits());
        assert_ne!(amp[r(2)], amp[ra], "a drawn mass runs its own SIS test");
    }
    let index = strs(&a, "sensitivity.parquet", "index");
    let param = strs(&a, "sensitivity.parquet", "parameter");
    assert_eq!(index.len(), 3 * 3 * 2);
    assert_eq!(
        (param[0].as_str(), index[0].as_str()),
        ("vehicle.cg_height_m", "S1")
    );
    // RCF3 sees no cg height: both of its indices are exactly 0.
    let metric = strs(&a, "sensitivity.parquet", "metric");
    let value = f64s(&a, "sensitivity.parquet", "value");
    for i in 0..index.len() {
        if metric[i] == "peak_rcf3" && param[i] == "vehicle.cg_height_m" {
            assert_eq!(value[i], 0.0);
        }
    }
}

/// `design export` order and `[design] file`: the exported design, run as an external
/// file, gives the same jobs (values, road seeds, figures) as the study itself.
#[test]
fn an_exported_design_reruns_as_a_file() {
    let p = plan(SOBOL);
    let dir = tmp("design");
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("points.csv");
    p.draws.as_ref().unwrap().table().write_csv(&csv).unwrap();
    let text = SOBOL
        .split("[[uncertain]]")
        .next()
        .unwrap()
        .replace("design = \"sobol\"\n", "");
    let text = format!("{text}\n[design]\nfile = \"points.csv\"\n");
    let study_path = dir.join("file.toml");
    std::fs::write(&study_path, &text).unwrap();
    let q = Plan::read(&study_path, None).unwrap();
    assert_eq!(q.total_jobs, p.total_jobs);
    let (a, b) = (tmp("own"), tmp("file"));
    run_in(&p, &a, 2);
    run_in(&q, &b, 2);
    for col in [
        "vehicle_cg_height_m",
        "amplitude_deg",
        "peak_rcf1n",
        "peak_rcf3",
    ] {
        let (x, y) = (f64s(&a, "jobs.parquet", col), f64s(&b, "jobs.parquet", col));
        assert_eq!(x.len(), y.len());
        assert!(
            x.iter().zip(&y).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{col}"
        );
    }
    // The file's content is part of the study (and so of its id).
    std::fs::write(
        &csv,
        std::fs::read_to_string(&csv)
            .unwrap()
            .replacen("0.", "0.4", 1),
    )
    .unwrap();
    assert_ne!(Plan::read(&study_path, None).unwrap().study_id, q.study_id);
}

/// Plain designs: one draw per replicate, every value in its support, one LHS point in
/// each of the n strata of a uniform; Morris: r (G + 1) jobs whose steps move one
/// group each.
#[test]
fn plain_and_morris_designs() {
    let lhs = SOBOL
        .replace("design = \"sobol\"", "design = \"lhs\"")
        .replace("replicates = 4", "replicates = 10")
        .split("[sensitivity]")
        .next()
        .unwrap()
        .to_string();
    let p = plan(&lhs);
    let d = p.draws.as_ref().unwrap();
    assert_eq!(p.total_jobs, 10);
    let mut strata = [false; 10];
    for r in 0..10 {
        let v = d.values(r);
        strata[((v[0] - 0.48) / 0.005) as usize] = true;
        assert!((1340.0..=1460.0).contains(&v[1]));
        assert_eq!(
            p.job(r).seed,
            rollsweep_study::seed::job_seed(11, r, rollsweep_study::seed::ROAD_STREAM)
        );
    }
    assert!(strata.iter().all(|&s| s));
    let morris = SOBOL
        .replace("design = \"sobol\"\n", "")
        .replace("method = \"sobol\"", "method = \"morris\"\npool = 8");
    let p = plan(&morris);
    let d = p.draws.as_ref().unwrap();
    assert_eq!(p.total_jobs, 4 * 4);
    for j in 0..4u64 {
        let pos: Vec<String> = (0..4).map(|s| d.position(4 * j + s).unwrap().1).collect();
        assert_eq!(pos[0], "start");
        let mut moved = pos[1..].to_vec();
        moved.sort();
        assert_eq!(
            moved,
            ["road", "vehicle.cg_height_m", "vehicle.sprung_mass_kg"]
        );
    }
}

/// Existing studies keep their serialised form: no new keys appear.
#[test]
fn studies_without_uncertain_serialise_as_before() {
    let s = StudyFile::from_toml("name = \"x\"\n", "x.toml").unwrap();
    let json = serde_json::to_string(&s).unwrap();
    for key in ["uncertain", "design", "sensitivity"] {
        assert!(!json.contains(key), "{json}");
    }
    assert!(plan("name = \"x\"\n").draws.is_none());
}

#[test]
fn bad_uncertain_tables_name_file_key_and_value() {
    let base = "name = \"u\"\nreplicates = 4\n[base]\nduration_s = 1.0\n";
    let one = |table: &str| format!("{base}[[uncertain]]\n{table}\n");
    let cases: Vec<(String, &str)> = vec![
        (
            one("path = \"vehicle.cg_height_m\"\ndist = \"normal\"\nmean = 0.5\nsd = 0.01"),
            "bad.toml: uncertain[0].dist = normal on [-inf, inf]: its support leaves the model's range of vehicle.cg_height_m [0.2, 2.5] m",
        ),
        (
            one("path = \"vehicle.cg_height_m\"\ndist = \"beta\""),
            "uncertain[0].dist = \"beta\": not a distribution",
        ),
        (
            one("path = \"tyre\"\ndist = \"uniform\"\nlo = 0.0\nhi = 1.0"),
            "bad.toml: drawn values of replicate 0: tyre: data did not match",
        ),
        (
            format!(
                "{base}[[axis]]\npath = \"speed_kmh\"\nvalues = [40.0, 50.0]\n[[uncertain]]\npath = \"speed_kmh\"\ndist = \"uniform\"\nlo = 40.0\nhi = 50.0\n"
            ),
            "uncertain[0].path = speed_kmh: is also an axis",
        ),
        (
            format!("design = \"lhs\"\n{base}"),
            "design = Points(\"lhs\"): draws [[uncertain]] parameters, and the study has none",
        ),
        (
            format!(
                "design = \"halton\"\n{}",
                one("path = \"speed_kmh\"\ndist = \"uniform\"\nlo = 40.0\nhi = 50.0")
            ),
            "design = \"halton\"",
        ),
        (
            format!(
                "{}[sensitivity]\nmethod = \"fast\"\nmetrics = [\"peak_rcf1n\"]\n",
                one("path = \"speed_kmh\"\ndist = \"uniform\"\nlo = 40.0\nhi = 50.0")
            ),
            "sensitivity.method = \"fast\"",
        ),
        (
            format!(
                "{}[sensitivity]\nmethod = \"sobol\"\nmetrics = [\"peak_rcf9\"]\n",
                one("path = \"speed_kmh\"\ndist = \"uniform\"\nlo = 40.0\nhi = 50.0")
            ),
            "sensitivity.metrics[0] = \"peak_rcf9\"",
        ),
        (
            format!("{base}[design]\nfile = \"does-not-exist.csv\"\n"),
            "does-not-exist.csv",
        ),
    ];
    for (text, want) in cases {
        let e = err(&text);
        assert!(e.contains(want), "{e}\nwanted: {want}");
    }
}
