//! # rollsweep-study
//!
//! The study engine, at the edge where the pure model and road meet files:
//!
//! - [`scenario`]: one case plus its road and seed (what `simulate` and every job run).
//! - [`study`]: the study file (TOML) — base scenario, axes, explicit cells, replicates.
//! - [`plan`]: expansion into cells and jobs, validation, job seeds ([`seed`]).
//! - [`run`]: chunks of jobs on a rayon pool, written atomically; resume and shards.
//! - [`reduce`]: chunk files to `jobs.parquet`, `cells.parquet`, `study.json`.
//! - [`regress`]: comparison of a finished study with a baseline (nightly drift check).
//! - [`risk`]: exceedance probabilities and adaptive replicates (`[risk]`).
//! - [`stats`]: means, quantiles, t and Wilson intervals.
//! - [`report`], [`svg`]: the study against the paper's values, Markdown + SVG plots.
//! - [`table`], [`trace`]: Parquet/CSV tables and run traces.

mod error;
pub mod jobs;
pub mod plan;
pub mod progress;
pub mod reduce;
pub mod regress;
pub mod report;
pub mod risk;
pub mod run;
pub mod scenario;
pub mod seed;
pub mod stats;
pub mod study;
pub mod svg;
pub mod table;
pub mod trace;

pub use error::StudyError;
pub use plan::{Cell, Job, Plan};
pub use progress::{Progress, Silent};
pub use run::{RunOptions, RunStats, Shard};
pub use scenario::{ResolvedScenario, RunReport, Scenario};
pub use study::StudyFile;
pub use table::{Table, Values};
pub use trace::{TraceRecorder, road_table};
