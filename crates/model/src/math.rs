//! `atan` and `sin` for the Magic Formula hot loop: branch-free, pure IEEE-754
//! arithmetic, so the same bits on every platform.
//!
//! The system libm's `atan`/`sin` differ between C libraries (glibc, musl, macOS) in the
//! last bit, and each call is opaque to the compiler. These versions use only `+ - * /`,
//! comparisons, selects and sign copies (no fused multiply-add, which Rust never
//! contracts), so a run gives the same bytes on any IEEE-754 target, and the four tyres'
//! evaluations can be inlined and vectorised together.
//!
//! # atan
//!
//! One division reduces `a = |x|` to `|t| <= tan(pi/8)`:
//!
//! | range of `a`                  | `t`               | offset |
//! |-------------------------------|-------------------|--------|
//! | `a <= tan(pi/8)`              | `a`               | 0      |
//! | `tan(pi/8) < a <= tan(3pi/8)` | `(a - 1)/(a + 1)` | pi/4   |
//! | `a > tan(3pi/8)`              | `-1/a`            | pi/2   |
//!
//! (`a - 1` is exact there by Sterbenz's lemma.) Then `atan t = t + t u P(u)`,
//! `u = t^2`, with `P` of degree 10 (evaluated by Estrin's scheme), the Chebyshev interpolant (mpmath `chebyfit`,
//! 50 digits) of `(atan(sqrt u) - sqrt u) / u^1.5` on `[0, tan^2(pi/8)]`: approximation
//! error below `6e-18 |t|`. The offsets are added as a high and a low part.
//!
//! # sin
//!
//! For `|y| <= pi` (the Magic Formula needs `|C atan(.)| < C pi/2 < pi` since `C < 2`):
//! `|y| > pi/2` is reflected to `pi - |y|` (exact by Sterbenz, plus the low part of
//! pi), then `sin s = s + s v S(v)`, `v = s^2`, `S` of degree 7 interpolating
//! `(sin(sqrt v) - sqrt v) / v^1.5` on `[0, (pi/2)^2]`: approximation error below
//! `1e-18 |s|`.
//!
//! Measured error against the (correctly rounded) glibc functions: at most 2 ulp for
//! both, see the tests.

use crate::lanes::Real;

/// tan(pi/8).
const TAN_PI_8: f64 = 0.414_213_562_373_095_05;
/// tan(3 pi/8).
const TAN_3PI_8: f64 = 2.414_213_562_373_095;
/// pi/4 = `PI_4_HI + PI_4_LO`.
const PI_4_HI: f64 = std::f64::consts::FRAC_PI_4;
const PI_4_LO: f64 = 3.061_616_997_868_383e-17;
/// pi/2 = `PI_2_HI + PI_2_LO`.
const PI_2_HI: f64 = std::f64::consts::FRAC_PI_2;
const PI_2_LO: f64 = 6.123_233_995_736_766e-17;
/// pi = `PI_HI + PI_LO`.
const PI_HI: f64 = std::f64::consts::PI;
const PI_LO: f64 = 1.224_646_799_147_353_2e-16;

/// `P(u)`, highest degree first (mpmath's digits; the compiler rounds them to f64).
#[allow(clippy::excessive_precision)]
const ATAN_P: [f64; 11] = [
    -0.019_176_887_119_062_259,
    0.039_231_658_295_587_191,
    -0.050_854_497_379_402_599,
    0.058_581_489_128_022_099,
    -0.066_645_114_473_819_48,
    0.076_921_831_908_260_866,
    -0.090_909_045_781_239_019,
    0.111_111_110_152_563_62,
    -0.142_857_142_846_665_43,
    0.199_999_999_999_955_21,
    -0.333_333_333_333_333_3,
];

/// `S(v)`, highest degree first.
#[allow(clippy::excessive_precision)]
const SIN_S: [f64; 8] = [
    2.731_444_766_986_399_3e-15,
    -7.643_970_296_798_572e-13,
    1.605_897_731_246_408_8e-10,
    -2.505_210_761_699_618_3e-8,
    2.755_731_921_916_323_3e-6,
    -1.984_126_984_125_497_4e-4,
    8.333_333_333_333_316e-3,
    -0.166_666_666_666_666_66,
];

/// Estrin evaluation of `c` (highest degree first) at `x >= 0`: pairs `c_{2k} +
/// c_{2k+1} x` combined with `x^2`, `x^4`, `x^8`, so the dependency chain is about 4
/// multiply-adds deep instead of `N - 1` (the hot loop is latency-bound). An odd one
/// out at a level passes up unchanged: the bits of the same scheme on the coefficients
/// padded with zeros to a power of two (for finite `x >= 0`, `0 x = +0` adds nothing),
/// without the operations on the zeros, which IEEE arithmetic cannot fold away. Up to
/// degree 15.
#[inline(always)]
fn estrin<T: Real, const N: usize>(c: &[f64; N], x: T) -> T {
    const { assert!(N >= 1 && N <= 16) };
    // Lowest degree first, padded to 16 (the padding is never read).
    let mut p = [0.0; 16];
    for (k, &ck) in c.iter().rev().enumerate() {
        p[k] = ck;
    }
    let p = p.map(T::splat);
    // `a + b x`, or `a` alone where `b` is padding (the flags are constants, so the
    // tests fold away).
    #[inline(always)]
    fn pair<T: Real>(a: T, b: T, x: T, b_is_term: bool) -> T {
        if b_is_term { a + b * x } else { a }
    }
    // Terms at each level: N, then ceil(N/2), ceil(N/4), ceil(N/8).
    let (n1, n2) = (N.div_ceil(2), N.div_ceil(4));
    let x2 = x * x;
    let x4 = x2 * x2;
    let q: [T; 8] = [
        pair(p[0], p[1], x, 1 < N),
        pair(p[2], p[3], x, 3 < N),
        pair(p[4], p[5], x, 5 < N),
        pair(p[6], p[7], x, 7 < N),
        pair(p[8], p[9], x, 9 < N),
        pair(p[10], p[11], x, 11 < N),
        pair(p[12], p[13], x, 13 < N),
        pair(p[14], p[15], x, 15 < N),
    ];
    let r = [
        pair(q[0], q[1], x2, 1 < n1),
        pair(q[2], q[3], x2, 3 < n1),
        pair(q[4], q[5], x2, 5 < n1),
        pair(q[6], q[7], x2, 7 < n1),
    ];
    let s = [pair(r[0], r[1], x4, 1 < n2), pair(r[2], r[3], x4, 3 < n2)];
    pair(s[0], s[1], x4 * x4, N > 8)
}

/// `atan(x)` \[rad\], within 2 ulp of the correctly rounded value; odd, `atan(+-inf) =
/// +-pi/2`, NaN in, NaN out. Branch-free (the range choice is a select).
#[inline(always)]
pub fn atan(x: f64) -> f64 {
    atan_l(x)
}

/// [`atan`] on any [`Real`] (lane by lane the same bits).
#[inline(always)]
pub fn atan_l<T: Real>(x: T) -> T {
    let a = x.abs();
    let (big, mid) = (a.gt(T::splat(TAN_3PI_8)), a.gt(T::splat(TAN_PI_8)));
    let one = T::splat(1.0);
    let pick = |b: f64, m: f64, s: f64| {
        T::select(big, T::splat(b), T::select(mid, T::splat(m), T::splat(s)))
    };
    let num = T::select(big, -one, T::select(mid, a - one, a));
    let den = T::select(big, a, T::select(mid, a + one, one));
    let (hi, lo) = (pick(PI_2_HI, PI_4_HI, 0.0), pick(PI_2_LO, PI_4_LO, 0.0));
    let t = num / den;
    let u = t * t;
    let r = hi + (t + (t * u * estrin(&ATAN_P, u) + lo));
    r.copysign(x)
}

/// `sin(y)` for `|y| <= pi`, within 2 ulp of the correctly rounded value; odd. Outside
/// `[-pi, pi]` the result is wrong (the Magic Formula never goes there: `|C atan| <
/// pi`). Branch-free.
#[inline(always)]
pub fn sin_pi(y: f64) -> f64 {
    sin_pi_l(y)
}

/// [`sin_pi`] on any [`Real`].
#[inline(always)]
pub fn sin_pi_l<T: Real>(y: T) -> T {
    let a = y.abs();
    // Reflect (pi/2, pi] onto [0, pi/2): sin(a) = sin(pi - a).
    let s = T::select(
        a.gt(T::splat(PI_2_HI)),
        (T::splat(PI_HI) - a) + T::splat(PI_LO),
        a,
    );
    let v = s * s;
    let r = s + s * v * estrin(&SIN_S, v);
    r.copysign(y)
}

/// `pi/2` in three parts of 33 significant bits (fdlibm's `pio2_1`, `pio2_2`,
/// `pio2_3`): `k * PIO2_n` is exact for `|k| < 2^20`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer (ties even)
/// for `|v| < 2^51`, in pure IEEE arithmetic.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// fdlibm's `__kernel_sin` coefficients, `|r| <= pi/4`.
#[allow(clippy::excessive_precision)]
const KSIN: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-01,
    8.333_333_333_322_489_461_24e-03,
    -1.984_126_982_985_794_931_34e-04,
    2.755_731_370_707_006_767_89e-06,
    -2.505_076_025_340_686_341_95e-08,
    1.589_690_995_211_550_102_21e-10,
];
/// fdlibm's `__kernel_cos` coefficients, `|r| <= pi/4`.
#[allow(clippy::excessive_precision)]
const KCOS: [f64; 6] = [
    4.166_666_666_666_660_190_37e-02,
    -1.388_888_888_887_410_957_49e-03,
    2.480_158_728_947_672_941_78e-05,
    -2.755_731_435_139_066_330_35e-07,
    2.087_572_321_298_174_827_90e-09,
    -1.135_964_755_778_819_482_65e-11,
];

/// `(sin x, cos x)` for `|x| < 1.6e6` rad (about 250,000 turns), within 2 ulp of the
/// correctly rounded values (absolutely within 1.2e-16 near their zeros) (fdlibm's kernels after an exact three-part Cody-Waite
/// reduction by pi/2); beyond that range the reduction loses accuracy. Branch-free
/// apart from the quadrant select. Used for the heading and the steer angle.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    sin_cos_l(x)
}

/// [`sin_cos`] on any [`Real`].
#[inline(always)]
pub fn sin_cos_l<T: Real>(x: T) -> (T, T) {
    let magic = T::splat(ROUND_MAGIC);
    let k = (x * T::splat(std::f64::consts::FRAC_2_PI) + magic) - magic;
    let r = ((x - k * T::splat(PIO2_1)) - k * T::splat(PIO2_2)) - k * T::splat(PIO2_3);
    let z = r * r;
    let c = KSIN.map(T::splat);
    let ps = c[0] + z * (c[1] + z * (c[2] + z * (c[3] + z * (c[4] + z * c[5]))));
    let s = r + r * z * ps;
    let c = cos_kernel(z);
    // Quadrant k mod 4.
    T::quadrant(k, s, c)
}

/// fdlibm's `__kernel_cos` at `z = r^2`, `|r| <= pi/4`.
#[inline(always)]
fn cos_kernel<T: Real>(z: T) -> T {
    let c = KCOS.map(T::splat);
    let pc = z * (c[0] + z * (c[1] + z * (c[2] + z * (c[3] + z * (c[4] + z * c[5])))));
    let hz = T::splat(0.5) * z;
    let one = T::splat(1.0);
    let w = one - hz;
    w + (((one - w) - hz) + z * pc)
}

/// Below this `|x|` \[rad\], `x 2/pi` rounds to 0 (with room for its rounding error),
/// so [`sin_cos`] reduces nothing.
const NO_REDUCTION: f64 = 0.78;
// At the bound x 2/pi is well below sin_cos's rounding point 0.5 (quadrant 0).
const _: () = assert!(NO_REDUCTION * std::f64::consts::FRAC_2_PI < 0.4999);

/// `cos x`, bit for bit the cosine of [`sin_cos`], without its reduction and sine
/// where `|x| < 0.78` (the steer angle, evaluated at every sample, always is).
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    if x.abs() < NO_REDUCTION {
        // sin_cos at k = 0: r = x exactly, and quadrant 0 returns its cosine kernel.
        cos_kernel(x * x)
    } else {
        sin_cos(x).1
    }
}

/// The cubic Hermite basis at fraction `s` of an interval: `[h00, h10, h01, h11]`, so
/// that `h00 y0 + h10 T y0' + h01 y1 + h11 T y1'` interpolates over an interval of
/// length `T`.
#[inline(always)]
pub(crate) fn hermite_basis(s: f64) -> [f64; 4] {
    let (s2, s3) = (s * s, s * s * s);
    [
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        3.0 * s2 - 2.0 * s3,
        s3 - s2,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// Deterministic sample of `[lo, hi]`: a uniform grid plus a log-spaced one.
    fn points(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        let mut v: Vec<f64> = (0..=n)
            .map(|i| lo + (hi - lo) * i as f64 / n as f64)
            .collect();
        for k in 0..n {
            let m = 10f64.powf(-300.0 + 300.5 * k as f64 / n as f64);
            if m <= hi {
                v.push(m);
                v.push(-m);
            }
        }
        v.retain(|x| (lo..=hi).contains(x));
        v
    }

    #[test]
    fn atan_is_within_two_ulp_of_libm() {
        let mut worst = 0;
        for x in points(-1e6, 1e6, 200_000)
            .into_iter()
            .chain(points(-4.0, 4.0, 400_000))
        {
            let (got, want) = (atan(x), x.atan());
            worst = worst.max(ulps(got, want));
        }
        assert!(worst <= 2, "worst {worst} ulp");
    }

    /// The range boundaries, and values just beside them.
    #[test]
    fn atan_is_continuous_at_the_reduction_boundaries() {
        for b in [TAN_PI_8, TAN_3PI_8] {
            let mut x = b;
            for _ in 0..4 {
                for y in [x, -x] {
                    assert!(ulps(atan(y), y.atan()) <= 2, "{y}");
                }
                x = f64::from_bits(x.to_bits() + 1);
            }
        }
    }

    #[test]
    fn atan_special_values() {
        assert_eq!(atan(0.0), 0.0);
        assert!(atan(-0.0).is_sign_negative());
        assert_eq!(atan(f64::INFINITY), std::f64::consts::FRAC_PI_2);
        assert_eq!(atan(f64::NEG_INFINITY), -std::f64::consts::FRAC_PI_2);
        assert!(atan(f64::NAN).is_nan());
        assert_eq!(atan(1.0), std::f64::consts::FRAC_PI_4);
        assert_eq!(atan(1e-300), 1e-300);
    }

    #[test]
    fn sin_is_within_two_ulp_of_libm_on_minus_pi_pi() {
        let mut worst = 0;
        for y in points(-std::f64::consts::PI, std::f64::consts::PI, 600_000) {
            let (got, want) = (sin_pi(y), y.sin());
            if want == 0.0 {
                assert_eq!(got, 0.0);
                continue;
            }
            worst = worst.max(ulps(got, want));
        }
        assert!(worst <= 2, "worst {worst} ulp");
    }

    #[test]
    fn sin_cos_is_within_two_ulp_of_libm() {
        let mut worst = (0, 0);
        for x in points(-2e4, 2e4, 400_000)
            .into_iter()
            .chain(points(-7.0, 7.0, 400_000))
        {
            let (s, c) = sin_cos(x);
            let (ws, wc) = x.sin_cos();
            // Near a zero of the function the ulp of the result is tiny: compare there
            // on the scale of the function's unit amplitude.
            let close = |a: f64, b: f64| {
                if b.abs() < 1e-3 {
                    assert!(
                        (a - b).abs() <= 1.2e-16 * b.abs().max(1e-3) * 1e3,
                        "{x}: {a} vs {b}"
                    );
                    0
                } else {
                    ulps(a, b)
                }
            };
            worst = (worst.0.max(close(s, ws)), worst.1.max(close(c, wc)));
        }
        assert!(
            worst.0 <= 2 && worst.1 <= 2,
            "worst sin {} cos {} ulp",
            worst.0,
            worst.1
        );
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    /// The shortcut is the cosine of sin_cos to the bit, on both sides of its bound.
    #[test]
    fn cos_is_the_cosine_of_sin_cos() {
        for x in points(-4.0, 4.0, 200_000).into_iter().chain([
            NO_REDUCTION,
            -NO_REDUCTION,
            std::f64::consts::FRAC_PI_4,
            0.0,
            -0.0,
        ]) {
            assert_eq!(cos(x).to_bits(), sin_cos(x).1.to_bits(), "{x}");
        }
    }

    #[test]
    fn sin_special_values() {
        assert_eq!(sin_pi(0.0), 0.0);
        assert!(sin_pi(-0.0).is_sign_negative());
        assert!(ulps(sin_pi(std::f64::consts::FRAC_PI_2), 1.0) <= 1);
        assert!(sin_pi(f64::NAN).is_nan());
        // sin(pi) = 1.2246e-16 (pi is not exact in binary), as libm gives it.
        let p = std::f64::consts::PI;
        assert_eq!(sin_pi(p), p.sin());
    }
}
