//! Rear tracks from front tracks: a pure delay `td = (a + b) / vx`, eq (28).
//!
//! Two implementations:
//!
//! - **Exact** (the default): the rear track at time `t` is the front track at the
//!   distance `vx t - L`, read from the same road grid by linear interpolation, so a
//!   wheelbase that is not a whole number of grid steps is handled and the delay is exact
//!   to the grid's resolution. The road grid starts at `-L` to make this possible.
//! - **Pade**: the paper's (29),
//!   `exp(-s td) ~ (1 - s td/2 + s^2 td^2/12) / (1 + s td/2 + s^2 td^2/12)`, an all-pass
//!   filter run on the road's time grid after the bilinear transform (which keeps it
//!   all-pass, see [`crate::filter`]). Its phase is `-2 atan((w td/2) / (1 - (w td)^2/12))`:
//!   within 1.4e-3 rad of `-w td` for `w td <= 1`, but 0.53 rad off (-3.47 rad for -4)
//!   at `w td = 4` (at 15 m/s and L = 2.642 m, `w td = 1` is at 0.9 Hz). It is offered to
//!   reproduce the paper; it is started from its stationary state (no transient).

use crate::filter::Tf2;

/// The Pade (2,2) approximation (29) of a delay of `td` \[s\].
pub(crate) fn pade_tf(td: f64) -> Tf2 {
    let c1 = td / 2.0;
    let c2 = td * td / 12.0;
    Tf2 {
        num: [1.0, -c1, c2],
        den: [1.0, c1, c2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Least-squares amplitude and phase of `y[from..]` against `r sin(w t + phi)`.
    fn fit_sine(y: &[f64], w: f64, dt: f64, from: usize) -> (f64, f64) {
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, &v) in y.iter().enumerate().skip(from) {
            let (s, c) = (w * k as f64 * dt).sin_cos();
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += v * s;
            yc += v * c;
        }
        let det = ss * cc - sc * sc;
        let a = (ys * cc - yc * sc) / det;
        let b = (yc * ss - ys * sc) / det;
        // y ~ a sin(wt) + b cos(wt) = r sin(wt + phi)
        ((a * a + b * b).sqrt(), b.atan2(a))
    }

    /// The discrete filter actually used for the road (bilinear Pade on the road's time
    /// grid), driven by sines: gain 1 and phase within 2e-3 rad of `-w td` for `w td <= 1`.
    #[test]
    fn discrete_pade_phase_matches_delay_at_low_frequency() {
        let (vx, l, dx) = (15.0, 2.642, 0.01);
        let (td, dt) = (l / vx, dx / vx);
        let bq = pade_tf(td).bilinear(dt);
        for wtd in [0.1, 0.3, 0.6, 1.0] {
            let w = wtd / td;
            // 40 periods, fit over the last 30 (the start transient is gone).
            let period = 2.0 * PI / w;
            let n = (40.0 * period / dt).round() as usize;
            let from = n - (30.0 * period / dt).round() as usize;
            let u: Vec<f64> = (0..n).map(|k| (w * k as f64 * dt).sin()).collect();
            let y = bq.filter(&u, [0.0; 2]);
            let (amp, phase) = fit_sine(&y, w, dt, from);
            assert!((amp - 1.0).abs() < 2e-3, "w td = {wtd}: gain {amp}");
            let err = phase + wtd;
            assert!(err.abs() < 2e-3, "w td = {wtd}: phase {phase}, error {err}");
        }
        // And the exact discrete response: unit modulus at every frequency.
        for f in [0.1, 1.0, 10.0, 100.0] {
            let (re, im) = bq.response(2.0 * PI * f * dt);
            assert!(((re * re + im * im).sqrt() - 1.0).abs() < 1e-9);
        }
    }
}
