//! The model's integration tests (one test binary for rollsweep-model): physics
//! against analytic results and limits, the tyre calibration, and the step's
//! convergence on smooth and rough roads.

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

mod calibration;
mod convergence;
mod physics;
mod validity;
