//! The reducer: chunk files -> `jobs.parquet` (one row group per chunk, in job order),
//! `cells.parquet` (statistics per cell) and `study.json` (manifest). Streams chunk by
//! chunk: memory is bounded by the largest cell, not by the number of jobs. The outputs
//! depend only on the chunk contents, so they are byte-identical whatever the thread
//! count, resume history or shard split.

use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use rollsweep_model::figures::CELL_FIGURES;

use crate::StudyError;
use crate::job::param_values;
use crate::plan::Plan;
use crate::risk::{Stop, event, half_width, stopping_point};
use crate::spec::risk::{RiskSpec, probability_column};
use crate::spill::Spill;
use crate::stats::{Describe, Proportion, wilson};
use crate::store::Layout;
use crate::table::{
    BatchExt, Table, Values, atomic_write, atomic_write_bytes, parquet_writer, read_parquet,
};

/// Statistics of one cell.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CellStats {
    /// Jobs in the cell.
    pub n_jobs: u64,
    /// Jobs that ran to the end (or stopped at lift-off as asked).
    pub n_ok: u64,
    /// Diverged jobs.
    pub n_diverged: u64,
    /// Failed jobs.
    pub n_failed: u64,
    /// Ok jobs that stayed in the model's range until two-wheel lift, if any
    /// ([`crate::risk::counts`]): the jobs the probabilities count.
    pub n_valid: u64,
    /// Ok jobs that left the model's range first (`validity` not `ok`).
    pub n_invalid: u64,
    /// Invalid jobs per assumption they left, and diverged jobs, largest first.
    pub outside_reasons: Vec<(String, u64)>,
    /// Valid jobs with two-wheel lift-off.
    pub n_two_wheel_lift: u64,
    /// Per metric of [`CELL_FIGURES`].
    pub describe: Vec<Describe>,
    /// Per metric: paired relative change against the baseline [%].
    pub rel_change_pct: Vec<Describe>,
    /// Risk figures (studies with `[risk]` only).
    pub risk: Option<RiskStats>,
    /// Critical-value distribution (studies with `[critical]` only).
    pub critical: Option<crate::critical::CriticalStats>,
    /// Against the reference cell (studies with `[paired]`, cells that have one).
    pub paired: Option<crate::paired::PairedStats>,
}

/// The risk figures of one cell (see [`crate::risk`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RiskStats {
    /// P(metric > t) per threshold, with its Wilson interval.
    pub exceed: Vec<Proportion>,
    /// Tail quantiles (p01, p99) of the risk metric and of peak RCF3, by column stem.
    pub tails: Vec<Tail>,
    /// Adaptive studies: why the cell stopped (None for a deterministic cell, which
    /// runs once), the target's events and counted jobs, and its Wilson half-width.
    pub adaptive: Option<AdaptiveStop>,
}

/// A metric's tail quantiles: column stem, p01, p99.
pub type Tail = (String, Option<f64>, Option<f64>);

/// Where an adaptive cell stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveStop {
    /// Why (None: a deterministic cell).
    pub stop: Option<Stop>,
    /// Target events.
    pub k: usize,
    /// Counted jobs.
    pub n: usize,
    /// Wilson half-width of the target at the stop.
    pub half_width: Option<f64>,
}

/// The metrics whose p01 / p99 a risk study adds: its metric, then peak RCF3.
pub fn tail_metrics(risk: &RiskSpec) -> Vec<&str> {
    let mut v = vec![risk.metric.as_str()];
    if risk.metric != "peak_rcf3" {
        v.push("peak_rcf3");
    }
    v
}

/// A cell's jobs by replicate, for the comparisons that pair replicates: the baseline's
/// relative changes, `[paired]` (both cells), `[critical]` (the searches). 16 bytes per
/// replicate and figure of [`CELL_FIGURES`] where the values are kept, 1 byte for the
/// lift, 24 for a search.
#[derive(Debug, Clone, Default)]
struct PerJob {
    /// Per figure, per replicate (None where the job was not ok); empty when not kept.
    values: Vec<Vec<Option<f64>>>,
    /// Two-wheel lift of each job that counts towards the probabilities, None for one
    /// that does not ([`crate::risk::counts`]); the paired McNemar tests pair these.
    lift: Vec<Option<bool>>,
    /// `[critical]` studies: value, status, multiple per replicate.
    critical: Vec<Search>,
}

impl PerJob {
    fn push(&mut self, job: &JobOutcome, keep_values: bool) {
        self.critical.extend(job.search);
        if keep_values {
            if self.values.is_empty() {
                self.values = vec![Vec::new(); CELL_FIGURES.len()];
            }
            let ok = job.ok();
            for (m, v) in job.values.iter().enumerate() {
                self.values[m].push(if ok { *v } else { None });
            }
            self.lift.push(job.counted().then_some(job.lift));
        }
    }

    /// The paired comparison's view: lift per replicate where the job counts, the
    /// searches.
    fn sample(&self) -> crate::paired::Sample<'_> {
        crate::paired::Sample {
            values: &self.values,
            lift: &self.lift,
            critical: &self.critical,
        }
    }
}

/// What the reducer keeps of the cell whose jobs are streaming past: counts, each
/// figure's finite values in a [`Spill`] (bounded memory, exact statistics), and the
/// per-replicate vectors only where a comparison pairs replicates ([`PerJob`]) or an
/// adaptive cell replays its stopping rule (1 byte per replicate).
#[derive(Debug)]
struct CellAcc {
    cell: usize,
    n_jobs: u64,
    n_ok: u64,
    n_diverged: u64,
    n_failed: u64,
    n_valid: u64,
    n_invalid: u64,
    n_two_wheel_lift: u64,
    /// Ok jobs that left the model's range, per assumption.
    left: std::collections::BTreeMap<String, u64>,
    /// Per figure: the ok jobs' finite values.
    values: Vec<Spill>,
    /// Per figure: the paired relative change against the baseline [%] (empty without
    /// a baseline).
    rel: Vec<Spill>,
    /// `[risk]`: counted jobs with a finite risk metric, and how many exceed each
    /// threshold.
    risk_n: usize,
    risk_k: Vec<usize>,
    /// Adaptive studies: each job's target event ([`event`]).
    events: Vec<Option<bool>>,
    per_job: PerJob,
}

/// The reducer's view of the study while it streams the cells.
struct Reducer<'a> {
    plan: &'a Plan,
    /// The baseline cell's jobs (studies with a baseline).
    baseline: Option<&'a PerJob>,
    /// The `[paired]` reference of every cell, and the reference cells' jobs.
    references: &'a [Option<usize>],
    loaded: &'a std::collections::BTreeMap<usize, PerJob>,
    /// Where cells larger than `cap` values per figure spill their sorted runs.
    spill_dir: std::sync::Arc<Path>,
    cap: usize,
    /// `[risk]`: the metric's index in [`CELL_FIGURES`] and the spec.
    risk: Option<(usize, &'a RiskSpec)>,
}

impl JobOutcome<'_> {
    fn ok(&self) -> bool {
        self.status == "ok" || self.status == "stopped_at_lift_off"
    }

    fn counted(&self) -> bool {
        crate::risk::counts(Some(self.status), self.validity)
    }
}

/// One jobs.parquet row as the reducer reads it.
struct JobOutcome<'a> {
    cell: usize,
    status: &'a str,
    validity: Option<&'a str>,
    lift: bool,
    values: Vec<Option<f64>>,
    search: Option<Search>,
}

/// The `[risk]` threshold events as (index into [`CELL_FIGURES`], t), for the paired
/// McNemar tests (empty without `[risk]`).
fn risk_events(plan: &Plan) -> Vec<(usize, f64)> {
    let Some(r) = &plan.study.risk else {
        return Vec::new();
    };
    let m = CELL_FIGURES
        .iter()
        .position(|x| *x == r.metric)
        .unwrap_or(0);
    r.thresholds.iter().map(|&t| (m, t)).collect()
}

/// Reads chunk `k` of `plan` at `path`, after checking it against its record
/// ([`Layout::verify_chunk`]) and that its rows are the chunk's jobs in order, feeding
/// every row to `sink`.
fn read_chunk_into(
    plan: &Plan,
    k: u64,
    path: &Path,
    mut sink: impl FnMut(JobOutcome) -> Result<(), StudyError>,
) -> Result<Vec<arrow_array::RecordBatch>, StudyError> {
    let folder = path
        .parent()
        .and_then(Path::parent)
        .unwrap_or(Path::new("."));
    Layout::new(folder)
        .verify_chunk(plan, k)
        .map_err(|why| StudyError::corrupt(path, why))?;
    let batches = read_parquet(path)?;
    let mut expected = plan.chunk_jobs(k);
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    if rows as u64 != expected.end - expected.start {
        return Err(StudyError::corrupt(
            path,
            format!(
                "holds {rows} rows for jobs {}..{}",
                expected.start, expected.end
            ),
        ));
    }
    for b in &batches {
        let jobs = b.u64_col("job").map_err(|e| e.in_file(path))?;
        if let Some((&got, want)) = jobs.iter().zip(expected.by_ref()).find(|(g, w)| **g != *w) {
            return Err(StudyError::corrupt(
                path,
                format!("holds job {got} where job {want} belongs"),
            ));
        }
    }
    if !expected.is_empty() {
        return Err(StudyError::corrupt(
            path,
            format!("ends before jobs {}..{}", expected.start, expected.end),
        ));
    }
    let columns = |b: &arrow_array::RecordBatch| -> Result<_, StudyError> {
        let cols: Vec<Vec<Option<f64>>> = CELL_FIGURES
            .iter()
            .map(|m| b.f64_col(m))
            .collect::<Result<_, _>>()?;
        Ok((
            b.u64_col("cell")?,
            b.str_col("status")?,
            b.str_col("validity")?,
            b.bool_col("two_wheel_lift")?,
            cols,
        ))
    };
    for b in &batches {
        let (cells, status, validity, lift, cols) = columns(b).map_err(|e| e.in_file(path))?;
        let searches = match plan.study.critical {
            Some(_) => Some(crate::critical::read_job_columns(b).map_err(|e| e.in_file(path))?),
            None => None,
        };
        for row in 0..b.num_rows() {
            sink(JobOutcome {
                cell: cells[row] as usize,
                status: status[row].as_deref().unwrap_or(""),
                validity: validity[row].as_deref(),
                lift: lift[row].unwrap_or(false),
                values: cols.iter().map(|c| c[row]).collect(),
                search: searches.as_ref().map(|s| s[row]),
            })?;
        }
    }
    Ok(batches)
}

/// One job's critical search as read back: value, status, multiple.
type Search = (Option<f64>, crate::critical::SearchStatus, bool);

impl Reducer<'_> {
    fn new_cell(&self, cell: usize) -> CellAcc {
        let spills = |kind: u64| -> Vec<Spill> {
            (0..CELL_FIGURES.len() as u64)
                .map(|m| {
                    Spill::new(
                        self.spill_dir.clone(),
                        (cell as u64 * 2 + kind) * 64 + m,
                        self.cap,
                    )
                })
                .collect()
        };
        CellAcc {
            cell,
            n_jobs: 0,
            n_ok: 0,
            n_diverged: 0,
            n_failed: 0,
            n_valid: 0,
            n_invalid: 0,
            n_two_wheel_lift: 0,
            left: Default::default(),
            values: spills(0),
            rel: if self.baseline.is_some() {
                spills(1)
            } else {
                Vec::new()
            },
            risk_n: 0,
            risk_k: vec![0; self.risk.map_or(0, |(_, r)| r.thresholds.len())],
            events: Vec::new(),
            per_job: PerJob::default(),
        }
    }

    fn push(&self, acc: &mut CellAcc, job: JobOutcome) -> Result<(), StudyError> {
        let r = acc.n_jobs as usize;
        acc.n_jobs += 1;
        let ok = job.ok();
        let counted = job.counted();
        match job.status {
            "ok" | "stopped_at_lift_off" => acc.n_ok += 1,
            "diverged" => acc.n_diverged += 1,
            "failed" => acc.n_failed += 1,
            _ => {}
        }
        if ok && !counted {
            acc.n_invalid += 1;
            *acc.left
                .entry(job.validity.unwrap_or("unknown").to_string())
                .or_default() += 1;
        }
        if counted {
            acc.n_valid += 1;
            acc.n_two_wheel_lift += u64::from(job.lift);
        }
        let value = |m: usize| if ok { job.values[m] } else { None };
        for m in 0..CELL_FIGURES.len() {
            if let Some(x) = value(m) {
                acc.values[m].push(x)?;
            }
            if let Some(b) = self.baseline {
                let y = crate::paired::partner(&b.values[m], r).flatten();
                if let (Some(x), Some(y)) = (value(m), y)
                    && y != 0.0
                {
                    acc.rel[m].push(100.0 * (x / y - 1.0))?;
                }
            }
        }
        if let Some((m, risk)) = self.risk {
            if let Some(x) = value(m).filter(|x| counted && x.is_finite()) {
                acc.risk_n += 1;
                for (k, &t) in acc.risk_k.iter_mut().zip(&risk.thresholds) {
                    *k += usize::from(x > t);
                }
            }
            if self.plan.adaptive().is_some() {
                let target = risk
                    .target()
                    .unwrap_or(crate::spec::risk::Target::TwoWheelLift);
                acc.events.push(event(
                    target,
                    &risk.thresholds,
                    counted,
                    counted && job.lift,
                    value(m),
                ));
            }
        }
        acc.per_job.push(&job, self.references[acc.cell].is_some());
        Ok(())
    }

    fn risk_stats(&self, acc: &CellAcc, tails: Vec<Tail>) -> RiskStats {
        let exceed = acc.risk_k.iter().map(|&k| wilson(k, acc.risk_n)).collect();
        let adaptive = self.plan.adaptive().map(|a| {
            let events = &acc.events;
            let (k, n) = (
                events.iter().flatten().filter(|e| **e).count(),
                events.iter().flatten().count(),
            );
            let stop = self.plan.cells[acc.cell]
                .stochastic
                .then(|| stopping_point(events, self.plan.study.replicates, a).1);
            AdaptiveStop {
                stop,
                k,
                n,
                half_width: half_width(k, n),
            }
        });
        RiskStats {
            exceed,
            tails,
            adaptive,
        }
    }

    fn finish(&self, mut acc: CellAcc) -> Result<CellStats, StudyError> {
        let plan = self.plan;
        // The risk study's p01 / p99 come from the same sorted values as the figure's
        // other statistics.
        let tail_index: Vec<(String, usize)> = self.risk.map_or_else(Vec::new, |(_, r)| {
            tail_metrics(r)
                .into_iter()
                .map(|name| {
                    let i = CELL_FIGURES.iter().position(|x| *x == name).unwrap_or(0);
                    (name.to_string(), i)
                })
                .collect()
        });
        let mut describe_all = Vec::with_capacity(CELL_FIGURES.len());
        let mut tail_q: Vec<Option<(f64, f64)>> = vec![None; CELL_FIGURES.len()];
        for (m, sample) in acc.values.iter_mut().enumerate() {
            let extra: &[f64] = if tail_index.iter().any(|(_, i)| *i == m) {
                &[0.01, 0.99]
            } else {
                &[]
            };
            let (d, q) = sample.describe(extra)?;
            if let [lo, hi] = q[..] {
                tail_q[m] = Some((lo, hi));
            }
            describe_all.push(d);
        }
        let rel = match self.baseline {
            None => vec![Describe::default(); CELL_FIGURES.len()],
            Some(_) => acc
                .rel
                .iter_mut()
                .map(|s| s.describe(&[]).map(|d| d.0))
                .collect::<Result<_, _>>()?,
        };
        let mut reasons: std::collections::BTreeMap<&str, u64> =
            acc.left.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        if acc.n_diverged > 0 {
            reasons.insert("diverged", acc.n_diverged);
        }
        let mut outside_reasons: Vec<(String, u64)> = reasons
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        outside_reasons.sort_by_key(|r| std::cmp::Reverse(r.1));
        let risk = plan.study.risk.as_ref().map(|_| {
            let tails = tail_index
                .iter()
                .map(|(name, i)| {
                    let q = tail_q[*i];
                    (name.clone(), q.map(|q| q.0), q.map(|q| q.1))
                })
                .collect();
            self.risk_stats(&acc, tails)
        });
        Ok(CellStats {
            n_jobs: acc.n_jobs,
            n_ok: acc.n_ok,
            n_valid: acc.n_valid,
            n_invalid: acc.n_invalid,
            outside_reasons,
            n_diverged: acc.n_diverged,
            n_failed: acc.n_failed,
            n_two_wheel_lift: acc.n_two_wheel_lift,
            describe: describe_all,
            rel_change_pct: rel,
            risk,
            critical: (plan.study.critical.as_ref())
                .map(|_| crate::critical::cell_stats(&acc.per_job.critical)),
            paired: self.references[acc.cell].map(|y| {
                crate::paired::compare(
                    y,
                    acc.per_job.sample(),
                    self.loaded[&y].sample(),
                    &risk_events(plan),
                )
            }),
        })
    }
}

/// Share of a cell's jobs outside the model's range above which the cell is marked
/// (`outside_range`) in cells.parquet, in every table and heat map of the report.
pub const OUTSIDE_LIMIT: f64 = 0.05;

impl CellStats {
    /// Share of the cell's jobs outside the model's range: invalid or diverged, of the
    /// jobs that ran (failed jobs are errors, not results). None without such jobs.
    pub fn outside_fraction(&self) -> Option<f64> {
        let ran = self.n_jobs - self.n_failed;
        (ran > 0).then(|| (self.n_invalid + self.n_diverged) as f64 / ran as f64)
    }

    /// More than [`OUTSIDE_LIMIT`] of the jobs left the model's range.
    pub fn outside_range(&self) -> bool {
        self.outside_fraction().is_some_and(|f| f > OUTSIDE_LIMIT)
    }

    /// `contact_tension 40, diverged 2`: why jobs left the range, largest first ("" if
    /// none did).
    pub fn outside_text(&self) -> String {
        self.outside_reasons
            .iter()
            .map(|(why, n)| format!("{why} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Checksums and counts of the outputs (the manifest's `outputs`).
#[derive(Debug, Clone, Serialize)]
pub struct OutputFile {
    /// File name.
    pub file: String,
    /// Rows.
    pub rows: u64,
    /// SHA-256 of the bytes.
    pub sha256: String,
}

/// The `study.json` manifest.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    /// Tool name.
    pub tool: &'static str,
    /// Tool version.
    pub version: &'static str,
    /// The seed -> road mapping's version ([`rollsweep_road::ROAD_GENERATOR_VERSION`]):
    /// the same seeds give the same roads only within one version.
    pub road_generator_version: u32,
    /// Study name.
    pub name: String,
    /// Study id.
    pub study_id: String,
    /// Cells.
    pub cells: usize,
    /// Jobs.
    pub jobs: u64,
    /// Jobs not ok (failed or diverged).
    pub jobs_not_ok: u64,
    /// Failed jobs (the model or road refused the job, or it panicked).
    pub jobs_failed: u64,
    /// Diverged jobs (the run left the model's range; a result, not an error).
    pub jobs_diverged: u64,
    /// Ok jobs that left an assumption of the model before two-wheel lift
    /// (`validity` not `ok`).
    pub jobs_invalid: u64,
    /// Cells with more than [`OUTSIDE_LIMIT`] of their jobs outside the model's range.
    pub cells_outside_range: Vec<String>,
    /// Adaptive cells that reached their budget without a single event (their
    /// probability is only bounded; the rare-event mode estimates it).
    pub cells_no_event_at_budget: Vec<String>,
    /// Output files.
    pub outputs: Vec<OutputFile>,
    /// SHA-256 over the outputs' hashes: one number for "same results".
    pub content_hash: String,
    /// The resolved study.
    pub study: serde_json::Value,
}

/// Builds the final outputs in `out` from the chunk files (indexed by chunk).
pub fn finalize(plan: &Plan, chunks: &[PathBuf], out: &Path) -> Result<Manifest, StudyError> {
    if chunks.len() as u64 != plan.chunks() {
        return Err(StudyError::corrupt(
            Layout::new(out).chunks_dir(),
            format!("{} chunk files for {} chunks", chunks.len(), plan.chunks()),
        ));
    }
    let indexed: Vec<(u64, PathBuf)> = chunks
        .iter()
        .cloned()
        .enumerate()
        .map(|(k, p)| (k as u64, p))
        .collect();
    finalize_chunks(plan, &indexed, out)
}

/// Builds the final outputs from the chunks that ran, as (chunk index, file) in chunk
/// order: every chunk of an ordinary study, the batches each cell used in an adaptive
/// one.
pub fn finalize_chunks(
    plan: &Plan,
    chunks: &[(u64, PathBuf)],
    out: &Path,
) -> Result<Manifest, StudyError> {
    // The baseline cell's values first, for the paired relative changes, and the
    // reference cells of `[paired]`.
    let references = match &plan.study.paired {
        Some(spec) => crate::paired::references(plan, spec)
            .map_err(|(_, why)| StudyError::corrupt(out, format!("[paired]: {why}")))?,
        None => vec![None; plan.cells.len()],
    };
    let wanted: std::collections::BTreeSet<usize> = plan
        .baseline
        .into_iter()
        .chain(references.iter().flatten().copied())
        .collect();
    let loaded = load_cells(plan, chunks, &wanted)?;
    let layout = Layout::new(out);
    let spill_dir = layout.reduce_spill_dir();
    let reducer = Reducer {
        plan,
        baseline: plan.baseline.map(|b| &loaded[&b]),
        references: &references,
        loaded: &loaded,
        spill_dir: std::sync::Arc::from(spill_dir.as_path()),
        cap: spill_cap(),
        risk: plan.study.risk.as_ref().map(|r| {
            let m = CELL_FIGURES
                .iter()
                .position(|x| *x == r.metric)
                .unwrap_or(0);
            (m, r)
        }),
    };
    let streamed = stream_cells(&reducer, chunks, &layout);
    // The runs of every cell are gone with their samples; the folder goes too.
    let _ = std::fs::remove_dir(&spill_dir);
    let (mut stats, rows) = streamed?;
    let jobs_path = layout.jobs();
    if plan.study.critical.is_some() {
        let no_road = crate::critical::no_road_values(plan);
        for (s, v) in stats.iter_mut().zip(no_road) {
            if let Some(c) = &mut s.critical {
                c.no_road = v;
            }
        }
    }
    if stats.len() != plan.cells.len() {
        return Err(StudyError::corrupt(
            layout.chunks_dir(),
            format!(
                "{} cells in the chunks, {} in the plan",
                stats.len(),
                plan.cells.len()
            ),
        ));
    }

    let cells_path = layout.cells();
    let mut cells = cells_table(plan, &stats);
    let rare = crate::rare::outputs::RareOutputs::read(plan, &layout)?;
    if let Some(r) = &rare {
        r.push_cell_columns(&mut cells);
    }
    cells.write_parquet(&cells_path)?;
    let jobs_failed = stats.iter().map(|s| s.n_failed).sum::<u64>();
    let jobs_diverged = stats.iter().map(|s| s.n_diverged).sum::<u64>();
    let keys = |pick: &dyn Fn(&CellStats) -> bool| -> Vec<String> {
        stats
            .iter()
            .zip(&plan.cells)
            .filter(|(s, _)| pick(s))
            .map(|(_, c)| c.key.clone())
            .collect()
    };
    let cells_outside_range = keys(&|s| s.outside_range());
    let cells_no_event_at_budget = keys(&|s| {
        s.risk
            .as_ref()
            .and_then(|r| r.adaptive)
            .is_some_and(|a| a.stop == Some(Stop::Budget) && a.k == 0)
    });
    let mut outputs = vec![
        output_file(&jobs_path, rows)?,
        output_file(&cells_path, plan.cells.len() as u64)?,
    ];
    if let Some(r) = &rare {
        outputs.push(output_file(
            &r.write_levels(plan, &layout)?,
            r.level_rows(),
        )?);
    }
    if let Some((path, n)) = crate::drawn::write_sensitivity(plan, out)? {
        outputs.push(output_file(&path, n)?);
    }
    let mut h = Sha256::new();
    for o in &outputs {
        h.update(o.sha256.as_bytes());
    }
    let json = |source| StudyError::Json {
        path: layout.manifest(),
        source,
    };
    let manifest = Manifest {
        tool: "rollsweep",
        version: env!("CARGO_PKG_VERSION"),
        road_generator_version: rollsweep_road::ROAD_GENERATOR_VERSION,
        name: plan.study.name.clone(),
        study_id: plan.study_id.clone(),
        cells: plan.cells.len(),
        jobs: rows,
        jobs_not_ok: jobs_failed + jobs_diverged,
        jobs_failed,
        jobs_diverged,
        jobs_invalid: stats.iter().map(|s| s.n_invalid).sum(),
        cells_outside_range,
        cells_no_event_at_budget,
        content_hash: hex(&h.finalize()),
        outputs,
        study: serde_json::to_value(&plan.study).map_err(json)?,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(json)?;
    atomic_write_bytes(&layout.manifest(), text.as_bytes())?;
    Ok(manifest)
}

/// Values a cell holds in memory per figure before it spills a sorted run:
/// [`crate::spill::DEFAULT_CAP`], or `ROLLSWEEP_REDUCE_SPILL_CAP` (a test hook that
/// forces the spilling path on small cells; the outputs are the same either way).
fn spill_cap() -> usize {
    std::env::var("ROLLSWEEP_REDUCE_SPILL_CAP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(crate::spill::DEFAULT_CAP)
}

/// Streams the chunks into `jobs.parquet` and every cell's statistics, one cell at a
/// time (a cell is finished at its last job); returns the statistics and the rows.
fn stream_cells(
    reducer: &Reducer,
    chunks: &[(u64, PathBuf)],
    layout: &Layout,
) -> Result<(Vec<CellStats>, u64), StudyError> {
    let plan = reducer.plan;
    let jobs_path = layout.jobs();
    let mut stats: Vec<CellStats> = Vec::with_capacity(plan.cells.len());
    let mut current = reducer.new_cell(0);
    let mut rows = 0u64;
    atomic_write(&jobs_path, |file| {
        let mut writer = None;
        for (k, path) in chunks {
            let batches = read_chunk_into(plan, *k, path, |job| {
                if job.cell != current.cell {
                    let done = std::mem::replace(&mut current, reducer.new_cell(job.cell));
                    if done.cell != stats.len() {
                        return Err(StudyError::corrupt(path, "cells out of order"));
                    }
                    stats.push(reducer.finish(done)?);
                }
                reducer.push(&mut current, job)
            })?;
            for b in &batches {
                rows += b.num_rows() as u64;
                let w = match &mut writer {
                    Some(w) => w,
                    None => {
                        let file = file.try_clone().map_err(StudyError::io(&jobs_path))?;
                        writer.insert(parquet_writer(file, b.schema(), &jobs_path)?)
                    }
                };
                w.write(b).map_err(StudyError::parquet(&jobs_path))?;
            }
            if let Some(w) = &mut writer {
                w.flush().map_err(StudyError::parquet(&jobs_path))?;
            }
        }
        match writer {
            Some(w) => w
                .close()
                .map(|_| ())
                .map_err(StudyError::parquet(&jobs_path)),
            // Never an empty jobs.parquet: a plan has at least one job.
            None => Err(StudyError::corrupt(&jobs_path, "no chunk holds any job")),
        }
    })?;
    stats.push(reducer.finish(current)?);
    Ok((stats, rows))
}

/// The values of the cells `wanted`, read from the chunks that hold their jobs.
fn load_cells(
    plan: &Plan,
    chunks: &[(u64, PathBuf)],
    wanted: &std::collections::BTreeSet<usize>,
) -> Result<std::collections::BTreeMap<usize, PerJob>, StudyError> {
    let mut loaded: std::collections::BTreeMap<usize, PerJob> =
        wanted.iter().map(|&c| (c, PerJob::default())).collect();
    let holds = |k: u64| {
        let r = plan.chunk_jobs(k);
        wanted.iter().any(|&c| {
            let cell = &plan.cells[c];
            r.start < cell.first_job + cell.jobs && cell.first_job < r.end
        })
    };
    for (k, path) in chunks.iter().filter(|(k, _)| holds(*k)) {
        read_chunk_into(plan, *k, path, |job| {
            if let Some(acc) = loaded.get_mut(&job.cell) {
                acc.push(&job, true);
            }
            Ok(())
        })?;
    }
    Ok(loaded)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn output_file(path: &Path, rows: u64) -> Result<OutputFile, StudyError> {
    // Streamed: jobs.parquet of a million-job study is hundreds of MB.
    let (_, sha256) = crate::store::file_sha256(path).map_err(StudyError::io(path))?;
    Ok(OutputFile {
        file: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        rows,
        sha256,
    })
}

/// The `cells.parquet` table.
pub fn cells_table(plan: &Plan, stats: &[CellStats]) -> Table {
    let mut t = Table::default();
    let all = || 0..plan.cells.len();
    t.push("cell", Values::U64(all().map(|c| Some(c as u64)).collect()));
    t.push(
        "cell_key",
        Values::Str(plan.cells.iter().map(|c| Some(c.key.clone())).collect()),
    );
    t.push(
        "label",
        Values::Str(plan.cells.iter().map(|c| c.label.clone()).collect()),
    );
    for (p, path) in plan.param_paths.iter().enumerate() {
        t.push(Plan::param_column(path), param_values(plan, p, all()));
    }
    t.push(
        "stochastic",
        Values::Bool(plan.cells.iter().map(|c| Some(c.stochastic)).collect()),
    );
    t.push(
        "is_baseline",
        Values::Bool(all().map(|c| Some(plan.baseline == Some(c))).collect()),
    );
    let u = |f: fn(&CellStats) -> u64| Values::U64(stats.iter().map(|s| Some(f(s))).collect());
    t.push("n_jobs", u(|s| s.n_jobs));
    t.push("n_ok", u(|s| s.n_ok));
    t.push("n_diverged", u(|s| s.n_diverged));
    t.push("n_failed", u(|s| s.n_failed));
    t.push("n_valid", u(|s| s.n_valid));
    t.push("n_invalid", u(|s| s.n_invalid));
    t.push(
        "outside_fraction",
        Values::F64(stats.iter().map(CellStats::outside_fraction).collect()),
    );
    t.push(
        "outside_range",
        Values::Bool(stats.iter().map(|s| Some(s.outside_range())).collect()),
    );
    t.push(
        "outside_reasons",
        Values::Str(stats.iter().map(|s| Some(s.outside_text())).collect()),
    );
    t.push("n_two_wheel_lift", u(|s| s.n_two_wheel_lift));
    let lift: Vec<_> = stats
        .iter()
        .map(|s| wilson(s.n_two_wheel_lift as usize, s.n_valid as usize))
        .collect();
    t.push(
        "p_two_wheel_lift",
        Values::F64(lift.iter().map(|w| w.p).collect()),
    );
    t.push(
        "p_two_wheel_lift_ci95_lo",
        Values::F64(lift.iter().map(|w| w.lo).collect()),
    );
    t.push(
        "p_two_wheel_lift_ci95_hi",
        Values::F64(lift.iter().map(|w| w.hi).collect()),
    );
    for (m, name) in CELL_FIGURES.iter().enumerate() {
        let col = |f: fn(&Describe) -> Option<f64>| {
            Values::F64(stats.iter().map(|s| f(&s.describe[m])).collect())
        };
        t.push(format!("{name}_mean"), col(|d| d.mean));
        t.push(format!("{name}_std"), col(|d| d.std));
        t.push(format!("{name}_min"), col(|d| d.min));
        t.push(format!("{name}_p05"), col(|d| d.p05));
        t.push(format!("{name}_p50"), col(|d| d.p50));
        t.push(format!("{name}_p95"), col(|d| d.p95));
        t.push(format!("{name}_max"), col(|d| d.max));
        t.push(format!("{name}_ci95_lo"), col(|d| d.ci95_lo));
        t.push(format!("{name}_ci95_hi"), col(|d| d.ci95_hi));
        let rel = |f: fn(&Describe) -> Option<f64>| {
            Values::F64(stats.iter().map(|s| f(&s.rel_change_pct[m])).collect())
        };
        t.push(format!("{name}_rel_change_pct"), rel(|d| d.mean));
        t.push(format!("{name}_rel_change_pct_ci95_lo"), rel(|d| d.ci95_lo));
        t.push(format!("{name}_rel_change_pct_ci95_hi"), rel(|d| d.ci95_hi));
    }
    if let Some(risk) = &plan.study.risk {
        push_risk_columns(&mut t, plan, risk, stats);
    }
    if plan.study.critical.is_some() {
        let c: Vec<_> = stats
            .iter()
            .map(|s| s.critical.clone().unwrap_or_default())
            .collect();
        crate::critical::push_cell_columns(&mut t, &c);
    }
    if plan.study.paired.is_some() {
        let p: Vec<_> = stats.iter().map(|s| s.paired.clone()).collect();
        let stems: Vec<String> = (plan.study.risk.iter())
            .flat_map(|r| {
                r.thresholds
                    .iter()
                    .map(|&t| probability_column(&r.metric, t))
            })
            .map(|c| c["p_".len()..].to_string())
            .collect();
        crate::paired::push_cell_columns(&mut t, &p, plan.study.critical.is_some(), &stems);
    }
    t
}

/// The columns of `[risk]` (appended, so studies without it keep their bytes):
/// `{metric}_p01, _p99` (also for peak_rcf3), then per threshold t
/// `n_{metric}_gt_{t}, p_{metric}_gt_{t}, _ci95_lo, _ci95_hi`, then for adaptive studies
/// `n_replicates, hit_budget, target_half_width`.
fn push_risk_columns(t: &mut Table, plan: &Plan, risk: &RiskSpec, stats: &[CellStats]) {
    let rs: Vec<RiskStats> = stats
        .iter()
        .map(|s| s.risk.clone().unwrap_or_default())
        .collect();
    for (i, name) in tail_metrics(risk).iter().enumerate() {
        t.push(
            format!("{name}_p01"),
            Values::F64(
                rs.iter()
                    .map(|r| r.tails.get(i).and_then(|x| x.1))
                    .collect(),
            ),
        );
        t.push(
            format!("{name}_p99"),
            Values::F64(
                rs.iter()
                    .map(|r| r.tails.get(i).and_then(|x| x.2))
                    .collect(),
            ),
        );
    }
    for (i, &th) in risk.thresholds.iter().enumerate() {
        let stem = probability_column(&risk.metric, th);
        let get = |f: fn(&Proportion) -> Option<f64>| {
            Values::F64(rs.iter().map(|r| r.exceed.get(i).and_then(f)).collect())
        };
        t.push(
            format!("n{}", &stem[1..]),
            Values::U64(
                rs.iter()
                    .map(|r| r.exceed.get(i).map(|p| p.k as u64))
                    .collect(),
            ),
        );
        t.push(stem.clone(), get(|p| p.p));
        t.push(format!("{stem}_ci95_lo"), get(|p| p.lo));
        t.push(format!("{stem}_ci95_hi"), get(|p| p.hi));
    }
    if plan.adaptive().is_some() {
        t.push(
            "n_replicates",
            Values::U64(stats.iter().map(|s| Some(s.n_jobs)).collect()),
        );
        t.push(
            "hit_budget",
            Values::Bool(
                rs.iter()
                    .map(|r| r.adaptive.map(|a| a.stop == Some(Stop::Budget)))
                    .collect(),
            ),
        );
        t.push(
            "target_half_width",
            Values::F64(
                rs.iter()
                    .map(|r| r.adaptive.and_then(|a| a.half_width))
                    .collect(),
            ),
        );
        t.push(
            "adaptive_stop",
            Values::Str(
                rs.iter()
                    .map(|r| {
                        r.adaptive
                            .map(|a| a.stop.map_or("deterministic", Stop::name).to_string())
                    })
                    .collect(),
            ),
        );
    }
}
