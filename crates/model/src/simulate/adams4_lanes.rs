//! [`run_adams_steps`](super::adams4::run_adams_steps) for `W` runs in lanes: runs that
//! share the model, the steer and the step grid and differ in their road (the rough-road
//! cells of a study). The derivative evaluations, the RK4 (re)starts, the AB4 steps, the
//! deviation from the road response, the wheels' road response itself and the samples'
//! reduction run on [`F64x<W>`]; the lanes' road heights are gathered from their roads
//! at each quarter-step point. Rare work is per lane: a refined peak
//! evaluates the model for that lane alone ([`LastThree::sample_at`]), and a lane that
//! stopped (lift-off, divergence) keeps computing with its figures taken at its stop,
//! so each lane folds the very samples its run alone would.

// Lane loops index several arrays by the lane number at once (see rk4_plain_lanes).
#![allow(clippy::needless_range_loop)]

use super::breakpoints::Breakpoints;
use super::deviation::{deviation_step_with, minus_response_rate, off_grid, quarter_grid, shift};
use super::integration::Integration;
use super::peaks::LastThree;
use super::rk4_plain_lanes::{DynRoad, Ends, LaneDerivative, fold_sample, heights};
use super::summary::{Reduction, Run};
use crate::adams::History;
use crate::dynamics::{Inputs, Model, Outputs, State};
use crate::lanes::F64x;
use crate::manoeuvre::Steer;
use crate::road_response::{Response, StepGrid, WheelFilter, grid_time};
use crate::validity::Limits;

/// The runs on `roads` (1 to `W` of them; lanes past the last hold a copy of it, whose
/// run is dropped), as [`run_adams_steps`](super::adams4::run_adams_steps) gives each
/// alone (without a recorder), with `derivative` the kernel's [`Model::derivative_l`].
#[inline(always)]
pub(super) fn run_adams_steps_lanes<const W: usize>(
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
    // The lanes' quarter-step grid and the step it is on.
    let lane_roads = |t: f64| heights::<W>(roads, t);
    let (mut grid, stride) = quarter_grid(model, &lane_roads, integration);
    let mut g: StepGrid<F64x<W>> = StepGrid::default();
    grid.next_step(&mut g);
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let (mut x, mut y) = at_rest(model, &g);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), d);
    let mut reduction: Reduction<F64x<W>> = Reduction::new(
        stride as f64 * d,
        breakpoints.times.clone(),
        Limits::of(model),
    );
    let mut ends = Ends::new(n_runs);
    // As in the loop of one run: the AB4 history, the points on the present smooth
    // stretch, the last three peak samples.
    let mut history: History<F64x<W>> = History::new();
    let mut smooth = 0usize;
    let mut sampled: LastThree<F64x<W>> = LastThree::default();
    'steps: for k in 0..=n {
        if k > 0 {
            grid.next_step(&mut g);
        }
        let (zg, r) = (&g.zg, &g.r);
        let t_step = time(k, 0);
        for m in 0..4 {
            let t = time(k, m);
            let hw = steer.handwheel(t);
            let (f, out) = derivative(&x, &Inputs::new(hw / steer.ratio, zg[m]));
            let fy = minus_response_rate(&f, &r[m]);
            let lanes = (steer, roads, grid.filter());
            if m % stride == 0 {
                let sample = ((&x, &y, &fy), (&out, &r[m]));
                fold(model, lanes, &mut sampled, &mut reduction, t, sample);
                ends.lift_off(integration, &reduction, &x, t);
            }
            if ends.all() || k == n {
                break 'steps;
            }
            let te = time(k, m + 1);
            let end = Inputs::new(steer.road_wheel(te), zg[m + 1]);
            // Inputs and road response off the grid points (restarts only).
            let at = |tq: f64| off_grid(&grid, &g, steer, t_step, tq);
            // Sub-steps to the steer breakpoints inside the quarter step (shared by the
            // lanes), each sampled.
            let Ok(last) = to_breakpoints_lanes(
                derivative,
                at,
                &mut breakpoints,
                ((t, &y, &fy), te),
                (&mut ends, &mut reduction, &x),
                |reduction, tc, sample| fold(model, lanes, &mut sampled, reduction, tc, sample),
            ) else {
                break 'steps;
            };
            let y_next = if let Some((ta, ya, fa)) = last {
                // The history restarts from the last breakpoint.
                let (mid, r_mid) = at(ta + 0.5 * (te - ta));
                smooth = 0;
                let (mid, end) = ((&r_mid, &mid), (&r[m + 1], &end));
                deviation_step_with(derivative, &ya, &fa, te - ta, mid, end)
            } else {
                history.push(&fy);
                if smooth < 3 {
                    let (mid, r_mid) = at(t + 0.5 * d);
                    smooth += 1;
                    let (mid, end) = ((&r_mid, &mid), (&r[m + 1], &end));
                    deviation_step_with(derivative, &y, &fy, d, mid, end)
                } else {
                    history.step(&y, d)
                }
            };
            let x_next = shift(&y_next, &r[m + 1], 1.0);
            ends.diverged(&reduction, &x_next, te, &x);
            if ends.all() {
                break 'steps;
            }
            y = y_next;
            x = x_next;
        }
    }
    ends.runs(&reduction, &x, integration)
}

// The helpers are functions, not closures, so that they compile into the kernel with
// its instruction set (see rk4_plain_lanes).

/// The lanes' state at rest on the road at t = 0 (each lane's static equilibrium on its
/// heights `g.zg[0]`, the first point of step `g`) and its deviation from the road
/// response there.
#[inline(always)]
pub(super) fn at_rest<const W: usize>(
    model: &Model,
    g: &StepGrid<F64x<W>>,
) -> (State<F64x<W>>, State<F64x<W>>) {
    let x = State::gather(|j| {
        crate::linear::static_equilibrium(&model.vehicle, &g.zg[0].map(|z| z.0[j]))
    });
    let y = shift(&x, &g.r[0], -1.0);
    (x, y)
}

/// A point of the deviation in lanes: time \[s\], deviation, its rate.
pub(super) type LaneKnot<const W: usize> = (f64, State<F64x<W>>, State<F64x<W>>);

/// Every lane has stopped.
pub(super) struct AllStopped;

/// A sample in lanes with its deviation: state, deviation and rate; outputs and road
/// response.
pub(super) type DeviationSample<'a, const W: usize> = (
    Deviation<'a, W>,
    (&'a Outputs<F64x<W>>, &'a Response<F64x<W>>),
);

/// RK4 sub-steps of the deviation in lanes from `(t, y, f)` (time \[s\], deviation,
/// its rate) to each steer breakpoint strictly inside `(t, te)`, with the inputs and
/// road response off the grid points from `at`, as
/// [`to_breakpoints`](super::breakpoints::to_breakpoints) for one run: each
/// breakpoint's sample goes to `at_breakpoint(reduction, tc, sample)`, and the lanes
/// whose state leaves the model stop in `ends` with their figures up to `x`. The last
/// breakpoint's knot (`None` when none lies inside), or [`AllStopped`].
#[inline(always)]
pub(super) fn to_breakpoints_lanes<const W: usize, D, A>(
    derivative: D,
    at: A,
    breakpoints: &mut Breakpoints,
    ((t, y, f), te): ((f64, &State<F64x<W>>, &State<F64x<W>>), f64),
    (ends, reduction, x): (&mut Ends, &mut Reduction<F64x<W>>, &State<F64x<W>>),
    mut at_breakpoint: impl FnMut(&mut Reduction<F64x<W>>, f64, DeviationSample<'_, W>),
) -> Result<Option<LaneKnot<W>>, AllStopped>
where
    D: Fn(&State<F64x<W>>, &Inputs<F64x<W>>) -> (State<F64x<W>>, Outputs<F64x<W>>) + Copy,
    A: Fn(f64) -> (Inputs<F64x<W>>, Response<F64x<W>>),
{
    let mut last: Option<LaneKnot<W>> = None;
    let mut ta = t;
    while let Some(tc) = breakpoints.first_inside(ta, te) {
        let (ya, fa) = last.as_ref().map_or((y, f), |(_, ya, fa)| (ya, fa));
        let ((mid, r_mid), (at_c, r_c)) = (at(ta + 0.5 * (tc - ta)), at(tc));
        let yc = deviation_step_with(derivative, ya, fa, tc - ta, (&r_mid, &mid), (&r_c, &at_c));
        let xc = shift(&yc, &r_c, 1.0);
        ends.diverged(reduction, &xc, tc, x);
        if ends.all() {
            return Err(AllStopped);
        }
        let (fc, oc) = derivative(&xc, &at_c);
        let fyc = minus_response_rate(&fc, &r_c);
        at_breakpoint(reduction, tc, ((&xc, &yc, &fyc), (&oc, &r_c)));
        ta = tc;
        last = Some((tc, yc, fyc));
    }
    Ok(last)
}

/// A state in lanes, its deviation and the deviation's rate.
type Deviation<'a, const W: usize> = (&'a State<F64x<W>>, &'a State<F64x<W>>, &'a State<F64x<W>>);

/// Folds the sample at `t` \[s\] (state, deviation and rate; outputs and road response)
/// into `reduction` for every lane, as the newest of `sampled`, on which a lane's
/// parabola vertex is evaluated (with that lane's road and grid).
#[inline(always)]
fn fold<const W: usize>(
    model: &Model,
    (steer, roads, filter): (&Steer, &[DynRoad<'_>], Option<&WheelFilter>),
    sampled: &mut LastThree<F64x<W>>,
    reduction: &mut Reduction<F64x<W>>,
    t: f64,
    ((x, y, f), (out, r)): DeviationSample<'_, W>,
) {
    sampled.put(t, y, f, r);
    let road = |j: usize| &roads[j.min(roads.len() - 1)];
    let mut refine =
        |j: usize, tv: f64| Some(sampled.sample_at(j, (model, steer), (road(j), filter), tv));
    fold_sample(model, reduction, t, (x, out), &mut refine);
}
