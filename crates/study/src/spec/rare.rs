//! The study file's `[rare]` table: rare-event probabilities by subset simulation
//! ([`crate::rare`]).
//!
//! ```toml
//! replicates = 1000              # = samples_per_level: level 0 is the crude study
//! [rare]
//! metric = "peak_rcf1n"          # any per-job figure of jobs.parquet
//! threshold = 1.4                # event: metric > threshold
//! samples_per_level = 1000       # N
//! level_probability = 0.1        # p0; N p0 must be a whole number
//! max_levels = 12                # the smallest reachable probability is ~ p0^(m-1) / N
//! ```

use serde::{Deserialize, Serialize};

use crate::StudyError;

/// Most samples per level a study may ask for.
pub const MAX_SAMPLES_PER_LEVEL: usize = 1_000_000;
/// Most levels a study may ask for (`0.1^29` is far below any decision level).
pub const MAX_LEVELS: usize = 30;

/// The `[rare]` table of a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RareSpec {
    /// The per-job figure (a column of jobs.parquet).
    pub metric: String,
    /// Event: metric > threshold.
    pub threshold: f64,
    /// Samples per level `N` (10 ..= 10^6); must equal the study's `replicates`.
    pub samples_per_level: usize,
    /// `p0` in (0, 0.5]; `N p0` a whole number >= 1. Default 0.1.
    #[serde(default = "default_p0")]
    pub level_probability: f64,
    /// Largest number of levels (1 ..= 30). Default 12.
    #[serde(default = "default_levels")]
    pub max_levels: usize,
}

fn default_p0() -> f64 {
    0.1
}
fn default_levels() -> usize {
    12
}

impl RareSpec {
    /// Checks the table; `origin` names the study file.
    pub fn validate(&self, origin: &str) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: &str| StudyError::Invalid {
            origin: origin.into(),
            key: format!("rare.{key}"),
            value,
            reason: reason.into(),
        };
        if !rollsweep_model::figures::is_figure(&self.metric) {
            return Err(bad(
                "metric",
                self.metric.clone(),
                &format!(
                    "not a per-job figure; one of {}",
                    crate::spec::job_metric_names()
                ),
            ));
        }
        if !self.threshold.is_finite() {
            return Err(bad(
                "threshold",
                self.threshold.to_string(),
                "must be finite",
            ));
        }
        let n = self.samples_per_level;
        if !(10..=MAX_SAMPLES_PER_LEVEL).contains(&n) {
            return Err(bad(
                "samples_per_level",
                n.to_string(),
                &format!("must be in 10..={MAX_SAMPLES_PER_LEVEL}"),
            ));
        }
        let p0 = self.level_probability;
        let seeds = n as f64 * p0;
        if !(p0 > 0.0 && p0 <= 0.5) {
            return Err(bad(
                "level_probability",
                p0.to_string(),
                "must be in (0, 0.5] (0.1 is the usual choice)",
            ));
        }
        if seeds < 1.0 || (seeds - seeds.round()).abs() > 1e-9 * seeds {
            return Err(bad(
                "level_probability",
                p0.to_string(),
                &format!(
                    "samples_per_level x level_probability = {seeds} must be a whole number >= 1 (the chains per level)"
                ),
            ));
        }
        if !(1..=MAX_LEVELS).contains(&self.max_levels) {
            return Err(bad(
                "max_levels",
                self.max_levels.to_string(),
                &format!("must be in 1..={MAX_LEVELS}"),
            ));
        }
        Ok(())
    }
}
