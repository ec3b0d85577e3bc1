//! Critical-value searches, paired comparisons and grid expressions through the engine.

use rollsweep_study::critical::SearchStatus;
use rollsweep_study::scenario::Scenario;
use rollsweep_study::table::{BatchExt, read_parquet};
use rollsweep_study::{Plan, RunOptions, Silent, StudyFile};

use crate::engine::{err, plan};

/// Two tyres on one class-D road, three replicates: the critical speed of two-wheel
/// lift, tyre A paired with tyre B.
const CRITICAL: &str = r#"
name = "critical"
seed = 7
replicates = 3
chunk_size = 2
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

fn run(p: &Plan, name: &str) -> std::path::PathBuf {
    let dir = crate::common::fresh("critical", name);
    rollsweep_study::run::execute(p, &dir, &RunOptions::default(), &Silent).unwrap();
    dir
}

/// A forward run of cell `cell`'s scenario with `path` set to `x`, on replicate `r`'s
/// road: whether it lifts two wheels.
fn lifts(p: &Plan, cell: usize, r: u64, path: &str, x: f64) -> bool {
    let mut s: Scenario = p.cells[cell]
        .scenario
        .with_override(path, toml::Value::Float(x), "test")
        .unwrap();
    s.seed = p.job(p.cells[cell].first_job + r).seed;
    s.resolve().unwrap().run(&mut ()).summary.two_wheel_lift
}

#[test]
fn critical_speeds_are_forward_runs_on_the_same_road_and_pair_up() {
    let p = plan(CRITICAL);
    let dir = run(&p, "speed");
    let jobs = &read_parquet(&dir.join("jobs.parquet")).unwrap();
    let mut rows = Vec::new();
    for b in jobs {
        let (c, r) = (b.u64_col("cell").unwrap(), b.u64_col("replicate").unwrap());
        let (v, s) = (
            b.f64_col("critical_value").unwrap(),
            b.str_col("critical_status").unwrap(),
        );
        let (runs, lift) = (
            b.u64_col("critical_runs").unwrap(),
            b.bool_col("two_wheel_lift").unwrap(),
        );
        let peak = b.f64_col("peak_rcf1n").unwrap();
        for i in 0..b.num_rows() {
            let status = SearchStatus::parse(s[i].as_deref().unwrap()).unwrap();
            rows.push((
                c[i] as usize,
                r[i],
                v[i],
                status,
                runs[i],
                lift[i].unwrap(),
                peak[i].unwrap(),
            ));
        }
    }
    assert_eq!(rows.len(), 6);
    let spec = p.study.critical.as_ref().unwrap();
    let mut found = 0;
    for &(cell, r, v, status, runs, ..) in &rows {
        assert!(
            runs <= spec.max_runs() && runs >= spec.scan as u64,
            "{runs}"
        );
        if status == SearchStatus::Found {
            found += 1;
            let v = v.unwrap();
            // The reported value is one the search saw lift at: the forward run at that
            // speed, on the road regenerated for it from the job's seed, lifts too.
            assert!(
                lifts(&p, cell, r, "speed_kmh", v),
                "cell {cell} rep {r} at {v}"
            );
            assert!((30.0..=120.0).contains(&v));
        }
    }
    assert!(found > 0, "no search found a critical speed: {rows:?}");

    let cells = &read_parquet(&dir.join("cells.parquet")).unwrap()[0];
    let n_found = cells.u64_col("critical_n_found").unwrap();
    let p50 = cells.f64_col("critical_p50").unwrap();
    let no_road = cells.f64_col("critical_value_no_road").unwrap();
    for c in 0..2 {
        let vals: Vec<f64> = rows
            .iter()
            .filter(|x| x.0 == c)
            .filter_map(|x| x.2)
            .collect();
        assert_eq!(n_found[c], vals.len() as u64);
        if vals.len() == 3 {
            let mut s = vals.clone();
            s.sort_by(f64::total_cmp);
            assert_eq!(p50[c], Some(s[1]));
        }
        // The flat-road reference against forward runs on a flat road. (The
        // tyre-limited vehicle does not lift there at any speed of the bracket: peak
        // RCF1n stays near 0.77.)
        let mut flat = p.cells[c].scenario.clone();
        flat.road = rollsweep_road::RoadSpec::None;
        let at = |x: f64| {
            let s = flat
                .with_override("speed_kmh", toml::Value::Float(x), "t")
                .unwrap();
            s.resolve().unwrap().run(&mut ()).summary.two_wheel_lift
        };
        match no_road[c] {
            Some(v) => assert!(at(v) && !at(spec.bracket[0]), "cell {c}: flat road at {v}"),
            None => assert!(!at(spec.bracket[1]), "cell {c}: lifts at the bracket's end"),
        }
    }

    // Tyre A (cell 0) against tyre B (cell 1) on the same three roads.
    let reference = cells.u64_col("paired_reference").unwrap();
    let diff = cells.f64_col("peak_rcf1n_paired_diff").unwrap();
    assert_eq!(
        (reference[0], diff[1]),
        (1, None),
        "B is the reference, without a partner"
    );
    let by = |c: usize| -> Vec<_> { rows.iter().filter(|x| x.0 == c).collect() };
    let (a, b) = (by(0), by(1));
    let want = a.iter().zip(&b).map(|(x, y)| x.6 - y.6).sum::<f64>() / 3.0;
    assert!((diff[0].unwrap() - want).abs() < 1e-12, "{diff:?} {want}");
    let n01 = a.iter().zip(&b).filter(|(x, y)| x.5 && !y.5).count() as u64;
    let n10 = a.iter().zip(&b).filter(|(x, y)| !x.5 && y.5).count() as u64;
    assert_eq!(cells.u64_col("two_wheel_lift_n01").unwrap()[0], n01);
    assert_eq!(cells.u64_col("two_wheel_lift_n10").unwrap()[0], n10);
    let p_mc = cells.f64_col("two_wheel_lift_mcnemar_p").unwrap()[0].unwrap();
    assert_eq!(p_mc, rollsweep_study::paired::mcnemar_exact(n01, n10));
}

#[test]
fn a_roughness_search_reuses_the_road_and_matches_a_forward_scale() {
    // road.scale is applied when the road is evaluated: the search generates the road
    // once, and its value is a forward run's scale at which the vehicle lifts.
    let text = r#"
name = "roughness"
seed = 7
replicates = 2
[base]
duration_s = 6.0
speed_kmh = 45.0
[base.manoeuvre]
kind = "fishhook"
[base.road]
kind = "iso"
class = "C"
[critical]
parameter = "road.scale"
bracket = [0.5, 8.0]
event = "two_wheel_lift"
tolerance = 0.05
scan = 7
"#;
    let p = plan(text);
    let dir = run(&p, "scale");
    let b = &read_parquet(&dir.join("jobs.parquet")).unwrap();
    let mut checked = 0;
    for b in b {
        let (v, s) = (
            b.f64_col("critical_value").unwrap(),
            b.str_col("critical_status").unwrap(),
        );
        let r = b.u64_col("replicate").unwrap();
        for i in 0..b.num_rows() {
            if s[i].as_deref() == Some("found") {
                assert!(lifts(&p, 0, r[i], "road.scale", v[i].unwrap()));
                checked += 1;
            }
        }
    }
    assert!(checked > 0, "no roughness search found a value");
}

#[test]
fn grid_expressions_expand_zip_and_exclude() {
    // Header keys, then the axes, then the base scenario.
    let study = |top: &str, axes: &str| format!("name = \"g\"\n{top}{axes}[base]\ntyre = \"A\"\n");
    // A range is its list: the same study id.
    let range = plan(&study(
        "",
        "[[axis]]\npath = \"speed_kmh\"\nvalues = { from = 40, to = 60, step = 10 }\n",
    ));
    let list = plan(&study(
        "",
        "[[axis]]\npath = \"speed_kmh\"\nvalues = [40, 50, 60]\n",
    ));
    assert_eq!(range.study_id, list.study_id);
    assert_eq!(range.cells.len(), 3);
    // Zipped: two values per row, both set; exclude drops the matching cells.
    let zipped = plan(&study(
        "exclude = [{ tyre = \"B\", speed_kmh = 72 }]\n",
        "[[axis]]\npath = \"tyre\"\nvalues = [\"A\", \"B\"]\n\
         [[axis]]\nzip = [\"speed_kmh\", \"manoeuvre.amplitude_deg\"]\nvalues = [[54.0, 200.0], [72.0, 180.0]]\n",
    ));
    let keys: Vec<&str> = zipped.cells.iter().map(|c| c.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "tyre=A; speed_kmh=54.0; manoeuvre.amplitude_deg=200.0",
            "tyre=A; speed_kmh=72.0; manoeuvre.amplitude_deg=180.0",
            "tyre=B; speed_kmh=54.0; manoeuvre.amplitude_deg=200.0",
        ]
    );
    assert_eq!(
        zipped.cells[1].scenario.case.manoeuvre.amplitude_deg,
        Some(180.0)
    );
    assert_eq!(zipped.cells[1].scenario.case.speed_kmh, 72.0);
    assert_eq!(zipped.cells[2].first_job, 2);

    let bad = |tail: &str| match tail.split_once("[[axis]]") {
        Some((top, axes)) => err(&study(top, &format!("[[axis]]{axes}"))),
        None => err(&study(tail, "")),
    };
    for (tail, want) in [
        (
            "[[axis]]\npath = \"speed_kmh\"\nvalues = { from = 40, to = 60, step = 7 }\n",
            "step does not fit",
        ),
        (
            "[[axis]]\npath = \"speed_kmh\"\nvalues = { from = 40, to = 60, step = 0 }\n",
            "step must be > 0",
        ),
        (
            "[[axis]]\npath = \"speed_kmh\"\nvalues = { from = 1, to = 1e8, step = 1 }\n",
            "more than a plan's",
        ),
        (
            "[[axis]]\nzip = [\"speed_kmh\", \"manoeuvre.amplitude_deg\"]\nvalues = [[54.0]]\n",
            "axis[0].values[0] = [54.0]: must be a list of 2 values",
        ),
        (
            "exclude = [{ road = \"x\" }]\n[[axis]]\npath = \"tyre\"\nvalues = [\"A\", \"B\"]\n",
            "exclude[0].road = \"x\": is not one of the study's parameters",
        ),
        (
            "exclude = [{ tyre = \"C\" }]\n[[axis]]\npath = \"tyre\"\nvalues = [\"A\", \"B\"]\n",
            "matches no cell",
        ),
    ] {
        let e = bad(tail);
        assert!(e.contains("bad.toml") && e.contains(want), "{tail}: {e}");
    }
}

#[test]
fn bad_critical_and_paired_tables_name_key_and_value() {
    for (from, to, want) in [
        (
            "bracket = [30.0, 120.0]",
            "bracket = [30.0, 20.0]",
            "critical.bracket = [30, 20]",
        ),
        (
            "tolerance = 1.0",
            "tolerance = 0.0",
            "critical.tolerance = 0",
        ),
        ("scan = 7", "scan = 1", "critical.scan = 1"),
        (
            "parameter = \"speed_kmh\"",
            "parameter = \"tyre\"",
            "critical.parameter = tyre",
        ),
        (
            "parameter = \"speed_kmh\"",
            "parameter = \"vehicle.nope\"",
            "critical.bracket",
        ),
        (
            "bracket = [30.0, 120.0]",
            "bracket = [30.0, 400.0]",
            "critical.bracket = 400",
        ),
        (
            "event = \"two_wheel_lift\"",
            "event = { metric = \"nope\", threshold = 1 }",
            "critical.event.metric = nope",
        ),
        (
            "event = \"two_wheel_lift\"",
            "event = \"lift\"",
            "event = \"lift\"",
        ),
        (
            "reference = \"B\"",
            "reference = \"C\"",
            "paired.reference = \"C\": no cell has tyre = C",
        ),
        (
            "axis = \"tyre\"",
            "axis = \"speed_kmh\"",
            "paired.axis = speed_kmh",
        ),
    ] {
        assert!(CRITICAL.contains(from), "{from}");
        let e = err(&CRITICAL.replace(from, to));
        assert!(e.contains("bad.toml") && e.contains(want), "{to}: {e}");
    }
    let _ = StudyFile::from_toml(CRITICAL, "ok.toml").unwrap();
}
