//! # rollsweep-model
//!
//! Pure numerics of the coupled vehicle model of Li et al., "Effect of vertical and
//! lateral coupling between tyre and road on vehicle rollover", Vehicle System Dynamics
//! 51(8), 2013 ("the paper"); equation numbers (n) below are the paper's. Conventions
//! (docs/model.md section 0): x forward, y left, z up; tyres 1 LF, 2 LR, 3 RF, 4 RR
//! (array index 0..3); roll phi > 0 lifts the left side; a left turn has ay > 0. SI
//! units inside.
//!
//! No I/O, clock, environment or global RNG here: roads come in as a function of time.
//!
//! - [`tyre`]: Magic Formula (1), the Table 2 fit and presets.
//! - [`vehicle`]: parameters and geometry.
//! - [`manoeuvre`]: fishhook 1a, SIS, J-turn, sine with dwell, step steer, slalom.
//! - [`dynamics`]: equations of motion (2)-(15), RK4 step, RCFs (17)-(21).
//! - [`simulate`](mod@simulate): one run reduced to a [`Summary`]; the SIS test.
//! - [`figures`]: the table of a Summary's per-job figures (names, units, peaks, cells).
//! - [`range`]: the documented range of every physical parameter.
//! - [`case`]: a user-level case and its resolution (NHTSA amplitude rule).
//! - [`linear`]: modal analysis (16) and frequency responses of the ride/roll model.
//! - [`calibrate`]: the joint calibration of grip and fishhook to every published no-road
//!   figure; [`reference`](mod@reference): its shipped result, data/calibration.toml, which the defaults read.
//! - [`lanes`]: [`lanes::Real`], the number type the per-step numerics run on: `f64` or
//!   `W` runs in SIMD lanes.
//! - [`math`]: platform-stable, branch-free `atan` and `sin` for the tyre hot loop.
//! - [`road_response`]: the wheels' exact road response, for rough roads at a long step.
//! - [`adams`]: the Adams-Bashforth 4 scheme of rough roads and its stability check.

#![warn(missing_docs)]

pub mod adams;
pub mod calibrate;
pub mod case;
pub mod dynamics;
mod error;
pub mod figures;
pub mod lanes;
pub mod linear;
pub mod manoeuvre;
pub mod math;
pub mod reference;
pub mod road_response;
pub mod simulate;
pub mod tyre;
pub mod validity;
pub mod vehicle;

pub use case::range;
pub use case::{AmplitudeSource, Case, ResolvedCase, SisMemo, Surface, TyreSpec};
pub use dynamics::{
    Contact, Inputs, Model, ModelOptions, Outputs, Rcf, RollEquation, SlipAngle, State,
};
pub use error::ModelError;
pub use figures::{CELL_FIGURES, FIGURES, Figure, PeakScale, figure, is_figure};
pub use manoeuvre::{Direction, Manoeuvre, ManoeuvreKind, Steer};
pub use simulate::{
    Integration, Recorder, Run, Sample, Scheme, Status, Summary, simulate, simulate_portable,
};
pub use tyre::MagicFormula;
pub use vehicle::{PerCorner, Vehicle};
