//! `rollsweep slurm`: check the options and the study, write `DIR/slurm/` (study copy,
//! both scripts, job file) and optionally submit the array and the merge behind it.

use std::path::{Path, PathBuf};

use rollsweep_study::{Plan, StudyFile};

use crate::error::ClusterError;
use crate::layout::{merged_dir, slurm_dir};
use crate::scheduler::Scheduler;
use crate::script::{
    JobFile, SlurmOptions, Submitted, check_option, job_name, merge_script, run_script,
    script_path, write_file,
};

/// Something worth telling about a prepared study (the CLI prints them as `note: `).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Note {
    /// Fewer than two chunks per shard: shards will be uneven.
    Uneven {
        /// Chunks of the study.
        chunks: u64,
        /// Shards.
        shards: u64,
    },
    /// More array tasks than many clusters allow (MaxArraySize, default 1001).
    LargeArray {
        /// Shards.
        shards: u64,
    },
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Uneven { chunks, shards } => write!(
                f,
                "{chunks} chunks over {shards} shards is under 2 per shard; shards will be uneven \
                 (consider fewer shards or a smaller chunk_size)"
            ),
            Self::LargeArray { shards } => write!(
                f,
                "{shards} array tasks: many clusters cap arrays at MaxArraySize (default 1001)"
            ),
        }
    }
}

/// What [`prepare`] wrote (and submitted).
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The absolute output folder.
    pub dir: PathBuf,
    /// `DIR/slurm/run.sbatch`.
    pub run_script: PathBuf,
    /// `DIR/slurm/merge.sbatch`.
    pub merge_script: PathBuf,
    /// `DIR/merged`, where the result will be.
    pub merged_dir: PathBuf,
    /// The job file as written (with the job ids when submitted now or before).
    pub job: JobFile,
    /// True when this call submitted the scripts.
    pub submitted_now: bool,
    /// CPUs per array task.
    pub cpus_per_task: u32,
    /// Notes on the shard count.
    pub notes: Vec<Note>,
}

/// Refuses flag values that would give a broken script, before anything is read.
fn check_options(opts: &SlurmOptions) -> Result<(), ClusterError> {
    if opts.shards == 0 {
        return Err(ClusterError::flag("--shards", 0, "must be >= 1"));
    }
    if opts.cpus_per_task == 0 {
        return Err(ClusterError::flag("--cpus-per-task", 0, "must be >= 1"));
    }
    if opts.max_running == Some(0) {
        return Err(ClusterError::flag("--max-running", 0, "must be >= 1"));
    }
    for (v, flag) in opts
        .partition
        .iter()
        .map(|p| (p, "--partition"))
        .chain(opts.time.iter().map(|t| (t, "--time")))
        .chain(opts.sbatch_args.iter().map(|a| (a, "--sbatch-arg")))
    {
        check_option(v, flag)?;
    }
    if let Some(a) = opts.sbatch_args.iter().find(|a| !a.starts_with('-')) {
        return Err(ClusterError::flag(
            "--sbatch-arg",
            format!("{a:?}"),
            "expected an sbatch option such as --account=NAME",
        ));
    }
    Ok(())
}

/// Writes `DIR/slurm/` for the study and, with `opts.submit`, submits the array and the
/// merge (`afterok` on the array) through `scheduler`. A folder already prepared for the
/// same study and shard count is rewritten (keeping its job ids); with `submit`, not
/// while jobs of it are still queued. Anything else in a non-empty folder is refused.
pub fn prepare(opts: &SlurmOptions, scheduler: &dyn Scheduler) -> Result<Prepared, ClusterError> {
    check_options(opts)?;
    let study_path = &opts.study;
    let origin = study_path.display().to_string();
    let text = rollsweep_study::input::read_text(study_path)?;
    let study = StudyFile::from_toml(&text, &origin)?;
    let plan = Plan::new(study, &origin, opts.replicates)?;
    if plan.adaptive().is_some() {
        return Err(ClusterError::Adaptive {
            path: study_path.clone(),
        });
    }
    // Every cell is validated now rather than in N queued tasks.
    plan.resolve_cells()?;
    let chunks = plan.chunks();
    if opts.shards > chunks {
        return Err(ClusterError::flag(
            "--shards",
            opts.shards,
            format!(
                "the study has only {chunks} chunks of {} jobs (a shard is a set of chunks); \
                 use at most {chunks} shards or a smaller chunk_size",
                plan.study.chunk_size
            ),
        ));
    }
    let out = std::path::absolute(&opts.out).map_err(ClusterError::io(&opts.out))?;
    let out_s = script_path(&out, "--out")?;
    let exe = match &opts.rollsweep {
        Some(p) => std::path::absolute(p).map_err(ClusterError::io(p))?,
        None => std::env::current_exe().map_err(ClusterError::io("current executable"))?,
    };
    if !exe.is_file() {
        return Err(ClusterError::flag(
            "--rollsweep",
            exe.display(),
            "no such file",
        ));
    }
    let exe_s = script_path(&exe, "rollsweep binary")?;

    let name = job_name(&plan.study.name, &out_s);
    let mut job = JobFile {
        study: plan.study.name.clone(),
        study_id: plan.study_id.clone(),
        shards: opts.shards,
        chunks,
        jobs: plan.total_jobs,
        replicates: opts.replicates,
        rollsweep: exe.clone(),
        merge_job_name: format!("{name}-merge"),
        array_job_name: name,
        submitted: None,
    };
    // A folder already prepared for this study and shard count may be rewritten (new
    // partition, time, ...); anything else is refused.
    if let Some(old) = JobFile::read(&out)? {
        if old.study_id != job.study_id || old.shards != job.shards {
            return Err(ClusterError::PreparedForOther {
                dir: out,
                old_study_id: old.study_id,
                old_shards: old.shards,
                study_id: job.study_id,
                shards: job.shards,
            });
        }
        if opts.submit {
            let names = [old.array_job_name.as_str(), old.merge_job_name.as_str()];
            if let Some(q) = scheduler.queue(&names).filter(|q| !q.is_empty()) {
                return Err(ClusterError::StillQueued {
                    dir: out,
                    job_ids: q.into_iter().map(|e| e.job_id).collect(),
                });
            }
        }
        job.submitted = old.submitted;
    } else if out.exists()
        && std::fs::read_dir(&out)
            .map_err(ClusterError::io(&out))?
            .next()
            .is_some()
    {
        return Err(ClusterError::NotEmpty { dir: out });
    }

    let sd = slurm_dir(&out);
    for sub in ["logs", "state"] {
        std::fs::create_dir_all(sd.join(sub)).map_err(ClusterError::io(sd.join(sub)))?;
    }
    write_file(&sd.join("study.toml"), &text, false)?;
    let run_path = sd.join("run.sbatch");
    let merge_path = sd.join("merge.sbatch");
    write_file(&run_path, &run_script(opts, &exe_s, &out_s, &job), true)?;
    write_file(&merge_path, &merge_script(opts, &exe_s, &out_s, &job), true)?;
    job.write(&out)?;

    if opts.submit {
        submit(&out, &mut job, &run_path, &merge_path, scheduler)?;
    }

    let mut notes = Vec::new();
    if chunks < 2 * job.shards {
        notes.push(Note::Uneven {
            chunks,
            shards: job.shards,
        });
    }
    if job.shards > 1000 {
        notes.push(Note::LargeArray { shards: job.shards });
    }
    Ok(Prepared {
        merged_dir: merged_dir(&out),
        dir: out,
        run_script: run_path,
        merge_script: merge_path,
        job,
        submitted_now: opts.submit,
        cpus_per_task: opts.cpus_per_task,
        notes,
    })
}

/// Submits the array, records its id at once (if the merge submission fails, status
/// still sees the array), then the merge behind it with `afterok`.
fn submit(
    out: &Path,
    job: &mut JobFile,
    run_path: &Path,
    merge_path: &Path,
    scheduler: &dyn Scheduler,
) -> Result<(), ClusterError> {
    let array_id = scheduler.submit(run_path, None)?;
    job.submitted = Some(Submitted {
        array_job_id: array_id.clone(),
        merge_job_id: String::new(),
    });
    job.write(out)?;
    let merge_id = scheduler.submit(merge_path, Some(&array_id))?;
    job.submitted = Some(Submitted {
        array_job_id: array_id,
        merge_job_id: merge_id,
    });
    job.write(out)
}
