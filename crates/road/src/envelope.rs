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

/// Running sums of one track for [`smooth_pair`], at raw index `c`:
/// `tri = sum_{|d| < m} (m - |d|) z_{c+d}` (and its neighbours), `ahead = sum_{k=1}^{m}
/// z_{c+k}`, `behind = sum_{k=0}^{m-1} z_{c-k}`. Then `tri_{c+1} = tri_c + ahead - behind`.
#[derive(Debug, Clone, Copy)]
struct Sums {
    tri_prev: f64,
    tri: f64,
    ahead: f64,
    behind: f64,
}

impl Sums {
    /// The sums at `c = m` (the first output), from the first `2m + 1` samples.
    fn start(z: &[f64], m: usize) -> Self {
        // At c = m - 1: the triangle directly, the two boxes directly.
        let c = m - 1;
        let tri_prev: f64 = (0..2 * m - 1)
            .map(|l| (m - l.abs_diff(c)) as f64 * z[l])
            .sum();
        let ahead: f64 = z[m..2 * m].iter().sum();
        let behind: f64 = z[..m].iter().sum();
        // Step to c = m.
        Self {
            tri_prev,
            tri: tri_prev + ahead - behind,
            ahead: ahead + z[2 * m] - z[m],
            behind: behind + z[m] - z[0],
        }
    }

    /// Knot value and per-index slope at `c` (unnormalised: times `m^2`, value times 6),
    /// then the sums moved to `c + 1` (the boxes only when `c + m + 1` exists).
    #[inline]
    fn next(&mut self, z: &[f64], c: usize, m: usize) -> (f64, f64) {
        let diff = self.ahead - self.behind;
        let tri_next = self.tri + diff;
        let y6 = self.tri_prev + 4.0 * self.tri + tri_next;
        let d = diff + z[c] - 0.5 * (z[c + m] + z[c - m]);
        self.tri_prev = self.tri;
        self.tri = tri_next;
        if let Some(&zin) = z.get(c + m + 1) {
            self.ahead += zin - z[c + 1];
            self.behind += z[c + 1] - z[c + 1 - m];
        }
        (y6, d)
    }
}

/// The enveloped pair of raw tracks `left`, `right` (same length `> 2 m`, `m >= 1`):
/// knot values and per-index slopes `dx y'` of the module docs,
/// `[yl_c, yr_c, dx yl'_c, dx yr'_c]` for `c = m .. len - m` (output index `c - m`).
/// One pass of running sums (the triangle's change from one index to the next is the
/// difference of the two boxes beside it), O(n) whatever `m`.
pub(crate) fn smooth_pair(left: &[f64], right: &[f64], m: usize) -> Vec<[f64; 4]> {
    debug_assert!(m >= 1 && left.len() > 2 * m && left.len() == right.len());
    let n = left.len();
    let inv_m2 = 1.0 / (m * m) as f64;
    let inv_6m2 = inv_m2 / 6.0;
    let (mut l, mut r) = (Sums::start(left, m), Sums::start(right, m));
    (m..n - m)
        .map(|c| {
            let (yl, dl) = l.next(left, c, m);
            let (yr, dr) = r.next(right, c, m);
            [yl * inv_6m2, yr * inv_6m2, dl * inv_m2, dr * inv_m2]
        })
        .collect()
}

/// [`smooth_pair`] of one track, as `[y_c, dx y'_c]`.
#[cfg(test)]
fn smooth(z: &[f64], m: usize) -> Vec<[f64; 2]> {
    smooth_pair(z, z, m).iter().map(|v| [v[0], v[2]]).collect()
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
