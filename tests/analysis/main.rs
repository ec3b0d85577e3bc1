//! The analyses' integration tests (one test binary for rollsweep-analysis): the paper
//! studies reported in small, and the Monte Carlo risk studies end to end.

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

#[path = "../common/mod.rs"]
mod common;

mod montecarlo;
mod plots;
mod report;
