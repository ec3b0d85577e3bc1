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
/// [`Group`]): with AVX-512F in one pass of 16 blocks side by side, with AVX2 in two
/// passes of 8, else through `rand_chacha`.
pub(crate) fn blocks(ks: &Keystream, counter: u64, out: &mut Group) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above), the only
            // requirement of calling a `#[target_feature(enable = "avx512f")]` function.
            #[allow(unsafe_code)]
            return unsafe { avx512::blocks(ks, counter, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as above, for AVX2.
            #[allow(unsafe_code)]
            return unsafe { avx2::blocks(ks, counter, out) };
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

/// The input state of `L` blocks from `counter` on, word by word (`L` lanes each): the
/// block counter's low and high words per lane, the other words the same in every lane.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn initial_words<const L: usize>(ks: &Keystream, counter: u64) -> [[u32; L]; BLOCK_WORDS] {
    const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];
    let mut x = [[0; L]; BLOCK_WORDS];
    for (w, s) in x.iter_mut().zip(SIGMA.iter().chain(&ks.key)) {
        *w = [*s; L];
    }
    let [.., lo, hi, _, _] = &mut x;
    for (b, (lo, hi)) in lo.iter_mut().zip(hi).enumerate() {
        let block = counter.wrapping_add(b as u64);
        (*lo, *hi) = (block as u32, (block >> 32) as u32);
    }
    x[14] = [ks.stream as u32; L];
    x[15] = [(ks.stream >> 32) as u32; L];
    x
}

/// ChaCha's quarter round on the state words `a, b, c, d`, with the lane type's
/// `add` and `xor` functions and `rot!(v, k)` rotating each lane left by `k` bits.
#[cfg(target_arch = "x86_64")]
macro_rules! quarter_round {
    ($add:path, $xor:path, $rot:ident; $a:ident, $b:ident, $c:ident, $d:ident) => {
        $a = $add($a, $b);
        $d = $rot!($xor($d, $a), 16);
        $c = $add($c, $d);
        $b = $rot!($xor($b, $c), 12);
        $a = $add($a, $b);
        $d = $rot!($xor($d, $a), 8);
        $c = $add($c, $d);
        $b = $rot!($xor($b, $c), 7);
    };
}

/// ChaCha8's block function on the input state `input` (sixteen vectors, one block per
/// lane): four double rounds on sixteen locals (so they stay in registers), then the
/// addition of the input. The ops as in [`quarter_round`].
#[cfg(target_arch = "x86_64")]
macro_rules! chacha8 {
    ($add:path, $xor:path, $rot:ident; $input:expr) => {{
        let input = $input;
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
        for _ in 0..4 {
            // A double round: the columns, then the diagonals.
            quarter_round!($add, $xor, $rot; x0, x4, x8, x12);
            quarter_round!($add, $xor, $rot; x1, x5, x9, x13);
            quarter_round!($add, $xor, $rot; x2, x6, x10, x14);
            quarter_round!($add, $xor, $rot; x3, x7, x11, x15);
            quarter_round!($add, $xor, $rot; x0, x5, x10, x15);
            quarter_round!($add, $xor, $rot; x1, x6, x11, x12);
            quarter_round!($add, $xor, $rot; x2, x7, x8, x13);
            quarter_round!($add, $xor, $rot; x3, x4, x9, x14);
        }
        let x = [
            x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15,
        ];
        let mut words = input;
        for (w, x) in words.iter_mut().zip(x) {
            *w = $add(x, *w);
        }
        words
    }};
}

/// A lane module's `blocks` (the group in passes of `$lanes` blocks, one vector of
/// `$lanes` words per state word) and its unaligned `load` and `store` of `$lanes` words,
/// for the instruction set `$feature` with the vector type `$v` and its intrinsics; the
/// module defines `rot!(v, k)`.
#[cfg(target_arch = "x86_64")]
macro_rules! lane_blocks {
    ($feature:literal, $v:ty, $lanes:literal, $zero:path, $add:path, $xor:path,
     $load:path, $store:path) => {
        /// [`super::blocks`] with this module's instruction set.
        #[target_feature(enable = $feature)]
        pub(super) fn blocks(ks: &Keystream, counter: u64, out: &mut Group) {
            for first in (0..GROUP).step_by($lanes) {
                let mut input = [$zero(); BLOCK_WORDS];
                let words = initial_words::<$lanes>(ks, counter.wrapping_add(first as u64));
                for (v, w) in input.iter_mut().zip(&words) {
                    *v = load(w);
                }
                let words = chacha8!($add, $xor, rot; input);
                for (o, w) in out.iter_mut().zip(words) {
                    let lanes: &mut [u32; $lanes] = (&mut o[first..first + $lanes])
                        .try_into()
                        .expect("a pass fills whole lanes of the group");
                    store(lanes, w);
                }
            }
        }

        /// The words of `a` as a vector.
        #[target_feature(enable = $feature)]
        fn load(a: &[u32; $lanes]) -> $v {
            // SAFETY: `a` is as many readable `u32` as the vector has lanes, what the
            // unaligned load reads.
            #[allow(unsafe_code)]
            unsafe {
                $load(a.as_ptr().cast())
            }
        }

        /// Writes the words of `v` to `a`.
        #[target_feature(enable = $feature)]
        fn store(a: &mut [u32; $lanes], v: $v) {
            // SAFETY: `a` is as many writable `u32` as the vector has lanes, what the
            // unaligned store writes.
            #[allow(unsafe_code)]
            unsafe {
                $store(a.as_mut_ptr().cast(), v)
            }
        }
    };
}

/// 16 lanes: one `__m512i` per state word, the whole group in one pass.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{BLOCK_WORDS, GROUP, Group, Keystream, initial_words};
    use std::arch::x86_64::{
        __m512i, _mm512_add_epi32, _mm512_loadu_epi32, _mm512_rol_epi32, _mm512_setzero_si512,
        _mm512_storeu_epi32, _mm512_xor_si512,
    };

    /// Rotates each lane left by `k` bits.
    macro_rules! rot {
        ($v:expr, $k:literal) => {
            _mm512_rol_epi32::<$k>($v)
        };
    }

    lane_blocks!(
        "avx512f",
        __m512i,
        16,
        _mm512_setzero_si512,
        _mm512_add_epi32,
        _mm512_xor_si512,
        _mm512_loadu_epi32,
        _mm512_storeu_epi32
    );
}

/// 8 lanes: one `__m256i` per state word, the group in two passes of 8 blocks.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{BLOCK_WORDS, GROUP, Group, Keystream, initial_words};
    use std::arch::x86_64::{
        __m256i, _mm256_add_epi32, _mm256_loadu_si256, _mm256_or_si256, _mm256_setzero_si256,
        _mm256_shuffle_epi8, _mm256_slli_epi32, _mm256_srli_epi32, _mm256_storeu_si256,
        _mm256_xor_si256,
    };

    /// Rotates each lane left by `k` bits: a byte shuffle for 16 and 8, else two shifts.
    macro_rules! rot {
        ($v:expr, 16) => {
            _mm256_shuffle_epi8($v, load(&BYTE_ROTATION_2))
        };
        ($v:expr, 8) => {
            _mm256_shuffle_epi8($v, load(&BYTE_ROTATION_1))
        };
        ($v:expr, $k:literal) => {{
            let v = $v;
            _mm256_or_si256(
                _mm256_slli_epi32::<$k>(v),
                _mm256_srli_epi32::<{ 32 - $k }>(v),
            )
        }};
    }

    /// The `pshufb` patterns that rotate each 32-bit lane left by 2 bytes (16 bits) and
    /// by 1 byte (8 bits).
    const BYTE_ROTATION_2: [u32; 8] = byte_rotation(2);
    const BYTE_ROTATION_1: [u32; 8] = byte_rotation(1);

    /// The `pshufb` pattern that rotates each 32-bit lane left by `n` bytes, as 8 words:
    /// byte `i` of lane `j` takes byte `(i - n) mod 4` of the same lane (the pattern's
    /// byte indices count within each 128-bit half, so lane `j` starts at `4 (j mod 4)`).
    const fn byte_rotation(n: u32) -> [u32; 8] {
        let mut words = [0; 8];
        let mut j = 0;
        while j < 8 {
            let mut i = 0;
            while i < 4 {
                words[j] |= (4 * (j as u32 % 4) + (i + 4 - n) % 4) << (8 * i);
                i += 1;
            }
            j += 1;
        }
        words
    }

    lane_blocks!(
        "avx2",
        __m256i,
        8,
        _mm256_setzero_si256,
        _mm256_add_epi32,
        _mm256_xor_si256,
        _mm256_loadu_si256,
        _mm256_storeu_si256
    );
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
            assert_eq!(
                in_order(&g),
                want,
                "seed {seed} stream {stream} at {counter}"
            );
            // The fallback, and each SIMD path the CPU has, give the same words.
            let mut fallback = [[0; GROUP]; BLOCK_WORDS];
            blocks_rand_chacha(&ks, counter, &mut fallback);
            assert_eq!(fallback, g);
            #[cfg(target_arch = "x86_64")]
            {
                type Path = unsafe fn(&Keystream, u64, &mut Group);
                let paths: [(&str, bool, Path); 2] = [
                    (
                        "AVX2",
                        std::arch::is_x86_feature_detected!("avx2"),
                        avx2::blocks,
                    ),
                    (
                        "AVX-512F",
                        std::arch::is_x86_feature_detected!("avx512f"),
                        avx512::blocks,
                    ),
                ];
                for (name, supported, path) in paths {
                    if !supported {
                        eprintln!("NOTE: no {name} here, its ChaCha path is not tested");
                        continue;
                    }
                    let mut p = [[0; GROUP]; BLOCK_WORDS];
                    // SAFETY: the CPU supports the path's instruction set (checked
                    // just above), the only requirement of calling it.
                    #[allow(unsafe_code)]
                    unsafe {
                        path(&ks, counter, &mut p)
                    };
                    assert_eq!(p, g, "{name}");
                }
            }
        }
    }
}
