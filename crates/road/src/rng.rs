//! Seeds, streams and the stable `u64 -> N(0, 1)` mapping.
//!
//! Every random road is a pure function of its parameters and one 64-bit seed. The
//! mapping from the seed to the samples is fixed here, by our own code, so that it does
//! not change when a distribution crate changes its algorithms:
//!
//! 1. **Generator.** `ChaCha8Rng::seed_from_u64(seed)` (rand_chacha 0.10). rand_chacha does
//!    not override `seed_from_u64`, so rand_core 0.10's default applies: the `u64` is
//!    expanded into the 32-byte ChaCha key by a PCG32 generator (state advanced as
//!    `state = state * 0x5851_F42D_4C95_7F2D + 0xA176_54E4_6FBE_17F3`, then the XSH-RR
//!    output, written as eight little-endian `u32` words), and `from_seed` builds the
//!    ChaCha8 state with a block counter of 0. rand_core documents a change of this
//!    function as value-breaking. Only the key is taken from `rand_chacha`: the keystream
//!    is computed by `chacha.rs`, 16 blocks per AVX-512 pass or 8 per AVX2 pass (through
//!    `rand_chacha` without either), word for word the same (tested against it).
//! 2. **Streams.** `set_stream(k)` sets ChaCha's 64-bit nonce; each stream is an independent
//!    keystream of the same key. Stream use:
//!    [`STREAM_LEFT`] = 0: the left track's white noise (its initial value first);
//!    [`STREAM_INCOHERENT`] = 1: the independent track `zg1'` of the PSD-preserving mode;
//!    [`STREAM_INIT_LEFT`] = 2 and [`STREAM_INIT_INCOHERENT`] = 3: the initial states of the
//!    coherence and Pade filters driven by stream 0 and by stream 1 (drawn from their
//!    stationary distribution conditional on the track's initial value). Keeping the filter
//!    states on their own streams means the left track of a seed is the same whatever the
//!    coherence profile, mode or delay mode (common random numbers across a study).
//! 3. **Uniform.** One `next_u64()` (two consecutive ChaCha `u32` words, the first as the
//!    low half) gives `u = (x >> 11) * 2^-53`, in `[0, 1)`, exactly representable.
//! 4. **Normal.** The ziggurat of Marsaglia & Tsang (2000) in Doornik's ZIGNOR form
//!    (2005), 128 blocks, `R = 3.442619855899`, `V = 9.91256303526217e-3`; the block edges
//!    `x_i` are computed once from `R` and `V` with `exp`/`ln` (see `ZigTable::build`).
//!    Each attempt takes one `next_u64()` `w`: block `i = w & 0x7F` (low 7 bits) and
//!    `u = 2 (w >> 11) 2^-53 - 1` in `[-1, 1)` (top 53 bits). If `|u| < x_{i+1}/x_i` the
//!    result is `u x_i`. Otherwise, block 0 draws from the tail beyond `R`: repeat
//!    `a = ln(u1)/R`, `b = ln(u2)` with `u1, u2 = ((w >> 11) + 1) 2^-53` in `(0, 1]` (one
//!    `next_u64()` each) until `-2 b >= a^2`, and return `R - a` (`a - R` if `u < 0`). Other
//!    blocks test the wedge with one more uniform `v` from step 3: accept `x = u x_i` if
//!    `f1 + v (f0 - f1) < 1`, `f0 = exp(-(x_i^2 - x^2)/2)`, `f1 = exp(-(x_{i+1}^2 - x^2)/2)`,
//!    else start a new attempt. About 98.8 % of the deviates take one `u64` and one
//!    multiplication.
//!
//! The mapping depends on `exp`/`ln` only in rare branches (wedges, tail, and the block
//! table's last bits), so it is the same on every IEEE-754 platform except, with
//! negligible probability, where a libm differs in the last bit exactly at a decision.

use std::sync::OnceLock;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::chacha::{BLOCK_WORDS, GROUP, Group, Keystream, blocks};

/// Stream of the left track's white noise (and of its initial value).
pub const STREAM_LEFT: u64 = 0;
/// Stream of the independent track `zg1'` of the PSD-preserving mode.
pub const STREAM_INCOHERENT: u64 = 1;
/// Stream of the initial states of the filters fed by the left track.
pub const STREAM_INIT_LEFT: u64 = 2;
/// Stream of the initial states of the filters fed by the independent track.
pub const STREAM_INIT_INCOHERENT: u64 = 3;

/// `2^-53`: the spacing of the uniform grid in `[0, 1)`.
const UNIT_53: f64 = 1.0 / (1u64 << 53) as f64;

/// Maps a `u64` to `[0, 1)` through its top 53 bits (step 3 of the module docs).
#[inline]
pub fn u64_to_unit(x: u64) -> f64 {
    (x >> 11) as f64 * UNIT_53
}

/// Number of ziggurat blocks.
const ZIG_C: usize = 128;
/// Start of the tail (right edge of the bottom block).
const ZIG_R: f64 = 3.442619855899;
/// Area of each block.
const ZIG_V: f64 = 9.91256303526217e-3;

/// Ziggurat block edges `x` (`x[0] = V / f(R)`, `x[1] = R`, ..., `x[128] = 0`) and the
/// ratios `r[i] = x[i+1] / x[i]`.
#[derive(Debug)]
struct ZigTable {
    x: [f64; ZIG_C + 1],
    r: [f64; ZIG_C],
}

impl ZigTable {
    fn build() -> Self {
        let mut x = [0.0; ZIG_C + 1];
        let mut f = (-0.5 * ZIG_R * ZIG_R).exp();
        x[0] = ZIG_V / f;
        x[1] = ZIG_R;
        for i in 2..ZIG_C {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + f).ln()).sqrt();
            f = (-0.5 * x[i] * x[i]).exp();
        }
        x[ZIG_C] = 0.0;
        let r = std::array::from_fn(|i| x[i + 1] / x[i]);
        Self { x, r }
    }

    /// The table, computed once (constant data, not random state).
    fn get() -> &'static ZigTable {
        static TABLE: OnceLock<ZigTable> = OnceLock::new();
        TABLE.get_or_init(ZigTable::build)
    }
}

/// `u64` words of one refill of a [`NormalStream`]: [`GROUP`] ChaCha blocks (1 KiB).
/// The buffer size changes no value: the words are the keystream's in order (`u64` =
/// little-endian pair of `u32`, first word low, as `rand_chacha`'s `next_u64`).
const BUF_WORDS: usize = GROUP * BLOCK_WORDS / 2;

/// A seeded stream of standard normal deviates (the module docs give the mapping).
#[derive(Debug, Clone)]
pub struct NormalStream {
    keystream: Keystream,
    /// Block counter of the next refill.
    counter: u64,
    /// The current group of blocks as `u64` words, in keystream order.
    buf: [u64; BUF_WORDS],
    /// Index of the next unused word of `buf`.
    pos: usize,
    table: &'static ZigTable,
}

impl NormalStream {
    /// The stream `stream` of the generator seeded with `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let key = ChaCha8Rng::seed_from_u64(seed).get_seed();
        Self {
            keystream: Keystream::new(&key, stream),
            counter: 0,
            buf: [0; BUF_WORDS],
            pos: BUF_WORDS,
            table: ZigTable::get(),
        }
    }

    /// The generator's next `u64` (step 3 of the module docs), from the buffer.
    #[inline(always)]
    fn next_u64(&mut self) -> u64 {
        if self.pos >= BUF_WORDS {
            self.refill();
        }
        let w = self.buf[self.pos];
        self.pos += 1;
        w
    }

    /// Refills the buffer with the keystream's next [`GROUP`] blocks: the `u64` word
    /// `8 b + j` of the buffer is the word pair `2j, 2j + 1` of block `b`.
    #[inline(never)]
    fn refill(&mut self) {
        let mut group: Group = [[0; GROUP]; BLOCK_WORDS];
        blocks(&self.keystream, self.counter, &mut group);
        for (b, words) in self.buf.chunks_exact_mut(BLOCK_WORDS / 2).enumerate() {
            for (j, w) in words.iter_mut().enumerate() {
                *w = u64::from(group[2 * j][b]) | u64::from(group[2 * j + 1][b]) << 32;
            }
        }
        self.counter = self.counter.wrapping_add(GROUP as u64);
        self.pos = 0;
    }

    /// Next uniform deviate in `[0, 1)`.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        u64_to_unit(self.next_u64())
    }

    /// Next uniform deviate in `(0, 1]`.
    #[inline]
    fn uniform_open0(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * UNIT_53
    }

    /// Fills `out` with the next `out.len()` standard normal deviates, in order.
    pub fn fill_normals(&mut self, out: &mut [f64]) {
        for x in out {
            *x = self.normal();
        }
    }

    /// Next standard normal deviate (ziggurat, module docs). The fast path (one `u64`,
    /// about 98.8 % of the deviates) is inlined; the rest is `normal_slow`.
    #[inline(always)]
    pub fn normal(&mut self) -> f64 {
        let t = self.table;
        let w = self.next_u64();
        let i = (w & 0x7F) as usize;
        let u = 2.0 * u64_to_unit(w) - 1.0;
        if u.abs() < t.r[i] {
            return u * t.x[i];
        }
        self.normal_slow(i, u)
    }

    /// The rest of the ziggurat attempt that drew block `i` and `u` and missed the
    /// rectangle: the tail (block 0) or the wedge test, then new attempts.
    #[inline(never)]
    fn normal_slow(&mut self, mut i: usize, mut u: f64) -> f64 {
        let t = self.table;
        loop {
            if i == 0 {
                return self.tail(u < 0.0);
            }
            let x = u * t.x[i];
            let f0 = (-0.5 * (t.x[i] * t.x[i] - x * x)).exp();
            let f1 = (-0.5 * (t.x[i + 1] * t.x[i + 1] - x * x)).exp();
            if f1 + self.uniform() * (f0 - f1) < 1.0 {
                return x;
            }
            let w = self.next_u64();
            i = (w & 0x7F) as usize;
            u = 2.0 * u64_to_unit(w) - 1.0;
            if u.abs() < t.r[i] {
                return u * t.x[i];
            }
        }
    }

    /// A deviate from the normal tail beyond `R` (Marsaglia 1964).
    #[cold]
    fn tail(&mut self, negative: bool) -> f64 {
        loop {
            let a = self.uniform_open0().ln() / ZIG_R;
            let b = self.uniform_open0().ln();
            if -2.0 * b >= a * a {
                return if negative { a - ZIG_R } else { ZIG_R - a };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed-to-sample mapping is a contract: these values were computed once by this
    /// code (rand_chacha 0.10.0, rand_core 0.10.1). A change means every stored study
    /// result that names a seed would silently change meaning.
    #[test]
    fn pinned_normals_of_seed_42() {
        let mut s0 = NormalStream::new(42, STREAM_LEFT);
        let got0: Vec<f64> = (0..4).map(|_| s0.normal()).collect();
        let mut s1 = NormalStream::new(42, STREAM_INCOHERENT);
        let got1: Vec<f64> = (0..2).map(|_| s1.normal()).collect();
        assert_eq!(got0, PINNED_STREAM0, "stream 0 mapping changed: {got0:?}");
        assert_eq!(got1, PINNED_STREAM1, "stream 1 mapping changed: {got1:?}");
    }

    const PINNED_STREAM0: [f64; 4] = [
        0.7298162244076054,
        2.436992784690939,
        -0.3667684037250807,
        0.32873013731747047,
    ];
    const PINNED_STREAM1: [f64; 2] = [1.0386203111932653, -1.3872892815426885];

    #[test]
    fn uniform_is_in_unit_interval_and_extremes_map_exactly() {
        assert_eq!(u64_to_unit(0), 0.0);
        assert_eq!(u64_to_unit(u64::MAX), 1.0 - UNIT_53);
        assert_eq!(u64_to_unit(1 << 63), 0.5);
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<f64> = {
            let mut s = NormalStream::new(7, 0);
            (0..8).map(|_| s.normal()).collect()
        };
        let b: Vec<f64> = {
            let mut s = NormalStream::new(7, 0);
            (0..8).map(|_| s.normal()).collect()
        };
        let c: Vec<f64> = {
            let mut s = NormalStream::new(7, 1);
            (0..8).map(|_| s.normal()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    /// Empirical CDF at a few points (including beyond the tail start R = 3.44) within
    /// 5 binomial standard errors of Phi.
    #[test]
    fn normal_cdf() {
        // Phi(x) for x = -3.5, -2, -1, 0, 0.5, 1.5, 3.44262 (R), 4.
        let pts: [(f64, f64); 8] = [
            (-3.5, 2.326_290_790_355_25e-4),
            (-2.0, 0.022_750_131_948_179_2),
            (-1.0, 0.158_655_253_931_457),
            (0.0, 0.5),
            (0.5, 0.691_462_461_274_013),
            (1.5, 0.933_192_798_731_142),
            (ZIG_R, 1.0 - 2.880_960_0e-4),
            (4.0, 0.999_968_328_758_167),
        ];
        let n = 2_000_000;
        let mut below = [0usize; 8];
        let mut s = NormalStream::new(99, 0);
        for _ in 0..n {
            let z = s.normal();
            for (b, (x, _)) in below.iter_mut().zip(pts) {
                if z < x {
                    *b += 1;
                }
            }
        }
        for (b, (x, p)) in below.iter().zip(pts) {
            let est = *b as f64 / n as f64;
            let se = (p * (1.0 - p) / n as f64).sqrt();
            assert!((est - p).abs() < 5.0 * se, "P(z < {x}) = {est}, want {p}");
        }
    }

    #[test]
    fn ziggurat_table_closes() {
        // Every block has area V: x[i] (f(x[i+1]) - f(x[i])) = V, and the top edge is 0.
        let t = ZigTable::get();
        let f = |x: f64| (-0.5 * x * x).exp();
        for i in 1..ZIG_C - 1 {
            let area = t.x[i] * (f(t.x[i + 1]) - f(t.x[i]));
            assert!((area / ZIG_V - 1.0).abs() < 1e-9, "block {i}: {area}");
        }
        // The top block [0, x[127]] x [f(x[127]), 1] closes the ziggurat.
        let top = t.x[ZIG_C - 1] * (1.0 - f(t.x[ZIG_C - 1]));
        assert!((top / ZIG_V - 1.0).abs() < 1e-6, "top block {top}");
    }

    #[test]
    fn normal_moments() {
        let mut s = NormalStream::new(1, 0);
        let n = 200_000;
        let (mut m1, mut m2, mut m4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = s.normal();
            m1 += z;
            m2 += z * z;
            m4 += z * z * z * z;
        }
        let nf = n as f64;
        let (m1, m2, m4) = (m1 / nf, m2 / nf, m4 / nf);
        // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the
        // variance, sqrt(96/n) = 0.022 for the 4th moment; 5 sigma bounds.
        assert!(m1.abs() < 0.012, "mean {m1}");
        assert!((m2 - 1.0).abs() < 0.016, "variance {m2}");
        assert!((m4 - 3.0).abs() < 0.11, "4th moment {m4}");
    }
}
