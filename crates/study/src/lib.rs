//! # rollsweep-study
//!
//! The study engine, at the edge where the pure model and road meet files, and the only
//! writer of study folders:
//!
//! - [`spec`]: the study file (TOML), the one owner of its schema — base scenario, axes
//!   (with the grid expressions of [`spec::grid`]),
//!   explicit cells, replicates, and the `[risk]`, `[regress]`, `[report]` tables.
//! - [`scenario`]: one case plus its road and seed (what `simulate` and every job run).
//! - [`plan`]: expansion into cells and jobs, validation, shards; job seeds ([`seed`]).
//! - [`job`]: one job run, and the jobs.parquet row schema.
//! - [`run`]: chunks of jobs on a rayon pool, written atomically; resume, shards, merge.
//! - [`critical`]: the critical-value search of `[critical]` (scan, then bisection).
//! - [`risk`]: the event counts and the adaptive stopping rule.
//! - [`rare`]: rare-event probabilities by subset simulation (generic, pure numerics).
//! - [`paired`]: paired comparisons on the same roads (`[paired]`): differences, McNemar.
//! - [`reduce`]: chunk files to `jobs.parquet`, `cells.parquet`, `study.json`.
//! - [`store`]: the output folder's layout, its lock, and the reader of a finished study.
//! - [`uncertain`]: drawn parameters per job, and sensitivity.parquet; its pure parts are
//!   [`design`] (Sobol', LHS, Morris points) and [`sensitivity`] (Sobol'/Morris indices).
//! - [`stats`]: means, quantiles, t and Wilson intervals.
//! - [`table`], [`trace`]: Parquet/CSV tables and run traces.
//! - [`input`]: reading users' text files (size limit, UTF-8 errors located).
//! - [`progress`]: the reporter seam (the CLI draws the bar).
//!
//! The analyses of finished studies (report, regress) live in `rollsweep-analysis`,
//! which reads what this crate writes and never runs a job.

#![warn(missing_docs)]

pub mod alloc;
pub mod critical;
pub mod design;
pub mod drawn;
mod error;
pub mod input;
pub mod job;
pub mod paired;
pub mod plan;
pub mod progress;
pub mod rare;
pub mod reduce;
pub mod risk;
pub mod run;
pub mod scenario;
pub mod seed;
pub mod sensitivity;
pub mod spec;
pub mod spill;
pub mod stats;
pub mod store;
pub mod table;
pub mod trace;
pub mod uncertain;

pub use error::StudyError;
pub use plan::{Cell, Job, Plan, Shard};
pub use progress::{Progress, Silent};
pub use run::{RunOptions, RunStats};
pub use scenario::{ResolvedScenario, RunReport, Scenario};
pub use spec::StudyFile;
pub use store::{FinishedStudy, Layout, Lock};
pub use table::{Table, Values};
pub use trace::{TraceRecorder, road_table};
