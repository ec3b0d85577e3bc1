//! Running a plan: chunks of jobs in parallel, each chunk written atomically to its own
//! file, so an interrupted run resumes from the last complete chunk and shards are just
//! subsets of chunks. [`crate::reduce`] turns the chunk files into the final outputs.
//!
//! Adaptive studies ([`crate::risk`]) run in rounds: each round computes the next batch
//! (chunk) of every cell that has not stopped, all in parallel; after the round each
//! cell's stopping rule is applied to its chunk files as written. A cell's decision
//! reads only its own chunks, in replicate order, so neither the thread count nor an
//! interruption changes which batches run: on `--resume` the existing chunk files are
//! read back first and the rounds continue from there. `--shard` is refused for
//! adaptive studies (which batches exist is not known in advance, so the chunks cannot
//! be split up front); run them in one process with as many threads as you like.
//!
//! The folder's files are named by [`crate::store::Layout`].

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;
use serde::Serialize;

use rollsweep_model::ResolvedCase;

use crate::StudyError;
use crate::job::{JobRow, jobs_table, run_jobs};
use crate::plan::{Job, Plan, Shard};
use crate::progress::Progress;
use crate::reduce::Manifest;
use crate::spec::risk::Adaptive;
use crate::store::{Layout, Lock, RunGuard};
use crate::table::{BatchExt, atomic_write_bytes, read_parquet};

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Continue an interrupted run in the same folder.
    pub resume: bool,
    /// Run only this shard's chunks (no final outputs).
    pub shard: Option<Shard>,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct RunStats {
    /// Chunks computed now.
    pub chunks_run: u64,
    /// Chunks found complete and intact (resume).
    pub chunks_reused: u64,
    /// Chunks found on resume that did not match their record (or had none: a run
    /// killed between the two writes), recomputed: the file and why.
    pub chunks_damaged: Vec<(PathBuf, String)>,
    /// Jobs computed now.
    pub jobs_run: u64,
    /// Jobs that failed among those computed now.
    pub jobs_failed: u64,
    /// Jobs that diverged among those computed now.
    pub jobs_diverged: u64,
}

/// Prepares `dir` for `plan`: takes its run lock (held until the returned guard drops),
/// creates the folder and its lock file, or checks an existing one. Refuses a folder
/// that holds another study, another build's results, or results without `resume`,
/// before it writes anything; a folder it created is removed again if it fails.
pub fn prepare(plan: &Plan, dir: &Path, options: &RunOptions) -> Result<RunGuard, StudyError> {
    let layout = Layout::new(dir);
    crate::store::no_link(dir)?;
    let existed = dir.exists();
    // Every refusal that reading can decide comes before the first write.
    if existed {
        check_existing(plan, &layout, options)?;
    }
    let created = !existed;
    std::fs::create_dir_all(dir).map_err(StudyError::io(dir))?;
    let prepared = (|| {
        let guard = layout.lock_for_writing()?;
        // Checked again under the lock: another process may have written meanwhile.
        if check_existing(plan, &layout, options)? {
            return Ok(guard);
        }
        let lock = Lock::of(plan, options.shard)?;
        let text = serde_json::to_string_pretty(&lock).map_err(|source| StudyError::Json {
            path: layout.lock(),
            source,
        })?;
        // The lock first: a folder with a lock is resumable, one without is refused.
        atomic_write_bytes(&layout.lock(), text.as_bytes())?;
        let chunks = layout.chunks_dir();
        crate::store::no_link(&chunks)?;
        std::fs::create_dir_all(&chunks).map_err(StudyError::io(&chunks))?;
        Ok(guard)
    })();
    if prepared.is_err() && created {
        let _ = std::fs::remove_dir_all(dir);
    }
    prepared
}

/// Checks an existing folder against `plan`: `Ok(true)` when it holds this study's
/// results (and may be resumed), `Ok(false)` when it is empty (but for the run lock),
/// else the refusal.
fn check_existing(plan: &Plan, layout: &Layout, options: &RunOptions) -> Result<bool, StudyError> {
    let dir = layout.dir();
    let input = |reason: String| StudyError::Invalid {
        origin: dir.display().to_string(),
        key: "--out".into(),
        value: dir.display().to_string(),
        reason,
    };
    let Some(lock) = layout.read_lock()? else {
        let mut entries = std::fs::read_dir(dir).map_err(StudyError::io(dir))?;
        if entries.all(|e| e.is_ok_and(|e| e.file_name() == Layout::RUN_LOCK)) {
            return Ok(false);
        }
        return Err(input("exists and is not empty; use a new folder".into()));
    };
    if lock.study_id != plan.study_id {
        return Err(input(format!(
            "holds results of another study (id {}, this one is {}); use another --out",
            lock.study_id, plan.study_id
        )));
    }
    if lock.shard != options.shard {
        return Err(input(format!(
            "holds shard {:?}, not {:?}",
            lock.shard, options.shard
        )));
    }
    if !options.resume {
        return Err(input(
            "already holds results of this study; add --resume to continue it (or, for merge, use a new --out)".into(),
        ));
    }
    lock.check_same_build(dir)?;
    crate::store::no_link(&layout.chunks_dir())?;
    Ok(true)
}

/// Computes every missing chunk of `plan` (of the shard, if any) into `dir`.
pub fn run_chunks(
    plan: &Plan,
    cases: &[ResolvedCase],
    dir: &Path,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunStats, StudyError> {
    if plan.adaptive().is_some() {
        return Err(not_adaptive(
            plan,
            "runs through `execute` (rounds of batches)",
        ));
    }
    let layout = Layout::new(dir);
    let trace_dir = trace_dir(plan, &layout)?;
    let mine: Vec<u64> = (0..plan.chunks())
        .filter(|k| options.shard.is_none_or(|s| s.owns(*k)))
        .collect();
    let mut damaged = Vec::new();
    let (done, todo): (Vec<u64>, Vec<u64>) = mine.into_iter().partition(|&k| {
        let path = layout.chunk(k);
        if !path.exists() {
            return false;
        }
        match layout.verify_chunk(plan, k) {
            Ok(()) => true,
            Err(why) => {
                damaged.push((path, why));
                false
            }
        }
    });
    let jobs_in = |ks: &[u64]| {
        ks.iter()
            .map(|&k| plan.chunk_jobs(k).count() as u64)
            .sum::<u64>()
    };
    progress.start(jobs_in(&done) + jobs_in(&todo), jobs_in(&done));
    let counts = Counts::default();
    let result = run_listed(
        plan,
        cases,
        &layout,
        trace_dir.as_deref(),
        &todo,
        &counts,
        progress,
    );
    progress.finish();
    result?;
    Ok(RunStats {
        chunks_run: todo.len() as u64,
        chunks_reused: done.len() as u64,
        chunks_damaged: damaged,
        jobs_run: jobs_in(&todo),
        jobs_failed: counts.failed.into_inner(),
        jobs_diverged: counts.diverged.into_inner(),
    })
}

/// `DIR/traces`, created, when the study keeps traces.
fn trace_dir(plan: &Plan, layout: &Layout) -> Result<Option<PathBuf>, StudyError> {
    if plan.study.keep.traces == 0 {
        return Ok(None);
    }
    let t = layout.traces_dir();
    crate::store::no_link(&t)?;
    std::fs::create_dir_all(&t).map_err(StudyError::io(&t))?;
    Ok(Some(t))
}

/// The refusal of an adaptive-only (or ordinary-only) step on the other kind of study.
fn not_adaptive(plan: &Plan, reason: &str) -> StudyError {
    StudyError::Invalid {
        origin: plan.origin.clone(),
        key: "risk.adaptive".into(),
        value: plan
            .adaptive()
            .map_or("(absent)".into(), |a| a.target.clone()),
        reason: reason.into(),
    }
}

/// Jobs handed to one worker at a time: a multiple of every lane width (8), small
/// enough that a chunk still spreads over the threads.
const LANE_GROUP: usize = 16;

/// Failed and diverged jobs among those computed, counted across worker threads.
#[derive(Debug, Default)]
struct Counts {
    failed: AtomicU64,
    diverged: AtomicU64,
}

/// Computes and writes the chunks `todo`, in parallel.
fn run_listed(
    plan: &Plan,
    cases: &[ResolvedCase],
    layout: &Layout,
    trace_dir: Option<&Path>,
    todo: &[u64],
    counts: &Counts,
    progress: &dyn Progress,
) -> Result<(), StudyError> {
    let interrupted = || StudyError::Interrupted {
        dir: layout.dir().to_path_buf(),
    };
    todo.par_iter().try_for_each(|&k| {
        // `None` once the run is cancelled: the chunk is then not written at all.
        // Groups of LANE_GROUP consecutive jobs, each run in SIMD lanes where it can
        // ([`run_jobs`]); rows in job order, whatever the grouping.
        let jobs: Vec<Job> = plan.chunk_jobs(k).map(|j| plan.job(j)).collect();
        let groups: Option<Vec<Vec<JobRow>>> = jobs
            .par_chunks(LANE_GROUP)
            .map(|group| {
                if progress.cancelled() {
                    return None;
                }
                Some(run_jobs(plan, cases, group, trace_dir))
            })
            .collect();
        let rows: Vec<JobRow> = groups.ok_or_else(interrupted)?.concat();
        let count = |status: &str| rows.iter().filter(|r| r.status == status).count() as u64;
        counts.failed.fetch_add(count("failed"), Ordering::Relaxed);
        counts
            .diverged
            .fetch_add(count("diverged"), Ordering::Relaxed);
        jobs_table(plan, &rows).write_parquet(&layout.chunk(k))?;
        layout.write_chunk_record(plan, k)?;
        progress.advance(rows.len() as u64);
        Ok::<(), StudyError>(())
    })
}

/// Where one cell of an adaptive study stands.
#[derive(Debug, Clone, Copy)]
struct CellState {
    /// Next chunk to run (or read).
    next: u64,
    /// Events and counted jobs so far.
    k: usize,
    n: usize,
    /// Stopped (converged, budget, or a deterministic cell done).
    done: bool,
}

/// Reads chunk `k` of an adaptive study and adds its events to `st`, then applies the
/// stopping rule at the chunk's end.
fn absorb(
    plan: &Plan,
    a: &Adaptive,
    cell_end: u64,
    st: &mut CellState,
    path: &Path,
) -> Result<(), StudyError> {
    let risk = plan
        .study
        .risk
        .as_ref()
        .ok_or_else(|| not_adaptive(plan, "an adaptive study needs [risk]"))?;
    let target = risk.target().map_err(|reason| StudyError::Invalid {
        origin: plan.origin.clone(),
        key: "risk.adaptive.target".into(),
        value: a.target.clone(),
        reason,
    })?;
    for b in read_parquet(path)? {
        let columns = || -> Result<_, StudyError> {
            Ok((
                b.str_col("status")?,
                b.str_col("validity")?,
                b.bool_col("two_wheel_lift")?,
                b.f64_col(&risk.metric)?,
            ))
        };
        let (status, validity, lift, metric) = columns().map_err(|e| e.in_file(path))?;
        for r in 0..b.num_rows() {
            let counted = crate::risk::counts(status[r].as_deref(), validity[r].as_deref());
            if let Some(e) = crate::risk::event(
                target,
                &risk.thresholds,
                counted,
                lift[r].unwrap_or(false),
                metric[r],
            ) {
                st.n += 1;
                st.k += usize::from(e);
            }
        }
    }
    st.next += 1;
    st.done = st.next == cell_end || crate::risk::decision(st.k, st.n, a).is_some();
    Ok(())
}

/// Runs an adaptive study's rounds into `dir`; returns the stats and, per cell in
/// order, the chunks that make up its results.
fn run_adaptive(
    plan: &Plan,
    cases: &[ResolvedCase],
    dir: &Path,
    progress: &dyn Progress,
) -> Result<(RunStats, Vec<u64>), StudyError> {
    let (Some(a), Some(batches)) = (plan.adaptive(), plan.batches.as_ref()) else {
        return Err(not_adaptive(plan, "absent: not an adaptive study"));
    };
    let layout = Layout::new(dir);
    let trace_dir = trace_dir(plan, &layout)?;
    let n_cells = plan.cells.len();
    let cell_end = |c: usize| batches.cell_first[c + 1];
    let mut state: Vec<CellState> = (0..n_cells)
        .map(|c| CellState {
            next: batches.cell_first[c],
            k: 0,
            n: 0,
            done: false,
        })
        .collect();
    // Resume: read back every cell's existing chunks, in order.
    let mut stats = RunStats::default();
    let mut reused_jobs = 0;
    for (c, st) in state.iter_mut().enumerate() {
        while !st.done && layout.chunk(st.next).exists() {
            let k = st.next;
            let path = layout.chunk(k);
            if let Err(why) = layout.verify_chunk(plan, k) {
                // Recomputed by the rounds below, like every later batch of the cell.
                stats.chunks_damaged.push((path, why));
                break;
            }
            absorb(plan, a, cell_end(c), st, &path)?;
            stats.chunks_reused += 1;
            reused_jobs += plan.chunk_jobs(k).count() as u64;
        }
    }
    // The bar counts towards the budget: most cells stop before it.
    progress.start(plan.total_jobs, reused_jobs);
    let counts = Counts::default();
    let result = (|| -> Result<(), StudyError> {
        loop {
            let todo: Vec<u64> = state.iter().filter(|s| !s.done).map(|s| s.next).collect();
            if todo.is_empty() {
                return Ok(());
            }
            run_listed(
                plan,
                cases,
                &layout,
                trace_dir.as_deref(),
                &todo,
                &counts,
                progress,
            )?;
            stats.chunks_run += todo.len() as u64;
            stats.jobs_run += todo
                .iter()
                .map(|&k| plan.chunk_jobs(k).count() as u64)
                .sum::<u64>();
            let next: Vec<(usize, CellState)> = state
                .par_iter()
                .enumerate()
                .filter(|(_, s)| !s.done)
                .map(|(c, s)| {
                    let mut s = *s;
                    let path = layout.chunk(s.next);
                    absorb(plan, a, cell_end(c), &mut s, &path)?;
                    Ok((c, s))
                })
                .collect::<Result<_, StudyError>>()?;
            for (c, s) in next {
                state[c] = s;
            }
        }
    })();
    progress.finish();
    result?;
    stats.jobs_failed = counts.failed.into_inner();
    stats.jobs_diverged = counts.diverged.into_inner();
    let used = (0..n_cells)
        .flat_map(|c| batches.cell_first[c]..state[c].next)
        .collect();
    Ok((stats, used))
}

/// Runs a whole study (or one shard of it) into `dir`. Without a shard the final
/// outputs are written and the chunk files removed; with one, the chunks stay for
/// `merge`. Returns the manifest when final outputs were written.
pub fn execute(
    plan: &Plan,
    dir: &Path,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<(RunStats, Option<Manifest>), StudyError> {
    // Every cell is validated (and its amplitude resolved) before anything is written.
    let cases = plan.resolve_cells()?;
    if plan.adaptive().is_some() && options.shard.is_some() {
        return Err(StudyError::Invalid {
            origin: plan.origin.clone(),
            key: "--shard".into(),
            value: options.shard.map(|s| format!("{}/{}", s.index, s.count)).unwrap_or_default(),
            reason: "an adaptive study ([risk.adaptive]) decides batch by batch which jobs run, so it cannot be split into shards; run it in one process".into(),
        });
    }
    if plan.study.rare.is_some() && options.shard.is_some() {
        return Err(StudyError::Invalid {
            origin: plan.origin.clone(),
            key: "--shard".into(),
            value: options.shard.map(|s| format!("{}/{}", s.index, s.count)).unwrap_or_default(),
            reason: "a rare-event study ([rare]) runs each cell's levels in sequence from its level 0, so it cannot be split into shards; run it in one process".into(),
        });
    }
    let created = !dir.exists();
    let _guard = prepare(plan, dir, options)?;
    let layout = Layout::new(dir);
    let ran = run_prepared(plan, &cases, &layout, options, progress);
    if ran.is_err() && created && !has_complete_chunk(&layout) {
        // A new folder that holds nothing worth resuming is not left behind.
        let _ = std::fs::remove_dir_all(dir);
    }
    ran
}

/// True when `chunks/` holds a complete chunk (one with its record).
fn has_complete_chunk(layout: &Layout) -> bool {
    std::fs::read_dir(layout.chunks_dir()).is_ok_and(|mut d| {
        d.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".json")))
    })
}

/// [`execute`] after [`prepare`]: the chunks, then the final outputs.
fn run_prepared(
    plan: &Plan,
    cases: &[ResolvedCase],
    layout: &Layout,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<(RunStats, Option<Manifest>), StudyError> {
    let dir = layout.dir();
    if options.shard.is_none() && layout.is_finished() {
        // A resumed run that had already finished: nothing to do.
        return Ok((RunStats::default(), None));
    }
    if plan.adaptive().is_some() {
        let (stats, used) = run_adaptive(plan, cases, dir, progress)?;
        let chunks: Vec<(u64, PathBuf)> = used.into_iter().map(|k| (k, layout.chunk(k))).collect();
        let manifest = crate::reduce::finalize_chunks(plan, &chunks, dir)?;
        remove_chunks(layout)?;
        return Ok((stats, Some(manifest)));
    }
    let stats = run_chunks(plan, cases, dir, options, progress)?;
    if options.shard.is_some() {
        return Ok((stats, None));
    }
    if let Some(rare) = &plan.study.rare {
        crate::rare::runner::run_cells(plan, cases, layout, rare, progress)?;
    }
    let chunks: Vec<PathBuf> = (0..plan.chunks()).map(|k| layout.chunk(k)).collect();
    let manifest = crate::reduce::finalize(plan, &chunks, dir)?;
    remove_chunks(layout)?;
    Ok((stats, Some(manifest)))
}

/// Removes `chunks/` once the final outputs hold everything in it.
fn remove_chunks(layout: &Layout) -> Result<(), StudyError> {
    let chunks = layout.chunks_dir();
    std::fs::remove_dir_all(&chunks).map_err(StudyError::io(&chunks))
}

/// Joins shard folders into the outputs a single run gives. Refuses folders of another
/// study, duplicate chunks (a shard given twice) and missing chunks (a shard not given,
/// or not finished), naming them.
pub fn merge(shard_dirs: &[PathBuf], out: &Path) -> Result<Manifest, StudyError> {
    let refuse = |what: &Path, reason: String| StudyError::Invalid {
        origin: "merge".into(),
        key: "shard".into(),
        value: what.display().to_string(),
        reason,
    };
    let first = shard_dirs
        .first()
        .ok_or_else(|| refuse(Path::new("-"), "no shard folders given".into()))?;
    let mut lock0: Option<Lock> = None;
    for d in shard_dirs {
        let lock = Layout::new(d).read_lock()?.ok_or_else(|| {
            refuse(
                d,
                format!("has no {}: not a rollsweep output folder", Layout::LOCK),
            )
        })?;
        if lock.shard.is_none() {
            return Err(refuse(d, "is a full run, not a shard".into()));
        }
        lock.check_same_build(d)?;
        match &lock0 {
            None => lock0 = Some(lock),
            Some(l) if l.study_id != lock.study_id => {
                return Err(refuse(
                    d,
                    format!(
                        "belongs to study {} but {} belongs to {}",
                        lock.study_id,
                        first.display(),
                        l.study_id
                    ),
                ));
            }
            Some(_) => {}
        }
    }
    let lock = lock0.ok_or_else(|| refuse(first, "no shard".into()))?;
    let plan = lock.plan()?;
    if plan.adaptive().is_some() {
        return Err(refuse(
            first,
            "an adaptive study has no shards to merge".into(),
        ));
    }
    if plan.study_id != lock.study_id {
        return Err(refuse(
            first,
            "its study does not hash to its id (edited by hand?)".into(),
        ));
    }
    let mut found: Vec<Option<PathBuf>> = vec![None; plan.chunks() as usize];
    for d in shard_dirs {
        let chunks = Layout::new(d).chunks_dir();
        let entries = std::fs::read_dir(&chunks).map_err(|e| refuse(d, format!("chunks/: {e}")))?;
        for e in entries {
            let path = e.map_err(StudyError::io(&chunks))?.path();
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            // Only the names a run writes: `chunk-1.parquet` is not chunk 1.
            let Some(k) = Layout::chunk_index(&name)
                .filter(|&k| Layout::new(d).chunk(k) == path)
                .and_then(|k| usize::try_from(k).ok())
            else {
                continue;
            };
            let slot = found
                .get_mut(k)
                .ok_or_else(|| refuse(&path, "chunk index beyond the study".into()))?;
            if let Some(other) = slot {
                return Err(refuse(
                    &path,
                    format!("duplicate of {} (a shard given twice?)", other.display()),
                ));
            }
            *slot = Some(path);
        }
    }
    let missing: Vec<usize> = found
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_none())
        .map(|(k, _)| k)
        .collect();
    if !missing.is_empty() {
        let shards: std::collections::BTreeSet<u64> = missing
            .iter()
            .map(|&k| k as u64 % lock.shard.map_or(1, |s| s.count))
            .collect();
        return Err(refuse(
            first,
            format!(
                "{} of {} chunks missing (first: {:?}); shards incomplete or not given: {shards:?}",
                missing.len(),
                found.len(),
                &missing[..missing.len().min(5)]
            ),
        ));
    }
    let chunks: Vec<PathBuf> = found.into_iter().flatten().collect();
    for (k, path) in chunks.iter().enumerate() {
        let layout = Layout::new(
            path.parent()
                .and_then(Path::parent)
                .unwrap_or(Path::new(".")),
        );
        layout.verify_chunk(&plan, k as u64).map_err(|why| {
            refuse(
                path,
                format!("cannot be merged: {why}; rerun its shard with --resume to recompute it"),
            )
        })?;
    }
    let options = RunOptions::default();
    let created = !out.exists();
    let _guard = prepare(&plan, out, &options)?;
    let merged = crate::reduce::finalize(&plan, &chunks, out).and_then(|m| {
        remove_chunks(&Layout::new(out))?;
        Ok(m)
    });
    if merged.is_err() && created {
        // Nothing half-merged is left behind: the folder was this merge's own.
        let _ = std::fs::remove_dir_all(out);
    }
    merged
}
