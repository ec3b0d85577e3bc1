//! Subset simulation on n-dimensional standard normal space.
//!
//! # Levels (Au & Beck 2001, section 3)
//!
//! The event `F = {u : metric(u) > b}` is written as the nested events
//! `F_j = {metric > b_j}`, `b_1 < b_2 < ... < b_m = b`, so `P(F) = prod_j P(F_j | F_{j-1})`.
//! Level 0 draws `N = samples_per_level` independent samples of `u ~ N(0, I_n)`. At every
//! level the `N` samples' metrics are sorted; if at least `N_c = p0 N` of them exceed `b`
//! the level is the last, with conditional probability `#{metric > b} / N`. Otherwise the
//! intermediate threshold `b_{j+1}` is the midpoint of the `N_c`-th and `(N_c + 1)`-th
//! largest metric (the `p0` quantile), the conditional probability is
//! `#{metric > b_{j+1}} / N` (`= p0` without ties), and the samples above `b_{j+1}` seed
//! the Markov chains of the next level; each chain runs until the level holds `N`
//! samples again (seed included; `1 / p0` per chain without ties). The estimate is the
//! product of the levels' conditional probabilities, `p0^(m-1) N_m / N`.
//!
//! # Conditional sampler: adaptive conditional sampling (pCN)
//!
//! Papaioannou et al. (2015), "MCMC algorithms for subset simulation", Prob. Eng. Mech.
//! 41, 89-103, section 4 (conditional sampling) and Algorithm 5 (its adaptive scaling).
//! From the chain's state `u`, the candidate is `v_k = rho_k u_k + sigma_k xi_k`,
//! `xi ~ N(0, I)`, `rho_k = sqrt(1 - sigma_k^2)`: a preconditioned Crank-Nicolson step,
//! reversible with respect to `N(0, I)` itself, so it is accepted exactly when
//! `metric(v) > b_j` (no density ratio, one metric evaluation per step). Unlike the
//! component-wise modified Metropolis of Au & Beck, its acceptance rate does not fall
//! with the dimension (Papaioannou et al. show it unchanged from n = 10 to 10^3; here
//! n = 10^4 is tested), which matters here: a road's `u` has thousands of components.
//! Scaling: `sigma_k = min(1, lambda sigma_hat_k)`, `sigma_hat_k` the sample standard
//! deviation of component k over the level's seeds; the chains run in groups of
//! `ceil(0.1 N_c)`, and after group `i = 1, 2, ...` with mean acceptance rate `a_i`,
//! `ln lambda <- ln lambda + (a_i - 0.44) / sqrt(i)` (target 0.44; `lambda = 0.6` at
//! level 1, then carried from level to level).
//!
//! # Coefficient of variation and interval
//!
//! Per level (Au & Beck 2001 eqs (19)-(29); Zuev 2015, "Subset simulation method for rare
//! event estimation: an introduction", eqs (25)-(29)):
//! `delta_j^2 = (1 - P_j) / (N P_j) (1 + gamma_j)`, with the chains' correlation factor
//! `gamma_j = 2 sum_{k>=1} (n_k / N) rho_j(k)`, `rho_j(k) = R_j(k) / R_j(0)`,
//! `R_j(k) = (1 / n_k) sum_chains sum_l I_l I_{l+k} - P_j^2`, `R_j(0) = P_j (1 - P_j)`, where
//! `I_l` is the indicator of the level's next event on the chain's `l`-th sample and
//! `n_k` the number of sample pairs at lag `k` (`N - k N_c` for equal chains, which gives
//! Zuev's weight `1 - k N_c / N`). Level 0 is direct Monte Carlo (`gamma_0 = 0`). The
//! total `delta^2 = sum_j delta_j^2` neglects the correlation between levels (Au & Beck
//! 2001, eq (30): a lower bound; they show it is close in their examples).
//!
//! The 95 % interval is lognormal with that CoV: `P exp(+-1.96 s)`, `s^2 = ln(1 + delta^2)`
//! (the estimator is a product of level ratios, so its logarithm is the sum that is
//! near normal). A zero estimate (no sample above `b` at `max_levels`) has no CoV and
//! the interval `[0, P_{m-1} (1 - 0.025^(1/N))]`, the one-sided 97.5 % Clopper-Pearson
//! bound of 0 in `N` times the probability of the last level reached.
//!
//! # Determinism
//!
//! Sample `i` of level 0 and chain `c` of level `j >= 1` draw from
//! `NormalStream::new(seed, j << 32 | i)`; the parallel map over samples (level 0) and
//! over the chains of a group is collected in index order, and the scaling is updated
//! between groups, so the result does not depend on the thread count.

use std::sync::Arc;

use rayon::prelude::*;
use rollsweep_road::rng::NormalStream;
use serde::{Deserialize, Serialize};

/// Which sample a metric evaluation is: level `level`, position `index` in that level's
/// `N` samples (chain-major: a chain's samples are consecutive, its seed first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Level (0: direct Monte Carlo).
    pub level: usize,
    /// Position in the level's samples.
    pub index: usize,
}

/// A performance function on n-dimensional standard normal space; the event is
/// `metric(u) > threshold`.
pub trait LimitState: Sync {
    /// The dimension `n` of `u`.
    fn dimension(&self) -> usize;
    /// The metric at `u`, evaluated as run `run`. A run that must not count (failed, or
    /// outside the model's range) returns `f64::NEG_INFINITY` (NaN is read the same way):
    /// it is in no event, seeds no chain and a chain never moves to it.
    fn metric(&self, u: &[f64], run: Run) -> f64;
    /// The point of level-0 sample `index` (direct Monte Carlo). Default: `n` deviates
    /// of `NormalStream::new(seed, index)`; the vehicle's cells use their crude Monte
    /// Carlo roads instead, so that level 0 is the ordinary study.
    fn initial_point(&self, index: usize, seed: u64) -> Vec<f64> {
        let mut u = vec![0.0; self.dimension()];
        NormalStream::new(seed, stream(0, index)).fill_normals(&mut u);
        u
    }
}

/// The algorithm's parameters (Au & Beck's `N` and `p0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubsetOptions {
    /// Event: metric > `threshold`.
    pub threshold: f64,
    /// Samples per level `N` (>= 2).
    pub samples_per_level: usize,
    /// Target conditional probability `p0` of a level, in (0, 0.5]; `N p0` must be a
    /// whole number >= 1 (0.1 is Au & Beck's and Zuev's recommendation).
    pub level_probability: f64,
    /// Largest number of levels `m` (>= 1): the smallest probability reachable is about
    /// `p0^(m-1) / N`.
    pub max_levels: usize,
    /// Seed of every random number (module docs, Determinism).
    pub seed: u64,
}

impl SubsetOptions {
    /// `N_c = N p0`, the seeds (chains) per level.
    pub fn seeds_per_level(&self) -> usize {
        ((self.samples_per_level as f64 * self.level_probability).round() as usize)
            .clamp(1, self.samples_per_level - 1)
    }
}

/// One level of a subset simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// The threshold whose conditional exceedance this level estimates: the intermediate
    /// `b_{j+1}`, or the target threshold at the last level.
    pub threshold: f64,
    /// `P(metric > threshold | metric > previous threshold)`.
    pub conditional_probability: f64,
    /// `P(metric > threshold)`: the product of the conditional probabilities so far.
    pub probability: f64,
    /// CoV of `probability` (the levels' `delta_j^2` summed so far; `None` once it is 0).
    pub probability_cov: Option<f64>,
    /// Accepted fraction of the chains' candidates that made this level's samples
    /// (`None` at level 0, which is direct Monte Carlo).
    pub acceptance_rate: Option<f64>,
    /// Metric evaluations made at this level (`N` at level 0, `N - N_c` later: the seeds
    /// are reused).
    pub runs: usize,
    /// The chains' correlation factor `gamma_j` (0 at level 0).
    pub gamma: f64,
}

/// Why a subset simulation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// At least `N_c` samples of the last level exceed the threshold.
    Reached,
    /// `max_levels` levels ran without reaching the threshold; the last level's estimate
    /// is used (it may be 0).
    MaxLevels,
    /// No sample of a level exceeds its intermediate threshold (a plateau of the metric,
    /// e.g. every sample failed): the estimate is 0.
    Plateau,
}

/// The estimate of `P(metric > threshold)` and its levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubsetResult {
    /// The estimate.
    pub p: f64,
    /// Its coefficient of variation (module docs; `None` for a zero estimate).
    pub cov: Option<f64>,
    /// Lower end of the 95 % interval.
    pub p_lo: f64,
    /// Upper end of the 95 % interval.
    pub p_hi: f64,
    /// The levels, level 0 first.
    pub levels: Vec<Level>,
    /// Metric evaluations in all.
    pub runs: usize,
    /// Why it stopped.
    pub stop: Stop,
}

/// One sample: its point (shared by a chain's repeated states) and metric.
type Sample = (Arc<[f64]>, f64);

/// Acceptance rate the scaling aims at (Papaioannou et al. 2015, Algorithm 5).
const TARGET_ACCEPTANCE: f64 = 0.44;
/// Initial scaling `lambda` (Papaioannou et al. 2015).
const INITIAL_LAMBDA: f64 = 0.6;
/// Fraction of a level's chains run between scaling updates.
const ADAPT_FRACTION: f64 = 0.1;
/// Two-sided 95 % normal quantile.
const Z975: f64 = 1.959963984540054;

/// The random stream of sample `index` of level 0 or chain `index` of level `level`.
fn stream(level: usize, index: usize) -> u64 {
    ((level as u64) << 32) | index as u64
}

/// A metric as the algorithm orders it: NaN is `-inf`.
fn clean(m: f64) -> f64 {
    if m.is_nan() { f64::NEG_INFINITY } else { m }
}

/// Estimates `P(metric(u) > threshold)`, `u ~ N(0, I_n)`, by subset simulation (module
/// docs). Parallel over the samples of a level (rayon); deterministic from `opt.seed`.
pub fn subset_simulation(ls: &impl LimitState, opt: &SubsetOptions) -> SubsetResult {
    let n = ls.dimension();
    let big_n = opt.samples_per_level;
    let nc = opt.seeds_per_level();
    let b = opt.threshold;

    let mut samples: Vec<Sample> = (0..big_n)
        .into_par_iter()
        .map(|i| {
            let u = ls.initial_point(i, opt.seed);
            debug_assert_eq!(u.len(), n);
            let g = clean(ls.metric(&u, Run { level: 0, index: i }));
            (Arc::from(u), g)
        })
        .collect();
    let mut chain_len = vec![1; big_n];
    let mut acceptance = None;
    let mut runs_here = big_n;
    let mut lambda = INITIAL_LAMBDA;

    let mut levels: Vec<Level> = Vec::new();
    let (mut p, mut var) = (1.0, 0.0);
    let mut runs = 0;
    let stop = loop {
        let j = levels.len();
        runs += runs_here;
        let mut sorted: Vec<f64> = samples.iter().map(|s| s.1).collect();
        sorted.sort_by(|x, y| y.total_cmp(x));
        let above_target = sorted.iter().take_while(|&&g| g > b).count();
        let (bj, last) = if above_target >= nc {
            (b, Some(Stop::Reached))
        } else if j + 1 >= opt.max_levels {
            (b, Some(Stop::MaxLevels))
        } else {
            let (hi, lo) = (sorted[nc - 1], sorted[nc]);
            let mid = if hi.is_finite() && lo.is_finite() {
                0.5 * (hi + lo)
            } else {
                lo
            };
            (mid, None)
        };
        let seeds: Vec<usize> = (0..big_n).filter(|&i| samples[i].1 > bj).collect();
        let pj = seeds.len() as f64 / big_n as f64;
        let gamma = correlation_factor(&samples, &chain_len, bj, pj);
        if pj > 0.0 {
            var += (1.0 - pj) / (big_n as f64 * pj) * (1.0 + gamma);
        }
        let p_before = p;
        p *= pj;
        levels.push(Level {
            threshold: bj,
            conditional_probability: pj,
            probability: p,
            probability_cov: (p > 0.0).then(|| var.sqrt()),
            acceptance_rate: acceptance,
            runs: runs_here,
            gamma,
        });
        if seeds.is_empty() {
            // A zero estimate: the last level reached bounds it.
            let hi = p_before * (1.0 - 0.025f64.powf(1.0 / big_n as f64));
            return SubsetResult {
                p: 0.0,
                cov: None,
                p_lo: 0.0,
                p_hi: hi,
                levels,
                runs,
                stop: last.unwrap_or(Stop::Plateau),
            };
        }
        if let Some(stop) = last {
            break stop;
        }

        // The next level: chains from the seeds, in groups, scaling adapted between groups.
        let scale = seed_spread(&samples, &seeds, n);
        let lens: Vec<usize> = (0..seeds.len())
            .map(|c| big_n / seeds.len() + usize::from(c < big_n % seeds.len()))
            .collect();
        let starts: Vec<usize> = lens
            .iter()
            .scan(0, |s, &l| {
                let at = *s;
                *s += l;
                Some(at)
            })
            .collect();
        let group = ((ADAPT_FRACTION * seeds.len() as f64).ceil() as usize).max(1);
        let mut next: Vec<Sample> = Vec::with_capacity(big_n);
        let (mut accepted, mut proposed) = (0usize, 0usize);
        for (gi, chunk) in (0..seeds.len())
            .collect::<Vec<_>>()
            .chunks(group)
            .enumerate()
        {
            let sigma: Vec<f64> = scale.iter().map(|s| (lambda * s).min(1.0)).collect();
            let chains: Vec<(Vec<Sample>, usize)> = chunk
                .par_iter()
                .map(|&c| {
                    let chain = Chain {
                        level: j + 1,
                        index: c,
                        start: starts[c],
                        len: lens[c],
                        threshold: bj,
                    };
                    chain.run(ls, samples[seeds[c]].clone(), &sigma, opt.seed)
                })
                .collect();
            let (mut acc, mut prop) = (0, 0);
            for ((s, a), &c) in chains.into_iter().zip(chunk) {
                acc += a;
                prop += lens[c] - 1;
                next.extend(s);
            }
            if prop > 0 {
                let rate = acc as f64 / prop as f64;
                lambda =
                    (lambda.ln() + (rate - TARGET_ACCEPTANCE) / ((gi + 1) as f64).sqrt()).exp();
            }
            accepted += acc;
            proposed += prop;
        }
        acceptance = (proposed > 0).then(|| accepted as f64 / proposed as f64);
        runs_here = proposed;
        samples = next;
        chain_len = lens;
    };

    let s = (1.0 + var).ln().sqrt();
    SubsetResult {
        p,
        cov: Some(var.sqrt()),
        p_lo: p * (-Z975 * s).exp(),
        p_hi: p * (Z975 * s).exp(),
        levels,
        runs,
        stop,
    }
}

/// One Markov chain of a level.
struct Chain {
    level: usize,
    index: usize,
    /// Position of its seed in the level's samples.
    start: usize,
    /// Samples, seed included.
    len: usize,
    /// The level's event: metric > threshold.
    threshold: f64,
}

impl Chain {
    /// Runs the conditional-sampling chain from `seed` with the step scales `sigma`;
    /// returns its samples and the number of accepted candidates.
    fn run(
        &self,
        ls: &impl LimitState,
        seed: Sample,
        sigma: &[f64],
        rng_seed: u64,
    ) -> (Vec<Sample>, usize) {
        let mut rng = NormalStream::new(rng_seed, stream(self.level, self.index));
        let mut out = Vec::with_capacity(self.len);
        let mut cur = seed;
        out.push(cur.clone());
        let mut accepted = 0;
        let mut v = vec![0.0; sigma.len()];
        for step in 1..self.len {
            rng.fill_normals(&mut v);
            for ((vk, uk), sk) in v.iter_mut().zip(cur.0.iter()).zip(sigma) {
                *vk = (1.0 - sk * sk).sqrt() * uk + sk * *vk;
            }
            let run = Run {
                level: self.level,
                index: self.start + step,
            };
            let g = clean(ls.metric(&v, run));
            if g > self.threshold {
                cur = (Arc::from(v.as_slice()), g);
                accepted += 1;
            }
            out.push(cur.clone());
        }
        (out, accepted)
    }
}

/// Per component, the sample standard deviation of the seeds (1 for a single seed).
fn seed_spread(samples: &[Sample], seeds: &[usize], n: usize) -> Vec<f64> {
    let m = seeds.len();
    if m < 2 {
        return vec![1.0; n];
    }
    let mut mean = vec![0.0; n];
    for &i in seeds {
        for (a, x) in mean.iter_mut().zip(samples[i].0.iter()) {
            *a += x;
        }
    }
    mean.iter_mut().for_each(|a| *a /= m as f64);
    let mut var = vec![0.0; n];
    for &i in seeds {
        for ((v, x), mu) in var.iter_mut().zip(samples[i].0.iter()).zip(&mean) {
            *v += (x - mu) * (x - mu);
        }
    }
    var.iter().map(|v| (v / (m - 1) as f64).sqrt()).collect()
}

/// The correlation factor `gamma` (module docs) of the indicator `metric > b` over the
/// level's chains (`chain_len`, chain-major samples) with mean `p`.
fn correlation_factor(samples: &[Sample], chain_len: &[usize], b: f64, p: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 {
        return 0.0;
    }
    let ind: Vec<f64> = samples
        .iter()
        .map(|s| f64::from(u8::from(s.1 > b)))
        .collect();
    let r0 = p * (1.0 - p);
    let longest = chain_len.iter().copied().max().unwrap_or(0);
    let mut gamma = 0.0;
    for k in 1..longest {
        let (mut sum, mut pairs, mut at) = (0.0, 0usize, 0usize);
        for &len in chain_len {
            for l in 0..len.saturating_sub(k) {
                sum += ind[at + l] * ind[at + l + k];
                pairs += 1;
            }
            at += len;
        }
        let rk = sum / pairs as f64 - p * p;
        gamma += 2.0 * (pairs as f64 / samples.len() as f64) * rk / r0;
    }
    gamma
}
