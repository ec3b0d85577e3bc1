//! The planner: a study file expanded into cells and jobs, validated before anything runs.
//!
//! Cells are the explicit `[[cell]]`s (or the base alone) times the Cartesian product of
//! the axes, in file order with the last axis varying fastest. A cell on an ISO road
//! runs `replicates` jobs (one per road realisation); a cell on a deterministic road
//! (none, periodic) runs one. Jobs are numbered cell by cell; chunk k holds jobs
//! k*chunk_size .. (k+1)*chunk_size.
//!
//! An adaptive study (`[risk.adaptive]`, see [`crate::risk`]) plans `max_replicates`
//! jobs per stochastic cell, and its chunks are the cells' batches instead: chunk k is
//! one batch of one cell (the first holds replicates 0..replicates, then `batch` each),
//! so a chunk file exists only for batches that ran, and a cell's stopping point is
//! decided from its own chunks in order. Job indices are those of the full plan, so a
//! cell that stops early leaves a gap in `job`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use rollsweep_model::{ModelError, ResolvedCase, SisMemo, TyreSpec};
use rollsweep_road::RoadSpec;

use crate::StudyError;
use crate::scenario::Scenario;
use crate::seed::{ROAD_STREAM, job_seed};
use crate::spec::risk::Adaptive;
use crate::spec::{Baseline, StudyFile, same_value};

/// A deterministic 1/N of the chunks: chunk k belongs to shard k mod N (0-based K).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 0..count.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// Parses `K/N` (0 <= K < N).
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let bad = |reason: &str| StudyError::Invalid {
            origin: "--shard".into(),
            key: "shard".into(),
            value: text.into(),
            reason: reason.into(),
        };
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 0/4"))?;
        let index: u64 = k.trim().parse().map_err(|_| bad("K is not a number"))?;
        let count: u64 = n.trim().parse().map_err(|_| bad("N is not a number"))?;
        if count == 0 || index >= count {
            return Err(bad("need 0 <= K < N (shards are numbered from 0)"));
        }
        Ok(Self { index, count })
    }

    /// True when chunk `k` is this shard's.
    pub fn owns(&self, k: u64) -> bool {
        k % self.count == self.index
    }
}

/// One cell of the plan.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Position in the plan.
    pub index: usize,
    /// Stable identity: `label=...; path=value; ...`.
    pub key: String,
    /// Explicit cell label.
    pub label: Option<String>,
    /// Value of every parameter column (see [`Plan::param_paths`]) in this cell.
    pub params: Vec<toml::Value>,
    /// The cell's scenario (seed set per job).
    pub scenario: Scenario,
    /// True on an ISO road: `replicates` jobs; else one.
    pub stochastic: bool,
    /// First job index.
    pub first_job: u64,
    /// Number of jobs.
    pub jobs: u64,
}

/// One job: a cell and a replicate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Job {
    /// Job index.
    pub index: u64,
    /// Cell index.
    pub cell: usize,
    /// Replicate.
    pub replicate: u64,
    /// Road seed.
    pub seed: u64,
}

/// An expanded, validated study.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The study as run (with any `--replicates` override applied).
    pub study: StudyFile,
    /// Where it came from (for messages).
    pub origin: String,
    /// Cells in order.
    pub cells: Vec<Cell>,
    /// Parameter columns: explicit-cell paths (sorted), then axis paths.
    pub param_paths: Vec<String>,
    /// Total jobs.
    pub total_jobs: u64,
    /// Baseline cell.
    pub baseline: Option<usize>,
    /// Content hash of the resolved study (hex): what resume, shards and merge check.
    pub study_id: String,
    /// Adaptive studies only: chunk k covers jobs `batch_starts[k]..batch_starts[k + 1]`,
    /// and the chunks of cell c are `cell_first_batch[c]..cell_first_batch[c + 1]`.
    pub batches: Option<Batches>,
    /// The study's `[report]` table, read and checked (metrics, plots, sweep axes).
    pub report: crate::spec::report::ReportSpec,
    /// Drawn parameters (`[[uncertain]]`, `[design] file`), when the study has them.
    pub draws: Option<crate::uncertain::Draws>,
}

/// The batch layout of an adaptive study (one chunk per batch of a cell).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Batches {
    /// First job of every chunk, then the total planned jobs.
    pub starts: Vec<u64>,
    /// First chunk of every cell, then the number of chunks.
    pub cell_first: Vec<u64>,
}

impl Plan {
    /// Reads the study file at `path` and plans it (`replicates` overrides the file's
    /// count): what `plan`, `run` and a cluster's status start from.
    pub fn read(path: &std::path::Path, replicates: Option<u64>) -> Result<Self, StudyError> {
        Self::new(
            StudyFile::read(path)?,
            &path.display().to_string(),
            replicates,
        )
    }

    /// Expands and validates `study`; `replicates` overrides the file's count.
    pub fn new(
        mut study: StudyFile,
        origin: &str,
        replicates: Option<u64>,
    ) -> Result<Self, StudyError> {
        let bad = |key: String, value: String, reason: String| StudyError::Invalid {
            origin: origin.into(),
            key,
            value,
            reason,
        };
        if let Some(r) = replicates {
            if r == 0 {
                return Err(bad(
                    "--replicates".into(),
                    "0".into(),
                    "must be >= 1".into(),
                ));
            }
            study.replicates = r;
        }
        let adaptive = study.risk.as_ref().and_then(|r| r.adaptive.clone());
        if let Some(a) = adaptive
            .as_ref()
            .filter(|a| study.replicates > a.max_replicates)
        {
            return Err(bad(
                "risk.adaptive.max_replicates".into(),
                a.max_replicates.to_string(),
                format!(
                    "is below replicates = {} (the first batch); raise it or lower replicates",
                    study.replicates
                ),
            ));
        }
        let explicit = study.cells.len().max(1) as u64;
        let too_many = |n: String| {
            bad(
                "axis".into(),
                n,
                format!(
                    "cells: a plan holds at most {MAX_CELLS} (each cell is planned and held in memory); split the study"
                ),
            )
        };
        let grid = study
            .axes
            .iter()
            .try_fold(1u64, |n, a| n.checked_mul(a.values.len() as u64))
            .and_then(|g| g.checked_mul(explicit))
            .filter(|&n| n <= MAX_CELLS)
            .map(|n| n / explicit)
            .ok_or_else(|| too_many(cell_count_text(&study)))?;
        let n_cells = explicit * grid;
        if n_cells > study.max_jobs {
            return Err(bad(
                "max_jobs".into(),
                study.max_jobs.to_string(),
                format!(
                    "the grid has {n_cells} cells, more than the job limit; raise max_jobs if you mean it"
                ),
            ));
        }

        let param_paths = param_paths(&study);
        let mut cells = expand_cells(&study, origin, &param_paths, grid, adaptive.as_ref())?;
        let iso = cells.iter().any(|c| c.stochastic);
        let draws = crate::uncertain::Draws::plan(&mut study, origin, iso)?;
        if let Some(d) = &draws {
            let mut first = 0u64;
            for c in cells.iter_mut() {
                c.stochastic = true;
                c.jobs = d.jobs_per_cell;
                c.first_job = first;
                first = first.saturating_add(d.jobs_per_cell);
            }
        }
        let total_jobs = count_jobs(&cells).filter(|&n| n <= study.max_jobs);
        let Some(total_jobs) = total_jobs else {
            return Err(bad(
                "max_jobs".into(),
                study.max_jobs.to_string(),
                format!(
                    "the study has {} jobs, more than the job limit; raise max_jobs or lower replicates",
                    job_count_text(&cells)
                ),
            ));
        };
        check_chunks(&study, &cells, total_jobs, adaptive.as_ref(), origin)?;
        check_work(&study, &cells, origin)?;
        check_distinct(&cells, origin)?;
        if let Some(c) = &study.critical {
            let scenarios: Vec<(&str, &Scenario)> = cells
                .iter()
                .map(|c| (c.key.as_str(), &c.scenario))
                .collect();
            c.check_cells(&scenarios, &study, origin)?;
        }
        let baseline = match &study.baseline {
            None => None,
            Some(b) => Some(find_baseline(&cells, &param_paths, b).map_err(|reason| {
                bad(
                    "baseline".into(),
                    toml::Value::try_from(b)
                        .map(|v| v.to_string())
                        .unwrap_or_default(),
                    reason,
                )
            })?),
        };
        let canonical = serde_json::to_string(&study).map_err(|source| StudyError::Json {
            path: origin.into(),
            source,
        })?;
        let study_id = hex(&Sha256::digest(canonical.as_bytes()))[..16].to_string();
        let report = crate::spec::report::ReportSpec::parse(&study.report, origin)?;
        check_sweep_axes(&report, &param_paths, origin)?;
        let batches = adaptive
            .as_ref()
            .map(|a| Batches::of(&cells, study.replicates, a, total_jobs));
        let plan = Self {
            study,
            origin: origin.into(),
            cells,
            param_paths,
            total_jobs,
            baseline,
            study_id,
            batches,
            report,
            draws,
        };
        if let Some(p) = &plan.study.paired {
            crate::spec::paired::references(&plan.param_paths, &cell_view(&plan.cells), p)
                .map_err(|(key, reason)| {
                    let value = match key {
                        "axis" => p.axis.clone(),
                        _ => p.reference.to_string(),
                    };
                    bad(format!("paired.{key}"), value, reason)
                })?;
        }
        Ok(plan)
    }

    /// Resolves every cell's case (NHTSA amplitude by SIS), in parallel, in cell order.
    /// An error names the first refused cell in cell order (the same one whatever the
    /// thread count), or `[base]` when the base scenario is refused for the same reason
    /// (a cell that overrides the faulty key has a fault of its own).
    pub fn resolve_cells(&self) -> Result<Vec<ResolvedCase>, StudyError> {
        let memo = SisMemo::default();
        let resolved: Vec<Result<ResolvedCase, (usize, ModelError)>> = self
            .cells
            .par_iter()
            .enumerate()
            .map(|(i, c)| {
                c.scenario
                    .case
                    .resolve_with(c.scenario.surface(), &memo)
                    .map_err(|e| (i, e))
            })
            .collect();
        let (i, e) = match resolved.into_iter().collect() {
            Ok(cases) => return Ok(cases),
            Err(first) => first,
        };
        let base = &self.study.base;
        let at = match base.case.resolve_on(base.surface()) {
            Err(base_error) if base_error.to_string() == e.to_string() => "[base]".to_string(),
            _ => format!("cell {}", self.cells[i].key),
        };
        Err(StudyError::Parse {
            origin: self.origin.clone(),
            message: format!("{at}: {e}"),
        })
    }

    /// The job with index `j` (< total_jobs).
    pub fn job(&self, j: u64) -> Job {
        let cell = self.cells.partition_point(|c| c.first_job <= j) - 1;
        let replicate = j - self.cells[cell].first_job;
        Job {
            index: j,
            cell,
            replicate,
            seed: self
                .draws
                .as_ref()
                .and_then(|d| d.road_seed(replicate))
                .unwrap_or_else(|| job_seed(self.study.seed, replicate, ROAD_STREAM)),
        }
    }

    /// Number of chunks (in an adaptive study: of batches, most of which may not run).
    pub fn chunks(&self) -> u64 {
        match &self.batches {
            Some(b) => b.starts.len() as u64 - 1,
            None => self.total_jobs.div_ceil(self.study.chunk_size),
        }
    }

    /// Job range of chunk `k`.
    pub fn chunk_jobs(&self, k: u64) -> std::ops::Range<u64> {
        if let Some(b) = &self.batches {
            return b.starts[k as usize]..b.starts[k as usize + 1];
        }
        let cs = self.study.chunk_size;
        (k * cs)..((k + 1) * cs).min(self.total_jobs)
    }

    /// The adaptive settings, when the study has them.
    pub fn adaptive(&self) -> Option<&Adaptive> {
        self.study.risk.as_ref().and_then(|r| r.adaptive.as_ref())
    }

    /// Column name of a parameter path (dots become underscores).
    pub fn param_column(path: &str) -> String {
        path.replace('.', "_")
    }
}

/// Each cell's label and parameters (what `[paired]` matches cells by).
pub fn cell_view(cells: &[Cell]) -> Vec<(Option<&str>, &[toml::Value])> {
    (cells.iter())
        .map(|c| (c.label.as_deref(), c.params.as_slice()))
        .collect()
}

/// Reads a dotted path in a TOML tree.
pub fn get_path<'a>(tree: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(tree, |node, part| node.get(part))
}

/// A value as written in cell keys and string columns (strings without quotes).
pub fn display_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn find_baseline(cells: &[Cell], paths: &[String], b: &Baseline) -> Result<usize, String> {
    let matches: Vec<usize> = match b {
        Baseline::Label(l) => cells
            .iter()
            .filter(|c| c.label.as_deref() == Some(l))
            .map(|c| c.index)
            .collect(),
        Baseline::Select(sel) => cells
            .iter()
            .filter(|c| {
                sel.iter().all(|(p, v)| match p.as_str() {
                    "label" => c.label.as_deref() == v.as_str(),
                    _ => paths
                        .iter()
                        .position(|q| q == p)
                        .is_some_and(|i| same_value(&c.params[i], v)),
                })
            })
            .map(|c| c.index)
            .collect(),
    };
    match matches.len() {
        1 => Ok(matches[0]),
        0 => Err("matches no cell".into()),
        n => Err(format!("matches {n} cells; it must select exactly one")),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// What `rollsweep plan` prints.
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    /// Study name.
    pub name: String,
    /// Study id.
    pub study_id: String,
    /// Cells.
    pub cells: usize,
    /// Stochastic cells.
    pub stochastic_cells: usize,
    /// Jobs.
    pub jobs: u64,
    /// Chunks.
    pub chunks: u64,
    /// Axes: path and values.
    pub axes: Vec<(String, Vec<String>)>,
    /// Explicit cell labels.
    pub labels: Vec<String>,
    /// Baseline cell key.
    pub baseline: Option<String>,
    /// What a user should know about the study's parameters
    /// ([`notes`]); absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl Plan {
    /// The plan in brief.
    pub fn summary(&self) -> PlanSummary {
        PlanSummary {
            name: self.study.name.clone(),
            study_id: self.study_id.clone(),
            cells: self.cells.len(),
            stochastic_cells: self.cells.iter().filter(|c| c.stochastic).count(),
            jobs: self.total_jobs,
            chunks: self.chunks(),
            axes: self
                .study
                .axes
                .iter()
                .map(|a| {
                    let path = crate::spec::grid::axis_paths(a).join("+");
                    (path, a.values.iter().map(display_value).collect())
                })
                .collect(),
            labels: self.study.cells.iter().map(|c| c.label.clone()).collect(),
            baseline: self.baseline.map(|b| self.cells[b].key.clone()),
            notes: notes(self),
        }
    }
}
/// The parameter columns of a study: explicit-cell paths (sorted), then axis paths.
fn param_paths(study: &StudyFile) -> Vec<String> {
    let mut param_paths: Vec<String> = Vec::new();
    for c in &study.cells {
        for p in c.set.keys() {
            if !param_paths.contains(p) {
                param_paths.push(p.clone());
            }
        }
    }
    param_paths.sort();
    for path in study.axes.iter().flat_map(crate::spec::grid::axis_paths) {
        if !param_paths.iter().any(|p| p == path) {
            param_paths.push(path.to_string());
        }
    }
    param_paths
}

pub use crate::spec::grid::MAX_CELLS;

/// The number of cells a study's grid asks for, in words (it may not fit in a u64).
fn cell_count_text(study: &StudyFile) -> String {
    let n = study
        .axes
        .iter()
        .fold(study.cells.len().max(1) as f64, |n, a| {
            n * a.values.len() as f64
        });
    big_count(n)
}

/// The number of jobs of `cells`, in words (it may not fit in a u64).
fn job_count_text(cells: &[Cell]) -> String {
    big_count(cells.iter().map(|c| c.jobs as f64).sum())
}

fn big_count(n: f64) -> String {
    if n < 1e15 {
        format!("{n:.0}")
    } else {
        format!("about {n:.2e}")
    }
}

/// The total jobs of `cells`, or None when it does not fit in a u64.
fn count_jobs(cells: &[Cell]) -> Option<u64> {
    cells.iter().try_fold(0u64, |n, c| n.checked_add(c.jobs))
}

/// The most chunks (files, and entries the runner lists) a plan may have.
pub const MAX_CHUNKS: u64 = 10_000_000;

/// Refuses a plan of more than [`MAX_CHUNKS`] chunks (before any per-chunk list is built).
fn check_chunks(
    study: &StudyFile,
    cells: &[Cell],
    total_jobs: u64,
    adaptive: Option<&Adaptive>,
    origin: &str,
) -> Result<(), StudyError> {
    let (chunks, key, value) = match adaptive {
        None => (
            total_jobs.div_ceil(study.chunk_size) as f64,
            "chunk_size",
            study.chunk_size,
        ),
        Some(a) => {
            let first = study.replicates.min(a.max_replicates);
            let per_cell = 1.0 + ((a.max_replicates - first) as f64 / a.batch as f64).ceil();
            let n = cells
                .iter()
                .map(|c| if c.stochastic { per_cell } else { 1.0 })
                .sum();
            (n, "risk.adaptive.batch", a.batch)
        }
    };
    if chunks > MAX_CHUNKS as f64 {
        return Err(StudyError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value: value.to_string(),
            reason: format!(
                "the plan would have {} chunks, more than {MAX_CHUNKS}; make chunks larger",
                big_count(chunks)
            ),
        });
    }
    Ok(())
}

/// Refuses a study whose integration steps exceed `max_steps`: jobs x steps per job,
/// plus the SIS tests that set the amplitudes (one per distinct vehicle, tyre and SIS
/// rule, up to 45 deg of road-wheel angle each).
fn check_work(study: &StudyFile, cells: &[Cell], origin: &str) -> Result<(), StudyError> {
    let drawn = study.design.is_some() || !study.uncertain.is_empty();
    let runs: f64 = cells
        .iter()
        .map(|c| {
            let i = c.scenario.case.integration_on(c.scenario.surface());
            let runs = c.jobs as f64 * crate::spec::critical::runs_per_job(study);
            runs * (i.duration_s / i.dt_s).round().max(1.0)
        })
        .sum();
    let mut sis_tests = std::collections::HashMap::new();
    for c in cells {
        let case = &c.scenario.case;
        let Some(key) = crate::uncertain::sis_key(case) else {
            continue;
        };
        let m = &case.manoeuvre;
        let dt = case.step_on(rollsweep_model::Surface::Smooth);
        let steps = 45.0 / (m.sis.rate_dps / m.steering_ratio) / dt;
        let steps = if steps.is_finite() { steps } else { 0.0 };
        // Drawn vehicles run one SIS test per job (at most; see crate::uncertain).
        let per_job = if drawn { c.jobs as f64 } else { 1.0 };
        sis_tests.insert(key, steps * per_job);
    }
    let sis_steps = sis_tests.values().sum::<f64>();
    let steps = runs + sis_steps;
    if steps > study.max_steps {
        return Err(StudyError::Invalid {
            origin: origin.into(),
            key: "max_steps".into(),
            value: format!("{:e}", study.max_steps),
            reason: format!(
                "the study needs {steps:.2e} integration steps (jobs x steps per job, plus {sis_steps:.2e} for {} SIS tests that set the amplitudes), about {:.0} core-hours at 10^6 steps/s; raise max_steps if you mean it, or lower replicates or the grid",
                sis_tests.len(),
                steps / 1e6 / 3600.0
            ),
        });
    }
    Ok(())
}

/// Refuses two cells with the same scenario (however their values were written: `54`
/// and `54.0`, a value set twice by a cell and an axis), naming both.
fn check_distinct(cells: &[Cell], origin: &str) -> Result<(), StudyError> {
    use std::hash::{BuildHasher, Hasher};
    /// Feeds JSON text into a hasher without building the string.
    struct HashWriter<H: Hasher>(H);
    impl<H: Hasher> std::io::Write for HashWriter<H> {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.write(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    // Preset names as the model knows them ("a" is "A"), looked up once per spelling.
    let mut presets: std::collections::HashMap<String, String> = Default::default();
    for c in cells {
        if let TyreSpec::Preset(name) = &c.scenario.case.tyre
            && !presets.contains_key(name)
        {
            let known = rollsweep_model::tyre::preset(name).map_or(name.clone(), |p| p.name);
            presets.insert(name.clone(), known);
        }
    }
    let effective = |s: &Scenario| effective_scenario(s, &presets);
    // A fixed hasher: the check's outcome must not depend on a random seed.
    let state =
        std::hash::BuildHasherDefault::<std::collections::hash_map::DefaultHasher>::default();
    let hashes: Vec<u64> = cells
        .par_iter()
        .map(|c| {
            let mut w = HashWriter(state.build_hasher());
            // Serialising a scenario cannot fail (no maps with non-string keys).
            let _ = serde_json::to_writer(&mut w, &effective(&c.scenario));
            w.0.finish()
        })
        .collect();
    let mut seen: std::collections::HashMap<u64, Vec<usize>> =
        std::collections::HashMap::with_capacity(cells.len());
    for (i, h) in hashes.into_iter().enumerate() {
        let same = seen.entry(h).or_default();
        let mine = effective(&cells[i].scenario);
        if let Some(&j) = same
            .iter()
            .find(|&&j| effective(&cells[j].scenario) == mine)
        {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: format!("cell {}", cells[i].key),
                value: "scenario".into(),
                reason: format!(
                    "is the same scenario as cell {} (values that differ only in how they are written, e.g. 54 and 54.0, are one value)",
                    cells[j].key
                ),
            });
        }
        same.push(i);
    }
    Ok(())
}

/// `s` as it will run: the tyre preset under its own name and the integration settings
/// the road implies written out (a cell with `dt_s = 0.01` on a flat road and one without
/// are the same cell).
fn effective_scenario(
    s: &Scenario,
    presets: &std::collections::HashMap<String, String>,
) -> Scenario {
    let mut s = s.clone();
    if let TyreSpec::Preset(name) = &s.case.tyre
        && let Some(known) = presets.get(name)
    {
        s.case.tyre = TyreSpec::Preset(known.clone());
    }
    let i = s.case.integration_on(s.surface());
    s.case.dt_s = Some(i.dt_s);
    s.case.scheme = Some(i.scheme);
    s.case.peak_samples = Some(i.peak_samples);
    s.case.road_response = Some(i.road_response);
    s
}

/// The cells of a study in plan order: explicit cells (or the base alone) times the
/// axis grid, last axis fastest; each cell's scenario checked, its parameters read, its
/// jobs counted (`max_replicates` per stochastic cell of an adaptive study). Cells are
/// built in parallel; an error names the first refused cell in plan order.
fn expand_cells(
    study: &StudyFile,
    origin: &str,
    param_paths: &[String],
    grid: u64,
    adaptive: Option<&Adaptive>,
) -> Result<Vec<Cell>, StudyError> {
    let explicit_cells: Vec<Option<&crate::spec::CellSpec>> = if study.cells.is_empty() {
        vec![None]
    } else {
        study.cells.iter().map(Some).collect()
    };
    let mut cells = Vec::new();
    for spec in explicit_cells {
        let mut s0 = study.base.clone();
        if let Some(c) = spec {
            for (path, value) in &c.set {
                s0 = s0.with_override(
                    path,
                    value.clone(),
                    &format!("{origin}: cell {:?}", c.label),
                )?;
            }
        }
        let tree0 = s0.to_value()?;
        let built: Vec<Result<Cell, StudyError>> = (0..grid)
            .into_par_iter()
            .map(|combo| grid_cell(study, origin, param_paths, spec, &s0, &tree0, combo))
            .collect();
        for cell in built {
            cells.push(cell?);
        }
    }
    exclude_cells(study, origin, param_paths, &mut cells)?;
    let mut first_job = 0u64;
    for (index, c) in cells.iter_mut().enumerate() {
        c.index = index;
        c.jobs = match (adaptive, c.stochastic) {
            (_, false) => 1,
            (None, true) => study.replicates,
            (Some(a), true) => a.max_replicates,
        };
        c.first_job = first_job;
        // An overflow is refused by the caller (count_jobs) before any index is used.
        first_job = first_job.saturating_add(c.jobs);
    }
    Ok(cells)
}

/// Drops the cells an `exclude` entry matches; refuses an entry that names no
/// parameter of the study, matches no cell, or leaves no cell.
fn exclude_cells(
    study: &StudyFile,
    origin: &str,
    param_paths: &[String],
    cells: &mut Vec<Cell>,
) -> Result<(), StudyError> {
    let bad = |i: usize, key: String, value: String, reason: String| StudyError::Invalid {
        origin: origin.into(),
        key: format!("exclude[{i}]{key}"),
        value,
        reason,
    };
    for (i, entry) in study.exclude.iter().enumerate() {
        if entry.is_empty() {
            return Err(bad(
                i,
                String::new(),
                "{}".into(),
                "excludes every cell".into(),
            ));
        }
        if let Some((k, v)) = entry
            .iter()
            .find(|(k, _)| *k != "label" && !param_paths.contains(k))
        {
            return Err(bad(
                i,
                format!(".{k}"),
                v.to_string(),
                format!(
                    "is not one of the study's parameters ({})",
                    param_paths.join(", ")
                ),
            ));
        }
        let hit = |c: &Cell| {
            crate::spec::grid::matches(entry, param_paths, &c.params, c.label.as_deref())
        };
        if !cells.iter().any(hit) {
            return Err(bad(
                i,
                String::new(),
                toml::Value::Table(entry.clone()).to_string(),
                "matches no cell".into(),
            ));
        }
        cells.retain(|c| !hit(c));
        if cells.is_empty() {
            return Err(bad(
                i,
                String::new(),
                toml::Value::Table(entry.clone()).to_string(),
                "leaves no cell".into(),
            ));
        }
    }
    Ok(())
}

/// Cell number `combo` of the grid under explicit cell `spec` (scenario `s0`, as a tree
/// `tree0`): the axis values set on the tree and the scenario read back once. When
/// that is refused, the values are applied one by one so that the error names the axis
/// (the slow path runs only on the way to an error).
fn grid_cell(
    study: &StudyFile,
    origin: &str,
    param_paths: &[String],
    spec: Option<&crate::spec::CellSpec>,
    s0: &Scenario,
    tree0: &toml::Value,
    combo: u64,
) -> Result<Cell, StudyError> {
    let mut picks = vec![0usize; study.axes.len()];
    let mut rest = combo;
    for (i, a) in study.axes.iter().enumerate().rev() {
        picks[i] = (rest % a.values.len() as u64) as usize;
        rest /= a.values.len() as u64;
    }
    let mut parts: Vec<String> = spec
        .map(|c| format!("label={}", c.label))
        .into_iter()
        .collect();
    let mut tree = tree0.clone();
    let mut fast = true;
    for (a, &k) in study.axes.iter().zip(&picks) {
        for (path, v) in crate::spec::grid::assignments(a, k) {
            fast &= crate::scenario::set_path(&mut tree, path, v.clone()).is_ok();
            parts.push(format!("{path}={}", display_value(v)));
        }
    }
    let read = if fast {
        Scenario::from_value(tree, origin).ok()
    } else {
        None
    };
    let s = match read {
        Some(s) => s,
        None => {
            let mut s = s0.clone();
            for (a, &k) in study.axes.iter().zip(&picks) {
                for (path, v) in crate::spec::grid::assignments(a, k) {
                    let at = format!("{origin}: axis {path}");
                    s = s.with_override(path, v.clone(), &at)?;
                }
            }
            s
        }
    };
    s.road.validate().map_err(|e| StudyError::Invalid {
        origin: origin.into(),
        key: format!("cell {}", parts.join("; ")),
        value: "road".into(),
        reason: e.to_string(),
    })?;
    // Outside the model's range: refused here, before the work estimate, so that the
    // message names the parameter rather than the budget it would blow; `[base]` when
    // the base scenario has the same fault (as in `Plan::resolve_cells`).
    if !s.case.allow_out_of_range
        && let Err(e) = rollsweep_model::range::check(&s.case)
    {
        let base = &study.base.case;
        let in_base =
            !base.allow_out_of_range && rollsweep_model::range::check(base).is_err_and(|b| b == e);
        let at = if in_base || parts.is_empty() {
            "[base]".to_string()
        } else {
            format!("cell {}", parts.join("; "))
        };
        return Err(StudyError::Parse {
            origin: origin.into(),
            message: format!("{at}: {e}"),
        });
    }
    // The parameters as the scenario holds them (54 written as an integer reads 54.0).
    let tree = s.to_value()?;
    let params = param_paths
        .iter()
        .map(|p| {
            get_path(&tree, p)
                .cloned()
                .unwrap_or(toml::Value::String(String::new()))
        })
        .collect();
    let stochastic = matches!(s.road, RoadSpec::Iso(_));
    Ok(Cell {
        index: 0,
        key: if parts.is_empty() {
            "base".into()
        } else {
            parts.join("; ")
        },
        label: spec.map(|c| c.label.clone()),
        params,
        scenario: s,
        stochastic,
        first_job: 0,
        jobs: 0,
    })
}

/// Checks that every `[[report.sweep]]` plots against one of the study's parameters.
fn check_sweep_axes(
    report: &crate::spec::report::ReportSpec,
    param_paths: &[String],
    origin: &str,
) -> Result<(), StudyError> {
    // A sweep's x axis is looked up among the parameters (its `over` only labels
    // the spread).
    for (i, s) in report.sweep.iter().enumerate() {
        if !param_paths.contains(&s.x) {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: format!("report.sweep[{i}].x"),
                value: s.x.clone(),
                reason: if param_paths.is_empty() {
                    "the study has no axes or cell parameters to plot against".into()
                } else {
                    format!(
                        "is not one of the study's parameters ({})",
                        param_paths.join(", ")
                    )
                },
            });
        }
    }
    Ok(())
}

impl Batches {
    /// The batch layout of an adaptive study's `cells` (`total_jobs` planned).
    fn of(cells: &[Cell], replicates: u64, a: &Adaptive, total_jobs: u64) -> Self {
        let mut starts = Vec::new();
        let mut cell_first = Vec::with_capacity(cells.len() + 1);
        let bounds = crate::risk::boundaries(replicates, a);
        for c in cells {
            cell_first.push(starts.len() as u64);
            starts.push(c.first_job);
            if c.stochastic {
                starts.extend(bounds[..bounds.len() - 1].iter().map(|b| c.first_job + b));
            }
        }
        cell_first.push(starts.len() as u64);
        starts.push(total_jobs);
        Batches { starts, cell_first }
    }
}

/// Notes for `rollsweep plan`: a varied or drawn key that enters only the rollover
/// criteria ([`crate::uncertain::CRITERIA_ONLY`]), the SIS cost of drawn vehicles, and a Sobol' design
/// whose base rows are not a power of two (its balance is then lost).
pub fn notes(plan: &Plan) -> Vec<String> {
    let mut notes = Vec::new();
    let drawn = plan
        .draws
        .as_ref()
        .map(|d| d.paths.clone())
        .unwrap_or_default();
    for p in plan.param_paths.iter().chain(&drawn) {
        if crate::uncertain::CRITERIA_ONLY.contains(&p.as_str()) {
            notes.push(format!(
                "{p} enters only the rollover criteria RCF1 and RCF2 (eqs. (17)-(21)), not the equations of motion: it changes no tyre load, state or RCF3, and no SIS amplitude (the roll moment arm is vehicle.roll_arm_m)"
            ));
        }
    }
    let Some(d) = &plan.draws else {
        return notes;
    };
    let sis = plan
        .cells
        .iter()
        .any(|c| crate::uncertain::sis_key(&c.scenario.case).is_some());
    if sis
        && d.paths.iter().any(|p| {
            !crate::uncertain::CRITERIA_ONLY.contains(&p.as_str()) && !p.starts_with("road.")
        })
    {
        notes.push("the NHTSA amplitude follows every drawn vehicle: a job whose draws change the vehicle, tyre or SIS rule runs its own SIS test (set manoeuvre.amplitude_deg to fix the amplitude instead)".into());
    }
    if matches!(plan.study.design, Some(crate::spec::uncertain::DesignSpec::Points(ref s)) if s == "sobol")
        && !plan.study.replicates.is_power_of_two()
    {
        notes.push(format!(
            "design = \"sobol\" with {} points: a power of two keeps the scrambled Sobol' set balanced",
            plan.study.replicates
        ));
    }
    notes
}
