//! [`run_adams_steps`](super::adams4::run_adams_steps) for `W` runs in lanes: runs that
//! share the model, the steer and the step grid and differ in their road (the rough-road
//! cells of a study). The derivative evaluations, the RK4 (re)starts, the AB4 steps, the
//! deviation from the road response and the samples' reduction run on [`F64x<W>`]; each
//! lane keeps its own quarter-step grid (its road samples and its wheels' road
//! response), gathered into lanes once per step. Rare work is per lane: a refined peak
//! evaluates the model for that lane alone ([`LastThree::lane`]), and a lane that
//! stopped (lift-off, divergence) keeps computing with its figures taken at its stop,
//! so each lane folds the very samples its run alone would.

// Lane loops index several arrays by the lane number at once (see rk4_plain_lanes).
#![allow(clippy::needless_range_loop)]

use super::breakpoints::Breakpoints;
use super::deviation::{deviation_step_with, minus_response_rate, off_grid, quarter_grid, shift};
use super::integration::Integration;
use super::peaks::LastThree;
use super::rk4_plain_lanes::{DynRoad, LaneDerivative, diverged, fold_sample, lane_inputs};
use super::run::Status;
use super::summary::{Reduction, Run, Summary};
use crate::adams::History;
use crate::dynamics::{Inputs, Model, Outputs, State};
use crate::lanes::F64x;
use crate::manoeuvre::Steer;
use crate::road_response::{QuarterGrid, Response, StepGrid, grid_time};
use crate::validity::Limits;

/// The runs on `roads` (1 to `W` of them; lanes past the last hold a copy of it, whose
/// run is dropped), as [`run_adams_steps`](super::adams4::run_adams_steps) gives each alone (without a recorder), with
/// `derivative` the kernel's [`Model::derivative_l`].
#[inline(always)]
pub(super) fn run_adams_steps_lanes<const W: usize>(
    model: &Model,
    derivative: LaneDerivative<W>,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    let n_runs = roads.len().min(W);
    let road = |j: usize| &roads[j.min(n_runs - 1)];
    let (h, n, d) = (
        integration.dt_s,
        integration.steps(),
        0.25 * integration.dt_s,
    );
    let derivative = |x: &State<F64x<W>>, inputs: &Inputs<F64x<W>>| derivative(model, x, inputs);
    // Each lane's quarter-step grid and the step it is on.
    let stride = quarter_grid(model, road(0), integration).1;
    let mut grids: [QuarterGrid<'_, DynRoad<'_>>; W] =
        std::array::from_fn(|j| quarter_grid(model, road(j), integration).0);
    let mut g = [StepGrid::default(); W];
    let (mut zg, mut r) = next_step(&mut grids, &mut g);
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let mut x = State::gather(|j| crate::linear::static_equilibrium(&model.vehicle, &g[j].zg[0]));
    let mut y = shift(&x, &r[0], -1.0);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), d);
    let mut reduction: Reduction<F64x<W>> = Reduction::new(
        stride as f64 * d,
        breakpoints.times.clone(),
        Limits::of(model),
    );
    let mut ended: Vec<Option<(Status, Summary)>> = vec![None; n_runs];
    let mut running = n_runs;
    // As in the loop of one run: the AB4 history, the points on the present smooth
    // stretch, the last three peak samples.
    let mut history: History<F64x<W>> = History::new();
    let mut smooth = 0usize;
    let mut sampled: LastThree<F64x<W>> = LastThree::default();
    'steps: for k in 0..=n {
        if k > 0 {
            (zg, r) = next_step(&mut grids, &mut g);
        }
        let t_step = time(k, 0);
        for m in 0..4 {
            let t = time(k, m);
            let hw = steer.handwheel(t);
            let (f, out) = derivative(&x, &lane_inputs(hw / steer.ratio, zg[m]));
            let fy = minus_response_rate(&f, &r[m]);
            let lanes = (steer, roads, &grids[..]);
            if m % stride == 0 {
                let sample = ((&x, &y, &fy), (&out, &r[m]));
                fold(model, lanes, &mut sampled, &mut reduction, t, sample);
                if integration.stop_at_two_wheel_lift {
                    for j in 0..n_runs {
                        if ended[j].is_none() && reduction.two_wheel_lift(j) {
                            let summary = reduction.finish_lane(j, &x.lane(j));
                            ended[j] = Some((Status::StoppedAtLiftOff { t_s: t }, summary));
                            running -= 1;
                        }
                    }
                }
            }
            if running == 0 || k == n {
                break 'steps;
            }
            let te = time(k, m + 1);
            let end = lane_inputs(steer.road_wheel(te), zg[m + 1]);
            // Inputs and road response off the grid points (restarts only).
            let at = |tq: f64| off_grid_lanes(&grids, &g, steer, t_step, tq);
            // Sub-steps to the steer breakpoints inside the quarter step (shared by the
            // lanes), each sampled.
            let mut last: Option<(f64, State<F64x<W>>, State<F64x<W>>)> = None;
            let mut ta = t;
            while let Some(tc) = breakpoints.first_inside(ta, te) {
                let (ya, fa) = last.as_ref().map_or((&y, &fy), |(_, ya, fa)| (ya, fa));
                let ((mid, r_mid), (at_c, r_c)) = (at(ta + 0.5 * (tc - ta)), at(tc));
                let (mid, at_c) = ((&r_mid, &mid), (&r_c, &at_c));
                let yc = deviation_step_with(derivative, ya, fa, tc - ta, mid, at_c);
                let xc = shift(&yc, &r_c, 1.0);
                diverged(&mut ended, &mut running, &reduction, &xc, tc, &x);
                if running == 0 {
                    break 'steps;
                }
                let (fc, oc) = derivative(&xc, at_c.1);
                let fyc = minus_response_rate(&fc, &r_c);
                let sample = ((&xc, &yc, &fyc), (&oc, &r_c));
                fold(model, lanes, &mut sampled, &mut reduction, tc, sample);
                ta = tc;
                last = Some((tc, yc, fyc));
            }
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
            diverged(&mut ended, &mut running, &reduction, &x_next, te, &x);
            if running == 0 {
                break 'steps;
            }
            y = y_next;
            x = x_next;
        }
    }
    ended
        .into_iter()
        .enumerate()
        .map(|(j, end)| {
            let (status, summary) =
                end.unwrap_or_else(|| (Status::Ok, reduction.finish_lane(j, &x.lane(j))));
            Run::new(status, summary, integration.duration_s)
        })
        .collect()
}

// The helpers are functions, not closures, so that they compile into the kernel with
// its instruction set (see rk4_plain_lanes).

/// The road heights and the road response at the five points of a step, in lanes.
pub(super) type StepLanes<const W: usize> = ([[F64x<W>; 4]; 5], [Response<F64x<W>>; 5]);

/// Moves every lane's grid on to its next step, into `g`, and gathers that step's road
/// heights and road response into lanes.
#[inline(always)]
pub(super) fn next_step<const W: usize>(
    grids: &mut [QuarterGrid<'_, DynRoad<'_>>; W],
    g: &mut [StepGrid; W],
) -> StepLanes<W> {
    for j in 0..W {
        grids[j].next_step(&mut g[j]);
    }
    let mut zg = [[F64x::default(); 4]; 5];
    let mut r = [Response::default(); 5];
    for m in 0..5 {
        for j in 0..W {
            for i in 0..4 {
                zg[m][i].0[j] = g[j].zg[m][i];
            }
            r[m].set_lane(j, &g[j].r[m]);
        }
    }
    (zg, r)
}

/// Every lane's inputs and road response at `tq` \[s\], off the grid points of the
/// steps `g` that start at `t_step` \[s\] ([`off_grid`]; the RK4 restarts only).
#[inline(always)]
pub(super) fn off_grid_lanes<const W: usize>(
    grids: &[QuarterGrid<'_, DynRoad<'_>>; W],
    g: &[StepGrid; W],
    steer: &Steer,
    t_step: f64,
    tq: f64,
) -> (Inputs<F64x<W>>, Response<F64x<W>>) {
    let (mut zg, mut r, mut delta) = ([F64x::default(); 4], Response::default(), 0.0);
    for j in 0..W {
        let (inputs, rj) = off_grid(&grids[j], &g[j], steer, t_step, tq);
        for i in 0..4 {
            zg[i].0[j] = inputs.zg[i];
        }
        r.set_lane(j, &rj);
        delta = inputs.delta;
    }
    (lane_inputs(delta, zg), r)
}

/// A state in lanes, its deviation and the deviation's rate.
type Deviation<'a, const W: usize> = (&'a State<F64x<W>>, &'a State<F64x<W>>, &'a State<F64x<W>>);

/// Folds the sample at `t` \[s\] (state, deviation and rate; outputs and road response)
/// into `reduction` for every lane, as the newest of `sampled`, on which a lane's
/// parabola vertex is evaluated (with that lane's road and grid).
#[inline(always)]
fn fold<const W: usize>(
    model: &Model,
    (steer, roads, grids): (&Steer, &[DynRoad<'_>], &[QuarterGrid<'_, DynRoad<'_>>]),
    sampled: &mut LastThree<F64x<W>>,
    reduction: &mut Reduction<F64x<W>>,
    t: f64,
    ((x, y, f), (out, r)): (Deviation<'_, W>, (&Outputs<F64x<W>>, &Response<F64x<W>>)),
) {
    sampled.put(t, y, f, r);
    let road = |j: usize| &roads[j.min(roads.len() - 1)];
    let mut refine = |j: usize, tv: f64| {
        Some(
            sampled
                .lane(j)
                .sample_at(model, steer, road(j), &grids[j], tv),
        )
    };
    fold_sample(model, reduction, t, (x, out), &mut refine);
}
