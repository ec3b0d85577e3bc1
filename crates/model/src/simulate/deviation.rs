//! The deviation `y = x - p(t)` of the state from the wheels' road response `p`
//! ([`crate::road_response`]): its rate and RK4 step, the cubic Hermite dense output,
//! and the quarter-step grid of the rough-road loops.

use super::integration::Integration;
use crate::dynamics::{Inputs, Model, Outputs, State};
use crate::lanes::Real;
use crate::manoeuvre::Steer;
use crate::road_response::{QuarterGrid, Response, StepGrid, WheelFilter};

/// `x` with the road response `r` added to (`sign` 1) or taken from (`sign` -1) its
/// unsprung components.
#[inline(always)]
pub(super) fn shift<T: Real>(x: &State<T>, r: &Response<T>, sign: f64) -> State<T> {
    let (mut s, sign) = (*x, T::splat(sign));
    for i in 0..4 {
        s.zu[i] = s.zu[i] + sign * r.p[i];
        s.zu_dot[i] = s.zu_dot[i] + sign * r.pv[i];
    }
    s
}

/// A state derivative minus the road response's derivative (at the same instant as `r`).
#[inline(always)]
pub(super) fn minus_response_rate<T: Real>(f: &State<T>, r: &Response<T>) -> State<T> {
    let mut s = *f;
    for i in 0..4 {
        s.zu[i] = s.zu[i] - r.pv[i];
        s.zu_dot[i] = s.zu_dot[i] - r.pa[i];
    }
    s
}

/// One RK4 step of the deviation `y`, whose rate `f` at the start is known, over `h`
/// [s], with the road response and inputs at the midpoint and at the end.
#[inline(always)]
pub(super) fn deviation_step(
    model: &Model,
    y: &State,
    f: &State,
    h: f64,
    mid: (&Response, &Inputs),
    end: (&Response, &Inputs),
) -> State {
    deviation_step_with(|x, i| model.derivative_at(x, i), y, f, h, mid, end)
}

/// [`deviation_step`] on any number type, with `derivative` the model's (in lanes, a
/// kernel's [`Model::derivative_l`]).
#[inline(always)]
pub(super) fn deviation_step_with<T, D>(
    derivative: D,
    y: &State<T>,
    f: &State<T>,
    h: f64,
    (r_mid, mid): (&Response<T>, &Inputs<T>),
    (r_end, end): (&Response<T>, &Inputs<T>),
) -> State<T>
where
    T: Real,
    D: Fn(&State<T>, &Inputs<T>) -> (State<T>, Outputs<T>),
{
    // y' of the deviation `y` where the road response is `r`.
    let rate = |y: &State<T>, r: &Response<T>, inputs: &Inputs<T>| {
        minus_response_rate(&derivative(&shift(y, r, 1.0), inputs).0, r)
    };
    let k2 = rate(&y.add_scaled(f, 0.5 * h), r_mid, mid);
    let k3 = rate(&y.add_scaled(&k2, 0.5 * h), r_mid, mid);
    let k4 = rate(&y.add_scaled(&k3, h), r_end, end);
    crate::dynamics::rk4_combine(y, h, [f, &k2, &k3, &k4])
}

/// The cubic Hermite dense output at fraction `s` of a step `h` from `(y0, f0)` to
/// `(y1, f1)`.
#[inline(always)]
pub(super) fn hermite<T: Real>(
    y0: &State<T>,
    f0: &State<T>,
    y1: &State<T>,
    f1: &State<T>,
    h: f64,
    s: f64,
) -> State<T> {
    let [h00, h10, h01, h11] = crate::math::hermite_basis(s);
    let [h00, h10, h01, h11] = [h00, h10 * h, h01, h11 * h].map(T::splat);
    let (a, b, c, d) = (y0.to_array(), f0.to_array(), y1.to_array(), f1.to_array());
    let mut r = [T::splat(0.0); crate::dynamics::N_STATES];
    for i in 0..r.len() {
        r[i] = h00 * a[i] + h10 * b[i] + h01 * c[i] + h11 * d[i];
    }
    State::from_array(&r)
}

/// A point of the dense output inside a step split at steer breakpoints: time \[s\],
/// the deviation `y` and its rate `y'`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Knot<T = f64> {
    pub(super) t: f64,
    pub(super) y: State<T>,
    pub(super) f: State<T>,
}

/// The dense output at point `m` (time `tq`) of the quarter grid of a step of `h` \[s\]
/// that starts at `t0` with `(y0, f0)` and ends at `t1` with `(y1, f1)`, split at the
/// breakpoint knots `knots` (in time order, inside the step): the step's Hermite cubic
/// at `s = m / 4` without knots, else the cubic of the sub-step that holds `tq`.
#[inline(always)]
pub(super) fn dense_at<T: Real>(
    (t0, y0, f0): (f64, &State<T>, &State<T>),
    (t1, y1, f1): (f64, &State<T>, &State<T>),
    knots: &[Knot<T>],
    h: f64,
    m: usize,
    tq: f64,
) -> State<T> {
    if knots.is_empty() {
        return hermite(y0, f0, y1, f1, h, m as f64 * 0.25);
    }
    // Points 0 (the start), 1..=len (the knots) and len + 1 (the end); the sub-step
    // [a, b] that holds tq is [point i, point i + 1].
    let point = |j: usize| match j {
        0 => (t0, y0, f0),
        j if j > knots.len() => (t1, y1, f1),
        j => (knots[j - 1].t, &knots[j - 1].y, &knots[j - 1].f),
    };
    let i = knots.partition_point(|kn| kn.t <= tq);
    let ((ta, ya, fa), (tb, yb, fb)) = (point(i), point(i + 1));
    hermite(ya, fa, yb, fb, tb - ta, (tq - ta) / (tb - ta))
}

/// The quarter-step grid of the runs on `road` (one run's heights, or `W` runs' in
/// lanes: their road samples and, with `road_response`, their wheels' road response)
/// and the stride of its peak samples (4 / `peak_samples`).
#[inline(always)]
pub(super) fn quarter_grid<'a, R, T>(
    model: &Model,
    road: &'a R,
    integration: &Integration,
) -> (QuarterGrid<'a, R, T>, usize)
where
    R: Fn(f64) -> [T; 4],
    T: Real,
{
    let (h, d) = (integration.dt_s, 0.25 * integration.dt_s);
    let filter = integration
        .road_response
        .then(|| WheelFilter::new(&model.vehicle, d));
    let stride = (4 / integration.peak_samples.clamp(1, 4)) as usize;
    let grid = QuarterGrid::new(road, h, integration.steps(), filter);
    (grid, stride)
}

/// The inputs and the road response at `tq` \[s\], off the grid points of step `g`
/// (starting at `t_step` \[s\]): for the sub-steps to steer breakpoints and the Adams
/// loop's RK4 restarts, a few per run.
#[inline(always)]
pub(super) fn off_grid<R, T>(
    grid: &QuarterGrid<'_, R, T>,
    g: &StepGrid<T>,
    steer: &Steer,
    t_step: f64,
    tq: f64,
) -> (Inputs<T>, Response<T>)
where
    R: Fn(f64) -> [T; 4],
    T: Real,
{
    let (zg, r) = grid.between(g, t_step, tq);
    (Inputs::new(steer.road_wheel(tq), zg), r)
}
