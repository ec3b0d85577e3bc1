//! # rollsweep-analysis
//!
//! The analyses of finished studies. This crate reads what `rollsweep-study` writes
//! (through [`rollsweep_study::FinishedStudy`]) and never runs a job:
//!
//! - [`report`]: the study against the paper's published values, Markdown with SVG
//!   plots ([`svg`], [`plots`]); its risk section is [`risk`], its data [`finished`],
//!   its verdicts, per-table readings and opening summary [`fidelity`].
//! - [`regress`]: a finished study against a baseline (nightly drift check): per-job
//!   tolerances, cell statistics, and distributions by the [`ks`] test with Holm's
//!   procedure.

#![warn(missing_docs)]

mod critical;
pub mod fidelity;
pub mod finished;
pub mod ks;
pub mod plots;
mod rare;
pub mod regress;
pub mod report;
pub mod risk;
mod sensitivity;
pub mod svg;
mod text;

pub use finished::Finished;
