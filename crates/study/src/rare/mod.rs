//! Rare-event probabilities by subset simulation (Au & Beck 2001).
//!
//! - [`subset`]: the generic algorithm on n-dimensional standard normal space (event
//!   `metric(u) > threshold`), its estimator, coefficient of variation and interval.
//! - [`runner`]: a study's cells as limit states on their roads' noise (level 0 is the
//!   crude study), run cell by cell; the resume unit is the cell.
//! - [`outputs`]: the `rare_*` columns of cells.parquet and levels.parquet.
//!
//! [`subset`] is pure numerics: no files, no clock; the random numbers come from the study seed
//! through [`rollsweep_road::rng::NormalStream`], keyed by (level, chain), so every
//! result is a pure function of the seed whatever the thread count.

pub mod outputs;
pub mod runner;
pub mod subset;

pub use subset::{Level, LimitState, Stop, SubsetOptions, SubsetResult, subset_simulation};

#[cfg(test)]
mod tests;
