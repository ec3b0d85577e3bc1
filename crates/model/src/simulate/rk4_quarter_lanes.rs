//! [`run_quarter_steps`](super::rk4_quarter::run_quarter_steps) for `W` runs in lanes:
//! RK4 on the quarter-step grid (`scheme = "rk4"` on rough roads), its dense peak
//! samples, its breakpoint sub-steps and the wheels' road response on [`F64x<W>`] (as
//! in [`adams4_lanes`](super::adams4_lanes)). A lane that stopped
//! (lift-off, divergence) keeps computing with its figures taken at its stop, so each
//! lane folds the very samples its run alone would.

// Lane loops index several arrays by the lane number at once (see rk4_plain_lanes).
#![allow(clippy::needless_range_loop)]

use super::adams4_lanes::{DeviationSample, at_rest, to_breakpoints_lanes};
use super::breakpoints::Breakpoints;
use super::deviation::{
    Knot, dense_at, deviation_step_with, minus_response_rate, off_grid, quarter_grid, shift,
};
use super::integration::Integration;
use super::rk4_plain_lanes::{DynRoad, Ends, LaneDerivative, fold_sample, heights};
use super::summary::{Reduction, Run};
use crate::dynamics::{Inputs, Model, Outputs, State};
use crate::lanes::F64x;
use crate::manoeuvre::Steer;
use crate::road_response::{StepGrid, grid_time};
use crate::validity::Limits;

/// A breakpoint's sample in lanes, folded after the dense samples before it: time \[s\],
/// state, outputs.
type BreakSample<const W: usize> = (f64, State<F64x<W>>, Outputs<F64x<W>>);

/// The runs on `roads` (1 to `W` of them; lanes past the last hold a copy of it, whose
/// run is dropped), as [`run_quarter_steps`](super::rk4_quarter::run_quarter_steps)
/// gives each alone (without a recorder), with `derivative` the kernel's
/// [`Model::derivative_l`].
#[inline(always)]
pub(super) fn run_quarter_steps_lanes<const W: usize>(
    model: &Model,
    derivative: LaneDerivative<W>,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    let n_runs = roads.len().min(W);
    let (h, n, d) = (
        integration.dt_s,
        integration.steps(),
        0.25 * integration.dt_s,
    );
    let derivative = |x: &State<F64x<W>>, inputs: &Inputs<F64x<W>>| derivative(model, x, inputs);
    let no_refine = &mut |_: usize, _: f64| None;
    let lane_roads = |t: f64| heights::<W>(roads, t);
    let (mut grid, stride) = quarter_grid(model, &lane_roads, integration);
    // This step's grid and the previous one's, swapped each step (no copies).
    let (mut g, mut g_prev): (StepGrid<F64x<W>>, _) = (StepGrid::default(), StepGrid::default());
    grid.next_step(&mut g);
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let (mut x, mut y) = at_rest(model, &g);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction: Reduction<F64x<W>> = Reduction::new(
        stride as f64 * d,
        breakpoints.times.clone(),
        Limits::of(model),
    );
    let mut ends = Ends::new(n_runs);
    let mut now = Inputs::new(steer.handwheel(0.0) / steer.ratio, g.zg[0]);
    // As in the loop of one run: the previous step's start (y, y'), for its inner
    // samples; when it was split, its breakpoints' knots and samples too.
    let mut previous: Option<(State<F64x<W>>, State<F64x<W>>)> = None;
    let (mut knots, mut breaks): (Vec<Knot<F64x<W>>>, Vec<BreakSample<W>>) =
        (Vec::with_capacity(8), Vec::with_capacity(8));
    'steps: for k in 0..=n {
        let t = time(k, 0);
        let (f, out) = derivative(&x, &now);
        let ky = minus_response_rate(&f, &g.r[0]);
        if let Some((y0, k0)) = &previous {
            let mut pending = breaks.iter().peekable();
            for m in (stride..4).step_by(stride) {
                let tq = time(k - 1, m);
                while let Some((tb, xb, ob)) = pending.next_if(|b| b.0 < tq) {
                    fold_sample(model, &mut reduction, *tb, (xb, ob), no_refine);
                }
                let inputs = Inputs::new(steer.handwheel(tq) / steer.ratio, g_prev.zg[m]);
                let yq = dense_at((time(k - 1, 0), y0, k0), (t, &y, &ky), &knots, h, m, tq);
                let xq = shift(&yq, &g_prev.r[m], 1.0);
                let (_, oq) = derivative(&xq, &inputs);
                fold_sample(model, &mut reduction, tq, (&xq, &oq), no_refine);
            }
            for (tb, xb, ob) in pending {
                fold_sample(model, &mut reduction, *tb, (xb, ob), no_refine);
            }
        }
        fold_sample(model, &mut reduction, t, (&x, &out), no_refine);
        ends.lift_off(integration, &reduction, &x, t);
        if ends.all() || k == n {
            break;
        }
        let te = time(k, 4);
        let hw_end = steer.handwheel(te);
        let end = Inputs::new(hw_end / steer.ratio, g.zg[4]);
        knots.clear();
        breaks.clear();
        // Sub-steps up to each breakpoint inside the step (shared by the lanes), whose
        // samples are folded with the step's dense ones; inputs and road response off
        // the grid points.
        let at = |tq: f64| off_grid(&grid, &g, steer, t, tq);
        let keep =
            |_: &mut Reduction<F64x<W>>, tc, ((xc, yc, fc), (oc, _)): DeviationSample<'_, W>| {
                knots.push(Knot {
                    t: tc,
                    y: *yc,
                    f: *fc,
                });
                breaks.push((tc, *xc, *oc));
            };
        let Ok(last) = to_breakpoints_lanes(
            derivative,
            at,
            &mut breakpoints,
            ((t, &y, &ky), te),
            (&mut ends, &mut reduction, &x),
            keep,
        ) else {
            break 'steps;
        };
        let y_next = if let Some((ta, ya, fa)) = last {
            let (mid, r_mid) = at(ta + 0.5 * (te - ta));
            let (mid, end) = ((&r_mid, &mid), (&g.r[4], &end));
            deviation_step_with(derivative, &ya, &fa, te - ta, mid, end)
        } else {
            let mid = Inputs::new(steer.road_wheel(time(k, 2)), g.zg[2]);
            deviation_step_with(derivative, &y, &ky, h, (&g.r[2], &mid), (&g.r[4], &end))
        };
        let x_next = shift(&y_next, &g.r[4], 1.0);
        ends.diverged(&reduction, &x_next, te, &x);
        if ends.all() {
            break;
        }
        previous = Some((y, ky));
        std::mem::swap(&mut g, &mut g_prev);
        grid.next_step(&mut g);
        y = y_next;
        x = x_next;
        now = end;
    }
    ends.runs(&reduction, &x, integration)
}
