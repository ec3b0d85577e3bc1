//! # rollsweep-cluster
//!
//! One study across a batch cluster (Slurm, issue 8): `rollsweep slurm` and
//! `rollsweep status` as library functions behind a small [`Scheduler`] seam, so that
//! they can be tested without a cluster ([`FakeScheduler`]) and run on one ([`Slurm`]).
//!
//! [`prepare`] writes an sbatch array script (one array task per shard, each a
//! `rollsweep run --shard K/N --resume` into its own folder) and a merge script that
//! `submit` queues behind the array with `afterok`. The scripts record each task's
//! state in a small file; [`status`] reads those and counts each shard's chunk files
//! against the plan rebuilt from the shard's lock. Layout of `DIR`:
//!
//! ```text
//! DIR/slurm/study.toml            the study file, copied (jobs do not read the submit dir)
//! DIR/slurm/run.sbatch            the shard array: --array=0-(N-1)
//! DIR/slurm/merge.sbatch          the merge job
//! DIR/slurm/job.json              what was written and submitted (study id, N, job ids)
//! DIR/slurm/logs/shard-K.JOBID.out, merge.JOBID.out
//! DIR/slurm/state/shard-K.state   "running job=.. array=.. host=.. at=.." / "done .." / "failed .. exit=.."
//! DIR/slurm/state/merge.state
//! DIR/shard-K/                    study.lock.json, chunks/chunk-XXXXXXXX.parquet
//! DIR/merged/                     jobs.parquet, cells.parquet, study.json (the result)
//! ```
//!
//! The state files live outside the shard folders on purpose: `run` refuses a non-empty
//! folder without a lock, so a file written there before the run would block it.
//!
//! Nothing here prints: [`prepare`] returns a [`Prepared`], [`status`] a
//! [`StatusReport`], failures a [`ClusterError`] classified by [`ErrorKind`].

#![warn(missing_docs)]

mod error;
mod layout;
mod prepare;
mod scheduler;
mod script;
mod status;

pub use error::{ClusterError, ErrorKind};
pub use prepare::{Note, Prepared, prepare};
pub use scheduler::{
    FakeScheduler, QueueEntry, Scheduler, Slurm, Submission, parse_sbatch_parsable, parse_squeue,
};
pub use script::{JobFile, SlurmOptions, Submitted, job_name, merge_script, run_script};
pub use status::{
    MergeReport, MergeState, NextStep, ShardReport, ShardState, StatusOptions, StatusReport, status,
};

#[cfg(test)]
mod tests;
