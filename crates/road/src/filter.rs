//! Second-order continuous transfer functions and their discretisation.
//!
//! A continuous filter `(n0 + n1 s + n2 s^2) / (d0 + d1 s + d2 s^2)` (s in rad/s, the
//! time-domain Laplace variable at the vehicle's speed) is applied on the road's time grid
//! `dt = dx / vx` after the **bilinear (Tustin) transform** `s = (2/dt) (1 - z^-1)/(1 + z^-1)`,
//! without prewarping. Why bilinear and not an exact zero- or first-order-hold:
//!
//! - it maps the whole `j w` axis onto the unit circle, so the discrete gain at frequency
//!   `f` is the continuous gain at the warped frequency `f' = tan(pi f dt) / (pi dt)`: a
//!   gain bounded by one stays bounded by one, and **`|G31|^2 + |H|^2 = 1` holds exactly**
//!   for the discrete pair as well, so the PSD-preserving mode preserves the PSD of the
//!   sampled track exactly (a hold discretisation breaks this by the hold's distortion);
//! - stability, minimum phase and all-pass (the Pade delay) are preserved;
//! - the warping error is small on the road grid: `f'/f - 1 ~ (pi f dt)^2 / 3`, i.e.
//!   `5.8e-4` at 20 Hz with the default `dx = 0.01 m` at 15 m/s (`dt = 0.67 ms`), and
//!   `2.1e-2` at 20 Hz and 5 m/s with `dx = 0.02 m` (`dt = 4 ms`).
//!
//! Prewarping is not used because the filters are broadband: there is no single frequency
//! to make exact, and the warping is already negligible below 50 Hz.
//!
//! The transform keeps the order of the filter: the order is the larger of the degrees
//! of numerator and denominator (a constant gain stays a gain, a first-order filter stays
//! first-order), so no pole-zero pair is created at `z = -1`.

/// A continuous transfer function `(n0 + n1 s + n2 s^2) / (d0 + d1 s + d2 s^2)`, s in rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tf2 {
    /// Numerator coefficients `[n0, n1, n2]` (units s^k).
    pub num: [f64; 3],
    /// Denominator coefficients `[d0, d1, d2]` (units s^k).
    pub den: [f64; 3],
}

/// Degree of a coefficient triple: index of the highest non-zero coefficient (0 if none).
fn degree(c: &[f64; 3]) -> usize {
    if c[2] != 0.0 {
        2
    } else if c[1] != 0.0 {
        1
    } else {
        0
    }
}

/// `c0 + c1 s + c2 s^2` at `s = j w`, as (re, im).
fn poly_jw(c: &[f64; 3], w: f64) -> (f64, f64) {
    (c[0] - c[2] * w * w, c[1] * w)
}

impl Tf2 {
    /// The frequency response at `w` [rad/s], as (re, im).
    #[cfg(test)]
    pub fn response(&self, w: f64) -> (f64, f64) {
        let (nr, ni) = poly_jw(&self.num, w);
        let (dr, di) = poly_jw(&self.den, w);
        let d2 = dr * dr + di * di;
        ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2)
    }

    /// `|G(j w)|` at `w` [rad/s].
    pub fn magnitude(&self, w: f64) -> f64 {
        let (nr, ni) = poly_jw(&self.num, w);
        let (dr, di) = poly_jw(&self.den, w);
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }

    /// The gain as `w -> infinity` (infinite for an improper function).
    pub fn gain_at_infinity(&self) -> f64 {
        let dn = degree(&self.num);
        let dd = degree(&self.den);
        if self.num == [0.0; 3] || dn < dd {
            0.0
        } else if dn > dd {
            f64::INFINITY
        } else {
            (self.num[dn] / self.den[dd]).abs()
        }
    }

    /// Bilinear transform on the step `dt` \[s\] (module docs). The denominator must be
    /// stable (checked by the callers), so the leading discrete coefficient is non-zero.
    pub fn bilinear(&self, dt: f64) -> Biquad {
        let k = 2.0 / dt;
        let order = degree(&self.num).max(degree(&self.den));
        // Multiply N(s) by (1 + z^-1)^order with s = k (1 - z^-1)/(1 + z^-1).
        let map = |c: &[f64; 3]| -> [f64; 3] {
            match order {
                0 => [c[0], 0.0, 0.0],
                1 => [c[0] + c[1] * k, c[0] - c[1] * k, 0.0],
                _ => {
                    let k2 = k * k;
                    [
                        c[0] + c[1] * k + c[2] * k2,
                        2.0 * (c[0] - c[2] * k2),
                        c[0] - c[1] * k + c[2] * k2,
                    ]
                }
            }
        };
        let n = map(&self.num);
        let d = map(&self.den);
        let inv = 1.0 / d[0];
        Biquad {
            b: [n[0] * inv, n[1] * inv, n[2] * inv],
            a: [d[1] * inv, d[2] * inv],
            order,
        }
    }
}

/// A discrete filter `(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)` of order 0, 1
/// or 2, run in transposed direct form II: `y = b0 u + s1`, `s1 <- b1 u - a1 y + s2`,
/// `s2 <- b2 u - a2 y` (only the first `order` states are used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Biquad {
    /// Numerator `[b0, b1, b2]`.
    pub b: [f64; 3],
    /// Denominator `[a1, a2]` (a0 = 1).
    pub a: [f64; 2],
    /// Number of states (0, 1 or 2).
    pub order: usize,
}

impl Biquad {
    /// The states to start from: `state` with the entries beyond `order` zeroed.
    #[inline]
    pub fn start(&self, state: [f64; 2]) -> [f64; 2] {
        [state[0], if self.order == 2 { state[1] } else { 0.0 }]
    }

    /// One sample: the output for input `u`, the states `s` (from [`Self::start`]) advanced.
    /// Order 0 is the plain gain `b0 u`; orders 1 and 2 run the transposed direct form II
    /// of the type docs (the unused coefficients of order 1 are zero).
    #[inline(always)]
    pub fn step(&self, u: f64, s: &mut [f64; 2]) -> f64 {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        if self.order == 0 {
            return b0 * u;
        }
        let v = b0 * u + s[0];
        s[0] = b1 * u - a1 * v + s[1];
        s[1] = b2 * u - a2 * v;
        v
    }

    /// Filters `input` from the states `state` (`[s1, s2]`; unused entries ignored).
    pub fn filter(&self, input: &[f64], state: [f64; 2]) -> Vec<f64> {
        self.filter_iter(input.iter().copied(), state)
    }

    /// [`Self::filter`] of the inputs of an iterator.
    pub fn filter_iter(&self, input: impl Iterator<Item = f64>, state: [f64; 2]) -> Vec<f64> {
        let mut s = self.start(state);
        input.map(|u| self.step(u, &mut s)).collect()
    }

    /// The discrete frequency response at `w dt` [rad/sample], as (re, im).
    #[cfg(test)]
    pub fn response(&self, w_dt: f64) -> (f64, f64) {
        // z^-1 = e^{-j w dt}
        let (c1, s1) = (w_dt.cos(), -w_dt.sin());
        let (c2, s2) = ((2.0 * w_dt).cos(), -(2.0 * w_dt).sin());
        let nr = self.b[0] + self.b[1] * c1 + self.b[2] * c2;
        let ni = self.b[1] * s1 + self.b[2] * s2;
        let dr = 1.0 + self.a[0] * c1 + self.a[1] * c2;
        let di = self.a[0] * s1 + self.a[1] * s2;
        let d2 = dr * dr + di * di;
        ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn bilinear_matches_continuous_at_warped_frequency() {
        let tf = Tf2 {
            num: [1.0, 0.3, 0.01],
            den: [1.0, 0.2, 0.02],
        };
        let dt = 1e-3;
        let bq = tf.bilinear(dt);
        for f in [0.1, 1.0, 5.0, 20.0, 100.0] {
            let w = 2.0 * PI * f;
            let warped = 2.0 / dt * (w * dt / 2.0).tan();
            let (dr, di) = bq.response(w * dt);
            let (cr, ci) = tf.response(warped);
            assert!((dr - cr).abs() < 1e-9 && (di - ci).abs() < 1e-9, "f = {f}");
        }
    }

    #[test]
    fn order_is_kept_and_filtering_a_gain_is_a_gain() {
        let gain = Tf2 {
            num: [0.15, 0.0, 0.0],
            den: [1.0, 0.0, 0.0],
        };
        let bq = gain.bilinear(1e-3);
        assert_eq!(bq.order, 0);
        assert_eq!(bq.filter(&[1.0, -2.0], [0.0; 2]), vec![0.15, -0.3]);
        let first = Tf2 {
            num: [1.0, 0.0, 0.0],
            den: [1.0, 0.1, 0.0],
        };
        assert_eq!(first.bilinear(1e-3).order, 1);
        // Unit step through a first-order low-pass settles at the DC gain.
        let y = first.bilinear(1e-3).filter(&vec![1.0; 20_000], [0.0; 2]);
        assert!((y[19_999] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn gain_at_infinity() {
        let tf = |num, den| Tf2 { num, den };
        assert_eq!(tf([1.0, 0.0, 2.0], [1.0, 1.0, 4.0]).gain_at_infinity(), 0.5);
        assert_eq!(tf([1.0, 0.0, 0.0], [1.0, 1.0, 0.0]).gain_at_infinity(), 0.0);
        assert!(
            tf([1.0, 1.0, 0.0], [1.0, 0.0, 0.0])
                .gain_at_infinity()
                .is_infinite()
        );
        assert_eq!(tf([0.3, 0.0, 0.0], [1.0, 0.0, 0.0]).gain_at_infinity(), 0.3);
    }
}
