//! [`run_plain_steps`](super::rk4_plain::run_plain_steps) for `W` runs in lanes: runs
//! that share the model, the steer and the step grid and differ in their road. The
//! derivative evaluations, the RK4 stages and the samples' reduction run on
//! [`F64x<W>`] (the reduction's rare events, lane by lane: see
//! [`Reduction`](super::summary::Reduction)); the stops and divergence checks are per
//! lane, on that lane's scalar values, so each lane folds the very samples its run
//! alone would. A lane that stopped (lift-off, divergence) keeps computing: its figures
//! are taken at its stop. The batch ends when every lane has stopped or the grid ends.

// Lane loops index several arrays by the lane number at once: an index reads clearer
// than zipped iterators, and it is what the vectoriser is given.
#![allow(clippy::needless_range_loop)]

use super::breakpoints::Breakpoints;
use super::integration::Integration;
use super::run::{MAX_ROLL_RAD, Sample, Status, divergence};
use super::summary::{Reduction, Run, Summary};
use crate::dynamics::{Inputs, Model, Outputs, State, rk4_combine};
use crate::lanes::{F64x, Real};
use crate::manoeuvre::Steer;
use crate::validity::Limits;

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
    let h = integration.dt_s;
    let n = integration.steps();
    let mut x = State::gather(|j| {
        crate::linear::static_equilibrium(&model.vehicle, &roads[j.min(n_runs - 1)](0.0))
    });
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction: Reduction<F64x<W>> =
        Reduction::new(h, breakpoints.times.clone(), Limits::of(model));
    let mut ends = Ends::new(n_runs);
    let mut now = Inputs::new(steer.handwheel(0.0) / steer.ratio, heights(roads, 0.0));
    'steps: for k in 0..=n {
        let t = k as f64 * h;
        let (k1, out) = derivative(model, &x, &now);
        fold_sample(model, &mut reduction, t, (&x, &out), &mut |_, _| None);
        ends.lift_off(integration, &reduction, &x, t);
        if ends.all() || k == n {
            break;
        }
        let te = (k + 1) as f64 * h;
        let hw_end = steer.handwheel(te);
        let end = Inputs::new(hw_end / steer.ratio, heights(roads, te));
        // Sub-steps up to each breakpoint inside the step (shared by the lanes).
        let (mut xa, mut fa, mut ta) = (x, k1, t);
        while let Some(tc) = breakpoints.first_inside(ta, te) {
            let hs = tc - ta;
            let tm = ta + 0.5 * hs;
            let mid = Inputs::new(steer.road_wheel(tm), heights(roads, tm));
            let hw_c = steer.handwheel(tc);
            let at_c = Inputs::new(hw_c / steer.ratio, heights(roads, tc));
            let xc = rk4_step(model, derivative, (&xa, &fa), hs, &mid, &at_c);
            ends.diverged(&reduction, &xc, tc, &x);
            if ends.all() {
                break 'steps;
            }
            let (fc, oc) = derivative(model, &xc, &at_c);
            fold_sample(model, &mut reduction, tc, (&xc, &oc), &mut |_, _| None);
            (xa, fa, ta) = (xc, fc, tc);
        }
        let hs = if ta == t { h } else { te - ta };
        let tm = ta + 0.5 * hs;
        let mid = Inputs::new(steer.road_wheel(tm), heights(roads, tm));
        let next = rk4_step(model, derivative, (&xa, &fa), hs, &mid, &end);
        ends.diverged(&reduction, &next, te, &x);
        if ends.all() {
            break;
        }
        x = next;
        now = end;
    }
    ends.runs(&reduction, &x, integration)
}

// The kernels' helpers are functions, not closures: a closure the compiler does not
// inline is compiled apart from the kernel, without its instruction set (measured: the
// samples' reduction ran on SSE2 in the AVX-512 kernel).

/// The four road heights \[m\] of every lane at `t` \[s\] (lanes past the last road
/// repeat it).
#[inline(always)]
pub(super) fn heights<const W: usize>(roads: &[DynRoad<'_>], t: f64) -> [F64x<W>; 4] {
    let mut zg = [F64x::default(); 4];
    for j in 0..W {
        let z = roads[j.min(roads.len() - 1)](t);
        for i in 0..4 {
            zg[i].0[j] = z[i];
        }
    }
    zg
}

/// Folds the sample at `t` \[s\] of state `x` with outputs `out` into `reduction` for
/// every lane, `refine` evaluating a lane's parabola vertex.
#[inline(always)]
pub(super) fn fold_sample<const W: usize>(
    model: &Model,
    reduction: &mut Reduction<F64x<W>>,
    t: f64,
    (x, out): (&State<F64x<W>>, &Outputs<F64x<W>>),
    refine: &mut impl FnMut(usize, f64) -> Option<Sample>,
) {
    let rcf = model.rcf_l(x, out);
    reduction.fold_l(t, (x, out, &rcf), refine);
}

/// How the lanes of a batch ended: each lane's status and figures once it stopped, and
/// how many still run.
pub(super) struct Ends {
    ended: Vec<Option<(Status, Summary)>>,
    running: usize,
}

impl Ends {
    /// `n_runs` running lanes.
    pub(super) fn new(n_runs: usize) -> Self {
        Self {
            ended: vec![None; n_runs],
            running: n_runs,
        }
    }

    /// True once every lane has stopped.
    #[inline(always)]
    pub(super) fn all(&self) -> bool {
        self.running == 0
    }

    /// Stops, at `t` \[s\] in state `x`, the running lanes whose two wheels of one side
    /// have lifted (where `integration` stops there).
    #[inline(always)]
    pub(super) fn lift_off<const W: usize>(
        &mut self,
        integration: &Integration,
        reduction: &Reduction<F64x<W>>,
        x: &State<F64x<W>>,
        t: f64,
    ) {
        if !integration.stop_at_two_wheel_lift {
            return;
        }
        for (j, end) in self.ended.iter_mut().enumerate() {
            if end.is_none() && reduction.two_wheel_lift(j) {
                *end = Some((
                    Status::StoppedAtLiftOff { t_s: t },
                    reduction.finish_lane(j, &x.lane(j)),
                ));
                self.running -= 1;
            }
        }
    }

    /// Stops the running lanes whose state `next` after a step to `t` \[s\] left the
    /// model, with their figures up to the step's start `x` (as their runs alone end).
    #[inline(always)]
    pub(super) fn diverged<const W: usize>(
        &mut self,
        reduction: &Reduction<F64x<W>>,
        next: &State<F64x<W>>,
        t: f64,
        x: &State<F64x<W>>,
    ) {
        // Nearly always every lane stays within: one test, and each lane's own only if not.
        let within = next.within_l(MAX_ROLL_RAD);
        if F64x::all(within) {
            return;
        }
        for (j, end) in self.ended.iter_mut().enumerate() {
            if end.is_none()
                && !F64x::<W>::mask_lane(within, j)
                && let Some(s) = divergence(&next.lane(j), t)
            {
                *end = Some((s, reduction.finish_lane(j, &x.lane(j))));
                self.running -= 1;
            }
        }
    }

    /// The runs: each stopped lane as it stopped, the others as they end in state `x`.
    pub(super) fn runs<const W: usize>(
        self,
        reduction: &Reduction<F64x<W>>,
        x: &State<F64x<W>>,
        integration: &Integration,
    ) -> Vec<Run> {
        self.ended
            .into_iter()
            .enumerate()
            .map(|(j, end)| {
                let (status, summary) =
                    end.unwrap_or_else(|| (Status::Ok, reduction.finish_lane(j, &x.lane(j))));
                Run::new(status, summary, integration.duration_s)
            })
            .collect()
    }
}
