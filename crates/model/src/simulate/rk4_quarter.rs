//! RK4 on the quarter-step grid, with dense peak samples and optionally on the deviation
//! from the wheels' road response (`scheme = "rk4"` with `peak_samples` > 1 or
//! `road_response`).

use super::breakpoints::{Breakpoints, to_breakpoints};
use super::deviation::{
    Knot, dense_at, deviation_step, minus_response_rate, off_grid, quarter_grid, shift,
};
use super::integration::Integration;
use super::run::{Recorder, Sample, Status, divergence, sample_at};
use super::summary::{Reduction, Run};
use crate::dynamics::{Inputs, Model, State};
use crate::manoeuvre::Steer;
use crate::road_response::{Response, StepGrid, grid_time};
use crate::validity::Limits;

/// RK4 on the quarter-step grid: optionally on the deviation `y = x - p(t)` from the
/// wheels' road response ([`crate::road_response`]), with 1, 2 or 4 peak samples per
/// step read off the dense output (`scheme = "rk4"` with `peak_samples` > 1 or
/// `road_response`; the rough-road default is
/// [`run_adams_steps`](super::adams4::run_adams_steps)). A step across a steer breakpoint
/// is split there (the road response between grid points from
/// [`QuarterGrid::response_between`](crate::road_response::QuarterGrid::response_between)),
/// the breakpoint is sampled, and the step's dense samples come from the sub-step they
/// fall in.
#[inline(always)]
pub(super) fn run_quarter_steps<R, O>(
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
    let (h, n, d) = (
        integration.dt_s,
        integration.steps(),
        0.25 * integration.dt_s,
    );
    let (mut grid, stride) = quarter_grid(model, road, integration);
    // This step's grid and the previous one's, swapped each step (no copies).
    let (mut g, mut g_prev) = (StepGrid::default(), StepGrid::default());
    grid.next_step(&mut g);
    // Time of point m of step k on the quarter grid.
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &g.zg[0]);
    let mut y = shift(&x, &g.r[0], -1.0);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction = Reduction::new(
        stride as f64 * d,
        breakpoints.times.clone(),
        Limits::of(model),
    );
    let mut status = Status::Ok;
    let mut handwheel = steer.handwheel(0.0);
    let mut now = Inputs::new(handwheel / steer.ratio, g.zg[0]);
    // The previous step's start (y, y'), for its inner samples (its grid is g_prev); and
    // when it was split, its breakpoints' knots and samples too.
    let mut previous: Option<(State, State)> = None;
    let (mut knots, mut breaks): (Vec<Knot>, Vec<Sample>) =
        (Vec::with_capacity(8), Vec::with_capacity(8));
    'steps: for k in 0..=n {
        let t = time(k, 0);
        let (f, out) = model.derivative_at(&x, &now);
        let ky = minus_response_rate(&f, &g.r[0]);
        if let Some((y0, k0)) = &previous {
            let gp = &g_prev;
            let mut pending = breaks.iter().peekable();
            for m in (stride..4).step_by(stride) {
                let tq = time(k - 1, m);
                while let Some(b) = pending.next_if(|b| b.t < tq) {
                    reduction.fold(b);
                }
                let hw = steer.handwheel(tq);
                let inputs = Inputs::new(hw / steer.ratio, gp.zg[m]);
                let yq = dense_at((time(k - 1, 0), y0, k0), (t, &y, &ky), &knots, h, m, tq);
                let xq = shift(&yq, &gp.r[m], 1.0);
                let (_, oq) = model.derivative_at(&xq, &inputs);
                reduction.fold(&sample_at(model, tq, hw, &inputs, &xq, &oq));
            }
            for b in pending {
                reduction.fold(b);
            }
        }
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
        let te = time(k, 4);
        let hw_end = steer.handwheel(te);
        let end = Inputs::new(hw_end / steer.ratio, g.zg[4]);
        knots.clear();
        breaks.clear();
        // Sub-steps up to each breakpoint inside the step, sampled there.
        // Inputs and road response off the grid points (at breakpoints only).
        let at = |tq: f64| off_grid(&grid, &g, steer, t, tq);
        let keep = |yc: &State, fc: &State, _: &Response, sample: Sample| {
            knots.push(Knot {
                t: sample.t,
                y: *yc,
                f: *fc,
            });
            breaks.push(sample);
        };
        let last = match to_breakpoints(model, steer, &at, &mut breakpoints, (t, &y, &ky), te, keep)
        {
            Ok(last) => last,
            Err(s) => {
                status = s;
                break 'steps;
            }
        };
        let y_next = if let Some((ta, ya, fa)) = last {
            let (mid, r_mid) = at(ta + 0.5 * (te - ta));
            deviation_step(model, &ya, &fa, te - ta, (&r_mid, &mid), (&g.r[4], &end))
        } else {
            let mid = Inputs::new(steer.road_wheel(time(k, 2)), g.zg[2]);
            deviation_step(model, &y, &ky, h, (&g.r[2], &mid), (&g.r[4], &end))
        };
        let x_next = shift(&y_next, &g.r[4], 1.0);
        if let Some(s) = divergence(&x_next, te) {
            status = s;
            break;
        }
        previous = Some((y, ky));
        std::mem::swap(&mut g, &mut g_prev);
        grid.next_step(&mut g);
        y = y_next;
        x = x_next;
        handwheel = hw_end;
        now = end;
    }
    Run::new(status, reduction.finish(&x), integration.duration_s)
}
