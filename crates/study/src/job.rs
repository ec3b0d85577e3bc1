//! Running one job, and the job row schema of `jobs.parquet`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use rollsweep_model::figures::FIGURES;
use rollsweep_model::{ResolvedCase, Summary};
use rollsweep_road::{Noise, Road};

use crate::plan::{Job, Plan, display_value};
use crate::scenario::RunReport;
use crate::store::Layout;
use crate::table::{Table, Values};
use crate::trace::TraceRecorder;

/// Seconds per job on one thread, timed over a few jobs spread over the plan (what
/// `rollsweep plan` and the Python `plan()` base their run-time estimate on).
pub fn seconds_per_job(plan: &Plan) -> Result<f64, crate::StudyError> {
    let cases = plan.resolve_cells()?;
    let samples = plan.total_jobs.clamp(1, 6);
    let start = std::time::Instant::now();
    for i in 0..samples {
        let j = i * plan.total_jobs / samples;
        run_job(plan, &cases, plan.job(j), None);
    }
    Ok(start.elapsed().as_secs_f64() / samples as f64)
}

/// Outcome of one job.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    /// The job.
    pub job: Job,
    /// "ok", "stopped_at_lift_off", "diverged" or "failed".
    pub status: String,
    /// Why it diverged or failed.
    pub reason: Option<String>,
    /// End time of a run that stopped early \[s\].
    pub t_end_s: Option<f64>,
    /// Handwheel amplitude used \[deg\].
    pub amplitude_deg: f64,
    /// Figures (None for a failed job).
    pub summary: Option<Summary>,
    /// The critical-value search (studies with `[critical]` only).
    pub critical: Option<crate::critical::Outcome>,
}

/// Runs `job` of `plan` on its cell's resolved case. Never panics: a panic inside the
/// model or road becomes a "failed" row with the panic message. With `trace_dir`,
/// the full trace is written there as `cell-CCCCC-rep-RRRRR.parquet`.
pub fn run_job(plan: &Plan, cases: &[ResolvedCase], job: Job, trace_dir: Option<&Path>) -> JobRow {
    run_job_on(plan, cases, job, Noise::Seed(job.seed), trace_dir)
}

/// [`run_job`] on the road of `noise` (the job's seed, or a vector of standard normals
/// moved by [`crate::rare`]).
pub fn run_job_on(
    plan: &Plan,
    cases: &[ResolvedCase],
    job: Job,
    noise: Noise<'_>,
    trace_dir: Option<&Path>,
) -> JobRow {
    let cell = &plan.cells[job.cell];
    // A study with drawn parameters resolves every job's own case.
    let drawn;
    let (scenario, case) = match plan.draws.as_ref().map(|_| plan.job_case(cases, job)) {
        None => (&cell.scenario, &cases[job.cell]),
        Some(Ok(x)) => {
            drawn = x;
            (&drawn.0, &drawn.1)
        }
        Some(Err(reason)) => {
            return JobRow {
                job,
                status: "failed".into(),
                reason: Some(reason),
                t_end_s: None,
                amplitude_deg: f64::NAN,
                summary: None,
                critical: None,
            };
        }
    };
    let failed = |reason: String| JobRow {
        job,
        status: "failed".into(),
        reason: Some(reason),
        t_end_s: None,
        amplitude_deg: case.amplitude_deg,
        summary: None,
        critical: None,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let c = &scenario.case;
        let road = Road::generate_from(
            &scenario.road,
            c.speed_kmh / 3.6,
            c.vehicle.wheelbase_m(),
            c.duration_s,
            noise,
        )
        .map_err(|e| e.to_string())?;
        let run = match trace_dir {
            Some(dir) => {
                let mut trace = TraceRecorder::default();
                let run = case.run_on(|t| road.heights(t), &mut trace);
                let path = dir.join(Layout::trace_name(job.cell, job.replicate));
                trace
                    .table()
                    .write_parquet(&path)
                    .map_err(|e| format!("trace: {e}"))?;
                run
            }
            None => case.run_on(|t| road.heights(t), &mut ()),
        };
        let critical = (plan.study.critical.as_ref())
            .map(|spec| crate::critical::search_job(spec, scenario, job.seed, road));
        Ok::<_, String>((run, critical))
    }));
    match outcome {
        Ok(Ok((run, critical))) => run_row(job, case, &run, critical),
        Ok(Err(reason)) => failed(reason),
        Err(panic) => failed(format!("panic: {}", panic_message(&*panic))),
    }
}

/// The row of `job`, which ran on `case` to `run`.
fn run_row(
    job: Job,
    case: &ResolvedCase,
    run: &rollsweep_model::Run,
    critical: Option<crate::critical::Outcome>,
) -> JobRow {
    let r = RunReport::new(run);
    JobRow {
        job,
        status: r.status.into(),
        reason: r.reason,
        t_end_s: r.t_end_s,
        amplitude_deg: case.amplitude_deg,
        summary: Some(r.summary),
        critical,
    }
}

/// A caught panic's message.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_string()))
        .unwrap_or_else(|| "unknown".into())
}

/// Whether jobs share SIMD lanes ([`run_jobs`]); on unless `ROLLSWEEP_LANES=off` or
/// [`set_lanes`]`(false)` (on smooth roads the lane kernels are 1.8-1.9x one job at a
/// time, on ISO roads 1.07x, README Performance). Either way a job's row has
/// the same bytes.
static LANES: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(UNSET);
const UNSET: u8 = 2;

/// Turns lanes on or off for this process (`rollsweep bench` and tests compare both).
pub fn set_lanes(on: bool) {
    LANES.store(u8::from(on), std::sync::atomic::Ordering::Relaxed);
}

/// True when jobs share SIMD lanes: [`set_lanes`], else the environment
/// (`ROLLSWEEP_LANES=off` turns them off).
pub fn lanes_on() -> bool {
    use std::sync::atomic::Ordering::Relaxed;
    match LANES.load(Relaxed) {
        UNSET => {
            let on = !std::env::var("ROLLSWEEP_LANES").is_ok_and(|v| v == "off");
            let _ = LANES.compare_exchange(UNSET, u8::from(on), Relaxed, Relaxed);
            LANES.load(Relaxed) == 1
        }
        v => v == 1,
    }
}

/// Runs `jobs` (consecutive jobs of one chunk, in order) as [`run_job`] runs each:
/// the same rows, byte for byte. Consecutive jobs of one cell run in batches sharing
/// SIMD lanes ([`rollsweep_model::simulate::simulate_lanes`]; every stepping loop has a
/// lane kernel), unless a job keeps a trace, the study draws per-job parameters or
/// searches a critical value, or lanes are off ([`lanes_on`]); those run one by one.
/// A batch in which anything panics is rerun job by job.
pub fn run_jobs(
    plan: &Plan,
    cases: &[ResolvedCase],
    jobs: &[Job],
    trace_dir: Option<&Path>,
) -> Vec<JobRow> {
    let batched = |job: &Job| {
        lanes_on()
            && plan.draws.is_none()
            && plan.study.critical.is_none()
            && trace_dir.is_none_or(|_| job.replicate >= plan.study.keep.traces)
    };
    let mut rows = Vec::with_capacity(jobs.len());
    let mut i = 0;
    while i < jobs.len() {
        let start = i;
        while i < jobs.len() && batched(&jobs[i]) && jobs[i].cell == jobs[start].cell {
            i += 1;
        }
        if i == start {
            let job = jobs[i];
            let keep = trace_dir.filter(|_| job.replicate < plan.study.keep.traces);
            rows.push(run_job(plan, cases, job, keep));
            i += 1;
        } else {
            rows.extend(run_batch(plan, cases, &jobs[start..i]));
        }
    }
    rows
}

/// Jobs of one cell on its shared case, in lanes (see [`run_jobs`]).
fn run_batch(plan: &Plan, cases: &[ResolvedCase], jobs: &[Job]) -> Vec<JobRow> {
    let cell = &plan.cells[jobs[0].cell];
    let case = &cases[jobs[0].cell];
    let c = &cell.scenario.case;
    // Each job's road (a road the generator refuses is that job's failed row).
    let roads: Vec<Result<Road, String>> = jobs
        .iter()
        .map(|job| {
            catch_unwind(AssertUnwindSafe(|| {
                Road::generate_from(
                    &cell.scenario.road,
                    c.speed_kmh / 3.6,
                    c.vehicle.wheelbase_m(),
                    c.duration_s,
                    Noise::Seed(job.seed),
                )
                .map_err(|e| e.to_string())
            }))
            .unwrap_or_else(|p| Err(format!("panic: {}", panic_message(&*p))))
        })
        .collect();
    let ok: Vec<&Road> = roads.iter().filter_map(|r| r.as_ref().ok()).collect();
    let heights: Vec<_> = ok.iter().map(|r| move |t: f64| r.heights(t)).collect();
    let runs = catch_unwind(AssertUnwindSafe(|| {
        rollsweep_model::simulate::simulate_lanes(
            &case.model,
            &case.steer,
            &heights,
            &case.integration,
        )
    }));
    let Ok(runs) = runs else {
        return jobs
            .iter()
            .map(|&j| run_job(plan, cases, j, None))
            .collect();
    };
    let mut runs = runs.iter();
    jobs.iter()
        .zip(&roads)
        .map(|(&job, road)| match road.as_ref().ok().and(runs.next()) {
            Some(run) => run_row(job, case, run, None),
            // The road's refusal, as the job alone reports it.
            None => run_job(plan, cases, job, None),
        })
        .collect()
}

/// The `validity` column's value of a run: `ok` or the assumption it left.
pub fn validity_name(s: &Summary) -> &'static str {
    s.validity.map_or(VALID, |v| v.assumption.name())
}

pub use crate::risk::VALID;

/// Parameter columns of a set of cells: numbers as f64, booleans as bool, else strings.
pub fn param_values(plan: &Plan, p: usize, cells: impl Iterator<Item = usize>) -> Values {
    let vals: Vec<&toml::Value> = cells.map(|c| &plan.cells[c].params[p]).collect();
    let numeric = plan
        .cells
        .iter()
        .all(|c| matches!(c.params[p], toml::Value::Float(_) | toml::Value::Integer(_)));
    let boolean = plan
        .cells
        .iter()
        .all(|c| matches!(c.params[p], toml::Value::Boolean(_)));
    if numeric {
        Values::F64(
            vals.iter()
                .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .collect(),
        )
    } else if boolean {
        Values::Bool(vals.iter().map(|v| v.as_bool()).collect())
    } else {
        Values::Str(vals.iter().map(|v| Some(display_value(v))).collect())
    }
}

/// The `jobs.parquet` table of `rows`.
///
/// Columns: job, cell, cell_key, label, the parameter columns, replicate, seed, status,
/// reason, t_end_s, amplitude_deg, two_wheel_lift, validity (`ok` or the first
/// assumption the run left before two-wheel lift, [`rollsweep_model::validity`]),
/// t_invalid_s (when), then every figure of [`FIGURES`] in its order; then the columns
/// of `[critical]` and, in a study with drawn parameters, the drawn values
/// ([`crate::drawn::push_drawn_columns`]).
pub fn jobs_table(plan: &Plan, rows: &[JobRow]) -> Table {
    let mut t = Table::default();
    t.push(
        "job",
        Values::U64(rows.iter().map(|r| Some(r.job.index)).collect()),
    );
    t.push(
        "cell",
        Values::U64(rows.iter().map(|r| Some(r.job.cell as u64)).collect()),
    );
    t.push(
        "cell_key",
        Values::Str(
            rows.iter()
                .map(|r| Some(plan.cells[r.job.cell].key.clone()))
                .collect(),
        ),
    );
    t.push(
        "label",
        Values::Str(
            rows.iter()
                .map(|r| plan.cells[r.job.cell].label.clone())
                .collect(),
        ),
    );
    for (p, path) in plan.param_paths.iter().enumerate() {
        t.push(
            Plan::param_column(path),
            param_values(plan, p, rows.iter().map(|r| r.job.cell)),
        );
    }
    t.push(
        "replicate",
        Values::U64(rows.iter().map(|r| Some(r.job.replicate)).collect()),
    );
    t.push(
        "seed",
        Values::U64(rows.iter().map(|r| Some(r.job.seed)).collect()),
    );
    t.push(
        "status",
        Values::Str(rows.iter().map(|r| Some(r.status.clone())).collect()),
    );
    t.push(
        "reason",
        Values::Str(rows.iter().map(|r| r.reason.clone()).collect()),
    );
    t.push(
        "t_end_s",
        Values::F64(rows.iter().map(|r| r.t_end_s).collect()),
    );
    t.push(
        "amplitude_deg",
        Values::F64(rows.iter().map(|r| Some(r.amplitude_deg)).collect()),
    );
    t.push(
        "two_wheel_lift",
        Values::Bool(
            rows.iter()
                .map(|r| r.summary.as_ref().map(|s| s.two_wheel_lift))
                .collect(),
        ),
    );
    t.push(
        "validity",
        Values::Str(
            rows.iter()
                .map(|r| r.summary.as_ref().map(|s| validity_name(s).to_string()))
                .collect(),
        ),
    );
    t.push(
        "t_invalid_s",
        Values::F64(
            rows.iter()
                .map(|r| r.summary.as_ref().and_then(|s| s.validity).map(|v| v.t_s))
                .collect(),
        ),
    );
    for f in FIGURES {
        t.push(
            f.name,
            Values::F64(
                rows.iter()
                    .map(|r| r.summary.as_ref().and_then(|s| f.value(s)))
                    .collect(),
            ),
        );
    }
    if plan.study.critical.is_some() {
        let searches: Vec<_> = rows.iter().map(|r| r.critical.as_ref()).collect();
        crate::critical::push_job_columns(&mut t, &searches);
    }
    if let Some(d) = &plan.draws {
        crate::drawn::push_drawn_columns(&mut t, d, rows.iter().map(|r| r.job.replicate));
    }
    t
}
