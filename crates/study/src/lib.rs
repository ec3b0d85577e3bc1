//! # rollsweep-study
//!
//! The edge where the pure model and road meet files: scenarios (a case plus its road),
//! column tables written atomically to Parquet or CSV, and run traces.

mod error;
pub mod scenario;
pub mod table;
pub mod trace;

pub use error::StudyError;
pub use scenario::{ResolvedScenario, RunReport, Scenario};
pub use table::{Table, Values};
pub use trace::{TraceRecorder, road_table};
