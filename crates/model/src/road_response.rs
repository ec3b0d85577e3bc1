//! The wheels' road response, so that rough roads can be integrated at a long step.
//!
//! # Why
//!
//! The tyre spring of (12) passes the road straight into the unsprung equations. An ISO
//! road (even enveloped) has content up to ~75 Hz at 54 km/h; an integrator at a long
//! step sees that forcing only at its stages (RK4 at 10 ms: every 5 ms), and the
//! wheel-hop response (hence every tyre load, lateral force and RCF) comes out 0.1-1 %
//! off a run at 1 ms, however finely the result is sampled.
//!
//! # Change of variables
//!
//! Let `p(t)` be the response of each unsprung mass to its road with the body held at
//! rest (2 states per corner, linear):
//!
//! `mu_i p_i'' = kt_i (zg_i - p_i) - ks_i p_i - cs_i p_i'`,
//! `p_i(0) = kt_i zg_i(0) / (kt_i + ks_i)`, `p_i'(0) = 0`.
//!
//! The integrator advances `y = x - p(t)` (only the `zu`, `zu'` components of `p` are
//! non-zero) with `y' = f(y + p(t), t) - p'(t)`: the same solution, since `p` is added
//! back exactly. In `y`'s unsprung rows the road terms cancel,
//!
//! `mu_i y_i'' = -kt_i y_i - ks_i (y_i - zs_i) - cs_i (y_i' - zs_i')`,
//!
//! so `y` is driven by the body only and is smooth; the road's fast content sits in
//! `p`, which is computed exactly.
//!
//! # Discretisation
//!
//! The road is sampled on the quarter-step grid `t_j = j h/4` (the Adams scheme's
//! points, and the RK4 stages and dense peak samples, are all on it). Between samples
//! the road is the cubic through the four nearest samples, `u_{j-1} .. u_{j+2}`, and
//! `p` is propagated exactly for that input: `P_{j+1} = Phi P_j + G [u_{j-1}, u_j,
//! u_{j+1}, u_{j+2}]` with `Phi = e^{A d}` and `G` read from the exponential of the
//! system augmented by the input's Taylor coefficients (Van Loan's block method), `d =
//! h/4`. Before the first and after the last sample the road is extrapolated
//! quadratically. The road is thus seen through a cubic interpolant of samples every
//! `d` (3.125 ms at the longest default rough-road step, 12.5 ms): error
//! `~ (w d)^4 / 384` of a component at `w`, 1.3e-4 at 24 Hz.

use nalgebra::{Matrix2, SMatrix, Vector2};

use crate::lanes::Real;
use crate::vehicle::Vehicle;

/// Exact one-sample propagator of the four corners' road-response filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WheelFilter {
    /// `e^{A_i d}`, row-major `[p, p']`: `phi[e][i]` is element `e` of corner `i`'s
    /// (corners innermost, so that the four corners are one vector).
    phi: [[f64; 4]; 4],
    /// Input gains: `gain[r][c][i]`, row `r` (0: `p`, 1: `p'`) and input `c`
    /// (`u_{j-1} .. u_{j+2}`) of corner `i`.
    gain: [[[f64; 4]; 4]; 2],
    /// `kt / mu` [1/s^2], `ks / mu` [1/s^2] and `cs / mu` [1/s] per corner, for `p''`.
    kt_mu: [f64; 4],
    ks_mu: [f64; 4],
    cs_mu: [f64; 4],
    /// Static share `kt / (kt + ks)` of a road height carried by the wheel's deflection.
    p0_gain: [f64; 4],
}

impl WheelFilter {
    /// The propagator for sample spacing `d` \[s\].
    pub(crate) fn new(v: &Vehicle, d: f64) -> Self {
        let (mu, kt, ks, cs) = (
            v.unsprung_mass_kg.0,
            v.tyre_vertical_stiffness_n_per_m.0,
            v.suspension_stiffness_n_per_m.0,
            v.suspension_damping_ns_per_m.0,
        );
        let mut phi = [[0.0; 4]; 4];
        let mut gain = [[[0.0; 4]; 4]; 2];
        // Taylor coefficients (u, d u', d^2 u'', d^3 u''') at the interval start of the
        // cubic through u_{-1}, u_0, u_1, u_2 at -d, 0, d, 2d.
        let taylor = SMatrix::<f64, 4, 4>::from_row_slice(&[
            0.0,
            1.0,
            0.0,
            0.0, //
            -1.0 / 3.0,
            -0.5,
            1.0,
            -1.0 / 6.0, //
            1.0,
            -2.0,
            1.0,
            0.0, //
            -1.0,
            3.0,
            -3.0,
            1.0,
        ]);
        for i in 0..4 {
            let a = Matrix2::new(0.0, 1.0, -(kt[i] + ks[i]) / mu[i], -cs[i] / mu[i]);
            let b = Vector2::new(0.0, kt[i] / mu[i]);
            // Augmented state [p, p', q0..q3] with q0 = u(s), q_k' = q_{k+1}: exp(M d)
            // maps (p, p', u, u', u'', u''') at s = 0 to the state at s = d.
            let mut m = SMatrix::<f64, 6, 6>::zeros();
            m.fixed_view_mut::<2, 2>(0, 0).copy_from(&a);
            m.fixed_view_mut::<2, 1>(0, 2).copy_from(&b);
            for k in 0..3 {
                m[(2 + k, 3 + k)] = 1.0;
            }
            let e = (m * d).exp();
            // Columns for (u, u', u'', u''') scaled to (u, d u', d^2 u'', d^3 u''').
            let mut by_taylor = SMatrix::<f64, 2, 4>::zeros();
            for k in 0..4 {
                let scale = d.powi(-(k as i32));
                for r in 0..2 {
                    by_taylor[(r, k)] = e[(r, 2 + k)] * scale;
                }
            }
            let g = by_taylor * taylor;
            for (el, (r, c)) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().enumerate() {
                phi[el][i] = e[(r, c)];
            }
            for r in 0..2 {
                for c in 0..4 {
                    gain[r][c][i] = g[(r, c)];
                }
            }
        }
        Self {
            phi,
            gain,
            kt_mu: std::array::from_fn(|i| kt[i] / mu[i]),
            ks_mu: std::array::from_fn(|i| ks[i] / mu[i]),
            cs_mu: std::array::from_fn(|i| cs[i] / mu[i]),
            p0_gain: std::array::from_fn(|i| kt[i] / (kt[i] + ks[i])),
        }
    }

    /// The filters' state at rest on road heights `zg` \[m\]: `([p; 4], [p'; 4])`.
    #[inline(always)]
    pub(crate) fn at_rest<T: Real>(&self, zg: &[T; 4]) -> ([T; 4], [T; 4]) {
        let p0 = self.p0_gain.map(T::splat);
        (std::array::from_fn(|i| p0[i] * zg[i]), [T::splat(0.0); 4])
    }

    /// One sample on: `(p, p')` at `t_j` to `t_{j+1}` given the road samples
    /// `u = [u_{j-1}, u_j, u_{j+1}, u_{j+2}]` (each the four wheels).
    #[inline(always)]
    pub(crate) fn advance<T: Real>(&self, p: &mut [T; 4], pv: &mut [T; 4], u: &[[T; 4]; 4]) {
        // Indexed as the one-run loop wants it (the corners, innermost, are one vector
        // there); `T::splat` is the identity on f64.
        let (f, g, s) = (&self.phi, &self.gain, T::splat);
        for i in 0..4 {
            let (z, w) = (p[i], pv[i]);
            let gz = s(g[0][0][i]) * u[0][i]
                + s(g[0][1][i]) * u[1][i]
                + s(g[0][2][i]) * u[2][i]
                + s(g[0][3][i]) * u[3][i];
            let gw = s(g[1][0][i]) * u[0][i]
                + s(g[1][1][i]) * u[1][i]
                + s(g[1][2][i]) * u[2][i]
                + s(g[1][3][i]) * u[3][i];
            p[i] = s(f[0][i]) * z + s(f[1][i]) * w + gz;
            pv[i] = s(f[2][i]) * z + s(f[3][i]) * w + gw;
        }
    }

    /// `p''` [m/s^2] from the filter equation at road heights `zg`.
    #[inline(always)]
    pub(crate) fn acceleration<T: Real>(&self, p: &[T; 4], pv: &[T; 4], zg: &[T; 4]) -> [T; 4] {
        let mut a = [T::splat(0.0); 4];
        for i in 0..4 {
            let (kt, ks, cs) = (
                T::splat(self.kt_mu[i]),
                T::splat(self.ks_mu[i]),
                T::splat(self.cs_mu[i]),
            );
            a[i] = kt * (zg[i] - p[i]) - ks * p[i] - cs * pv[i];
        }
        a
    }

    /// The road response at fraction `s` of the interval of `d` \[s\] from `a` to
    /// `b` (two samples of the response, on or off the grid), on road heights `zg` \[m\]
    /// there: `p`, `p'` from the cubic Hermite through the two, `p''` from the filter
    /// equation (so that the road terms still cancel in the deviation's equations).
    /// Used only off the grid points, a few times per run; its error is of the order of
    /// the road's own cubic interpolation.
    #[inline(always)]
    pub(crate) fn between<T: Real>(
        &self,
        (a, b): (&Response<T>, &Response<T>),
        d: f64,
        s: f64,
        zg: &[T; 4],
    ) -> Response<T> {
        let [h00, h10, h01, h11] = crate::math::hermite_basis(s);
        let s2 = s * s;
        // d/ds of the basis, divided by d for d/dt.
        let (d00, d10, d01, d11) = (
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            6.0 * s - 6.0 * s2,
            3.0 * s2 - 2.0 * s,
        );
        let [h00, h10, h01, h11, d00, d10, d01, d11, d] =
            [h00, h10, h01, h11, d00, d10, d01, d11, d].map(T::splat);
        let mut r = Response::zero();
        for i in 0..4 {
            r.p[i] = h00 * a.p[i] + h10 * d * a.pv[i] + h01 * b.p[i] + h11 * d * b.pv[i];
            r.pv[i] = (d00 * a.p[i] + d01 * b.p[i]) / d + d10 * a.pv[i] + d11 * b.pv[i];
        }
        r.pa = self.acceleration(&r.p, &r.pv, zg);
        r
    }
}

/// Time \[s\] of quarter-grid point `j` for step `h` \[s\]: the step points `k h` (as the
/// plain loop has them), the points between `k h + m h/4`. The road, the steer and the
/// samples all use this one definition.
#[inline(always)]
pub(crate) fn grid_time(h: f64, j: usize) -> f64 {
    let (k, m) = (j / 4, j % 4);
    if m == 0 {
        k as f64 * h
    } else {
        k as f64 * h + m as f64 * (0.25 * h)
    }
}

/// The wheels' road response at one instant (zero without the road response); `T` is
/// `f64`, or `W` runs in lanes ([`crate::lanes`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Response<T = f64> {
    /// p \[m\].
    pub p: [T; 4],
    /// p' [m/s].
    pub pv: [T; 4],
    /// p'' [m/s^2].
    pub pa: [T; 4],
}

impl<T: Real> Response<T> {
    /// No response (roads without the road response).
    #[inline(always)]
    pub(crate) fn zero() -> Self {
        let zero = [T::splat(0.0); 4];
        Self {
            p: zero,
            pv: zero,
            pa: zero,
        }
    }

    /// Lane `j`'s response.
    #[inline(always)]
    pub(crate) fn lane(&self, j: usize) -> Response {
        let lane = |a: &[T; 4]| a.map(|v| v.lane(j));
        Response {
            p: lane(&self.p),
            pv: lane(&self.pv),
            pa: lane(&self.pa),
        }
    }
}

/// Road heights and the wheels' road response at the five quarter-step points
/// `t_k + m h/4`, `m = 0..=4`, of one step; `T` as in [`Response`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepGrid<T = f64> {
    /// Road heights zg \[m\].
    pub zg: [[T; 4]; 5],
    /// Road response.
    pub r: [Response<T>; 5],
}

impl<T: Real> Default for StepGrid<T> {
    fn default() -> Self {
        Self {
            zg: [[T::splat(0.0); 4]; 5],
            r: [Response::zero(); 5],
        }
    }
}

/// Walks the quarter-step grid one step at a time: samples the road one sample ahead
/// (the cubic needs `u_{j+2}`) and propagates the road response. `road(t)` gives the
/// four heights \[m\] at `t` \[s\] of one run (`T = f64`) or of `W` runs in lanes
/// ([`crate::lanes`]), whose responses then advance together.
pub(crate) struct QuarterGrid<'a, R, T = f64> {
    road: &'a R,
    /// Step \[s\].
    h: f64,
    /// Index of the current step's first sample.
    j: usize,
    /// Last sample index the road may be asked for (later ones are extrapolated).
    j_last: usize,
    /// Road samples `u_{j-1}, u_j, u_{j+1}` at the current step's start.
    u: [[T; 4]; 3],
    filter: Option<WheelFilter>,
    p: [T; 4],
    pv: [T; 4],
}

/// The quadratic extrapolation `3 c - 3 b + a` of the road samples `a, b, c` one
/// sample on (before the first sample, from the next three reversed).
#[inline(always)]
fn extrapolate<T: Real>(a: &[T; 4], b: &[T; 4], c: &[T; 4]) -> [T; 4] {
    let three = T::splat(3.0);
    std::array::from_fn(|i| three * c[i] - three * b[i] + a[i])
}

impl<'a, R: Fn(f64) -> [T; 4], T: Real> QuarterGrid<'a, R, T> {
    /// Starts at t = 0 for `steps` steps of `h` \[s\]; with `filter`, the road response
    /// starts at rest on the road at t = 0.
    pub(crate) fn new(road: &'a R, h: f64, steps: usize, filter: Option<WheelFilter>) -> Self {
        let (u0, u1, u2) = (road(0.0), road(grid_time(h, 1)), road(grid_time(h, 2)));
        // Quadratic extrapolation to t = -d.
        let um = extrapolate(&u2, &u1, &u0);
        let zero = [T::splat(0.0); 4];
        let (p, pv) = filter.map_or((zero, zero), |f| f.at_rest(&u0));
        Self {
            road,
            h,
            j: 0,
            j_last: 4 * steps,
            u: [um, u0, u1],
            filter,
            p,
            pv,
        }
    }

    /// Road sample `j` (extrapolated quadratically past the last step).
    #[inline(always)]
    fn sample(&self, j: usize, prev: &[[T; 4]; 3]) -> [T; 4] {
        if j <= self.j_last {
            (self.road)(grid_time(self.h, j))
        } else {
            extrapolate(&prev[0], &prev[1], &prev[2])
        }
    }

    /// Writes the grid of the step starting at the current sample into `g` and moves on
    /// to the next step.
    #[inline(always)]
    pub(crate) fn next_step(&mut self, g: &mut StepGrid<T>) {
        // window[m] = u_{j+m-1}, m = 0..=6.
        let mut window = [[T::splat(0.0); 4]; 7];
        window[..3].copy_from_slice(&self.u);
        for m in 3..7 {
            let prev = [window[m - 3], window[m - 2], window[m - 1]];
            window[m] = self.sample(self.j + m - 1, &prev);
        }
        for m in 0..5 {
            g.zg[m] = window[m + 1];
            g.r[m].p = self.p;
            g.r[m].pv = self.pv;
            if let Some(f) = &self.filter {
                g.r[m].pa = f.acceleration(&self.p, &self.pv, &g.zg[m]);
                if m < 4 {
                    let u = [window[m], window[m + 1], window[m + 2], window[m + 3]];
                    f.advance(&mut self.p, &mut self.pv, &u);
                }
            }
        }
        // The last point's state was not advanced past: p, pv now hold t_{j+4}.
        self.j += 4;
        self.u = [window[4], window[5], window[6]];
    }

    /// The road heights \[m\] and the road response at `tq` \[s\], off the grid points of
    /// step `g`, which starts at `t_step` \[s\] ([`QuarterGrid::response_between`]).
    #[inline(always)]
    pub(crate) fn between(&self, g: &StepGrid<T>, t_step: f64, tq: f64) -> ([T; 4], Response<T>) {
        let zg = (self.road)(tq);
        let r = self.response_between(g, (tq - t_step) / (0.25 * self.h), &zg);
        (zg, r)
    }
}

impl<R, T: Real> QuarterGrid<'_, R, T> {
    /// The wheels' road-response filter (`None` without the road response).
    pub(crate) fn filter(&self) -> Option<&WheelFilter> {
        self.filter.as_ref()
    }

    /// The road response `u` quarter-step points [-] (0 <= u <= 4) into step `g`, off
    /// the grid points, on road heights `zg` \[m\] there: [`WheelFilter::between`] the
    /// neighbouring points (zero without the road response).
    #[inline(always)]
    pub(crate) fn response_between(&self, g: &StepGrid<T>, u: f64, zg: &[T; 4]) -> Response<T> {
        let m = (u.floor() as usize).min(3);
        self.filter.as_ref().map_or(Response::zero(), |f| {
            f.between((&g.r[m], &g.r[m + 1]), 0.25 * self.h, u - m as f64, zg)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact propagator against a fine RK4 of the filter equation on a smooth road
    /// (a cubic input is reproduced exactly, so a smooth road is followed to the cubic's
    /// interpolation error).
    #[test]
    fn propagator_matches_a_fine_integration() {
        let v = Vehicle::default();
        let h = 0.01;
        let road = |t: f64| -> [f64; 4] {
            std::array::from_fn(|i| 0.01 * (9.0 * t + i as f64).sin() + 0.002 * (60.0 * t).sin())
        };
        let steps = 200;
        let mut grid = QuarterGrid::new(&road, h, steps, Some(WheelFilter::new(&v, h / 4.0)));
        let mut coarse = Vec::new();
        // Off the grid, half a quarter step into each step (where a breakpoint can be).
        let mut between = Vec::new();
        let mut g = StepGrid::default();
        for k in 0..steps {
            grid.next_step(&mut g);
            coarse.push((g.r[0].p, g.r[0].pv));
            let t = k as f64 * h + h / 8.0;
            between.push(grid.response_between(&g, 0.5, &road(t)));
        }
        // Reference: RK4 at 1e-5 s on the same equation.
        let (mu, kt, ks, cs) = (
            v.unsprung_mass_kg.0,
            v.tyre_vertical_stiffness_n_per_m.0,
            v.suspension_stiffness_n_per_m.0,
            v.suspension_damping_ns_per_m.0,
        );
        let f = |t: f64, z: [f64; 4], w: [f64; 4]| -> ([f64; 4], [f64; 4]) {
            let g = road(t);
            (
                w,
                std::array::from_fn(|i| {
                    (kt[i] * (g[i] - z[i]) - ks[i] * z[i] - cs[i] * w[i]) / mu[i]
                }),
            )
        };
        let dt = 1e-5;
        let per = (h / dt).round() as usize;
        let g0 = road(0.0);
        let mut z: [f64; 4] = std::array::from_fn(|i| kt[i] * g0[i] / (kt[i] + ks[i]));
        let mut w = [0.0; 4];
        let mut worst = 0.0f64;
        let (mut worst_between, mut worst_rate_between) = (0.0f64, 0.0f64);
        for (k, (pz, _)) in coarse.iter().enumerate() {
            for i in 0..4 {
                worst = worst.max((pz[i] - z[i]).abs());
            }
            for s in 0..per {
                if s == per / 8 {
                    let r = &between[k];
                    for i in 0..4 {
                        worst_between = worst_between.max((r.p[i] - z[i]).abs());
                        worst_rate_between = worst_rate_between.max((r.pv[i] - w[i]).abs());
                    }
                }
                let t = (k * per + s) as f64 * dt;
                let add = |a: [f64; 4], b: [f64; 4], c: f64| -> [f64; 4] {
                    std::array::from_fn(|i| a[i] + c * b[i])
                };
                let (a1, b1) = f(t, z, w);
                let (a2, b2) = f(t + dt / 2.0, add(z, a1, dt / 2.0), add(w, b1, dt / 2.0));
                let (a3, b3) = f(t + dt / 2.0, add(z, a2, dt / 2.0), add(w, b2, dt / 2.0));
                let (a4, b4) = f(t + dt, add(z, a3, dt), add(w, b3, dt));
                z = std::array::from_fn(|i| {
                    z[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
                });
                w = std::array::from_fn(|i| {
                    w[i] + dt / 6.0 * (b1[i] + 2.0 * b2[i] + 2.0 * b3[i] + b4[i])
                });
            }
        }
        // 60 rad/s at d = 2.5 ms: cubic interpolation error (w d)^4/384 of 2 mm = 1e-7 m.
        assert!(worst < 2e-7, "worst {worst:.3e} m");
        // Between grid points p from the cubic Hermite of (p, p') is as accurate as on
        // them (measured 3.5e-8 m); its derivative is an order less accurate, O((w d)^3)
        // relative (measured 2.4e-6 m/s, against p' amplitudes of ~0.1 m/s).
        assert!(worst_between < 2e-7, "between: {worst_between:.3e} m");
        assert!(
            worst_rate_between < 1e-5,
            "between: {worst_rate_between:.3e} m/s"
        );
    }
}
