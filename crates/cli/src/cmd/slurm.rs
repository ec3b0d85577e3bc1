//! `rollsweep slurm` and `rollsweep status`: one study across a Slurm cluster (issue 8).
//!
//! The logic (scripts, submission, shard status) is in `rollsweep-cluster`; this module
//! maps the flags to its options, calls it with the real [`Slurm`], prints its report
//! and picks the exit code.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use rollsweep_cluster::{
    ClusterError, NextStep, Slurm, SlurmOptions, StatusOptions, prepare, status as cluster_status,
};

use rollsweep_study::{Layout, Lock};

use crate::exit::{BAD_RESULT, CmdResult, Failure};

/// `slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The study file (copied to DIR/slurm/study.toml).
    pub study: PathBuf,
    /// Output folder: shards go to DIR/shard-K, the merged result to DIR/merged.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of shards = array tasks (at most the study's chunk count).
    #[arg(long, value_name = "N")]
    pub shards: u64,
    /// Slurm partition (default: the cluster's default partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit per task, in sbatch syntax (e.g. 2:00:00 or 1-00:00:00).
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// CPUs per array task; each task runs that many worker threads.
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Override the file's replicate count.
    #[arg(long, value_name = "R")]
    pub replicates: Option<u64>,
    /// Run at most M array tasks at once (sbatch --array=0-(N-1)%M).
    #[arg(long, value_name = "M")]
    pub max_running: Option<u64>,
    /// Extra sbatch option for both scripts, e.g. `--sbatch-arg=--account=proj42`.
    /// Repeatable.
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// The rollsweep binary the jobs run (default: this one; it must be visible on the
    /// compute nodes under the same path).
    #[arg(long, value_name = "PATH")]
    pub rollsweep: Option<PathBuf>,
    /// Submit both scripts with sbatch and print the job ids.
    #[arg(long)]
    pub submit: bool,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// A study folder written by `rollsweep slurm` (or one holding DIR/shard-K folders),
    /// or one `rollsweep run` writes into (its chunks and whether it finished).
    pub dir: PathBuf,
    /// Report shard K only (and exit 0 only when it is done).
    #[arg(long, value_name = "K")]
    pub shard: Option<u64>,
    /// Trust the state files: do not ask squeue which tasks are queued or still alive.
    #[arg(long)]
    pub no_queue: bool,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// A cluster error as the binary's failure (exit 2 for every kind: bad flags, files or
/// folders, I/O, sbatch missing or refusing).
fn failure(e: ClusterError) -> Failure {
    if e.is_input_error() {
        Failure::Input(e.to_string())
    } else {
        Failure::Other(e.to_string())
    }
}

pub fn slurm(args: &SlurmArgs) -> CmdResult {
    let opts = SlurmOptions {
        study: args.study.clone(),
        out: args.out.clone(),
        shards: args.shards,
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        replicates: args.replicates,
        max_running: args.max_running,
        sbatch_args: args.sbatch_args.clone(),
        rollsweep: args.rollsweep.clone(),
        submit: args.submit,
    };
    let p = prepare(&opts, &Slurm::new()).map_err(failure)?;
    let job = &p.job;

    if args.json {
        let v = serde_json::json!({
            "dir": p.dir,
            "run_script": p.run_script,
            "merge_script": p.merge_script,
            "merged_dir": p.merged_dir,
            "job": job,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "study {} (id {}): {} jobs in {} chunks, {} shards (~{} chunks each), {} CPU(s) per task",
        job.study,
        job.study_id,
        job.jobs,
        job.chunks,
        job.shards,
        job.chunks.div_ceil(job.shards),
        p.cpus_per_task
    );
    println!(
        "wrote {} and {}",
        p.run_script.display(),
        p.merge_script.display()
    );
    match &job.submitted {
        Some(s) if p.submitted_now => {
            println!(
                "submitted array job {} ({} tasks) and merge job {} (afterok)",
                s.array_job_id, job.shards, s.merge_job_id
            );
        }
        _ => {
            println!("submit: sbatch {}", p.run_script.display());
            println!(
                "  then: sbatch --dependency=afterok:ARRAY_JOBID {}",
                p.merge_script.display()
            );
        }
    }
    println!("watch:  rollsweep status {}", p.dir.display());
    println!(
        "result: {}/merged (jobs.parquet, cells.parquet, study.json)",
        p.dir.display()
    );
    for note in &p.notes {
        eprintln!("note: {note}");
    }
    Ok(ExitCode::SUCCESS)
}

/// `status` of a folder that `rollsweep run` writes into (a plain run or one shard): its
/// chunks, whether it finished, and what to type next. Exit 0 when finished, 1 when not.
fn run_folder_status(args: &StatusArgs, lock: &Lock) -> CmdResult {
    let layout = Layout::new(&args.dir);
    let plan = lock.plan()?;
    let mine: Vec<u64> = (0..plan.chunks())
        .filter(|k| lock.shard.is_none_or(|s| s.owns(*k)))
        .collect();
    let finished = layout.is_finished();
    // Complete and intact only (a chunk that does not match its record is rerun).
    let intact: Vec<bool> = mine
        .iter()
        .map(|&k| layout.verify_chunk(&plan, k).is_ok())
        .collect();
    let present = intact.iter().filter(|&&ok| ok).count() as u64;
    let jobs: u64 = mine
        .iter()
        .map(|&k| plan.chunk_jobs(k).count() as u64)
        .sum();
    let jobs_done: u64 = mine
        .iter()
        .zip(&intact)
        .filter(|&(_, &ok)| finished || ok)
        .map(|(&k, _)| plan.chunk_jobs(k).count() as u64)
        .sum();
    let shard = lock.shard.map(|s| format!("{}/{}", s.index, s.count));
    let code = if finished || (shard.is_some() && present == mine.len() as u64) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(BAD_RESULT)
    };
    if args.json {
        let v = serde_json::json!({
            "dir": args.dir,
            "kind": if shard.is_some() { "shard" } else { "run" },
            "study": plan.study.name,
            "study_id": plan.study_id,
            "shard": shard,
            "chunks": mine.len(),
            "chunks_present": present,
            "jobs": jobs,
            "jobs_done": jobs_done,
            "finished": finished,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(code);
    }
    println!(
        "study {} (id {}): a `rollsweep run` folder{}, not a cluster folder",
        plan.study.name,
        plan.study_id,
        shard
            .as_deref()
            .map(|s| format!(" (shard {s})"))
            .unwrap_or_default()
    );
    if finished {
        println!(
            "finished: {jobs} jobs in {}; jobs.parquet, cells.parquet, study.json are written",
            super::study::count(mine.len() as u64, "chunk")
        );
    } else {
        println!(
            "chunks: {present}/{} present ({jobs_done}/{jobs} jobs){}",
            mine.len(),
            if shard.is_some() && present == mine.len() as u64 {
                "; the shard is complete: join the shards with `rollsweep merge`"
            } else {
                ""
            }
        );
        if present < mine.len() as u64 {
            println!(
                "next: rollsweep run STUDY --out {} --resume{} (computes only the missing chunks)",
                args.dir.display(),
                shard
                    .as_deref()
                    .map(|s| format!(" --shard {s}"))
                    .unwrap_or_default()
            );
        }
    }
    Ok(code)
}

pub fn status(args: &StatusArgs) -> CmdResult {
    if let Some(lock) = Layout::new(&args.dir).read_lock()? {
        return run_folder_status(args, &lock);
    }
    let opts = StatusOptions {
        dir: args.dir.clone(),
        shard: args.shard,
        no_queue: args.no_queue,
    };
    let r = cluster_status(&opts, &Slurm::new()).map_err(failure)?;
    // Not done yet (or a shard failed): the result is not there, exit 1.
    let code = if r.all_done {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(BAD_RESULT)
    };

    if args.json {
        let counts: BTreeMap<&str, u64> = r.counts.iter().map(|(s, n)| (s.as_str(), *n)).collect();
        let v = serde_json::json!({
            "dir": r.dir,
            "study": r.study,
            "study_id": r.study_id,
            "shards": r.shards,
            "chunks": r.chunks,
            "jobs": r.jobs,
            "queue_checked": r.queue_checked,
            "counts": counts,
            "all_done": r.all_done,
            "shard_status": r.shard_status,
            "merge": r.merge,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(code);
    }

    println!(
        "study {} (id {}): {} shards, {} chunks, {} jobs; queue {}",
        r.study,
        r.study_id,
        r.shards,
        r.chunks,
        r.jobs,
        if r.queue_checked {
            "checked with squeue"
        } else {
            "not checked"
        }
    );
    println!(
        "{:>6}  {:<10}  {:>9}  {:<10}  {:<12}  {:<20}  note",
        "shard", "status", "chunks", "job", "host", "at"
    );
    for s in &r.shard_status {
        let mut note = s.note.clone().unwrap_or_default();
        if let Some(c) = s.exit_code {
            note = format!("exit {c}{}{note}", if note.is_empty() { "" } else { "; " });
        }
        println!(
            "{:>6}  {:<10}  {:>9}  {:<10}  {:<12}  {:<20}  {note}",
            s.shard,
            s.status.as_str(),
            format!("{}/{}", s.chunks_present, s.chunks_total),
            s.job_id.as_deref().unwrap_or("-"),
            s.host.as_deref().unwrap_or("-"),
            s.at.as_deref().unwrap_or("-"),
        );
    }
    let summary: Vec<String> = r.counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    println!("shards: {}", summary.join(", "));
    println!(
        "merge: {}{}",
        r.merge.status,
        r.merge
            .note
            .as_deref()
            .map(|n| format!(" ({n})"))
            .unwrap_or_default()
    );
    match &r.next {
        Some(NextStep::Resubmit {
            shards,
            run_script,
            merge_script,
        }) => {
            let list: Vec<String> = shards.iter().map(u64::to_string).collect();
            println!(
                "resubmit: sbatch --array={} {}",
                list.join(","),
                run_script.display()
            );
            if let Some(m) = merge_script {
                println!(
                    "   merge: sbatch --dependency=afterok:NEW_JOBID {}",
                    m.display()
                );
            }
        }
        Some(NextStep::MergeNow { merge_script }) => {
            println!("merge now: sbatch {}", merge_script.display());
        }
        None => {}
    }
    Ok(code)
}
