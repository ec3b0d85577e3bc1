//! [`run_plain_steps`](super::rk4_plain::run_plain_steps) for `W` runs in lanes: runs
//! that share the model, the steer and the step grid and differ in their road. The
//! derivative evaluations and RK4 stages run on [`F64x<W>`]; the samples, peaks,
//! stops and divergence checks are per lane, on that lane's scalar values, so each lane
//! folds the very samples its run alone would. A lane that stopped (lift-off,
//! divergence) keeps computing, masked: its figures are frozen at its stop. The batch
//! ends when every lane has stopped or the grid ends.

// Lane loops index several arrays by the lane number at once: an index reads clearer
// than zipped iterators, and it is what the vectoriser is given.
#![allow(clippy::needless_range_loop)]

use super::breakpoints::Breakpoints;
use super::integration::Integration;
use super::run::{Status, divergence, sample_at};
use super::summary::{Reduction, Run};
use crate::dynamics::{Inputs, Model, Outputs, State, rk4_combine};
use crate::lanes::F64x;
use crate::manoeuvre::Steer;
use crate::validity::Limits;

/// Lane `j` of a state in lanes.
#[inline(always)]
fn lane_state<const W: usize>(x: &State<F64x<W>>, j: usize) -> State {
    State::from_array(&x.to_array().map(|v| v.0[j]))
}

/// Lane `j` of outputs in lanes.
#[inline(always)]
fn lane_outputs<const W: usize>(o: &Outputs<F64x<W>>, j: usize) -> Outputs {
    Outputs {
        ay: o.ay.0[j],
        alpha_front: o.alpha_front.0[j],
        alpha_rear: o.alpha_rear.0[j],
        fz: o.fz.map(|v| v.0[j]),
        fy: o.fy.map(|v| v.0[j]),
        phi_ddot: o.phi_ddot.0[j],
    }
}

/// Lane `j` of inputs in lanes.
#[inline(always)]
fn lane_inputs<const W: usize>(i: &Inputs<F64x<W>>, j: usize) -> Inputs {
    Inputs {
        delta: i.delta,
        cos_delta: i.cos_delta,
        zg: i.zg.map(|v| v.0[j]),
    }
}

/// A road as the lane kernel takes it (one indirect call per lane and time: small
/// against the derivative, and it keeps the kernel compiled once, in this crate).
pub(super) type DynRoad<'a> = &'a dyn Fn(f64) -> [f64; 4];

/// The derivative in lanes, [`Model::derivative_l`] as compiled for one kernel.
pub(super) type LaneDerivative<const W: usize> =
    fn(&Model, &State<F64x<W>>, &Inputs<F64x<W>>) -> (State<F64x<W>>, Outputs<F64x<W>>);

/// [`Model::rk4_step_l`] with the kernel's derivative.
#[inline(always)]
fn rk4_step<const W: usize>(
    model: &Model,
    derivative: LaneDerivative<W>,
    (x, k1): (&State<F64x<W>>, &State<F64x<W>>),
    h: f64,
    mid: &Inputs<F64x<W>>,
    end: &Inputs<F64x<W>>,
) -> State<F64x<W>> {
    let (k2, _) = derivative(model, &x.add_scaled(k1, 0.5 * h), mid);
    let (k3, _) = derivative(model, &x.add_scaled(&k2, 0.5 * h), mid);
    let (k4, _) = derivative(model, &x.add_scaled(&k3, h), end);
    rk4_combine(x, h, [k1, &k2, &k3, &k4])
}

/// The runs on `roads` (1 to `W` of them; lanes past the last hold a copy of it, whose
/// run is dropped), as [`run_plain_steps`](super::rk4_plain::run_plain_steps) gives
/// each alone (without a recorder), with `derivative` the kernel's
/// [`Model::derivative_l`] (one compiled copy per kernel, called five times a step).
#[inline(always)]
pub(super) fn run_plain_steps_lanes<const W: usize>(
    model: &Model,
    derivative: LaneDerivative<W>,
    steer: &Steer,
    roads: &[DynRoad<'_>],
    integration: &Integration,
) -> Vec<Run> {
    let n_runs = roads.len().min(W);
    let road = |j: usize| &roads[j.min(n_runs - 1)];
    // The four heights of every lane at `t`, as lanes.
    let heights = |t: f64| -> [F64x<W>; 4] {
        let z: [[f64; 4]; W] = std::array::from_fn(|j| road(j)(t));
        std::array::from_fn(|i| F64x::from_fn(|j| z[j][i]))
    };
    let inputs = |delta: f64, t: f64| Inputs {
        delta,
        cos_delta: crate::math::cos(delta),
        zg: heights(t),
    };
    let h = integration.dt_s;
    let n = integration.steps();
    let x0: [State; W] =
        std::array::from_fn(|j| crate::linear::static_equilibrium(&model.vehicle, &road(j)(0.0)));
    let mut x = State::from_array(&std::array::from_fn(|i| {
        F64x::from_fn(|j| x0[j].to_array()[i])
    }));
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reductions: Vec<Reduction> = (0..n_runs)
        .map(|_| Reduction::new(h, breakpoints.times.clone(), Limits::of(model)))
        .collect();
    // A lane's end: its status and its last state, once it stopped.
    let mut ended: Vec<Option<(Status, State)>> = vec![None; n_runs];
    let mut running = n_runs;
    let mut handwheel = steer.handwheel(0.0);
    let mut now = inputs(handwheel / steer.ratio, 0.0);
    'steps: for k in 0..=n {
        let t = k as f64 * h;
        let (k1, out) = derivative(model, &x, &now);
        for j in 0..n_runs {
            if ended[j].is_some() {
                continue;
            }
            let (xj, nj) = (lane_state(&x, j), lane_inputs(&now, j));
            let sample = sample_at(model, t, handwheel, &nj, &xj, &lane_outputs(&out, j));
            reductions[j].fold(&sample);
            if integration.stop_at_two_wheel_lift && reductions[j].summary.two_wheel_lift {
                ended[j] = Some((Status::StoppedAtLiftOff { t_s: t }, xj));
                running -= 1;
            }
        }
        if running == 0 || k == n {
            break;
        }
        let te = (k + 1) as f64 * h;
        let hw_end = steer.handwheel(te);
        let end = inputs(hw_end / steer.ratio, te);
        // Sub-steps up to each breakpoint inside the step (shared by the lanes).
        let (mut xa, mut fa, mut ta) = (x, k1, t);
        while let Some(tc) = breakpoints.first_inside(ta, te) {
            let hs = tc - ta;
            let tm = ta + 0.5 * hs;
            let mid = inputs(steer.road_wheel(tm), tm);
            let hw_c = steer.handwheel(tc);
            let at_c = inputs(hw_c / steer.ratio, tc);
            let xc = rk4_step(model, derivative, (&xa, &fa), hs, &mid, &at_c);
            for j in 0..n_runs {
                if ended[j].is_some() {
                    continue;
                }
                if let Some(s) = divergence(&lane_state(&xc, j), tc) {
                    ended[j] = Some((s, lane_state(&x, j)));
                    running -= 1;
                }
            }
            if running == 0 {
                break 'steps;
            }
            let (fc, oc) = derivative(model, &xc, &at_c);
            for j in 0..n_runs {
                if ended[j].is_none() {
                    let (xj, aj) = (lane_state(&xc, j), lane_inputs(&at_c, j));
                    reductions[j].fold(&sample_at(
                        model,
                        tc,
                        hw_c,
                        &aj,
                        &xj,
                        &lane_outputs(&oc, j),
                    ));
                }
            }
            (xa, fa, ta) = (xc, fc, tc);
        }
        let hs = if ta == t { h } else { te - ta };
        let tm = ta + 0.5 * hs;
        let mid = inputs(steer.road_wheel(tm), tm);
        let next = rk4_step(model, derivative, (&xa, &fa), hs, &mid, &end);
        for j in 0..n_runs {
            if ended[j].is_some() {
                continue;
            }
            if let Some(s) = divergence(&lane_state(&next, j), te) {
                ended[j] = Some((s, lane_state(&x, j)));
                running -= 1;
            }
        }
        if running == 0 {
            break;
        }
        x = next;
        handwheel = hw_end;
        now = end;
    }
    reductions
        .into_iter()
        .zip(ended)
        .enumerate()
        .map(|(j, (reduction, end))| {
            let (status, last) = end.unwrap_or_else(|| (Status::Ok, lane_state(&x, j)));
            Run::new(status, reduction.finish(&last), integration.duration_s)
        })
        .collect()
}
