//! Lanes: the per-step numerics written once over a number type, so that one
//! instruction stream advances `W` independent runs (jobs of one cell that differ only
//! in their road).
//!
//! [`Real`] is implemented by `f64` (one run) and by [`F64x`] (`W` runs, element-wise
//! operations the compiler vectorises). Every operation is an IEEE `+ - * /`, a sign
//! operation or a select, done lane by lane, and Rust never fuses a multiply and an add,
//! so lane `j` of an `F64x` computation has the bits of the same computation on `f64`:
//! a run's figures do not depend on its batch, its lane or the lane width.

// Lane loops index several arrays by the lane number at once: an index reads clearer
// than zipped iterators, and it is what the vectoriser is given.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number type the model's per-step numerics run on: `f64`, or `W` of them.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A comparison's result, one truth value per lane.
    type Mask: Copy;
    /// Runs per value: 1 for `f64`, `W` for [`F64x<W>`].
    const LANES: usize;
    /// Lane `j`'s value.
    fn lane(self, j: usize) -> f64;
    /// Sets lane `j` to `v`.
    fn set_lane(&mut self, j: usize, v: f64);
    /// Lane `j` of a mask.
    fn mask_lane(m: Self::Mask, j: usize) -> bool;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// Whether every lane of `m` is set.
    fn all(m: Self::Mask) -> bool;
    /// `a | b`, per lane.
    fn mask_or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `a & b`, per lane.
    fn mask_and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `f64::max`, per lane.
    fn max(self, other: Self) -> Self;
    /// `c` in every lane.
    fn splat(c: f64) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `|self|` with the sign of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// `self > other`, per lane.
    fn gt(self, other: Self) -> Self::Mask;
    /// `self <= other`, per lane.
    fn le(self, other: Self) -> Self::Mask;
    /// `self < other`, per lane.
    fn lt(self, other: Self) -> Self::Mask;
    /// `a` where `mask`, else `b`, per lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// `f` (a scalar function, e.g. libm's) applied lane by lane.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// Rounds an integer-valued `k` (`|k| < 2^31`) to `k mod 4` and picks, per lane,
    /// `(s, c)`, `(c, -s)`, `(-s, -c)` or `(-c, s)`: the quadrant select of a sine and
    /// cosine after reduction by pi/2.
    fn quadrant(k: Self, s: Self, c: Self) -> (Self, Self);
}

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn mask_lane(m: bool, _: usize) -> bool {
        m
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn mask_or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn mask_and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn splat(c: f64) -> Self {
        c
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask { a } else { b }
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn quadrant(k: Self, s: Self, c: Self) -> (Self, Self) {
        // Two's complement keeps negative k right.
        match (k as i64) & 3 {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        }
    }
}

/// `W` f64 lanes, aligned for a 512-bit load.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct F64x<const W: usize>(pub [f64; W]);

impl<const W: usize> F64x<W> {
    /// Lane `j` of `f`'s values: `[f(0), .., f(W-1)]`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> f64) -> Self {
        let mut a = [0.0; W];
        for (j, v) in a.iter_mut().enumerate() {
            *v = f(j);
        }
        Self(a)
    }
}

impl<const W: usize> Default for F64x<W> {
    fn default() -> Self {
        Self([0.0; W])
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const W: usize> $tr for F64x<W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = [0.0; W];
                for j in 0..W {
                    r[j] = self.0[j] $op o.0[j];
                }
                Self(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const W: usize> Neg for F64x<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self(self.0.map(|v| -v))
    }
}

/// A lane's truth value in a mask of [`F64x`]: all bits set for true, none for false,
/// the form SIMD compares give (so a mask can stay in a vector register; against
/// `[bool; W]` masks no speed difference was measurable).
const TRUE: u64 = u64::MAX;

/// `TRUE` where `c`, else 0.
#[inline(always)]
fn mask_of(c: bool) -> u64 {
    0u64.wrapping_sub(u64::from(c))
}

impl<const W: usize> Real for F64x<W> {
    type Mask = [u64; W];
    const LANES: usize = W;
    #[inline(always)]
    fn lane(self, j: usize) -> f64 {
        self.0[j]
    }
    #[inline(always)]
    fn set_lane(&mut self, j: usize, v: f64) {
        self.0[j] = v;
    }
    #[inline(always)]
    fn mask_lane(m: [u64; W], j: usize) -> bool {
        m[j] != 0
    }
    #[inline(always)]
    fn any(m: [u64; W]) -> bool {
        let mut any = 0;
        for j in 0..W {
            any |= m[j];
        }
        any != 0
    }
    #[inline(always)]
    fn all(m: [u64; W]) -> bool {
        let mut all = TRUE;
        for j in 0..W {
            all &= m[j];
        }
        all != 0
    }
    #[inline(always)]
    fn mask_or(a: [u64; W], b: [u64; W]) -> [u64; W] {
        let mut m = a;
        for j in 0..W {
            m[j] |= b[j];
        }
        m
    }
    #[inline(always)]
    fn mask_and(a: [u64; W], b: [u64; W]) -> [u64; W] {
        let mut m = a;
        for j in 0..W {
            m[j] &= b[j];
        }
        m
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        let mut r = [0.0; W];
        for j in 0..W {
            r[j] = f64::max(self.0[j], other.0[j]);
        }
        Self(r)
    }
    #[inline(always)]
    fn splat(c: f64) -> Self {
        Self([c; W])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let mut r = [0.0; W];
        for j in 0..W {
            r[j] = self.0[j].copysign(sign.0[j]);
        }
        Self(r)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> [u64; W] {
        let mut m = [0; W];
        for j in 0..W {
            m[j] = mask_of(self.0[j] > other.0[j]);
        }
        m
    }
    #[inline(always)]
    fn le(self, other: Self) -> [u64; W] {
        let mut m = [0; W];
        for j in 0..W {
            m[j] = mask_of(self.0[j] <= other.0[j]);
        }
        m
    }
    #[inline(always)]
    fn lt(self, other: Self) -> [u64; W] {
        let mut m = [0; W];
        for j in 0..W {
            m[j] = mask_of(self.0[j] < other.0[j]);
        }
        m
    }
    #[inline(always)]
    fn select(mask: [u64; W], a: Self, b: Self) -> Self {
        // Bitwise: the bits of `a` or of `b`, whole.
        let mut r = [0.0; W];
        for j in 0..W {
            let (a, b) = (a.0[j].to_bits(), b.0[j].to_bits());
            r[j] = f64::from_bits((a & mask[j]) | (b & !mask[j]));
        }
        Self(r)
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }
    #[inline(always)]
    fn quadrant(k: Self, s: Self, c: Self) -> (Self, Self) {
        let (mut rs, mut rc) = ([0.0; W], [0.0; W]);
        for j in 0..W {
            (rs[j], rc[j]) = f64::quadrant(k.0[j], s.0[j], c.0[j]);
        }
        (Self(rs), Self(rc))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_give_the_scalar_bits() {
        let a = F64x([1.5, -0.0, f64::NAN, 3.0e-310]);
        let b = F64x([0.1, 2.0, 1.0, -7.0]);
        for (r, f) in [
            (a + b, (|x: f64, y: f64| x + y) as fn(f64, f64) -> f64),
            (a - b, |x, y| x - y),
            (a * b, |x, y| x * y),
            (a / b, |x, y| x / y),
            (a.copysign(b), f64::copysign),
        ] {
            for j in 0..4 {
                assert_eq!(r.0[j].to_bits(), f(a.0[j], b.0[j]).to_bits());
            }
        }
        let m = a.gt(b);
        assert_eq!(m.map(|v| v != 0), [true, false, false, true]);
        assert!(F64x::<4>::any(m) && !F64x::<4>::all(m));
        let s = F64x::select(m, a, b);
        for j in 0..4 {
            let want = if F64x::<4>::mask_lane(m, j) {
                a.0[j]
            } else {
                b.0[j]
            };
            assert_eq!(s.0[j].to_bits(), want.to_bits());
        }
    }
}
