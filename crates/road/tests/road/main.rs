//! The road's integration tests (one test binary for rollsweep-road): PSD, coherence
//! and delay against their targets over many seeds, periodic roads, enveloping, the
//! spec's TOML, determinism and the pinned seed mapping, and (ignored by default) the
//! generation cost: `cargo test -p rollsweep-road --release --test road -- --ignored
//! --nocapture timing`.

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

mod coherence;
mod delay;
mod determinism;
mod envelope;
mod noise;
mod periodic;
mod psd;
mod spec;
mod timing;
