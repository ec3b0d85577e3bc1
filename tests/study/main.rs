//! The study engine's integration tests (one test binary for rollsweep-study).

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

#[path = "../common/mod.rs"]
mod common;

mod critical;
mod engine;
mod fuzz;
mod integrity;
mod rare;
mod uncertain;
