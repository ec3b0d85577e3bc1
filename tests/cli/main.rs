//! The `rollsweep` binary's integration tests (one test binary for the rollsweep
//! package): commands end to end, studies with kill -9 and resume, regress, Slurm,
//! outside Parquet readers, and the workspace's architecture check.

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

#[path = "../common/mod.rs"]
mod common;

mod architecture;
mod bin;
mod commands;
mod python_readers;
mod readme;
mod regress;
mod salib;
mod slurm;
mod study;
