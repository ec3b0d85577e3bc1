//! The PyO3 glue: `rollsweep._native`, one function per [`crate::api`] function. The
//! Python package (`python/rollsweep/__init__.py`) wraps these with the documented
//! signatures, turns the JSON text into dicts and the folder into a `Study`.
//!
//! The GIL is released while anything runs. A study runs on a worker thread while the
//! calling thread waits with the GIL released, waking every 50 ms to run Python's
//! signal handlers (`check_signals`) and the progress callback: Ctrl-C (or a Jupyter
//! interrupt) sets the engine's cancel flag, the chunks being computed are dropped, the
//! written ones are kept, and `KeyboardInterrupt` is raised once the workers stopped,
//! leaving a folder that `resume=True` continues.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use arrow_array::RecordBatch;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3_arrow::PyTable;

use rollsweep_study::{Progress, StudyError};

use crate::api::{self, CaseInput, Output};

create_exception!(
    _native,
    RollsweepError,
    PyException,
    "rollsweep could not do its work (the CLI's exit code 2): an I/O error, a damaged results file."
);
create_exception!(
    _native,
    InputError,
    RollsweepError,
    "Bad input (the CLI's exit code 2): the message names the file or function, the key and the value, as the CLI's does."
);

/// The exception of an engine error: [`InputError`] for bad input, else [`RollsweepError`].
fn to_py(e: StudyError) -> PyErr {
    if e.is_input_error() {
        InputError::new_err(e.to_string())
    } else {
        RollsweepError::new_err(e.to_string())
    }
}

/// Batches as a `pyarrow.Table`, through the Arrow C stream interface (no copy).
fn to_pyarrow(
    py: Python<'_>,
    batches: Vec<RecordBatch>,
    schema: arrow_schema::SchemaRef,
) -> PyResult<Bound<'_, PyAny>> {
    PyTable::try_new(batches, schema)?.into_pyarrow(py)
}

fn case_input(case_file: Option<PathBuf>, case_json: Option<String>) -> CaseInput {
    match (case_file, case_json) {
        (Some(f), _) => CaseInput::File(f),
        (None, Some(j)) => CaseInput::Json(j),
        (None, None) => CaseInput::Default,
    }
}

/// `simulate`: (the `simulate --json` text, the trace table or None).
#[pyfunction]
#[pyo3(signature = (case_file=None, case_json=None, overrides=Vec::new(), trace=false))]
fn simulate(
    py: Python<'_>,
    case_file: Option<PathBuf>,
    case_json: Option<String>,
    overrides: Vec<(String, String)>,
    trace: bool,
) -> PyResult<(String, Option<Bound<'_, PyAny>>)> {
    let case = case_input(case_file, case_json);
    let (json, batch) = py
        .detach(|| {
            let s = api::scenario(&case, &overrides, "simulate()")?;
            api::simulate(&s, trace, "simulate()")
        })
        .map_err(to_py)?;
    let table = match batch {
        Some(b) => {
            let schema = b.schema();
            Some(to_pyarrow(py, vec![b], schema)?)
        }
        None => None,
    };
    Ok((json, table))
}

/// `road`: the profile table.
#[pyfunction]
#[pyo3(signature = (overrides, sample_dt=None))]
fn road(
    py: Python<'_>,
    overrides: Vec<(String, String)>,
    sample_dt: Option<f64>,
) -> PyResult<Bound<'_, PyAny>> {
    let batch = py
        .detach(|| {
            let s = api::scenario(&CaseInput::Default, &overrides, "road()")?;
            api::road(&s, sample_dt, "road()")
        })
        .map_err(to_py)?;
    let schema = batch.schema();
    to_pyarrow(py, vec![batch], schema)
}

/// `modal`: the `modal --json` text.
#[pyfunction]
#[pyo3(signature = (case_file=None, case_json=None, overrides=Vec::new(), with_gravity=false))]
fn modal(
    py: Python<'_>,
    case_file: Option<PathBuf>,
    case_json: Option<String>,
    overrides: Vec<(String, String)>,
    with_gravity: bool,
) -> PyResult<String> {
    let case = case_input(case_file, case_json);
    py.detach(|| {
        let s = api::scenario(&case, &overrides, "modal()")?;
        api::modal(&s, with_gravity)
    })
    .map_err(to_py)
}

/// `freq_response`: the `freq-response --json` text.
#[pyfunction]
#[pyo3(signature = (case_file=None, case_json=None, overrides=Vec::new(), road_phase_difference_deg=180.0, f_min=0.2, f_max=20.0, points=400))]
#[allow(clippy::too_many_arguments)] // the Python signature, keywords all
fn freq_response(
    py: Python<'_>,
    case_file: Option<PathBuf>,
    case_json: Option<String>,
    overrides: Vec<(String, String)>,
    road_phase_difference_deg: f64,
    f_min: f64,
    f_max: f64,
    points: usize,
) -> PyResult<String> {
    let case = case_input(case_file, case_json);
    py.detach(|| {
        let s = api::scenario(&case, &overrides, "freq_response()")?;
        api::freq_response(
            &s,
            road_phase_difference_deg,
            f_min,
            f_max,
            points,
            "freq_response()",
        )
    })
    .map_err(to_py)
}

/// `plan`: the `plan --json` text.
#[pyfunction]
#[pyo3(signature = (study, replicates=None, threads=None))]
fn plan(
    py: Python<'_>,
    study: PathBuf,
    replicates: Option<u64>,
    threads: Option<usize>,
) -> PyResult<String> {
    py.detach(|| api::plan(&study, replicates, threads))
        .map_err(to_py)
}

/// The engine's progress, read by the waiting thread; its cancel flag is Ctrl-C's.
#[derive(Debug, Default)]
struct Watch {
    total: AtomicU64,
    done: AtomicU64,
    cancel: AtomicBool,
    finished: AtomicBool,
}

impl Progress for Watch {
    fn start(&self, total: u64, done: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
    fn finish(&self) {}
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// `run`: (the run's counts as JSON text, whether outputs were written now).
/// `progress(done, total)` is called from the calling thread whenever the count moved
/// (first with total 0, before the engine has planned the run).
#[pyfunction]
#[pyo3(signature = (study, out, threads=None, replicates=None, resume=false, progress=None))]
fn run(
    py: Python<'_>,
    study: PathBuf,
    out: PathBuf,
    threads: Option<usize>,
    replicates: Option<u64>,
    resume: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<(String, bool)> {
    let pool = api::pool(threads, "run()").map_err(to_py)?;
    let watch = Watch::default();
    let outcome = std::thread::scope(|scope| -> PyResult<api::RunOutcome> {
        let worker = scope.spawn(|| {
            let r = api::run(&study, &out, replicates, resume, &pool, &watch);
            watch.finished.store(true, Ordering::Release);
            r
        });
        // The callback and the signal handlers run first, then every 50 ms, and once
        // more after the engine finished (the final count).
        let mut shown = None;
        let mut finished = false;
        let stop = loop {
            if let Some(cb) = &progress {
                let now = (
                    watch.done.load(Ordering::Relaxed),
                    watch.total.load(Ordering::Relaxed),
                );
                if shown != Some(now) {
                    shown = Some(now);
                    if let Err(e) = cb.call1(now) {
                        break Some(e);
                    }
                }
            }
            if let Err(e) = py.check_signals() {
                break Some(e);
            }
            if finished {
                break None;
            }
            finished = py.detach(|| {
                std::thread::sleep(Duration::from_millis(50));
                watch.finished.load(Ordering::Acquire)
            });
        };
        if stop.is_some() {
            watch.cancel.store(true, Ordering::Relaxed);
        }
        let result = py
            .detach(move || worker.join())
            .map_err(|_| RollsweepError::new_err("run(): the engine panicked"))?;
        match stop {
            // Interrupted (or the callback raised): that error, the folder resumable.
            Some(e) => Err(e),
            None => result.map_err(to_py),
        }
    })?;
    let stats = serde_json::to_string(&outcome.stats)
        .map_err(|e| RollsweepError::new_err(e.to_string()))?;
    Ok((stats, outcome.wrote_outputs))
}

/// Checks that `dir` holds a finished study.
#[pyfunction]
fn open(dir: PathBuf) -> PyResult<()> {
    api::open(&dir).map_err(to_py)
}

/// `jobs.parquet` or `cells.parquet` of a finished study as a `pyarrow.Table`.
#[pyfunction]
fn table<'py>(py: Python<'py>, dir: PathBuf, which: &str) -> PyResult<Bound<'py, PyAny>> {
    let which = match which {
        "jobs" => Output::Jobs,
        "cells" => Output::Cells,
        other => {
            return Err(InputError::new_err(format!(
                "table(): which = {other}: one of jobs, cells"
            )));
        }
    };
    let (batches, schema) = py.detach(|| api::table(&dir, which)).map_err(to_py)?;
    to_pyarrow(py, batches, schema)
}

/// `study.json` of a finished study, as text.
#[pyfunction]
fn manifest(py: Python<'_>, dir: PathBuf) -> PyResult<String> {
    py.detach(|| api::manifest(&dir)).map_err(to_py)
}

/// Writes report.md and the plots; returns the Markdown.
#[pyfunction]
fn report(py: Python<'_>, dir: PathBuf) -> PyResult<String> {
    py.detach(|| api::report(&dir)).map_err(to_py)
}

/// The native module `rollsweep._native`.
#[pymodule(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    rollsweep_study::alloc::keep_freed_memory();
    let py = m.py();
    m.add("RollsweepError", py.get_type::<RollsweepError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(road, m)?)?;
    m.add_function(wrap_pyfunction!(modal, m)?)?;
    m.add_function(wrap_pyfunction!(freq_response, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(open, m)?)?;
    m.add_function(wrap_pyfunction!(table, m)?)?;
    m.add_function(wrap_pyfunction!(manifest, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    Ok(())
}
