//! Points in the unit hypercube for sampling uncertain parameters: plain random, Latin
//! hypercube, scrambled Sobol' points, and Morris trajectories. Pure functions of a seed
//! and an index, free of I/O; each point is computed on its own (random access), so
//! every job of a study draws its values without reference to the others.
//!
//! - [`sobol_point`]: Sobol' (1967) points in Gray-code order (Antonov & Saleev 1979)
//!   with the direction numbers of Joe & Kuo (2008), file `new-joe-kuo-6.21201`,
//!   dimensions 1..=[`SOBOL_MAX_DIM`] (embedded, `design/new-joe-kuo-6.21201.txt`).
//! - [`scrambled_sobol`]: the same points under nested uniform (Owen 1995) scrambling in
//!   the hash-based form of Burley (2020), seeded per dimension; a scrambled set keeps
//!   the (t,m,s)-net property of the unscrambled one.
//! - [`LatinHypercube`]: McKay, Beckman & Conover (1979), one permutation per dimension.
//! - [`morris_trajectories`]: Morris (1991) one-at-a-time trajectories on a p-level grid,
//!   optionally the most spread r of a pool by Campolongo, Cariboni & Saltelli (2007).

use std::sync::OnceLock;

use crate::seed::mix;

/// Most dimensions the embedded direction numbers cover.
pub const SOBOL_MAX_DIM: usize = 128;

/// Bits of a Sobol' coordinate (points are multiples of 2^-32; at most 2^32 points).
const BITS: usize = 32;

/// Joe & Kuo (2008), new-joe-kuo-6.21201, lines d = 2..=128: `d s a m_1 .. m_s`.
/// Source: <https://web.maths.unsw.edu.au/~fkuo/sobol/> (S. Joe and F. Y. Kuo,
/// "Constructing Sobol sequences with better two-dimensional projections", SIAM J. Sci.
/// Comput. 30, 2635-2654, 2008).
const JOE_KUO: &str = include_str!("new-joe-kuo-6.21201.txt");

/// The direction numbers V_1..V_32 (scaled to 32 bits) of every dimension.
fn directions() -> &'static [[u32; BITS]] {
    static V: OnceLock<Vec<[u32; BITS]>> = OnceLock::new();
    V.get_or_init(|| {
        let mut all = Vec::with_capacity(SOBOL_MAX_DIM);
        // Dimension 1: all m_i = 1 (the van der Corput sequence).
        all.push(std::array::from_fn(|i| 1u32 << (BITS - 1 - i)));
        for line in JOE_KUO.lines().skip(1) {
            let n: Vec<u32> = line
                .split_whitespace()
                .map(|w| w.parse().unwrap_or(0))
                .collect();
            let (s, a, m) = (n[1] as usize, n[2], &n[3..]);
            let mut v = [0u32; BITS];
            for i in 0..BITS {
                v[i] = if i < s {
                    m[i] << (BITS - 1 - i)
                } else {
                    // Bratley & Fox (1988) recurrence, as in Joe & Kuo's sobol.cc.
                    let mut x = v[i - s] ^ (v[i - s] >> s);
                    for k in 1..s {
                        if (a >> (s - 1 - k)) & 1 == 1 {
                            x ^= v[i - k];
                        }
                    }
                    x
                };
            }
            all.push(v);
        }
        all
    })
}

/// Coordinate `dim` (0-based, < [`SOBOL_MAX_DIM`]) of Sobol' point `index` (the first is
/// 0), as a 32-bit integer: the point is `x / 2^32`. Gray-code order, so the first 2^m
/// points are those of Joe & Kuo's generator.
pub fn sobol_point(index: u64, dim: usize) -> u32 {
    let v = &directions()[dim];
    let gray = index ^ (index >> 1);
    (0..BITS)
        .filter(|&b| (gray >> b) & 1 == 1)
        .fold(0u32, |x, b| x ^ v[b])
}

/// Burley (2020), "Practical hash-based Owen scrambling", JCGT 9(4), eq. of
/// `laine_karras_permutation`: bit j of the result depends only on bits 0..=j of `x`.
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform scrambling of a 32-bit coordinate (Burley 2020): the digit at depth j
/// (from the most significant) is permuted by a function of the digits above it only,
/// which is Owen's nested scramble.
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// The scrambling seed of dimension `dim` under study seed `seed`.
fn dim_seed(seed: u64, dim: usize) -> u32 {
    (mix(seed ^ mix(0x0053_4F42_4F4C ^ dim as u64)) >> 32) as u32 // "SOBOL"
}

/// Coordinate `dim` of scrambled Sobol' point `index` in the open interval (0, 1): the
/// scrambled 32-bit value plus half its last digit, so no coordinate is 0 or 1 and an
/// inverse CDF stays finite.
pub fn scrambled_sobol(seed: u64, index: u64, dim: usize) -> f64 {
    let x = owen_scramble(sobol_point(index, dim), dim_seed(seed, dim));
    (f64::from(x) + 0.5) / 2f64.powi(BITS as i32)
}

/// A uniform number in (0, 1) that is a pure function of `(seed, index, dim)`.
pub fn random_unit(seed: u64, index: u64, dim: usize) -> f64 {
    let x = mix(seed ^ mix(index ^ mix(0x5241_4E44 ^ dim as u64))); // "RAND"
    ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// A Latin hypercube of `n` points in `dims` dimensions: coordinate d of point i is
/// `(pi_d(i) + v) / n`, pi_d a permutation of 0..n (Fisher-Yates, seeded) and v uniform
/// in (0, 1), so each of the n strata of every axis holds exactly one point.
#[derive(Debug, Clone)]
pub struct LatinHypercube {
    seed: u64,
    n: u64,
    perms: Vec<Vec<u32>>,
}

impl LatinHypercube {
    /// The design of `n` (< 2^32) points in `dims` dimensions under `seed`.
    pub fn new(seed: u64, n: u64, dims: usize) -> Self {
        let perms = (0..dims)
            .map(|d| {
                let mut p: Vec<u32> = (0..n as u32).collect();
                let mut state = mix(seed ^ mix(0x004C_4853 ^ d as u64)); // "LHS"
                for i in (1..p.len()).rev() {
                    state = mix(state);
                    // Lemire's multiply-shift: unbiased enough for n << 2^32.
                    let j = ((u128::from(state >> 32) * (i as u128 + 1)) >> 32) as usize;
                    p.swap(i, j);
                }
                p
            })
            .collect();
        Self { seed, n, perms }
    }

    /// Coordinate `dim` of point `index`, in (0, 1).
    pub fn point(&self, index: u64, dim: usize) -> f64 {
        let stratum = f64::from(self.perms[dim][index as usize]);
        (stratum + random_unit(self.seed, index, dim)) / self.n as f64
    }
}

/// One Morris trajectory: `dims + 1` points of a p-level grid, each differing from the
/// one before in one coordinate by +-delta.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The points, `dims + 1` of them, each `dims` coordinates in [0, 1].
    pub points: Vec<Vec<f64>>,
    /// `moved[t]`: the coordinate that changes from point t to point t + 1.
    pub moved: Vec<usize>,
}

/// The Morris step for `levels` grid levels: `p / (2 (p - 1))` (Morris 1991).
pub fn morris_delta(levels: u32) -> f64 {
    f64::from(levels) / (2.0 * f64::from(levels - 1))
}

/// A random trajectory (Morris 1991, the randomised B* matrix): a start point on the
/// grid {0, 1/(p-1), .., 1}, a random direction per coordinate, coordinates moved once
/// each in a random order. `levels` is even and >= 2.
fn trajectory(seed: u64, index: u64, dims: usize, levels: u32) -> Trajectory {
    let delta = morris_delta(levels);
    let step = 1.0 / f64::from(levels - 1);
    // Start levels 0 .. p/2 - 1 keep x + delta on the grid (delta = (p/2) step).
    let starts = u64::from(levels / 2);
    let mut state = mix(seed ^ mix(0x4D4F_5252_4953 ^ index)); // "MORRIS"
    let mut next = || {
        state = mix(state);
        state
    };
    let mut x: Vec<f64> = (0..dims)
        .map(|_| {
            let base = (next() % starts) as f64 * step;
            if next() & 1 == 1 { base + delta } else { base }
        })
        .collect();
    let mut order: Vec<usize> = (0..dims).collect();
    for i in (1..dims).rev() {
        order.swap(i, (next() % (i as u64 + 1)) as usize);
    }
    let mut points = vec![x.clone()];
    for &i in &order {
        // A coordinate that started high moves down, one that started low moves up.
        x[i] = if x[i] + delta <= 1.0 + 1e-12 {
            x[i] + delta
        } else {
            x[i] - delta
        };
        points.push(x.clone());
    }
    Trajectory {
        points,
        moved: order,
    }
}

/// Campolongo et al. (2007), eq. (3): the spread of two trajectories, the sum of the
/// Euclidean distances between all their points.
fn spread(a: &Trajectory, b: &Trajectory) -> f64 {
    a.points
        .iter()
        .flat_map(|p| b.points.iter().map(move |q| (p, q)))
        .map(|(p, q)| {
            p.iter()
                .zip(q)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt()
        })
        .sum()
}

/// `r` Morris trajectories in `dims` dimensions on a `levels`-level grid. With
/// `pool > r`, `pool` random trajectories are drawn and r of them kept by the
/// Campolongo (2007) criterion (the sum of squared pairwise spreads), chosen greedily
/// (the farthest pair first, then the trajectory that adds most); else the first r.
pub fn morris_trajectories(
    seed: u64,
    r: usize,
    pool: usize,
    dims: usize,
    levels: u32,
) -> Vec<Trajectory> {
    let m = pool.max(r);
    let all: Vec<Trajectory> = (0..m as u64)
        .map(|i| trajectory(seed, i, dims, levels))
        .collect();
    if m == r {
        return all;
    }
    let mut d = vec![0.0; m * m];
    for i in 0..m {
        for j in i + 1..m {
            let s = spread(&all[i], &all[j]);
            d[i * m + j] = s;
            d[j * m + i] = s;
        }
    }
    let (mut best, mut first) = (f64::NEG_INFINITY, (0, 1));
    for i in 0..m {
        for j in i + 1..m {
            if d[i * m + j] > best {
                best = d[i * m + j];
                first = (i, j);
            }
        }
    }
    let mut chosen = vec![first.0, first.1];
    while chosen.len() < r {
        let gain = |c: usize| chosen.iter().map(|&s| d[c * m + s].powi(2)).sum::<f64>();
        let next = (0..m)
            .filter(|c| !chosen.contains(c))
            .max_by(|&a, &b| gain(a).total_cmp(&gain(b)))
            .unwrap_or(0);
        chosen.push(next);
    }
    chosen.sort_unstable();
    chosen.into_iter().map(|i| all[i].clone()).collect()
}

#[cfg(test)]
mod tests;
