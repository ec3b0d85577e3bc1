//! What a run hands out as it goes: its [`Sample`]s to a [`Recorder`], and how it
//! ended ([`Status`]); the divergence test and the sample constructor the stepping
//! loops share.

use serde::{Deserialize, Serialize};

use crate::dynamics::{Inputs, Model, Outputs, Rcf, State};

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

/// Largest roll angle \[rad\] the model is trusted at; beyond it a run counts as diverged.
pub const MAX_ROLL_RAD: f64 = 1.0;

/// `Some(status)` when the state after a step at `t` has left the model.
#[inline(always)]
pub(super) fn divergence(next: &State, t: f64) -> Option<Status> {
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
pub(super) fn sample_at(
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
