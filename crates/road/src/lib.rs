//! # rollsweep-road
//!
//! Road excitation for the rollover model of Li et al., "Effect of vertical and lateral
//! coupling between tyre and road on vehicle rollover", Vehicle System Dynamics 51(8),
//! 2013 ("the paper"); equation numbers (n) are the paper's, docs/model.md section 6 is
//! the spec.
//!
//! Conventions: heights in metres, z up; tracks in the order `[zg1, zg2, zg3, zg4]` =
//! left front, left rear, right front, right rear (docs/model.md's tyre index 1..4, array
//! index 0..3); time in seconds from the start of the run, with the front axle at
//! distance `vx t` and the rear axle at `vx t - L` (`L = a + b`, the wheelbase). Pure
//! numerics: no file system, clock, environment or global RNG.
//!
//! - [`spec`]: [`RoadSpec`], the serde description (TOML examples there) and validation.
//! - [`road`]: [`Road::generate`] and the O(1) [`Road::heights`].
//! - [`periodic`]: sinusoidal roads (22)-(25).
//! - [`iso8608`]: ISO 8608 tracks (26), the noise-intensity convention, exact AR(1).
//! - [`coherence`]: `G31` (27), the four profiles, validation, spectral factorisation.
//! - [`delay`]: rear from front (28)-(30), exact and Pade.
//! - [`envelope`]: tyre enveloping, the triangular smoothing of every track and its
//!   exact C^2 evaluation.
//! - [`filter`]: bilinear discretisation of the continuous filters.
//! - [`rng`]: seed, streams and the documented `u64 -> N(0,1)` mapping.
//! - [`noise`]: a road's deviates from the seeded streams or a given vector (its layout).
//! - [`analysis`]: Welch PSD / cross-spectrum / coherence and [`check`].
//!
//! ```
//! use rollsweep_road::{Road, RoadSpec};
//! let spec: RoadSpec = toml::from_str(r#"
//!     kind = "iso"
//!     class = "C"
//!     coherence = "coh3"
//!     mode = "psd_preserving"
//! "#).unwrap();
//! let road = Road::generate(&spec, 15.0, 2.642, 10.0, 42).unwrap();
//! let [zg1, zg2, zg3, zg4] = road.heights(1.234);
//! assert!(zg1.is_finite() && zg2.is_finite() && zg3.is_finite() && zg4.is_finite());
//! ```

#![warn(missing_docs)]

pub mod analysis;
mod chacha;
pub mod coherence;
pub mod delay;
pub mod envelope;
mod error;
pub mod filter;
pub mod iso8608;
mod iso_class;
pub mod noise;
pub mod periodic;
pub mod rng;
pub mod road;
pub mod spec;
mod stationary;

pub use analysis::{
    CheckOptions, CheckReport, CoherenceBand, CoherenceQuantity, CrossSpectrum, Psd, PsdBand,
    check, welch_psd,
};
pub use envelope::{envelope_gain, envelope_psd_gain};
pub use error::RoadError;
pub use iso8608::{IsoClass, N0_CPM, iso_line, shaped_psd, track_sigma};
pub use noise::Noise;

/// Version of the seed -> road mapping ([`rng`], [`noise`], [`Road::generate_from`]):
/// which road a seed gives. Bumped whenever a seed's road changes (a change of
/// realisations, not of distributions); recorded in every study lock, and a folder of
/// another version is neither resumed nor merged. Version 1: ChaCha8 streams and the
/// `u64 -> N(0,1)` mapping of [`rng`].
pub const ROAD_GENERATOR_VERSION: u32 = 1;
pub use road::{Road, RoadGrid, RoadSample};
pub use spec::{
    CoherenceMode, CoherenceSpec, Cutoff, IsoSpec, PeriodicRear, PeriodicSpec, RearDelay, RoadSpec,
    TfCoefficients,
};
