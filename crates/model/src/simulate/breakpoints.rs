//! Steer breakpoints ([`Steer::breakpoints`]): where the handwheel rate jumps, so a step
//! is split there and the breakpoint sampled.

use super::deviation::{deviation_step, minus_response_rate, shift};
use super::run::{Sample, Status, divergence, sample_at};
use crate::dynamics::{Inputs, Model, State};
use crate::manoeuvre::Steer;
use crate::road_response::Response;

/// Steer breakpoints ([`Steer::breakpoints`]) walked in time order: which one, if any,
/// lies strictly inside an interval. One within `tol` of an end counts as on it (a
/// sub-step that short gains nothing, and a sample there is on the breakpoint).
#[derive(Debug, Clone)]
pub(super) struct Breakpoints {
    pub(super) times: Vec<f64>,
    next: usize,
    pub(super) tol: f64,
}

impl Breakpoints {
    /// `times` increasing [s], tolerance `1e-6 * spacing` [s].
    pub(super) fn new(times: Vec<f64>, spacing: f64) -> Self {
        Self {
            times,
            next: 0,
            tol: 1e-6 * spacing,
        }
    }

    /// The first breakpoint strictly inside `(t0, t1)`, if any; `t0` must not decrease
    /// from call to call.
    #[inline(always)]
    pub(super) fn first_inside(&mut self, t0: f64, t1: f64) -> Option<f64> {
        while self.next < self.times.len() && self.times[self.next] <= t0 + self.tol {
            self.next += 1;
        }
        self.times
            .get(self.next)
            .copied()
            .filter(|&t| t < t1 - self.tol)
    }
}

/// RK4 of the deviation from `(ta, ya, fa)` (time \[s\], deviation, its rate) to the
/// steer breakpoint `tc` \[s\], with the inputs and road response off the grid points
/// from `at`: the deviation, its rate and the road response at `tc` and the
/// breakpoint's sample, or how
/// the run ended if the state left the model.
#[inline(always)]
pub(super) fn deviation_to_breakpoint<A>(
    model: &Model,
    steer: &Steer,
    at: &A,
    (ta, ya, fa): (f64, &State, &State),
    tc: f64,
) -> Result<(State, State, Response, Sample), Status>
where
    A: Fn(f64) -> (Inputs, Response),
{
    let ((mid, r_mid), (at_c, r_c)) = (at(ta + 0.5 * (tc - ta)), at(tc));
    let yc = deviation_step(model, ya, fa, tc - ta, (&r_mid, &mid), (&r_c, &at_c));
    let xc = shift(&yc, &r_c, 1.0);
    if let Some(s) = divergence(&xc, tc) {
        return Err(s);
    }
    let (fc, oc) = model.derivative_at(&xc, &at_c);
    let sample = sample_at(model, tc, steer.handwheel(tc), &at_c, &xc, &oc);
    Ok((yc, minus_response_rate(&fc, &r_c), r_c, sample))
}

/// Sub-steps from `(t, y, f)` (time \[s\], deviation, its rate) to each steer breakpoint
/// strictly inside `(t, te)` (a short phase can put several in one step), each sampled
/// and handed to `at_breakpoint` with the deviation, its rate and the road response
/// there: the last
/// breakpoint's `(time, deviation, rate)`, `None` when none lies inside (the common
/// case: nothing is copied), or how the run ended if the state left the model.
#[inline(always)]
pub(super) fn to_breakpoints<A>(
    model: &Model,
    steer: &Steer,
    at: &A,
    breakpoints: &mut Breakpoints,
    (t, y, f): (f64, &State, &State),
    te: f64,
    mut at_breakpoint: impl FnMut(&State, &State, &Response, Sample),
) -> Result<Option<(f64, State, State)>, Status>
where
    A: Fn(f64) -> (Inputs, Response),
{
    let mut last: Option<(f64, State, State)> = None;
    let mut ta = t;
    while let Some(tc) = breakpoints.first_inside(ta, te) {
        let (ya, fa) = last.as_ref().map_or((y, f), |(_, ya, fa)| (ya, fa));
        let (yc, fc, rc, sample) = deviation_to_breakpoint(model, steer, at, (ta, ya, fa), tc)?;
        at_breakpoint(&yc, &fc, &rc, sample);
        ta = tc;
        last = Some((tc, yc, fc));
    }
    Ok(last)
}
