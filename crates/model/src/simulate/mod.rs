//! One run: fixed steps (RK4, or Adams-Bashforth 4 on rough roads) over a manoeuvre
//! and a road, reduced on the fly to a [`Summary`] of peaks, with an optional
//! [`Recorder`] for the full time history.
//!
//! Here: [`simulate`], which picks one stepping loop and its instruction-set copy, and
//! the re-exports of the public types. The parts, each depending only on those listed
//! before it (this module uses them all, none uses it):
//!
//! - `integration`: the settings, [`Integration`] and [`Scheme`].
//! - `deviation`: the deviation from the wheels' road response, its RK4 step, the cubic
//!   Hermite dense output and the quarter-step grid.
//! - `run`: the run's interface, [`Sample`], [`Recorder`], [`Status`] and [`Run`].
//! - `breakpoints`: steer breakpoints in time order, and the deviation's sub-steps to
//!   them.
//! - `peaks`: the peak signals, their running maxima and the parabola-vertex
//!   refinement (`PeakTracker`, the Adams loop's `LastThree`).
//! - `summary`: [`Summary`], the figures of a run, `Reduction`, which folds the
//!   samples into it, and [`Run`], a Summary with its [`Status`]. (The comparisons
//!   over its peaks, [`Summary::peaks`] and the like, are in [`crate::figures`].)
//! - One file per stepping loop: `rk4_plain` (smooth roads), `rk4_quarter` (RK4 on the
//!   quarter-step grid, the alternative scheme on rough roads) and `adams4` (the
//!   rough-road default); `rk4_plain_lanes`, `adams4_lanes` and `rk4_quarter_lanes`,
//!   the same three loops for runs in SIMD lanes ([`simulate_lanes`]).
//! - `sis`: the slowly increasing steer test.

use crate::dynamics::Model;
use crate::manoeuvre::Steer;

mod adams4;
mod adams4_lanes;
mod breakpoints;
mod deviation;
mod integration;
mod peaks;
mod rk4_plain;
mod rk4_plain_lanes;
mod rk4_quarter;
mod rk4_quarter_lanes;
mod run;
mod sis;
mod summary;

pub use integration::{Integration, MAX_STEPS, Scheme};
pub use peaks::{N_PEAKS, peak_signals};
pub use run::{MAX_ROLL_RAD, Recorder, Sample, Status};
pub use sis::{needs_amplitude, sis_road_wheel_deg};
pub use summary::{Run, SECOND_PEAK_SEPARATION_S, Summary};

use crate::dynamics::{Inputs, Outputs, State};
use crate::lanes::F64x;
use adams4::run_adams_steps;
use adams4_lanes::run_adams_steps_lanes;
use rk4_plain::run_plain_steps;
use rk4_plain_lanes::{DynRoad, run_plain_steps_lanes};
use rk4_quarter::run_quarter_steps;
use rk4_quarter_lanes::run_quarter_steps_lanes;

/// Simulates one run from rest (static equilibrium on the road at t = 0) with steer
/// `steer` and road heights `road(t)` \[m\], sampling every step into `recorder`.
///
/// On x86-64 CPUs with AVX2 the loop runs in a copy compiled for AVX2 (four tyres per
/// vector instead of two); it gives the same bits as [`simulate_portable`], since both
/// use only IEEE `+ - * /` and Rust never fuses a multiply and an add (tested for each
/// of the three stepping loops, tests/model/physics.rs).
pub fn simulate<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    #[cfg(target_arch = "x86_64")]
    let road = match try_avx2(model, steer, road, integration, recorder) {
        Ok(run) => return run,
        Err(road) => road,
    };
    simulate_portable(model, steer, road, integration, recorder)
}

/// [`simulate`]'s AVX2 copy where the CPU has AVX2 (`Ok`), else the road back (`Err`).
/// Holds the crate's one `unsafe`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn try_avx2<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Result<Run, R>
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of
        // calling a `#[target_feature(enable = "avx2")]` function.
        #[allow(unsafe_code)]
        return Ok(unsafe { simulate_avx2(model, steer, road, integration, recorder) });
    }
    Err(road)
}

/// [`simulate`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn simulate_avx2<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    simulate_portable(model, steer, road, integration, recorder)
}

/// Test hook, not API: the run in [`simulate`]'s AVX2 copy, `None` where the CPU (or
/// the target) has no AVX2, so a test can compare it with [`simulate_portable`]
/// explicitly instead of through the dispatch.
#[doc(hidden)]
pub fn simulate_avx2_if_supported<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Option<Run>
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    #[cfg(target_arch = "x86_64")]
    return try_avx2(model, steer, road, integration, recorder).ok();
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (model, steer, road, integration, recorder);
        None
    }
}

/// Which of the three stepping loops a run takes (see [`stepping_loop`]).
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SteppingLoop {
    /// Plain RK4 on the state, one peak sample per step (smooth roads).
    Rk4Plain,
    /// RK4 on the quarter-step grid: `scheme = "rk4"` with `road_response` or
    /// `peak_samples` > 1.
    Rk4Quarter,
    /// Adams-Bashforth 4 at a quarter step (`scheme = "adams4"`, rough roads).
    Adams4,
}

/// Test hook, not API: the stepping loop `integration` selects, as
/// [`simulate_portable`] dispatches.
#[doc(hidden)]
#[inline(always)]
pub fn stepping_loop(integration: &Integration) -> SteppingLoop {
    if integration.scheme == Scheme::Adams4 {
        SteppingLoop::Adams4
    } else if integration.road_response || integration.peak_samples > 1 {
        SteppingLoop::Rk4Quarter
    } else {
        SteppingLoop::Rk4Plain
    }
}

/// [`simulate`] on the target's baseline instruction set (no run-time dispatch). Always
/// inlined, so that each instruction-set copy compiles the whole loop for itself.
#[inline(always)]
pub fn simulate_portable<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    match stepping_loop(integration) {
        SteppingLoop::Adams4 => run_adams_steps(model, steer, &road, integration, recorder),
        SteppingLoop::Rk4Quarter => run_quarter_steps(model, steer, &road, integration, recorder),
        SteppingLoop::Rk4Plain => run_plain_steps(model, steer, &road, integration, recorder),
    }
}

/// A copy of the lane kernel: instruction set and lane width (test hook and bench
/// label; [`simulate_lanes`] picks the widest the CPU has).
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneKernel {
    /// No lanes: one [`simulate`] per run.
    Off,
    /// Baseline instruction set, `W` = 4 or 8.
    Portable(usize),
    /// AVX2, 4 lanes.
    Avx2,
    /// AVX-512F, 8 lanes.
    Avx512,
}

impl LaneKernel {
    /// Runs per instruction stream (1 for `Off`).
    pub fn width(self) -> usize {
        match self {
            Self::Off => 1,
            Self::Portable(w) => w,
            Self::Avx2 => 4,
            Self::Avx512 => 8,
        }
    }

    /// The widest kernel this CPU runs.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Self::Avx2;
            }
        }
        Self::Portable(4)
    }
}

/// Runs of one case on several roads (no recorder), in batches of the CPU's lane width
/// ([`LaneKernel::best`]), on the lane kernel of the loop `integration` selects (each of
/// the three has one). Each run has the bits
/// [`simulate`] gives it alone: the lane kernel does the same IEEE operations lane by
/// lane (tested against the scalar loop for every kernel, tests/model/physics.rs).
pub fn simulate_lanes<R>(
    model: &Model,
    steer: &Steer,
    roads: &[R],
    integration: &Integration,
) -> Vec<Run>
where
    R: Fn(f64) -> [f64; 4],
{
    simulate_lanes_with(LaneKernel::best(), model, steer, roads, integration).unwrap_or_else(|| {
        roads
            .iter()
            .map(|r| simulate(model, steer, r, integration, &mut ()))
            .collect()
    })
}

/// Test hook, not API: [`simulate_lanes`] on kernel `kernel`, in batches of its width;
/// `None` where the CPU lacks its instruction set or the width is not 4 or 8; `Off` runs
/// them one by one.
#[doc(hidden)]
pub fn simulate_lanes_with<R>(
    kernel: LaneKernel,
    model: &Model,
    steer: &Steer,
    roads: &[R],
    integration: &Integration,
) -> Option<Vec<Run>>
where
    R: Fn(f64) -> [f64; 4],
{
    if kernel == LaneKernel::Off {
        return Some(
            roads
                .iter()
                .map(|r| simulate(model, steer, r, integration, &mut ()))
                .collect(),
        );
    }
    let roads: Vec<DynRoad<'_>> = roads.iter().map(|r| r as DynRoad<'_>).collect();
    lane_batches(kernel, model, steer, &roads, integration)
}

/// The lane kernels' dispatch, compiled once in this crate (not per road type).
#[inline(never)]
fn lane_batches(
    kernel: LaneKernel,
    model: &Model,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Option<Vec<Run>> {
    let w = kernel.width();
    #[cfg(target_arch = "x86_64")]
    let supported = match kernel {
        LaneKernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
        LaneKernel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
        LaneKernel::Portable(w) => w == 4 || w == 8,
        LaneKernel::Off => false,
    };
    #[cfg(not(target_arch = "x86_64"))]
    let supported = matches!(kernel, LaneKernel::Portable(4 | 8));
    if !supported {
        return None;
    }
    let mut runs = Vec::with_capacity(roads.len());
    for batch in roads.chunks(w) {
        runs.extend(match kernel {
            LaneKernel::Portable(4) => lanes_portable4(model, steer, batch, integration),
            #[cfg(target_arch = "x86_64")]
            LaneKernel::Avx2 => {
                // SAFETY: the CPU supports AVX2 (checked above), the only requirement of
                // calling a `#[target_feature(enable = "avx2")]` function.
                #[allow(unsafe_code)]
                unsafe {
                    lanes_avx2(model, steer, batch, integration)
                }
            }
            #[cfg(target_arch = "x86_64")]
            LaneKernel::Avx512 => {
                // SAFETY: the CPU supports AVX-512F (checked above), the only requirement
                // of calling a `#[target_feature(enable = "avx512f")]` function.
                #[allow(unsafe_code)]
                unsafe {
                    lanes_avx512(model, steer, batch, integration)
                }
            }
            _ => lanes_portable8(model, steer, batch, integration),
        });
    }
    Some(runs)
}

/// A lane kernel set: `$kernels`, the kernel of the loop `integration` selects
/// ([`stepping_loop`]), over one compiled function per stepping loop, each with its loop
/// inlined whole (one function holding all three loops optimised worse and took LLVM
/// minutes to compile). `[$attr]` is the instruction set's target feature (none for the
/// baseline), `$w` the lanes, `$derivative` the set's [`Model::derivative_l`].
macro_rules! lane_kernels {
    (
        [$($attr:meta)*] $w:literal, $derivative:expr =>
        $kernels:ident($plain:ident, $adams:ident, $quarter:ident)
    ) => {
        $(#[$attr])*
        fn $kernels(m: &Model, s: &Steer, roads: &[DynRoad<'_>], i: &Integration) -> Vec<Run> {
            match stepping_loop(i) {
                SteppingLoop::Rk4Plain => $plain(m, s, roads, i),
                SteppingLoop::Adams4 => $adams(m, s, roads, i),
                SteppingLoop::Rk4Quarter => $quarter(m, s, roads, i),
            }
        }
        $(#[$attr])*
        #[inline(never)]
        fn $plain(m: &Model, s: &Steer, roads: &[DynRoad<'_>], i: &Integration) -> Vec<Run> {
            run_plain_steps_lanes::<$w>(m, $derivative, s, roads, i)
        }
        $(#[$attr])*
        #[inline(never)]
        fn $adams(m: &Model, s: &Steer, roads: &[DynRoad<'_>], i: &Integration) -> Vec<Run> {
            run_adams_steps_lanes::<$w>(m, $derivative, s, roads, i)
        }
        $(#[$attr])*
        #[inline(never)]
        fn $quarter(m: &Model, s: &Steer, roads: &[DynRoad<'_>], i: &Integration) -> Vec<Run> {
            run_quarter_steps_lanes::<$w>(m, $derivative, s, roads, i)
        }
    };
}

lane_kernels!([] 4, derivative_portable::<4> =>
    lanes_portable4(plain_portable4, adams_portable4, quarter_portable4));
lane_kernels!([] 8, derivative_portable::<8> =>
    lanes_portable8(plain_portable8, adams_portable8, quarter_portable8));

/// [`Model::derivative_l`] on the baseline instruction set, one copy per width.
#[inline(never)]
fn derivative_portable<const W: usize>(
    model: &Model,
    x: &State<F64x<W>>,
    inputs: &Inputs<F64x<W>>,
) -> (State<F64x<W>>, Outputs<F64x<W>>) {
    model.derivative_l(x, inputs)
}

/// [`Model::derivative_l`] at 4 lanes compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn derivative_avx2(
    model: &Model,
    x: &State<F64x<4>>,
    inputs: &Inputs<F64x<4>>,
) -> (State<F64x<4>>, Outputs<F64x<4>>) {
    model.derivative_l(x, inputs)
}

/// [`Model::derivative_l`] at 8 lanes compiled with AVX-512F enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn derivative_avx512(
    model: &Model,
    x: &State<F64x<8>>,
    inputs: &Inputs<F64x<8>>,
) -> (State<F64x<8>>, Outputs<F64x<8>>) {
    model.derivative_l(x, inputs)
}

// A closure in a target-feature function inherits its features, so the calls to the
// derivative are safe.
#[cfg(target_arch = "x86_64")]
lane_kernels!([target_feature(enable = "avx2")] 4, |m, x, i| derivative_avx2(m, x, i) =>
    lanes_avx2(plain_avx2, adams_avx2, quarter_avx2));
#[cfg(target_arch = "x86_64")]
lane_kernels!([target_feature(enable = "avx512f")] 8, |m, x, i| derivative_avx512(m, x, i) =>
    lanes_avx512(plain_avx512, adams_avx512, quarter_avx512));
