//! The binding's work in plain Rust: each function is what one Python function does,
//! over the same library calls the CLI makes, with results as JSON text (the CLI's
//! `--json` objects) or Arrow batches. No Python here, so `cargo test` covers it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_schema::Schema;

use rollsweep_model::linear::{
    GravityStiffness, Input, ModeReport, ResponseReport, frequency_responses, modes,
};
use rollsweep_road::RoadSpec;
use rollsweep_study::job::seconds_per_job;
use rollsweep_study::run::execute;
use rollsweep_study::scenario::SimulateJson;
use rollsweep_study::{
    FinishedStudy, Plan, Progress, RunOptions, RunReport, RunStats, Scenario, StudyError,
    TraceRecorder, road_table,
};

/// Where a case comes from.
#[derive(Debug, Clone)]
pub enum CaseInput {
    /// The paper's reference case (`Scenario::default()`).
    Default,
    /// A scenario TOML file, as `--case FILE`.
    File(PathBuf),
    /// A scenario as JSON text (a Python dict through `json.dumps`); `origin` names it.
    Json(String),
}

/// A bad input named by origin, key and value, as the CLI's exit-2 messages are.
fn invalid(origin: &str, key: &str, value: impl ToString, reason: impl Into<String>) -> StudyError {
    StudyError::Invalid {
        origin: origin.into(),
        key: key.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// JSON text to a TOML value: what a Python value means in a scenario file.
fn toml_value(json: &str, origin: &str, key: &str) -> Result<toml::Value, StudyError> {
    serde_json::from_str::<toml::Value>(json)
        .map_err(|e| invalid(origin, key, json, format!("not a scenario value ({e})")))
}

/// The scenario of `case` with each `(dotted key, JSON value)` override applied in
/// order, as `simulate --case FILE --set KEY=VALUE ...` builds it; `origin` (the
/// Python function) names the overrides in errors.
pub fn scenario(
    case: &CaseInput,
    overrides: &[(String, String)],
    origin: &str,
) -> Result<Scenario, StudyError> {
    let mut s = match case {
        CaseInput::Default => Scenario::default(),
        CaseInput::File(path) => {
            let text = std::fs::read_to_string(path).map_err(StudyError::io(path))?;
            Scenario::from_toml(&text, &path.display().to_string())?
        }
        CaseInput::Json(json) => Scenario::from_value(toml_value(json, "case", "case")?, "case")?,
    };
    for (key, json) in overrides {
        s = s.with_override(key, toml_value(json, origin, key)?, origin)?;
    }
    Ok(s)
}

/// `simulate --json`'s object (pretty JSON, the same text) and, with `trace`, the
/// time history `--trace` writes. A case the model refuses names `origin` first, as the
/// CLI names the flag after.
pub fn simulate(
    s: &Scenario,
    trace: bool,
    origin: &str,
) -> Result<(String, Option<RecordBatch>), StudyError> {
    let resolved = s.resolve().map_err(|e| match e {
        e if e.is_input_error() => StudyError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        },
        e => e,
    })?;
    let mut recorder = TraceRecorder::default();
    let run = if trace {
        resolved.run(&mut recorder)
    } else {
        resolved.run(&mut ())
    };
    let json = SimulateJson::new(s, &resolved, RunReport::new(&run));
    let text = serde_json::to_string_pretty(&json).map_err(|source| StudyError::Json {
        path: PathBuf::new(),
        source,
    })?;
    let batch = trace.then(|| recorder.table().to_batch()).transpose()?;
    Ok((text, batch))
}

/// The road profile `rollsweep road --out` writes for `s`, sampled every `sample_dt`
/// seconds (default: the scenario's step on its road).
pub fn road(s: &Scenario, sample_dt: Option<f64>, origin: &str) -> Result<RecordBatch, StudyError> {
    if matches!(s.road, RoadSpec::None) {
        return Err(invalid(
            origin,
            "spec.kind",
            "none",
            "no road given; choose kind = \"iso\" or \"periodic\"",
        ));
    }
    let road = s.generate_road()?;
    let c = &s.case;
    let dt = sample_dt.unwrap_or(c.step_on(s.surface()));
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(invalid(origin, "sample_dt", dt, "must be > 0"));
    }
    road_table(&road, dt, c.duration_s).to_batch()
}

fn pretty(value: &serde_json::Value) -> Result<String, StudyError> {
    serde_json::to_string_pretty(value).map_err(|source| StudyError::Json {
        path: PathBuf::new(),
        source,
    })
}

/// `modal --json`'s object for the scenario's vehicle.
pub fn modal(s: &Scenario, with_gravity: bool) -> Result<String, StudyError> {
    let v = s.case.vehicle;
    v.validate()?;
    let gravity = if with_gravity {
        GravityStiffness::Included
    } else {
        GravityStiffness::Excluded
    };
    let list: Vec<ModeReport> = modes(&v, gravity).iter().map(ModeReport::from).collect();
    pretty(&serde_json::json!({ "modes": list }))
}

/// `freq-response --json`'s object for the scenario's vehicle.
pub fn freq_response(
    s: &Scenario,
    road_phase_difference_deg: f64,
    f_min: f64,
    f_max: f64,
    points: usize,
    origin: &str,
) -> Result<String, StudyError> {
    let v = s.case.vehicle;
    v.validate()?;
    if !(f_min > 0.0 && f_max > f_min && points >= 3) {
        return Err(invalid(
            origin,
            "f_min, f_max, points",
            format!("{f_min}, {f_max}, {points}"),
            "need 0 < f_min < f_max and at least 3 points",
        ));
    }
    let mut all = frequency_responses(&v, Input::LateralAcceleration, f_min, f_max, points);
    all.extend(frequency_responses(
        &v,
        Input::Road {
            phase_deg: road_phase_difference_deg,
        },
        f_min,
        f_max,
        points,
    ));
    let rows: Vec<ResponseReport> = all.iter().map(ResponseReport::from).collect();
    pretty(&serde_json::json!({ "responses": rows }))
}

/// A worker pool of `threads` (default: all cores), refusing 0 as `--threads 0` is.
pub fn pool(threads: Option<usize>, origin: &str) -> Result<rayon::ThreadPool, StudyError> {
    if threads == Some(0) {
        return Err(invalid(origin, "threads", 0, "must be >= 1"));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| invalid(origin, "threads", threads.unwrap_or(0), e.to_string()))
}

/// `plan --json`'s object: the plan, and the run-time estimate on `threads`.
pub fn plan(
    study: &Path,
    replicates: Option<u64>,
    threads: Option<usize>,
) -> Result<String, StudyError> {
    let plan = Plan::read(study, replicates)?;
    let threads = pool(threads, "plan()")?.current_num_threads();
    let per_job = seconds_per_job(&plan)?;
    let estimate = per_job * plan.total_jobs as f64 / threads as f64;
    pretty(&serde_json::json!({
        "plan": plan.summary(),
        "seconds_per_job": per_job,
        "threads": threads,
        "estimated_seconds": estimate,
    }))
}

/// What `run` did: the engine's counts, and whether final outputs were written now.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The engine's counts.
    pub stats: RunStats,
    /// False when the folder was already complete (a resume of a finished run).
    pub wrote_outputs: bool,
}

/// Runs `study` into `out` as `rollsweep run` does (same plan, same engine call, so the
/// same bytes), on `pool`; `progress` reports and may cancel.
pub fn run(
    study: &Path,
    out: &Path,
    replicates: Option<u64>,
    resume: bool,
    pool: &rayon::ThreadPool,
    progress: &dyn Progress,
) -> Result<RunOutcome, StudyError> {
    let plan = Plan::read(study, replicates)?;
    let options = RunOptions {
        resume,
        shard: None,
    };
    let (stats, manifest) = pool.install(|| execute(&plan, out, &options, progress))?;
    Ok(RunOutcome {
        stats,
        wrote_outputs: manifest.is_some(),
    })
}

/// Which table of a finished study.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    /// `jobs.parquet`.
    Jobs,
    /// `cells.parquet`.
    Cells,
}

/// One output table of the finished study in `dir`, with its schema.
pub fn table(dir: &Path, which: Output) -> Result<(Vec<RecordBatch>, Arc<Schema>), StudyError> {
    let f = FinishedStudy::open(dir)?;
    let (batches, path) = match which {
        Output::Jobs => (f.jobs()?, f.layout.jobs()),
        Output::Cells => (f.cells()?, f.layout.cells()),
    };
    let schema = batches
        .first()
        .map(RecordBatch::schema)
        .ok_or_else(|| StudyError::corrupt(path, "holds no record batch"))?;
    Ok((batches, schema))
}

/// `study.json` of the finished study in `dir`, as text.
pub fn manifest(dir: &Path) -> Result<String, StudyError> {
    pretty(&FinishedStudy::open(dir)?.manifest()?)
}

/// Checks that `dir` holds a finished study.
pub fn open(dir: &Path) -> Result<(), StudyError> {
    FinishedStudy::open(dir).map(|_| ())
}

/// Writes `report.md` and the plots for the finished study in `dir` (as `rollsweep
/// report`); returns the Markdown.
pub fn report(dir: &Path) -> Result<String, StudyError> {
    rollsweep_analysis::report::write_report(dir)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // tests: a panic is the failure report
    use super::*;

    #[test]
    fn overrides_are_scenario_keys_and_bad_ones_name_origin_key_and_value() {
        let over = |k: &str, v: &str| vec![(k.to_string(), v.to_string())];
        let s = scenario(
            &CaseInput::Default,
            &over("vehicle.cg_height_m", "0.6"),
            "simulate()",
        )
        .unwrap();
        assert_eq!(s.case.vehicle.cg_height_m, 0.6);
        let e = scenario(&CaseInput::Default, &over("tyre", "7"), "simulate()").unwrap_err();
        let m = e.to_string();
        assert!(e.is_input_error(), "{m}");
        assert!(m.starts_with("simulate(): tyre = 7"), "{m}");
        let e = scenario(&CaseInput::Default, &over("no_such_key", "1"), "simulate()").unwrap_err();
        assert!(e.to_string().contains("no_such_key"), "{e}");
    }

    #[test]
    fn a_case_as_json_is_a_scenario_file() {
        let case = CaseInput::Json(
            r#"{"speed_kmh": 72, "road": {"kind": "iso", "class": "D"}, "seed": 3}"#.into(),
        );
        let s = scenario(&case, &[], "simulate()").unwrap();
        assert_eq!(s.case.speed_kmh, 72.0);
        assert_eq!(s.seed, 3);
        assert_eq!(s.road.kind(), "iso");
        let bad = CaseInput::Json(r#"{"speed": 72}"#.into());
        let m = scenario(&bad, &[], "simulate()").unwrap_err().to_string();
        assert!(m.starts_with("case: ") && m.contains("speed"), "{m}");
    }

    #[test]
    fn a_case_the_model_refuses_names_the_function() {
        let over = vec![("tyre".to_string(), "\"Z\"".to_string())];
        let s = scenario(&CaseInput::Default, &over, "simulate()").unwrap();
        let m = simulate(&s, false, "simulate()").unwrap_err().to_string();
        assert!(m.starts_with("simulate(): tyre = \"Z\": unknown"), "{m}");
    }

    #[test]
    fn a_flat_road_has_no_profile_and_threads_zero_is_refused() {
        let m = road(&Scenario::default(), None, "road()")
            .unwrap_err()
            .to_string();
        assert_eq!(
            m,
            "road(): spec.kind = none: no road given; choose kind = \"iso\" or \"periodic\""
        );
        let m = pool(Some(0), "run()").unwrap_err().to_string();
        assert_eq!(m, "run(): threads = 0: must be >= 1");
    }
}
