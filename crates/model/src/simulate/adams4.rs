//! The rough-road loop: Adams-Bashforth 4 ([`crate::adams`]) at a quarter step on the
//! deviation from the wheels' road response, every grid point a peak sample.

use super::breakpoints::{Breakpoints, to_breakpoints};
use super::deviation::{deviation_step, minus_response_rate, off_grid, quarter_grid, shift};
use super::integration::Integration;
use super::peaks::LastThree;
use super::run::{Recorder, Sample, Status, divergence, sample_at};
use super::summary::{Reduction, Run};
use crate::dynamics::{Inputs, Model, State};
use crate::manoeuvre::Steer;
use crate::road_response::{Response, StepGrid, grid_time};
use crate::validity::Limits;

/// Adams-Bashforth 4 ([`crate::adams`]) at `d = h/4` on the quarter-step grid,
/// optionally on the deviation from the wheels' road response: rough roads. Each grid
/// point is evaluated once, and that evaluation is both the peak sample and the
/// method's rate (1, 2 or 4 of every 4 points are folded into the peaks, by
/// `peak_samples`). The first three points, and the three after each steer breakpoint,
/// are advanced by RK4 over `d` (the history must be smooth); a quarter step that holds
/// a breakpoint is split there by RK4, and the breakpoint is sampled. A candidate peak
/// is evaluated at its parabola's vertex ([`LastThree::sample_at`]), about 75 extra
/// evaluations in a 10 s run on class C.
#[inline(always)]
pub(super) fn run_adams_steps<R, O>(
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
    let mut g = StepGrid::default();
    grid.next_step(&mut g);
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &g.zg[0]);
    let mut y = shift(&x, &g.r[0], -1.0);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), d);
    let mut reduction = Reduction::new(
        stride as f64 * d,
        breakpoints.times.clone(),
        Limits::of(model),
    );
    let mut status = Status::Ok;
    // The deviation's last rates, and how many of the previous points lie on the
    // present smooth stretch (since the start or the last breakpoint).
    let mut history = crate::adams::History::new();
    let mut smooth = 0usize;
    // The last three peak samples, for the peaks' refinement.
    let mut sampled = LastThree::default();
    'steps: for k in 0..=n {
        if k > 0 {
            grid.next_step(&mut g);
        }
        let t_step = time(k, 0);
        for m in 0..4 {
            let t = time(k, m);
            let hw = steer.handwheel(t);
            let inputs = Inputs::new(hw / steer.ratio, g.zg[m]);
            let (f, out) = model.derivative_at(&x, &inputs);
            let fy = minus_response_rate(&f, &g.r[m]);
            if m % stride == 0 {
                let sample = sample_at(model, t, hw, &inputs, &x, &out);
                sampled.put(t, &y, &fy, &g.r[m]);
                let mut refine =
                    |tv: f64| Some(sampled.sample_at(0, (model, steer), (road, grid.filter()), tv));
                reduction.fold_refined(&sample, &mut refine);
                if m == 0 {
                    recorder.record(&sample);
                }
                if integration.stop_at_two_wheel_lift && reduction.two_wheel_lift(0) {
                    status = Status::StoppedAtLiftOff { t_s: t };
                    break 'steps;
                }
            }
            if k == n {
                break 'steps;
            }
            let te = time(k, m + 1);
            // The end's inputs only for an RK4 (re)start: AB4 needs none.
            let end = || Inputs::new(steer.road_wheel(te), g.zg[m + 1]);
            // Inputs and road response off the grid points (restarts only).
            let at = |tq: f64| off_grid(&grid, &g, steer, t_step, tq);
            let fold_breakpoint = |yc: &State, fc: &State, rc: &Response, sample: Sample| {
                sampled.put(sample.t, yc, fc, rc);
                let mut refine =
                    |tv: f64| Some(sampled.sample_at(0, (model, steer), (road, grid.filter()), tv));
                reduction.fold_refined(&sample, &mut refine);
            };
            let last = match to_breakpoints(
                model,
                steer,
                &at,
                &mut breakpoints,
                (t, &y, &fy),
                te,
                fold_breakpoint,
            ) {
                Ok(last) => last,
                Err(s) => {
                    status = s;
                    break 'steps;
                }
            };
            let y_next = if let Some((ta, ya, fa)) = last {
                // A breakpoint (or several) inside the quarter step: the history
                // restarts from the last one.
                let (mid, r_mid) = at(ta + 0.5 * (te - ta));
                smooth = 0;
                deviation_step(
                    model,
                    &ya,
                    &fa,
                    te - ta,
                    (&r_mid, &mid),
                    (&g.r[m + 1], &end()),
                )
            } else {
                history.push(&fy);
                if smooth < 3 {
                    let (mid, r_mid) = at(t + 0.5 * d);
                    smooth += 1;
                    deviation_step(model, &y, &fy, d, (&r_mid, &mid), (&g.r[m + 1], &end()))
                } else {
                    history.step(&y, d)
                }
            };
            let x_next = shift(&y_next, &g.r[m + 1], 1.0);
            if let Some(s) = divergence(&x_next, te) {
                status = s;
                break 'steps;
            }
            y = y_next;
            x = x_next;
        }
    }
    Run::new(status, reduction.finish(&x), integration.duration_s)
}
