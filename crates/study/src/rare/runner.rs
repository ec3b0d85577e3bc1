//! Subset simulation of a study's cells: every run is one job of the cell on the road of
//! its noise vector ([`rollsweep_road::noise`]).
//!
//! **Level 0 is the study itself.** Sample `i` of level 0 is the cell's replicate `i`
//! (the road of its job seed, as [`rollsweep_road::Road::seed_noise`]), and the study
//! requires `replicates = samples_per_level`, so the ordinary chunks (and jobs.parquet,
//! cells.parquet's ordinary columns) are exactly the crude Monte Carlo study of `N`
//! replicates; the levels above read level 0's metrics back from the chunk files and
//! move the roads with the conditional sampler. Their runs are conditional samples
//! (given `metric > b_j`), so they are not job rows: their aggregates are levels.parquet.
//!
//! **Seeds.** The chains' random numbers come from one seed per study,
//! `job_seed(study seed, 0, RARE_STREAM)`, the same in every cell (common random numbers,
//! as the job seeds). **Resume unit: the cell.** A cell's result is written atomically
//! to `chunks/rare-CCCCC.json` once its last level is done; a resumed run reuses the
//! cells found there (same study id) and reruns the others from their level 0, so the
//! bytes are the same whatever the interruptions or the thread count.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use rollsweep_model::ResolvedCase;
use rollsweep_model::figures::{Figure, figure};
use rollsweep_road::{Noise, Road};

use super::subset::{LimitState, Run, SubsetOptions, SubsetResult, subset_simulation};
use crate::StudyError;
use crate::job::{JobRow, run_job_on};
use crate::plan::Plan;
use crate::progress::Progress;
use crate::spec::rare::RareSpec;
use crate::store::Layout;
use crate::table::{BatchExt, atomic_write_bytes, read_parquet};

/// Seed stream of the subset simulation's Markov chains ("RARE").
pub const RARE_STREAM: u64 = 0x5241_5245;

/// A run's metric as the estimator reads it: the figure of a run that counts
/// ([`crate::risk::counts`]: it ran and stayed in the model's range until it lifted two
/// wheels), else `-inf`. A run that does not count is in no event, seeds no chain, and
/// no chain moves to it, so `rare_p` estimates P(metric > threshold and the run stays
/// in the model's range); the crude level 0's `outside_fraction` says how much that
/// can differ from P(metric > threshold).
fn estimator_metric(status: &str, validity: Option<&str>, value: Option<f64>) -> f64 {
    match value {
        Some(v) if crate::risk::counts(Some(status), validity) && v.is_finite() => v,
        _ => f64::NEG_INFINITY,
    }
}

/// One result file of a cell (`chunks/rare-CCCCC.json`).
#[derive(Debug, Serialize, Deserialize)]
struct CellFile {
    study_id: String,
    cell: usize,
    result: SubsetResult,
}

/// Where the result of `cell` is kept until the outputs are written.
pub fn cell_file(layout: &Layout, cell: usize) -> PathBuf {
    layout.chunks_dir().join(format!("rare-{cell:05}.json"))
}

/// The finished result of `cell`, if a file of this study holds it.
pub fn read_cell(plan: &Plan, layout: &Layout, cell: usize) -> Option<SubsetResult> {
    let text = std::fs::read_to_string(cell_file(layout, cell)).ok()?;
    let f: CellFile = serde_json::from_str(&text).ok()?;
    (f.study_id == plan.study_id && f.cell == cell).then_some(f.result)
}

/// A cell as a limit state on its road's noise space.
struct CellLimitState<'a> {
    plan: &'a Plan,
    cases: &'a [ResolvedCase],
    cell: usize,
    figure: &'static Figure,
    /// Level 0's metrics (the cell's replicates, from the chunk files).
    level0: Vec<f64>,
    dimension: usize,
    progress: &'a dyn Progress,
    cancelled: AtomicBool,
}

impl CellLimitState<'_> {
    /// Road parameters of the cell: spec, speed [m/s], wheelbase \[m\], duration \[s\].
    fn road(&self) -> (&rollsweep_road::RoadSpec, f64, f64, f64) {
        let s = &self.plan.cells[self.cell].scenario;
        let c = &s.case;
        (
            &s.road,
            c.speed_kmh / 3.6,
            c.vehicle.wheelbase_m(),
            c.duration_s,
        )
    }
}

impl LimitState for CellLimitState<'_> {
    fn dimension(&self) -> usize {
        self.dimension
    }

    fn metric(&self, u: &[f64], run: Run) -> f64 {
        if run.level == 0 {
            return self.level0[run.index];
        }
        if self.progress.cancelled() {
            self.cancelled.store(true, Ordering::Relaxed);
            return f64::NEG_INFINITY;
        }
        // The job fields name the cell; the road is that of `u`.
        let job = self.plan.job(self.plan.cells[self.cell].first_job);
        let row: JobRow = run_job_on(self.plan, self.cases, job, Noise::Vector(u), None);
        let value = row.summary.as_ref().and_then(|s| self.figure.value(s));
        let validity = row.summary.as_ref().map(crate::job::validity_name);
        estimator_metric(&row.status, validity, value)
    }

    fn initial_point(&self, index: usize, _seed: u64) -> Vec<f64> {
        let (spec, vx, l, t) = self.road();
        let seed = self
            .plan
            .job(self.plan.cells[self.cell].first_job + index as u64)
            .seed;
        // The cell's road was generated from these values by its level-0 job already.
        Road::seed_noise(spec, vx, l, t, seed).unwrap_or_default()
    }
}

/// Level 0's metrics of `cell` (its replicates in order), read from the chunk files.
fn level0_metrics(
    plan: &Plan,
    layout: &Layout,
    cell: usize,
    metric: &str,
) -> Result<Vec<f64>, StudyError> {
    let c = &plan.cells[cell];
    let range = c.first_job..c.first_job + c.jobs;
    let mut out = vec![f64::NEG_INFINITY; c.jobs as usize];
    for k in 0..plan.chunks() {
        let r = plan.chunk_jobs(k);
        if r.end <= range.start || r.start >= range.end {
            continue;
        }
        let path = layout.chunk(k);
        for b in read_parquet(&path)? {
            let cols = || -> Result<_, StudyError> {
                Ok((
                    b.u64_col("job")?,
                    b.str_col("status")?,
                    b.str_col("validity")?,
                    b.f64_col(metric)?,
                ))
            };
            let (job, status, validity, value) = cols().map_err(|e| e.in_file(&path))?;
            for i in 0..b.num_rows() {
                if range.contains(&job[i]) {
                    let s = status[i].as_deref().unwrap_or("");
                    out[(job[i] - range.start) as usize] =
                        estimator_metric(s, validity[i].as_deref(), value[i]);
                }
            }
        }
    }
    Ok(out)
}

/// Runs the subset simulation of every stochastic cell of a `[rare]` study whose result
/// is not in `chunks/` yet (cells in parallel, each parallel within its levels), after
/// the ordinary chunks (level 0) are complete.
pub fn run_cells(
    plan: &Plan,
    cases: &[ResolvedCase],
    layout: &Layout,
    rare: &RareSpec,
    progress: &dyn Progress,
) -> Result<(), StudyError> {
    let figure = figure(&rare.metric).ok_or_else(|| StudyError::Invalid {
        origin: plan.origin.clone(),
        key: "rare.metric".into(),
        value: rare.metric.clone(),
        reason: "not a per-job figure".into(),
    })?;
    let seed = crate::seed::job_seed(plan.study.seed, 0, RARE_STREAM);
    let todo: Vec<usize> = (0..plan.cells.len())
        .filter(|&c| plan.cells[c].stochastic && read_cell(plan, layout, c).is_none())
        .collect();
    todo.par_iter().try_for_each(|&c| {
        let cell = &plan.cells[c];
        let sc = &cell.scenario;
        let dimension = Road::noise_dimension(
            &sc.road,
            sc.case.speed_kmh / 3.6,
            sc.case.vehicle.wheelbase_m(),
            sc.case.duration_s,
        )?;
        let ls = CellLimitState {
            plan,
            cases,
            cell: c,
            figure,
            level0: level0_metrics(plan, layout, c, &rare.metric)?,
            dimension,
            progress,
            cancelled: AtomicBool::new(false),
        };
        let options = SubsetOptions {
            threshold: rare.threshold,
            samples_per_level: rare.samples_per_level,
            level_probability: rare.level_probability,
            max_levels: rare.max_levels,
            seed,
        };
        let result = subset_simulation(&ls, &options);
        if ls.cancelled.load(Ordering::Relaxed) {
            return Err(StudyError::Interrupted {
                dir: layout.dir().to_path_buf(),
            });
        }
        let file = CellFile {
            study_id: plan.study_id.clone(),
            cell: c,
            result,
        };
        let path = cell_file(layout, c);
        let text = serde_json::to_string(&file).map_err(|source| StudyError::Json {
            path: path.clone(),
            source,
        })?;
        atomic_write_bytes(&path, text.as_bytes())
    })
}
