//! The smooth-road loop: plain RK4 on the state, one peak sample per step.

use super::breakpoints::Breakpoints;
use super::integration::Integration;
use super::run::{Recorder, Status, divergence, sample_at};
use super::summary::{Reduction, Run};
use crate::dynamics::{Inputs, Model};
use crate::manoeuvre::Steer;
use crate::validity::Limits;

/// Plain RK4 on the state, one (refined) peak sample per step: smooth roads. A step across a
/// steer breakpoint is split there, and the breakpoint is sampled.
#[inline(always)]
pub(super) fn run_plain_steps<R, O>(
    model: &Model,
    steer: &Steer,
    road: &R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    let h = integration.dt_s;
    let n = integration.steps();
    // Start in static equilibrium on the road under the wheels at t = 0 (on a flat road:
    // the zero state), so a road that does not start at zero height causes no transient.
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &road(0.0));
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction = Reduction::new(h, breakpoints.times.clone(), Limits::of(model));
    let mut status = Status::Ok;
    // Time-only inputs at the current step; the end of one step is the next one's start,
    // so steer, cos(steer) and the road are evaluated twice per step, not four times.
    let inputs_at = |t: f64, handwheel: f64| Inputs::new(handwheel / steer.ratio, road(t));
    let mut handwheel = steer.handwheel(0.0);
    let mut now = inputs_at(0.0, handwheel);
    'steps: for k in 0..=n {
        let t = k as f64 * h;
        let (k1, out) = model.derivative_at(&x, &now);
        let sample = sample_at(model, t, handwheel, &now, &x, &out);
        reduction.fold(&sample);
        recorder.record(&sample);
        if integration.stop_at_two_wheel_lift && reduction.two_wheel_lift(0) {
            status = Status::StoppedAtLiftOff { t_s: t };
            break;
        }
        if k == n {
            break;
        }
        // The next sample's time, computed as the loop computes it.
        let te = (k + 1) as f64 * h;
        let hw_end = steer.handwheel(te);
        let end = inputs_at(te, hw_end);
        // Sub-steps up to each breakpoint inside the step, sampled there.
        let (mut xa, mut fa, mut ta) = (x, k1, t);
        while let Some(tc) = breakpoints.first_inside(ta, te) {
            let hs = tc - ta;
            let tm = ta + 0.5 * hs;
            let mid = Inputs::new(steer.road_wheel(tm), road(tm));
            let hw_c = steer.handwheel(tc);
            let at_c = inputs_at(tc, hw_c);
            let xc = model.rk4_step_at(&xa, &fa, hs, &mid, &at_c);
            if let Some(s) = divergence(&xc, tc) {
                status = s;
                break 'steps;
            }
            let (fc, oc) = model.derivative_at(&xc, &at_c);
            reduction.fold(&sample_at(model, tc, hw_c, &at_c, &xc, &oc));
            (xa, fa, ta) = (xc, fc, tc);
        }
        let hs = if ta == t { h } else { te - ta };
        let tm = ta + 0.5 * hs;
        let mid = Inputs::new(steer.road_wheel(tm), road(tm));
        let next = model.rk4_step_at(&xa, &fa, hs, &mid, &end);
        if let Some(s) = divergence(&next, te) {
            status = s;
            break;
        }
        x = next;
        handwheel = hw_end;
        now = end;
    }
    Run::new(status, reduction.finish(&x), integration.duration_s)
}
