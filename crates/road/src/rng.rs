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
//!    function as value-breaking.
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
//! 4. **Normal.** Marsaglia's polar method: take `u1, u2` as above, `v1 = 2 u1 - 1`,
//!    `v2 = 2 u2 - 1`, `r2 = v1^2 + v2^2`; reject unless `0 < r2 < 1`; then
//!    `m = sqrt(-2 ln(r2) / r2)` and the pair `(v1 m, v2 m)` is returned in that order (the
//!    second is kept for the next call).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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

/// A seeded stream of standard normal deviates (the module docs give the mapping).
#[derive(Debug, Clone)]
pub struct NormalStream {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl NormalStream {
    /// The stream `stream` of the generator seeded with `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self { rng, spare: None }
    }

    /// Next uniform deviate in `[0, 1)`.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        u64_to_unit(self.rng.next_u64())
    }

    /// Next standard normal deviate (Marsaglia polar method).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let v1 = 2.0 * self.uniform() - 1.0;
            let v2 = 2.0 * self.uniform() - 1.0;
            let r2 = v1 * v1 + v2 * v2;
            if r2 < 1.0 && r2 > 0.0 {
                let m = (-2.0 * r2.ln() / r2).sqrt();
                self.spare = Some(v2 * m);
                return v1 * m;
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
        0.12793483831474636,
        0.31669663200296094,
        -1.095928063849364,
        1.925649042090921,
    ];
    const PINNED_STREAM1: [f64; 2] = [0.5227595332212347, -0.803194188035024];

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
