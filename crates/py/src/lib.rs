//! # rollsweep-py
//!
//! The Python module `rollsweep._native` behind `import rollsweep` (python/): a front
//! end like the binary, calling the same library functions, so a study run from Python
//! writes the same bytes as `rollsweep run`.
//!
//! - [`api`]: what each Python function does, in plain Rust (JSON text and Arrow
//!   batches out), tested by `cargo test` without Python;
//! - `python` (feature `python`, which maturin turns on): the PyO3 glue, tables out
//!   through the Arrow C stream interface (pyo3-arrow), the GIL released while jobs run
//!   and Ctrl-C as the engine's cancel flag.
//!
//! Without the feature the crate needs nothing but cargo, so `cargo build/test/clippy
//! --workspace` work on a machine without Python.

#![warn(missing_docs)]

pub mod api;
#[cfg(feature = "python")]
mod python;
