//! Subset simulation against exact and published reference probabilities.
//!
//! Tolerance: an estimate passes when `|ln(p / p_ref)| <= 3 s`, `s^2 = ln(1 + cov^2)` with
//! the run's own CoV (the lognormal interval of the estimator widened from 1.96 to 3
//! standard deviations: a correct estimator with an honest CoV misses it with
//! probability about 0.3 %, and each test is deterministic for its seed). The CoV itself
//! is bounded, so a run that only "passes" through a huge CoV fails, and
//! `reported_cov_matches_the_spread_over_seeds` checks that the CoV is honest.

use super::subset::{LimitState, Run, Stop, SubsetOptions, SubsetResult, subset_simulation};

/// `erfc(x)`, fractional error below 1.2e-7 everywhere (Numerical Recipes, 2nd ed.,
/// section 6.2, `erfcc`: a Chebyshev fit).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let c = [
        -1.26551223,
        1.00002368,
        0.37409196,
        0.09678418,
        -0.18628806,
        0.27886807,
        -1.13520398,
        1.48851587,
        -0.82215223,
        0.17087277,
    ];
    let poly = c.iter().rev().fold(0.0, |acc, &ci| acc * t + ci);
    let r = t * (-z * z + poly).exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// The standard normal CDF.
fn phi_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal density.
fn phi_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// `integral f(x) phi(x) dx` over [-10, 10] by Simpson's rule on 20,000 intervals (the
/// integrands below are smooth or have one jump, placed on a node).
fn gauss_expectation(f: impl Fn(f64) -> f64) -> f64 {
    let (a, b, m) = (-10.0, 10.0, 20_000);
    let h = (b - a) / m as f64;
    let mut s = 0.0;
    for i in 0..=m {
        let x = a + i as f64 * h;
        let w = if i == 0 || i == m {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += w * f(x) * phi_pdf(x);
    }
    s * h / 3.0
}

/// The linear limit state `sum(u) / sqrt(n) > beta`: `P = Phi(-beta)` in any dimension.
struct Linear(usize);

impl LimitState for Linear {
    fn dimension(&self) -> usize {
        self.0
    }
    fn metric(&self, u: &[f64], _: Run) -> f64 {
        u.iter().sum::<f64>() / (self.0 as f64).sqrt()
    }
}

/// A two-dimensional problem as `metric = -g(u)`, failure `g <= 0` (threshold 0).
struct Planar(fn(f64, f64) -> f64);

impl LimitState for Planar {
    fn dimension(&self) -> usize {
        2
    }
    fn metric(&self, u: &[f64], _: Run) -> f64 {
        -(self.0)(u[0], u[1])
    }
}

fn options(threshold: f64, seed: u64) -> SubsetOptions {
    SubsetOptions {
        threshold,
        samples_per_level: 1000,
        level_probability: 0.1,
        max_levels: 12,
        seed,
    }
}

fn assert_close(r: &SubsetResult, p_ref: f64, max_cov: f64, what: &str) {
    assert_eq!(r.stop, Stop::Reached, "{what}: {r:?}");
    let cov = r.cov.unwrap_or(f64::NAN);
    assert!(cov > 0.0 && cov < max_cov, "{what}: CoV {cov}");
    let s = (1.0 + cov * cov).ln().sqrt();
    assert!(
        (r.p / p_ref).ln().abs() <= 3.0 * s,
        "{what}: p = {:.4e} (CoV {cov:.3}), reference {p_ref:.4e}",
        r.p
    );
    assert!(r.p_lo < r.p && r.p < r.p_hi, "{what}: interval {r:?}");
    let runs: usize = r.levels.iter().map(|l| l.runs).sum();
    assert_eq!(runs, r.runs, "{what}");
}

/// Linear limit state at beta = 3, 4, 4.75 (P = 1.35e-3, 3.17e-5, 1.02e-6) in 100 and
/// 10,000 dimensions. CoV bound: about 0.05 sqrt(levels (1 + gamma)) for N = 1000 and
/// p0 = 0.1 with gamma up to ~4 (Au & Beck 2001, Fig. 6), i.e. < 0.4 at six levels.
#[test]
fn linear_limit_state_in_high_dimensions() {
    for n in [100, 10_000] {
        for (i, beta) in [3.0, 4.0, 4.75].into_iter().enumerate() {
            let r = subset_simulation(&Linear(n), &options(beta, 11 + i as u64));
            let p_ref = phi_cdf(-beta);
            assert_close(&r, p_ref, 0.4, &format!("n = {n}, beta = {beta}"));
            // Levels: ceil(log10(1 / P)) with p0 = 0.1, give or take one.
            let want = (-p_ref.log10()).ceil() as usize;
            assert!(
                r.levels.len().abs_diff(want) <= 1,
                "{} levels",
                r.levels.len()
            );
            // The adaptive pCN keeps its acceptance near the 0.44 target even at n = 10^4
            // (component-wise Metropolis would fall towards 0 there).
            for l in &r.levels[1..] {
                assert!(
                    l.acceptance_rate.is_some_and(|a| (0.2..0.7).contains(&a)),
                    "n = {n}, beta = {beta}: acceptance {}",
                    l.acceptance_rate.unwrap_or(f64::NAN)
                );
            }
        }
    }
}

/// Four-branch series system, `k = 7 / sqrt(2)` (Waarts 2000; Papaioannou, Papadimitriou &
/// Straub 2016, Struct. Saf. 62, 66-75, reference `P = 2.2e-3`). Verified here by
/// quadrature in the rotated coordinates `y1 = (u1 + u2) / sqrt 2`, `y2 = (u1 - u2) / sqrt 2`:
/// failure is `|y1| >= 3 + 0.2 y2^2` or `|y2| >= 3.5`.
#[test]
fn four_branch_series_system() {
    fn g(u1: f64, u2: f64) -> f64 {
        let s = std::f64::consts::SQRT_2;
        let d = 0.1 * (u1 - u2) * (u1 - u2);
        (3.0 + d - (u1 + u2) / s)
            .min(3.0 + d + (u1 + u2) / s)
            .min(u1 - u2 + 7.0 / s)
            .min(u2 - u1 + 7.0 / s)
    }
    let quad = gauss_expectation(|y2| {
        if y2.abs() >= 3.5 {
            1.0
        } else {
            2.0 * phi_cdf(-(3.0 + 0.2 * y2 * y2))
        }
    });
    // The reference is printed to two digits: agree within half a unit of the last.
    assert!((quad - 2.2e-3).abs() <= 0.05e-3, "quadrature {quad:.5e}");
    let r = subset_simulation(&Planar(g), &options(0.0, 5));
    assert_close(&r, quad, 0.3, "four-branch series");
}

/// Parabolic limit state with two design points, `g = b - u2 - kappa (u1 - e)^2`, `b = 5`,
/// `kappa = 0.5`, `e = 0.1` (Der Kiureghian & Dakessian 1998, Struct. Saf. 20, 37-49;
/// reference `P = 3.01e-3`, Papaioannou et al. 2016). Verified by quadrature:
/// `P = E[Phi(-(b - kappa (u1 - e)^2))]`.
#[test]
fn parabolic_limit_state() {
    fn g(u1: f64, u2: f64) -> f64 {
        5.0 - u2 - 0.5 * (u1 - 0.1) * (u1 - 0.1)
    }
    let quad = gauss_expectation(|u1| phi_cdf(-(5.0 - 0.5 * (u1 - 0.1) * (u1 - 0.1))));
    // The published value (three digits) is a sampling estimate; the quadrature (exact to
    // ~1e-7) gives 3.016e-3: agree within 0.5 %.
    assert!(
        (quad / 3.01e-3 - 1.0).abs() < 0.005,
        "quadrature {quad:.5e}"
    );
    let r = subset_simulation(&Planar(g), &options(0.0, 6));
    assert_close(&r, quad, 0.3, "parabolic");
}

/// The CoV the estimator reports (with the chains' correlation factor) is the spread it
/// has: over 40 seeds, the sample CoV of the estimates is within [0.6, 1.6] times the
/// mean reported CoV (40 samples give the sample standard deviation to about 11 %;
/// ignoring gamma would understate the CoV by a factor sqrt(1 + gamma) ~ 1.5-2).
#[test]
fn reported_cov_matches_the_spread_over_seeds() {
    let mut ps = Vec::new();
    let mut covs = Vec::new();
    for seed in 0..40 {
        let mut o = options(3.5, 1000 + seed);
        o.samples_per_level = 500;
        let r = subset_simulation(&Linear(20), &o);
        ps.push(r.p);
        covs.push(r.cov.unwrap_or(f64::NAN));
    }
    let m = ps.iter().sum::<f64>() / ps.len() as f64;
    let sd = (ps.iter().map(|p| (p - m) * (p - m)).sum::<f64>() / (ps.len() - 1) as f64).sqrt();
    let reported = covs.iter().sum::<f64>() / covs.len() as f64;
    let ratio = sd / m / reported;
    assert!(
        (0.6..1.6).contains(&ratio),
        "spread {:.3} vs reported {reported:.3}",
        sd / m
    );
    // And the mean of 40 estimates is unbiased within 3 of its standard errors.
    let p_ref = phi_cdf(-3.5);
    assert!(
        (m - p_ref).abs() < 3.0 * sd / 40f64.sqrt(),
        "mean {m:.4e} vs {p_ref:.4e}"
    );
}

/// Same result, bit for bit, on one thread and on several.
#[test]
fn result_does_not_depend_on_the_thread_count() {
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| subset_simulation(&Linear(50), &options(3.0, 3)))
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

/// A metric that never rises (every run "failed") gives a zero estimate with a bound,
/// not a panic or a NaN probability.
#[test]
fn a_plateau_stops_with_a_bound() {
    struct Dead;
    impl LimitState for Dead {
        fn dimension(&self) -> usize {
            3
        }
        fn metric(&self, _: &[f64], _: Run) -> f64 {
            f64::NAN
        }
    }
    let r = subset_simulation(&Dead, &options(1.0, 1));
    assert_eq!((r.p, r.p_lo, r.stop), (0.0, 0.0, Stop::Plateau));
    assert!(r.p_hi > 0.0 && r.p_hi < 0.01, "{r:?}");
    assert_eq!(r.runs, 1000);
}
