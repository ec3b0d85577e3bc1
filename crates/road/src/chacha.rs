//! The ChaCha8 keystream, many blocks at once in SIMD lanes.
//!
//! Bit-identical to `rand_chacha::ChaCha8Rng` (the generator of [`crate::rng`]): the same
//! state layout (Bernstein's variant: words 0-3 the constant `"expand 32-byte k"`, 4-11
//! the key, 12-13 the 64-bit block counter, low word first, 14-15 the 64-bit stream, low
//! word first), four double rounds and the final addition of the input. The keystream is
//! a pure function of key, stream and block index, so computing [`GROUP`] consecutive
//! blocks side by side, one block per SIMD lane (state word `i` of block `b` in
//! `out[i][b]`), changes no word: it only lets one AVX-512 instruction advance 16 blocks
//! where `rand_chacha` advances 4. The key itself still comes from `rand_chacha`'s
//! `seed_from_u64` (see [`crate::rng`]).

/// Blocks per call of [`blocks`]: 16 (one AVX-512 register per state word).
pub(crate) const GROUP: usize = 16;

/// 32-bit words of one ChaCha block.
pub(crate) const BLOCK_WORDS: usize = 16;

/// `GROUP` blocks, word-major: `out[i][b]` is word `i` of block `b` of the group.
pub(crate) type Group = [[u32; GROUP]; BLOCK_WORDS];

/// The key and stream of one keystream (the counter is an argument of [`blocks`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Keystream {
    /// State words 4-11, the key as eight little-endian `u32`.
    pub key: [u32; 8],
    /// State words 14-15: the stream (ChaCha's 64-bit nonce).
    pub stream: u64,
}

impl Keystream {
    /// The keystream of a 32-byte key (`rand_chacha`'s seed) and a stream.
    pub fn new(key: &[u8; 32], stream: u64) -> Self {
        let key = std::array::from_fn(|i| {
            u32::from_le_bytes([key[4 * i], key[4 * i + 1], key[4 * i + 2], key[4 * i + 3]])
        });
        Self { key, stream }
    }
}

/// Writes blocks `counter .. counter + GROUP` of `ks` into `out` (word-major, see
/// [`Group`]): with AVX-512F in one pass of 16 blocks side by side, else through
/// `rand_chacha` (whose AVX2 code advances 4 blocks at a time).
pub(crate) fn blocks(ks: &Keystream, counter: u64, out: &mut Group) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above), the only
            // requirement of calling a `#[target_feature(enable = "avx512f")]` function.
            #[allow(unsafe_code)]
            return unsafe { avx512::blocks(ks, counter, out) };
        }
    }
    blocks_rand_chacha(ks, counter, out);
}

/// [`blocks`] through `rand_chacha`: its keystream from block `counter`, transposed.
fn blocks_rand_chacha(ks: &Keystream, counter: u64, out: &mut Group) {
    use rand::{Rng, SeedableRng};
    let mut seed = [0u8; 32];
    for (b, w) in seed.chunks_exact_mut(4).zip(ks.key) {
        b.copy_from_slice(&w.to_le_bytes());
    }
    let mut rng = rand_chacha::ChaCha8Rng::from_seed(seed);
    rng.set_stream(ks.stream);
    rng.set_word_pos(u128::from(counter) * BLOCK_WORDS as u128);
    for b in 0..GROUP {
        for word in out.iter_mut() {
            word[b] = rng.next_u32();
        }
    }
}

/// The 16-lane block function: one `__m512i` per state word, 16 blocks per pass.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{BLOCK_WORDS, GROUP, Group, Keystream};
    use std::arch::x86_64::{
        __m512i, _mm512_add_epi32, _mm512_loadu_epi32, _mm512_rol_epi32, _mm512_set1_epi32,
        _mm512_storeu_epi32, _mm512_xor_si512,
    };

    /// [`super::blocks`] with AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) fn blocks(ks: &Keystream, counter: u64, out: &mut Group) {
        const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];
        let splat = |w: u32| _mm512_set1_epi32(w as i32);
        let (mut lo, mut hi) = ([0u32; GROUP], [0u32; GROUP]);
        for (b, (lo, hi)) in lo.iter_mut().zip(&mut hi).enumerate() {
            let block = counter.wrapping_add(b as u64);
            (*lo, *hi) = (block as u32, (block >> 32) as u32);
        }
        let k = ks.key;
        let input: [__m512i; BLOCK_WORDS] = [
            splat(SIGMA[0]),
            splat(SIGMA[1]),
            splat(SIGMA[2]),
            splat(SIGMA[3]),
            splat(k[0]),
            splat(k[1]),
            splat(k[2]),
            splat(k[3]),
            splat(k[4]),
            splat(k[5]),
            splat(k[6]),
            splat(k[7]),
            load(&lo),
            load(&hi),
            splat(ks.stream as u32),
            splat((ks.stream >> 32) as u32),
        ];
        let [
            mut x0,
            mut x1,
            mut x2,
            mut x3,
            mut x4,
            mut x5,
            mut x6,
            mut x7,
            mut x8,
            mut x9,
            mut x10,
            mut x11,
            mut x12,
            mut x13,
            mut x14,
            mut x15,
        ] = input;
        // ChaCha's quarter round on four state words, in every lane.
        macro_rules! quarter_round {
            ($a:ident, $b:ident, $c:ident, $d:ident) => {
                $a = _mm512_add_epi32($a, $b);
                $d = _mm512_rol_epi32::<16>(_mm512_xor_si512($d, $a));
                $c = _mm512_add_epi32($c, $d);
                $b = _mm512_rol_epi32::<12>(_mm512_xor_si512($b, $c));
                $a = _mm512_add_epi32($a, $b);
                $d = _mm512_rol_epi32::<8>(_mm512_xor_si512($d, $a));
                $c = _mm512_add_epi32($c, $d);
                $b = _mm512_rol_epi32::<7>(_mm512_xor_si512($b, $c));
            };
        }
        for _ in 0..4 {
            // A double round: the columns, then the diagonals.
            quarter_round!(x0, x4, x8, x12);
            quarter_round!(x1, x5, x9, x13);
            quarter_round!(x2, x6, x10, x14);
            quarter_round!(x3, x7, x11, x15);
            quarter_round!(x0, x5, x10, x15);
            quarter_round!(x1, x6, x11, x12);
            quarter_round!(x2, x7, x8, x13);
            quarter_round!(x3, x4, x9, x14);
        }
        let x = [
            x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15,
        ];
        for ((o, w), w0) in out.iter_mut().zip(x).zip(input) {
            store(o, _mm512_add_epi32(w, w0));
        }
    }

    /// The 16 words of `a` as a vector.
    #[target_feature(enable = "avx512f")]
    fn load(a: &[u32; GROUP]) -> __m512i {
        // SAFETY: `a` is 16 readable `u32`, what the unaligned load reads.
        #[allow(unsafe_code)]
        unsafe {
            _mm512_loadu_epi32(a.as_ptr().cast())
        }
    }

    /// Writes the 16 words of `v` to `a`.
    #[target_feature(enable = "avx512f")]
    fn store(a: &mut [u32; GROUP], v: __m512i) {
        // SAFETY: `a` is 16 writable `u32`, what the unaligned store writes.
        #[allow(unsafe_code)]
        unsafe {
            _mm512_storeu_epi32(a.as_mut_ptr().cast(), v)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `rand_chacha`'s words from block `counter` on, in keystream order.
    fn reference(seed: u64, stream: u64, counter: u64, words: usize) -> Vec<u32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        rng.set_word_pos(u128::from(counter) * BLOCK_WORDS as u128);
        (0..words).map(|_| rng.next_u32()).collect()
    }

    /// The group in keystream order (block by block).
    fn in_order(g: &Group) -> Vec<u32> {
        (0..GROUP)
            .flat_map(|b| (0..BLOCK_WORDS).map(move |i| g[i][b]))
            .collect()
    }

    #[test]
    fn keystream_equals_rand_chacha() {
        // Counters near 2^32 cross the carry into word 13.
        for (seed, stream, counter) in [
            (0, 0, 0),
            (42, 1, 16),
            (7, 3, (1 << 32) - 5),
            (u64::MAX, u64::MAX, 12_345),
        ] {
            let key = ChaCha8Rng::seed_from_u64(seed).get_seed();
            let ks = Keystream::new(&key, stream);
            let want = reference(seed, stream, counter, GROUP * BLOCK_WORDS);
            let mut g = [[0; GROUP]; BLOCK_WORDS];
            blocks(&ks, counter, &mut g);
            assert_eq!(in_order(&g), want, "seed {seed} stream {stream} at {counter}");
            // The fallback gives the same words as the dispatched path.
            let mut fallback = [[0; GROUP]; BLOCK_WORDS];
            blocks_rand_chacha(&ks, counter, &mut fallback);
            assert_eq!(fallback, g);
        }
    }
}
