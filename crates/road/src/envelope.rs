//! Tyre enveloping of ISO tracks: a zero-phase triangular smoothing along distance, and
//! the exact C^2 reconstruction of the smoothed track from its grid.
//!
//! # Why
//!
//! The ISO line `Gd ~ n^-2` up to any spatial frequency is a Brownian-like, nowhere
//! differentiable profile; a point-contact tyre spring passes that roughness to the tyre
//! load (about 0.7 mm, i.e. 140 N at 200 kN/m, between 0.01 m grid points on class C),
//! so sampled peaks never converge with the integration step. A real tyre envelopes the
//! road over its contact patch, which removes the short wavelengths.
//!
//! # Window and transfer function
//!
//! Let `r(s)` be the raw track: the linear interpolant of the AR(1) grid samples `z_j`
//! (the road of `envelope_m = 0`). The enveloped track is
//!
//! `y = r * T_a`, `T_a(u) = (a - |u|) / a^2` for `|u| < a` (0 elsewhere),
//!
//! the triangle of base `2a` and unit area, i.e. a moving average over the length `a`
//! applied twice. `a = m dx` is `envelope_m` rounded to a whole number `m >= 1` of grid
//! steps. Its spatial transfer function is real and positive-definite in phase (zero
//! phase, symmetric window):
//!
//! `T_a(n) = sinc^2(pi n a)`, `sinc x = sin x / x`; PSD gain `sinc^4(pi n a)`,
//!
//! -3 dB (half power) at `n = 0.319 / a`, first zero at `n = 1 / a`, PSD sidelobes below
//! `2.3e-3`. The smoothed PSD is thus `Gd(n) sinc^4(pi n a)` (times the raw road's
//! own `sinc^2(pi n dx)` of the linear interpolation, see [`crate::spec::IsoSpec`]).
//!
//! # Smoothness and exact evaluation
//!
//! `r` is piecewise linear and `T_a` piecewise linear, both with knots on the grid, so
//! `y` is a **piecewise cubic, C^2 spline with knots at the grid points** (its fourth
//! derivative is `r'' * T_a''`, a train of deltas on the grid). A cubic on one grid
//! interval is fixed by its end values and end slopes, so cubic Hermite interpolation of
//! the exact knot values `y_c` and slopes `y'_c` reproduces `y` exactly, everywhere:
//! no interpolation error and no kinks. The knot values and slopes are discrete sums:
//!
//! - `y_c = (t_{c-1} + 4 t_c + t_{c+1}) / 6`, `t_c = sum_{|d| < m} (m - |d|) z_{c+d} / m^2`
//!   (the sampled triangle, then the sampled `hat * hat`, the cubic B-spline `1/6, 2/3, 1/6`);
//! - `dx y'_c = (sum_{k=1}^{m-1} (z_{c+k} - z_{c-k}) + (z_{c+m} - z_{c-m}) / 2) / m^2`
//!   (from `y' = r * T_a'`, `T_a'` = `+-1/a^2` on either side, integrated exactly by the
//!   trapezoid rule on the piecewise-linear `r`).
//!
//! Both need `z` from `c - m` to `c + m`, so the raw grid is generated `m` samples longer
//! at each end than the enveloped one. Cost: O(n) running sums, independent of `m`
//! (rounding: the sums drift like a random walk of `eps |z| m` per step, ~1e-15 m over
//! a 10 s road).

/// `sinc x = sin x / x` (1 at 0).
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 { 1.0 } else { x.sin() / x }
}

/// Whole grid steps `m` of the envelope: `round(envelope_m / dx)`, at least 1 when
/// `envelope_m > 0`; 0 for the raw road.
pub fn envelope_steps(envelope_m: f64, dx_m: f64) -> usize {
    if envelope_m > 0.0 {
        ((envelope_m / dx_m).round() as usize).max(1)
    } else {
        0
    }
}

/// Amplitude gain `sinc^2(pi n a)` of the envelope of length `a` \[m\] at `n` [cycles/m]
/// (1 for `a = 0`).
pub fn envelope_gain(envelope_m: f64, n_cpm: f64) -> f64 {
    sinc(std::f64::consts::PI * n_cpm * envelope_m).powi(2)
}

/// PSD gain `sinc^4(pi n a)` of the envelope of length `a` \[m\] at `n` [cycles/m].
pub fn envelope_psd_gain(envelope_m: f64, n_cpm: f64) -> f64 {
    envelope_gain(envelope_m, n_cpm).powi(2)
}

/// Running sums of both tracks of a pair for [`smooth_pairs`], at raw index `c`, one
/// `[left, right]` lane each: `tri = sum_{|d| < m} (m - |d|) z_{c+d}` (and its
/// predecessor `tri_prev`), `ahead = sum_{k=1}^{m} z_{c+k}`,
/// `behind = sum_{k=0}^{m-1} z_{c-k}`. Then `tri_{c+1} = tri_c + ahead - behind`.
/// The two lanes see the same operations in the same order (so they may run as one
/// SIMD pair); each lane is exactly the one-track computation.
#[derive(Debug, Clone, Copy)]
struct Sums {
    tri_prev: [f64; 2],
    tri: [f64; 2],
    ahead: [f64; 2],
    behind: [f64; 2],
}

/// Lane-wise `a + b`, `a - b` and `k a` of `[left, right]` pairs.
#[inline(always)]
fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline(always)]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline(always)]
fn scale(k: f64, a: [f64; 2]) -> [f64; 2] {
    [k * a[0], k * a[1]]
}

impl Sums {
    /// The sums at `c = m` (the first output), from the first `2m + 1` samples.
    fn start(z: &[[f64; 2]], m: usize) -> Self {
        // At c = m - 1: the triangle directly, the two boxes directly.
        let c = m - 1;
        let lane = |j: usize| {
            let tri_prev: f64 = (0..2 * m - 1)
                .map(|l| (m - l.abs_diff(c)) as f64 * z[l][j])
                .sum();
            let ahead: f64 = z[m..2 * m].iter().map(|p| p[j]).sum();
            let behind: f64 = z[..m].iter().map(|p| p[j]).sum();
            [tri_prev, ahead, behind]
        };
        let (l, r) = (lane(0), lane(1));
        let (tri_prev, ahead, behind) = ([l[0], r[0]], [l[1], r[1]], [l[2], r[2]]);
        // Step to c = m.
        Self {
            tri_prev,
            tri: sub(add(tri_prev, ahead), behind),
            ahead: sub(add(ahead, z[2 * m]), z[m]),
            behind: sub(add(behind, z[m]), z[0]),
        }
    }

    /// Knot value and per-index slope at `c` (unnormalised: times `m^2`, value times 6),
    /// from `w = z[c - m ..= c + m]`; the triangle moves to `c + 1`, the boxes do not.
    #[inline(always)]
    fn knot(&mut self, w: &[[f64; 2]], m: usize) -> ([f64; 2], [f64; 2]) {
        let diff = sub(self.ahead, self.behind);
        let tri_next = add(self.tri, diff);
        let y6 = add(add(self.tri_prev, scale(4.0, self.tri)), tri_next);
        let d = sub(add(diff, w[m]), scale(0.5, add(w[2 * m], w[0])));
        self.tri_prev = self.tri;
        self.tri = tri_next;
        (y6, d)
    }

    /// Moves the boxes to `c + 1`, from `w = z[c - m ..= c + m + 1]`.
    #[inline(always)]
    fn slide(&mut self, w: &[[f64; 2]], m: usize) {
        self.ahead = add(self.ahead, sub(w[2 * m + 1], w[m + 1]));
        self.behind = add(self.behind, sub(w[m + 1], w[1]));
    }
}

/// The enveloped pairs of raw tracks `z = [left, right]` (length `> 2 m`, `m >= 1`):
/// knot values and per-index slopes `dx y'` of the module docs,
/// `[yl_c, yr_c, dx yl'_c, dx yr'_c]` for `c = m .. len - m` (output index `c - m`).
/// One pass of running sums (the triangle's change from one index to the next is the
/// difference of the two boxes beside it), O(n) whatever `m`.
pub(crate) fn smooth_pairs(z: &[[f64; 2]], m: usize) -> Vec<[f64; 4]> {
    debug_assert!(m >= 1 && z.len() > 2 * m);
    let n = z.len();
    let inv_m2 = 1.0 / (m * m) as f64;
    let inv_6m2 = inv_m2 / 6.0;
    let mut s = Sums::start(z, m);
    let mut knots = vec![[0.0; 4]; n - 2 * m];
    let Some((last, knots_but_last)) = knots.split_last_mut() else {
        unreachable!("len > 2 m")
    };
    // A plain loop on locals (the sums stay in registers): every c but the last, then the
    // last, whose boxes would need z[n].
    for (k, w) in knots_but_last.iter_mut().zip(z.windows(2 * m + 2)) {
        let (y, d) = s.knot(w, m);
        s.slide(w, m);
        *k = [y[0] * inv_6m2, y[1] * inv_6m2, d[0] * inv_m2, d[1] * inv_m2];
    }
    let (y, d) = s.knot(&z[n - 2 * m - 1..], m);
    *last = [y[0] * inv_6m2, y[1] * inv_6m2, d[0] * inv_m2, d[1] * inv_m2];
    knots
}

/// [`smooth_pairs`] of one track, as `[y_c, dx y'_c]`.
#[cfg(test)]
fn smooth(z: &[f64], m: usize) -> Vec<[f64; 2]> {
    let pairs: Vec<[f64; 2]> = z.iter().map(|&x| [x, x]).collect();
    smooth_pairs(&pairs, m)
        .iter()
        .map(|v| [v[0], v[2]])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::NormalStream;

    fn walk(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = NormalStream::new(seed, 0);
        let mut z = 0.05;
        (0..n)
            .map(|_| {
                z = 0.999 * z + 7e-4 * rng.normal();
                z
            })
            .collect()
    }

    /// The prefix-sum evaluation equals the direct sums of the module docs.
    #[test]
    fn running_sums_match_direct_sums() {
        let z = walk(3000, 1);
        for m in [1, 2, 7, 20] {
            let s = smooth(&z, m);
            assert_eq!(s.len(), z.len() - 2 * m);
            let tri = |c: usize| {
                let mut acc = 0.0;
                for d in -(m as i64 - 1)..=(m as i64 - 1) {
                    acc += (m as i64 - d.abs()) as f64 * z[(c as i64 + d) as usize];
                }
                acc / (m * m) as f64
            };
            for c in (m..z.len() - m).step_by(37) {
                let y = (tri(c - 1) + 4.0 * tri(c) + tri(c + 1)) / 6.0;
                let mut d = 0.5 * (z[c + m] - z[c - m]);
                for k in 1..m {
                    d += z[c + k] - z[c - k];
                }
                d /= (m * m) as f64;
                let [ys, ds] = s[c - m];
                assert!((ys - y).abs() < 1e-13, "m {m} c {c}: {ys} vs {y}");
                assert!((ds - d).abs() < 1e-13, "m {m} c {c}: {ds} vs {d}");
            }
        }
    }

    /// The knot values and slopes are those of the continuous convolution `r * T_a` of
    /// the linear interpolant (midpoint quadrature, fine enough to be exact to 1e-9).
    #[test]
    fn knots_are_the_continuous_convolution() {
        let z = walk(400, 2);
        let m = 10;
        let s = smooth(&z, m);
        let a = m as f64; // in grid units (dx = 1)
        let r = |x: f64| {
            let i = x.floor() as usize;
            let f = x - i as f64;
            z[i] * (1.0 - f) + z[i + 1] * f
        };
        let quad = |c: usize, kernel: &dyn Fn(f64) -> f64| {
            let k = 20_000;
            let h = 2.0 * a / k as f64;
            (0..k)
                .map(|i| {
                    let u = -a + (i as f64 + 0.5) * h;
                    r(c as f64 - u) * kernel(u) * h
                })
                .sum::<f64>()
        };
        for c in [m + 1, 100, 203, 389 - m] {
            let y = quad(c, &|u| (a - u.abs()) / (a * a));
            let d = quad(c, &|u| {
                if u < 0.0 {
                    1.0 / (a * a)
                } else {
                    -1.0 / (a * a)
                }
            });
            assert!((s[c - m][0] - y).abs() < 1e-9, "value at {c}");
            assert!((s[c - m][1] - d).abs() < 1e-8, "slope at {c}");
        }
    }

    #[test]
    fn gains_and_steps() {
        assert_eq!(envelope_gain(0.0, 3.0), 1.0);
        assert_eq!(envelope_psd_gain(0.2, 0.0), 1.0);
        assert!(envelope_gain(0.2, 5.0).abs() < 1e-30);
        // Half power at n = 0.319 / a.
        assert!((envelope_psd_gain(0.2, 0.319 / 0.2) - 0.5).abs() < 2e-3);
        assert_eq!(envelope_steps(0.0, 0.01), 0);
        assert_eq!(envelope_steps(0.2, 0.01), 20);
        assert_eq!(envelope_steps(0.001, 0.01), 1);
        assert_eq!(envelope_steps(0.125, 0.01), 13);
    }
}
