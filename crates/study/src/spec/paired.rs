//! The study file's `[paired]` table: which cells are compared on the same roads (the
//! statistics are [`crate::paired`]).
//!
//! ```toml
//! [paired]
//! axis = "tyre"       # the parameter that differs between the two cells of a pair
//! reference = "B"     # its value in the reference cell
//! ```
//!
//! Every cell is compared with the cell that has the same parameters except `axis`,
//! where it has `reference` (the reference cells themselves have no partner). Cells of
//! one study share their road realisations replicate by replicate (the job seed depends
//! on the replicate only), so the pairs are common random numbers.

use serde::{Deserialize, Serialize};

/// The `[paired]` table of a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairedSpec {
    /// A parameter path of the study (an axis or explicit-cell key, or `label`).
    pub axis: String,
    /// The value of `axis` in the reference cell of every pair.
    pub reference: toml::Value,
}
