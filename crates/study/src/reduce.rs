//! The reducer: chunk files -> `jobs.parquet` (one row group per chunk, in job order),
//! `cells.parquet` (statistics per cell) and `study.json` (manifest). Streams chunk by
//! chunk: memory is bounded by the largest cell, not by the number of jobs. The outputs
//! depend only on the chunk contents, so they are byte-identical whatever the thread
//! count, resume history or shard split.

use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::StudyError;
use crate::jobs::param_values;
use crate::plan::Plan;
use crate::stats::{Describe, describe, wilson};
use crate::table::{BatchExt, Table, Values, atomic_write, atomic_write_bytes, parquet_writer, read_parquet};

/// The per-job figures summarised per cell in `cells.parquet`.
pub const CELL_METRICS: [&str; 22] = [
    "peak_rcf1n",
    "t_peak_rcf1n_s",
    "peak_rcf2",
    "peak_rcf3",
    "max_abs_roll_deg",
    "max_abs_ay_mps2",
    "min_fz1_n",
    "min_fz2_n",
    "min_fz3_n",
    "min_fz4_n",
    "max_fz1_n",
    "max_fz2_n",
    "max_fz3_n",
    "max_fz4_n",
    "min_fy1_n",
    "min_fy2_n",
    "min_fy3_n",
    "min_fy4_n",
    "max_fy1_n",
    "max_fy2_n",
    "max_fy3_n",
    "max_fy4_n",
];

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
    /// Ok jobs with two-wheel lift-off.
    pub n_two_wheel_lift: u64,
    /// Per metric of [`CELL_METRICS`].
    pub describe: Vec<Describe>,
    /// Per metric: paired relative change against the baseline [%].
    pub rel_change_pct: Vec<Describe>,
}

/// Values of one cell by replicate (None where the job was not ok).
#[derive(Debug, Clone, Default)]
struct CellValues {
    cell: usize,
    values: Vec<Vec<Option<f64>>>,
    status: Vec<String>,
    lift: Vec<bool>,
}

impl CellValues {
    fn new(cell: usize) -> Self {
        Self { cell, values: vec![Vec::new(); CELL_METRICS.len()], ..Self::default() }
    }
}

fn read_chunk_into(path: &Path, mut sink: impl FnMut(usize, &str, bool, Vec<Option<f64>>)) -> Result<Vec<arrow_array::RecordBatch>, StudyError> {
    let batches = read_parquet(path)?;
    for b in &batches {
        let cells = b.u64_col("cell")?;
        let status = b.str_col("status")?;
        let lift = b.bool_col("two_wheel_lift")?;
        let cols: Vec<Vec<Option<f64>>> = CELL_METRICS.iter().map(|m| b.f64_col(m)).collect::<Result<_, _>>()?;
        for row in 0..b.num_rows() {
            let vals = cols.iter().map(|c| c[row]).collect();
            sink(cells[row] as usize, status[row].as_deref().unwrap_or(""), lift[row].unwrap_or(false), vals);
        }
    }
    Ok(batches)
}

fn push(acc: &mut CellValues, status: &str, lift: bool, vals: Vec<Option<f64>>) {
    let ok = status == "ok" || status == "stopped_at_lift_off";
    for (m, v) in vals.into_iter().enumerate() {
        acc.values[m].push(if ok { v } else { None });
    }
    acc.status.push(status.to_string());
    acc.lift.push(ok && lift);
}

fn finish(acc: &CellValues, baseline: Option<&CellValues>) -> CellStats {
    let count = |s: &str| acc.status.iter().filter(|x| *x == s).count() as u64;
    let n_ok = count("ok") + count("stopped_at_lift_off");
    let describe_all = acc.values.iter().map(|v| describe(&v.iter().flatten().copied().collect::<Vec<_>>())).collect();
    let rel = acc
        .values
        .iter()
        .enumerate()
        .map(|(m, v)| match baseline {
            None => Describe::default(),
            Some(b) => {
                let base = &b.values[m];
                let d: Vec<f64> = v
                    .iter()
                    .enumerate()
                    .filter_map(|(r, x)| {
                        let y = base[r % base.len().max(1)];
                        match (x, y) {
                            (Some(x), Some(y)) if y != 0.0 => Some(100.0 * (x / y - 1.0)),
                            _ => None,
                        }
                    })
                    .collect();
                describe(&d)
            }
        })
        .collect();
    CellStats {
        n_jobs: acc.status.len() as u64,
        n_ok,
        n_diverged: count("diverged"),
        n_failed: count("failed"),
        n_two_wheel_lift: acc.lift.iter().filter(|l| **l).count() as u64,
        describe: describe_all,
        rel_change_pct: rel,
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
        return Err(StudyError::Output(format!("{} chunk files for {} chunks", chunks.len(), plan.chunks())));
    }
    // The baseline cell's values first, for the paired relative changes.
    let baseline = match plan.baseline {
        None => None,
        Some(b) => {
            let cell = &plan.cells[b];
            let mut acc = CellValues::new(b);
            let (first, last) = (cell.first_job / plan.study.chunk_size, (cell.first_job + cell.jobs - 1) / plan.study.chunk_size);
            for path in &chunks[first as usize..=last as usize] {
                read_chunk_into(path, |c, s, l, v| {
                    if c == b {
                        push(&mut acc, s, l, v);
                    }
                })?;
            }
            Some(acc)
        }
    };

    let jobs_path = out.join("jobs.parquet");
    let mut stats: Vec<CellStats> = Vec::with_capacity(plan.cells.len());
    let mut current = CellValues::new(0);
    atomic_write(&jobs_path, |file| {
        let mut writer = None;
        for path in chunks {
            let mut closed: Vec<CellValues> = Vec::new();
            let batches = read_chunk_into(path, |c, s, l, v| {
                if c != current.cell {
                    closed.push(std::mem::replace(&mut current, CellValues::new(c)));
                }
                push(&mut current, s, l, v);
            })?;
            for acc in closed {
                if acc.cell != stats.len() {
                    return Err(StudyError::Output(format!("chunk {}: cells out of order", path.display())));
                }
                stats.push(finish(&acc, baseline.as_ref()));
            }
            for b in &batches {
                let w = match &mut writer {
                    Some(w) => w,
                    None => writer.insert(parquet_writer(file.try_clone().map_err(io)?, b.schema())?),
                };
                w.write(b).map_err(io)?;
            }
            if let Some(w) = &mut writer {
                w.flush().map_err(io)?;
            }
        }
        if let Some(w) = writer {
            w.close().map_err(io)?;
        }
        Ok(())
    })?;
    stats.push(finish(&current, baseline.as_ref()));
    if stats.len() != plan.cells.len() {
        return Err(StudyError::Output(format!("{} cells in the chunks, {} in the plan", stats.len(), plan.cells.len())));
    }

    let cells_path = out.join("cells.parquet");
    cells_table(plan, &stats).write_parquet(&cells_path)?;
    let jobs_not_ok = stats.iter().map(|s| s.n_diverged + s.n_failed).sum();
    let outputs = vec![
        output_file(&jobs_path, plan.total_jobs)?,
        output_file(&cells_path, plan.cells.len() as u64)?,
    ];
    let mut h = Sha256::new();
    for o in &outputs {
        h.update(o.sha256.as_bytes());
    }
    let manifest = Manifest {
        tool: "rollsweep",
        version: env!("CARGO_PKG_VERSION"),
        name: plan.study.name.clone(),
        study_id: plan.study_id.clone(),
        cells: plan.cells.len(),
        jobs: plan.total_jobs,
        jobs_not_ok,
        content_hash: hex(&h.finalize()),
        outputs,
        study: serde_json::to_value(&plan.study).map_err(io)?,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(io)?;
    atomic_write_bytes(&out.join("study.json"), text.as_bytes())?;
    Ok(manifest)
}

fn io(e: impl std::fmt::Display) -> StudyError {
    StudyError::Output(e.to_string())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn output_file(path: &Path, rows: u64) -> Result<OutputFile, StudyError> {
    let bytes = std::fs::read(path).map_err(|e| StudyError::Output(format!("{}: {e}", path.display())))?;
    Ok(OutputFile {
        file: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        rows,
        sha256: hex(&Sha256::digest(&bytes)),
    })
}

/// The `cells.parquet` table.
pub fn cells_table(plan: &Plan, stats: &[CellStats]) -> Table {
    let mut t = Table::default();
    let all = || 0..plan.cells.len();
    t.push("cell", Values::U64(all().map(|c| Some(c as u64)).collect()));
    t.push("cell_key", Values::Str(plan.cells.iter().map(|c| Some(c.key.clone())).collect()));
    t.push("label", Values::Str(plan.cells.iter().map(|c| c.label.clone()).collect()));
    for (p, path) in plan.param_paths.iter().enumerate() {
        t.push(Plan::param_column(path), param_values(plan, p, all()));
    }
    t.push("stochastic", Values::Bool(plan.cells.iter().map(|c| Some(c.stochastic)).collect()));
    t.push("is_baseline", Values::Bool(all().map(|c| Some(plan.baseline == Some(c))).collect()));
    let u = |f: fn(&CellStats) -> u64| Values::U64(stats.iter().map(|s| Some(f(s))).collect());
    t.push("n_jobs", u(|s| s.n_jobs));
    t.push("n_ok", u(|s| s.n_ok));
    t.push("n_diverged", u(|s| s.n_diverged));
    t.push("n_failed", u(|s| s.n_failed));
    t.push("n_two_wheel_lift", u(|s| s.n_two_wheel_lift));
    let lift: Vec<_> = stats.iter().map(|s| wilson(s.n_two_wheel_lift as usize, s.n_ok as usize)).collect();
    t.push("p_two_wheel_lift", Values::F64(lift.iter().map(|w| w.p).collect()));
    t.push("p_two_wheel_lift_ci95_lo", Values::F64(lift.iter().map(|w| w.lo).collect()));
    t.push("p_two_wheel_lift_ci95_hi", Values::F64(lift.iter().map(|w| w.hi).collect()));
    for (m, name) in CELL_METRICS.iter().enumerate() {
        let col = |f: fn(&Describe) -> Option<f64>| Values::F64(stats.iter().map(|s| f(&s.describe[m])).collect());
        t.push(format!("{name}_mean"), col(|d| d.mean));
        t.push(format!("{name}_std"), col(|d| d.std));
        t.push(format!("{name}_min"), col(|d| d.min));
        t.push(format!("{name}_p05"), col(|d| d.p05));
        t.push(format!("{name}_p50"), col(|d| d.p50));
        t.push(format!("{name}_p95"), col(|d| d.p95));
        t.push(format!("{name}_max"), col(|d| d.max));
        t.push(format!("{name}_ci95_lo"), col(|d| d.ci95_lo));
        t.push(format!("{name}_ci95_hi"), col(|d| d.ci95_hi));
        let rel = |f: fn(&Describe) -> Option<f64>| Values::F64(stats.iter().map(|s| f(&s.rel_change_pct[m])).collect());
        t.push(format!("{name}_rel_change_pct"), rel(|d| d.mean));
        t.push(format!("{name}_rel_change_pct_ci95_lo"), rel(|d| d.ci95_lo));
        t.push(format!("{name}_rel_change_pct_ci95_hi"), rel(|d| d.ci95_hi));
    }
    t
}
