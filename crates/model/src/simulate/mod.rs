//! One run: fixed steps (RK4, or Adams-Bashforth 4 on rough roads) over a manoeuvre
//! and a road, reduced on the fly to a [`Summary`] of peaks, with an optional
//! [`Recorder`] for the full time history.
//!
//! Here: the settings ([`Integration`], [`Scheme`]), the run's interface ([`Sample`],
//! [`Recorder`], [`Status`], [`Run`]) and [`simulate`], which picks one stepping loop
//! and its instruction-set copy. The parts:
//!
//! - `summary`: [`Summary`], the figures of a run, and how samples fold into it.
//! - `peaks`: the peak signals, their running maxima and the parabola-vertex
//!   refinement (`PeakTracker`, `Reduction`, the Adams loop's `LastThree`).
//! - `breakpoints`: steer breakpoints in time order, and the deviation's sub-steps to
//!   them.
//! - `deviation`: the deviation from the wheels' road response, its RK4 step, the cubic
//!   Hermite dense output and the quarter-step grid.
//! - One file per stepping loop: `rk4_plain` (smooth roads), `rk4_quarter` (RK4 on the
//!   quarter-step grid, the alternative scheme on rough roads) and `adams4` (the
//!   rough-road default).
//! - `sis`: the slowly increasing steer test.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::dynamics::{Inputs, Model, Outputs, Rcf, State};
use crate::manoeuvre::Steer;

mod adams4;
mod breakpoints;
mod deviation;
mod peaks;
mod rk4_plain;
mod rk4_quarter;
mod sis;
mod summary;

pub use peaks::{N_PEAKS, peak_signals};
pub use sis::{needs_amplitude, sis_road_wheel_deg};
pub use summary::Summary;

use adams4::run_adams_steps;
use rk4_plain::run_plain_steps;
use rk4_quarter::run_quarter_steps;

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    /// Fixed step \[s\]. Default 10 ms: on the reference fishhook every Summary peak
    /// is then within 0.1 % of a run at 1 ms, flat and on a periodic road (worst
    /// 3.0e-5 and 7.0e-5; tests/convergence.rs). Wheel hop (12 Hz, |lambda| h = 0.75) is
    /// well inside RK4's stability limit (2.8); the Adams scheme of rough roads steps
    /// at h/4 and is checked when a case is resolved ([`crate::adams`]). A step that
    /// holds a steer breakpoint ([`Steer::breakpoints`]) is split there.
    pub dt_s: f64,
    /// Simulated time \[s\]. Default 10 s (the paper's figures).
    pub duration_s: f64,
    /// Stop at the first two-wheel lift-off (the paper's termination test). Default
    /// false: record and continue, since the paper reports RCF values above 1.
    pub stop_at_two_wheel_lift: bool,
    /// Samples per step folded into the [`Summary`]'s peaks: 1, 2 or 4, plus one at
    /// each steer breakpoint. With 2 or 4 the points inside each step are, under RK4,
    /// read off its dense output (the cubic Hermite of the state through both ends and
    /// their derivatives); under Adams-Bashforth they are the scheme's own quarter-step
    /// points, each evaluated in full. Each peak is refined at the vertex of the
    /// parabola through it and its two neighbours (not across a steer breakpoint,
    /// whose own sample ends one smooth stretch and starts the next): the Adams scheme
    /// evaluates the model there (from the cubic Hermite of its samples) when the
    /// vertex beats the best so far by more than 1e-4 of it, and otherwise, like the
    /// RK4 loops, takes the vertex's value. Default 1; rough (ISO) roads need 4, see
    /// [`Integration::for_rough_road`].
    pub peak_samples: u32,
    /// Integrate the deviation from the wheels' road response (see
    /// [`crate::road_response`]) instead of the state itself. Default false.
    pub road_response: bool,
    /// The integration scheme. Default RK4; rough roads use Adams-Bashforth 4 on the
    /// quarter-step grid, see [`Integration::for_rough_road`].
    pub scheme: Scheme,
}

/// How a run advances in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Classical RK4 at the step `dt_s` (stable up to `|lambda| dt_s = 2.79`).
    #[default]
    Rk4,
    /// Adams-Bashforth 4 at `dt_s / 4`, one model evaluation per quarter-step sample,
    /// restarted with RK4 at each steer breakpoint ([`crate::adams`]). Needs
    /// `|lambda| dt_s / 4` well inside 0.3 (checked when a case is resolved).
    Adams4,
}

impl Default for Integration {
    fn default() -> Self {
        Self {
            dt_s: 1e-2,
            duration_s: 10.0,
            stop_at_two_wheel_lift: false,
            peak_samples: 1,
            road_response: false,
            scheme: Scheme::Rk4,
        }
    }
}

impl Integration {
    /// Checks the step and duration.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.dt_s.is_finite() && self.dt_s > 0.0 && self.dt_s <= 0.02) {
            return Err(ModelError::invalid(
                "dt_s",
                self.dt_s,
                "must be in (0, 0.02] s (RK4 stability at wheel hop)",
            ));
        }
        if ![1, 2, 4].contains(&self.peak_samples) {
            return Err(ModelError::invalid(
                "peak_samples",
                self.peak_samples as f64,
                "must be 1, 2 or 4",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(ModelError::invalid(
                "duration_s",
                self.duration_s,
                "must be in (0, 3600] s",
            ));
        }
        Ok(())
    }

    /// The settings a rough road needs at the same step: the wheels' road response,
    /// four peak samples per step and the Adams scheme that evaluates the model once per
    /// sample. On the reference fishhook over ISO class C (coh3)
    /// every peak is then within 0.1 % of a run at a ten times smaller step (measured
    /// against its magnitude, or the natural scale of a peak near zero; see
    /// tests/convergence.rs), where the plain step misses tyre-load minima by up to 12 %.
    pub fn for_rough_road(self) -> Self {
        Self {
            peak_samples: 4,
            road_response: true,
            scheme: Scheme::Adams4,
            ..self
        }
    }

    /// Number of steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }
}

/// One instant of a run, as handed to a [`Recorder`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Handwheel angle \[rad\].
    pub handwheel: f64,
    /// Road-wheel angle delta1 \[rad\].
    pub delta: f64,
    /// Road heights zg_i \[m\].
    pub zg: [f64; 4],
    /// State.
    pub state: State,
    /// Forces, accelerations, slip angles.
    pub out: Outputs,
    /// Rollover critical factors.
    pub rcf: Rcf,
}

/// Receives every sample of a run (a trace writer, a plot, a test). `()` ignores them.
pub trait Recorder {
    /// Called once per step, in time order, including t = 0 and the last step.
    fn record(&mut self, sample: &Sample);
}

impl Recorder for () {
    #[inline]
    fn record(&mut self, _: &Sample) {}
}

impl Recorder for Vec<Sample> {
    fn record(&mut self, sample: &Sample) {
        self.push(*sample);
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// Ran to the end.
    Ok,
    /// Stopped at two-wheel lift-off because `stop_at_two_wheel_lift` was set.
    StoppedAtLiftOff {
        /// Time \[s\].
        t_s: f64,
    },
    /// A state became non-finite or left the model's range (|roll| > 1 rad).
    Diverged {
        /// Time \[s\].
        t_s: f64,
        /// What happened.
        reason: String,
    },
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// How it ended.
    pub status: Status,
    /// Peaks over the simulated part.
    pub summary: Summary,
}

/// Largest roll angle \[rad\] the model is trusted at; beyond it a run counts as diverged.
pub const MAX_ROLL_RAD: f64 = 1.0;

/// Simulates one run from rest (static equilibrium on the road at t = 0) with steer
/// `steer` and road heights `road(t)` \[m\], sampling every step into `recorder`.
///
/// On x86-64 CPUs with AVX2 the loop runs in a copy compiled for AVX2 (four tyres per
/// vector instead of two); it gives the same bits as [`simulate_portable`], since both
/// use only IEEE `+ - * /` and Rust never fuses a multiply and an add (tested for each
/// of the three stepping loops, tests/physics.rs).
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

/// `Some(status)` when the state after a step at `t` has left the model.
#[inline(always)]
fn divergence(next: &State, t: f64) -> Option<Status> {
    if !next.is_finite() {
        return Some(Status::Diverged {
            t_s: t,
            reason: "non-finite state".into(),
        });
    }
    if next.phi.abs() > MAX_ROLL_RAD {
        return Some(Status::Diverged {
            t_s: t,
            reason: format!(
                "roll angle {:.1} deg beyond the model's range (rollover)",
                next.phi.to_degrees()
            ),
        });
    }
    None
}

/// The sample at `t` of state `x` with inputs `inputs` and its outputs `out`.
#[inline(always)]
fn sample_at(
    model: &Model,
    t: f64,
    handwheel: f64,
    inputs: &Inputs,
    x: &State,
    out: &Outputs,
) -> Sample {
    Sample {
        t,
        handwheel,
        delta: inputs.delta,
        zg: inputs.zg,
        state: *x,
        out: *out,
        rcf: model.rcf(x, out),
    }
}
