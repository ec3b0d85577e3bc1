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
//!   rough-road default); `rk4_plain_lanes` and `adams4_lanes`, the smooth-road and
//!   the rough-road default loops for runs in SIMD lanes ([`simulate_lanes`]).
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
use rk4_plain_lanes::{DynRoad, LaneDerivative, run_plain_steps_lanes};
use rk4_quarter::run_quarter_steps;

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

/// True when runs with `integration` can share lanes: the smooth-road loop (plain RK4,
/// one peak sample per step) and the rough-road default (Adams-Bashforth 4). RK4 on the
/// quarter-step grid (an alternative scheme on rough roads) runs one by one.
pub fn lanes_apply(integration: &Integration) -> bool {
    matches!(
        stepping_loop(integration),
        SteppingLoop::Rk4Plain | SteppingLoop::Adams4
    )
}

/// Runs of one case on several roads (no recorder), in batches of the CPU's lane width
/// ([`LaneKernel::best`]) where [`lanes_apply`], else one by one. Each run has the bits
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
    let kernel = if lanes_apply(integration) {
        LaneKernel::best()
    } else {
        LaneKernel::Off
    };
    simulate_lanes_with(kernel, model, steer, roads, integration).unwrap_or_else(|| {
        roads
            .iter()
            .map(|r| simulate(model, steer, r, integration, &mut ()))
            .collect()
    })
}

/// Test hook, not API: [`simulate_lanes`] on kernel `kernel`, in batches of its width;
/// `None` where the CPU lacks its instruction set or the width is not 4 or 8. Runs
/// whose loop has no lane kernel run one by one.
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
    if kernel == LaneKernel::Off || !lanes_apply(integration) {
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
            LaneKernel::Portable(4) => {
                run_lanes::<4>(model, derivative_portable, steer, batch, integration)
            }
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
            _ => run_lanes::<8>(model, derivative_portable, steer, batch, integration),
        });
    }
    Some(runs)
}

/// The lane kernel of the loop `integration` selects ([`lanes_apply`]), on `derivative`.
#[inline(always)]
fn run_lanes<const W: usize>(
    model: &Model,
    derivative: LaneDerivative<W>,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    if stepping_loop(integration) == SteppingLoop::Adams4 {
        run_adams_steps_lanes::<W>(model, derivative, steer, roads, integration)
    } else {
        run_plain_steps_lanes::<W>(model, derivative, steer, roads, integration)
    }
}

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

/// The 4-lane loop compiled with AVX2 enabled, on [`derivative_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lanes_avx2(
    model: &Model,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    // A closure here inherits the function's target features, so the call is safe.
    let derivative: LaneDerivative<4> = |m, x, i| derivative_avx2(m, x, i);
    run_lanes::<4>(model, derivative, steer, roads, integration)
}

/// The 8-lane loop compiled with AVX-512F enabled, on [`derivative_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn lanes_avx512(
    model: &Model,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    // A closure here inherits the function's target features, so the call is safe.
    let derivative: LaneDerivative<8> = |m, x, i| derivative_avx512(m, x, i);
    run_lanes::<8>(model, derivative, steer, roads, integration)
}
