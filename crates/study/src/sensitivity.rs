//! Global sensitivity estimators, pure and generic over the model: they take the outputs
//! of a design in its order, whatever computed them.
//!
//! - Sobol' indices from the radial A, AB_1..AB_k, B design of Saltelli et al. (2010),
//!   "Variance based sensitivity analysis of model output", Comput. Phys. Commun. 181,
//!   259-270: first order by their eq. (b) of Table 2, `S_i = mean(f_B (f_ABi - f_A)) / V`,
//!   total by Jansen (1999) (Table 2 (f)), `ST_i = mean((f_A - f_ABi)^2) / (2 V)`, with V
//!   the (population) variance of f_A and f_B together. The outputs are first centred
//!   by their mean over the whole design, as SALib 1.4+ does (the first-order estimator
//!   is not shift-invariant), so the values equal SALib's `sobol.analyze(...,
//!   calc_second_order=False)` on the same outputs.
//! - Morris (1991) elementary effects: mu, mu* (Campolongo et al. 2007) and sigma.
//!
//! Confidence intervals are percentile bootstraps over base rows (trajectories),
//! seeded, so they are reproducible.

use crate::design::Trajectory;
use crate::seed::mix;

/// An estimate and its 95 % bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The estimate from all rows.
    pub value: f64,
    /// 2.5 % bootstrap percentile.
    pub lo: f64,
    /// 97.5 % bootstrap percentile.
    pub hi: f64,
}

/// First-order and total Sobol' indices of k parameter groups.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// S_i, i = 0..k.
    pub first: Vec<Estimate>,
    /// ST_i.
    pub total: Vec<Estimate>,
    /// Base rows used (rows with a non-finite output are left out).
    pub rows: usize,
}

/// Coordinate `i` (0..k) of row `m` (0..k+2) of a base row of the radial design: row 0
/// is A, rows 1..=k are AB_1..AB_k (A with column m-1 from B), row k+1 is B. `base(c)`
/// is coordinate c of the base point in 2k dimensions: A is its first k, B its last k.
pub fn saltelli_coordinate(m: usize, i: usize, k: usize, base: impl Fn(usize) -> f64) -> f64 {
    if m == k + 1 || m == i + 1 {
        base(k + i)
    } else {
        base(i)
    }
}

/// A bootstrap resample of 0..n: `draws[r][j]` is the row drawn at position j of
/// resample r (SplitMix64 on a counter, seeded).
fn resamples(n: usize, count: usize, seed: u64) -> Vec<Vec<usize>> {
    (0..count as u64)
        .map(|r| {
            (0..n as u64)
                .map(|j| {
                    let x = mix(seed ^ mix(r ^ mix(j ^ 0x424F_4F54))); // "BOOT"
                    ((u128::from(x) * n as u128) >> 64) as usize
                })
                .collect()
        })
        .collect()
}

/// The 2.5 % and 97.5 % points of `v` (sorted in place), linear interpolation.
fn percentiles(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (
        crate::stats::quantile_sorted(v, 0.025),
        crate::stats::quantile_sorted(v, 0.975),
    )
}

/// Sobol' indices of `k` groups from outputs `y` in the radial design's order (per base
/// row: A, AB_1..AB_k, B; `y.len()` a multiple of k + 2). `boot` bootstrap resamples of
/// the base rows give the intervals. None when no base row is complete or the outputs
/// of A and B do not vary (the indices are undefined).
pub fn sobol_indices(y: &[f64], k: usize, boot: usize, seed: u64) -> Option<SobolIndices> {
    let step = k + 2;
    let rows: Vec<&[f64]> = y
        .chunks_exact(step)
        .filter(|r| r.iter().all(|v| v.is_finite()))
        .collect();
    let n = rows.len();
    if n == 0 {
        return None;
    }
    let centre = rows.iter().flat_map(|r| r.iter()).sum::<f64>() / (n * step) as f64;
    let rows: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| r.iter().map(|v| v - centre).collect())
        .collect();
    // Both indices of group i over a selection of rows.
    let indices = |pick: &mut dyn Iterator<Item = usize>| -> Option<(Vec<f64>, Vec<f64>)> {
        let (mut s, mut s2, mut first, mut total, mut count) =
            (0.0, 0.0, vec![0.0; k], vec![0.0; k], 0.0);
        for j in pick {
            let r = &rows[j];
            let (a, b) = (r[0], r[k + 1]);
            s += a + b;
            s2 += a * a + b * b;
            for i in 0..k {
                first[i] += b * (r[i + 1] - a);
                total[i] += (a - r[i + 1]).powi(2);
            }
            count += 1.0;
        }
        let mean = s / (2.0 * count);
        let var = s2 / (2.0 * count) - mean * mean;
        (var > 0.0).then(|| {
            (
                first.iter().map(|f| f / count / var).collect(),
                total.iter().map(|t| 0.5 * t / count / var).collect(),
            )
        })
    };
    let (s1, st) = indices(&mut (0..n))?;
    let mut boot_s1 = vec![Vec::with_capacity(boot); k];
    let mut boot_st = vec![Vec::with_capacity(boot); k];
    for draw in resamples(n, boot, seed) {
        if let Some((a, b)) = indices(&mut draw.into_iter()) {
            for i in 0..k {
                boot_s1[i].push(a[i]);
                boot_st[i].push(b[i]);
            }
        }
    }
    let estimate = |value: f64, v: &mut Vec<f64>| {
        let (lo, hi) = if v.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            percentiles(v)
        };
        Estimate { value, lo, hi }
    };
    Some(SobolIndices {
        first: (0..k).map(|i| estimate(s1[i], &mut boot_s1[i])).collect(),
        total: (0..k).map(|i| estimate(st[i], &mut boot_st[i])).collect(),
        rows: n,
    })
}

/// Morris measures of k parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisIndices {
    /// mu* = mean |EE_i| (Campolongo et al. 2007), with its bootstrap interval.
    pub mu_star: Vec<Estimate>,
    /// mu = mean EE_i (Morris 1991).
    pub mu: Vec<f64>,
    /// sigma = standard deviation of EE_i (n - 1 in the denominator; NaN for one
    /// trajectory).
    pub sigma: Vec<f64>,
    /// Trajectories used (those with a non-finite output are left out).
    pub trajectories: usize,
}

/// Morris measures from `trajectories` and their outputs `y` (`dims + 1` per
/// trajectory, in point order). Elementary effects are per unit of the hypercube
/// coordinate: `EE_i = (f(x + delta e_i) - f(x)) / delta` (delta signed). None when no
/// trajectory is complete.
pub fn morris_indices(
    trajectories: &[Trajectory],
    y: &[f64],
    boot: usize,
    seed: u64,
) -> Option<MorrisIndices> {
    let k = trajectories.first()?.moved.len();
    let effects: Vec<Vec<f64>> = trajectories
        .iter()
        .zip(y.chunks_exact(k + 1))
        .filter(|(_, y)| y.iter().all(|v| v.is_finite()))
        .map(|(t, y)| {
            let mut ee = vec![0.0; k];
            for (s, &i) in t.moved.iter().enumerate() {
                ee[i] = (y[s + 1] - y[s]) / (t.points[s + 1][i] - t.points[s][i]);
            }
            ee
        })
        .collect();
    let n = effects.len();
    if n == 0 {
        return None;
    }
    let mean_abs = |rows: &mut dyn Iterator<Item = usize>, i: usize| -> f64 {
        let (mut s, mut c) = (0.0, 0.0);
        for j in rows {
            s += effects[j][i].abs();
            c += 1.0;
        }
        s / c
    };
    let draws = resamples(n, boot, seed);
    let mu_star = (0..k)
        .map(|i| {
            let mut b: Vec<f64> = draws
                .iter()
                .map(|d| mean_abs(&mut d.iter().copied(), i))
                .collect();
            let (lo, hi) = if b.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                percentiles(&mut b)
            };
            Estimate {
                value: mean_abs(&mut (0..n), i),
                lo,
                hi,
            }
        })
        .collect();
    let mu: Vec<f64> = (0..k)
        .map(|i| effects.iter().map(|e| e[i]).sum::<f64>() / n as f64)
        .collect();
    let sigma = (0..k)
        .map(|i| {
            let ss = effects.iter().map(|e| (e[i] - mu[i]).powi(2)).sum::<f64>();
            if n > 1 {
                (ss / (n - 1) as f64).sqrt()
            } else {
                f64::NAN
            }
        })
        .collect();
    Some(MorrisIndices {
        mu_star,
        mu,
        sigma,
        trajectories: n,
    })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // indices name the parameters
mod tests {
    use super::*;
    use crate::design::{morris_trajectories, scrambled_sobol};
    use std::f64::consts::PI;

    /// Outputs of `f` on the radial design of n base rows of k coordinates on [0, 1),
    /// from scrambled Sobol' points in 2k dimensions.
    fn radial_outputs(f: impl Fn(&[f64]) -> f64, n: u64, k: usize) -> Vec<f64> {
        let mut y = Vec::new();
        for j in 0..n {
            for m in 0..k + 2 {
                let x: Vec<f64> = (0..k)
                    .map(|i| saltelli_coordinate(m, i, k, |c| scrambled_sobol(42, j, c)))
                    .collect();
                y.push(f(&x));
            }
        }
        y
    }

    /// Ishigami & Homma (1990), a = 7, b = 0.1, on [-pi, pi]^3: the analytic indices
    /// (Sobol' & Levitan 1999; Saltelli et al. 2010 quote S = 0.314, 0.442, 0 and
    /// ST = 0.558, 0.442, 0.244) lie within the 95 % bootstrap intervals of 2^13 base
    /// rows, and the estimates within 0.03 of them (the intervals' half-width is about
    /// 0.01-0.02 at this n).
    #[test]
    fn ishigami_indices_are_recovered() {
        let (a, b) = (7.0, 0.1);
        let ishigami = |u: &[f64]| {
            let x: Vec<f64> = u.iter().map(|u| -PI + 2.0 * PI * u).collect();
            x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
        };
        let pi4 = PI.powi(4);
        let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        let s1 = [v1 / v, v2 / v, 0.0];
        let st = [(v1 + v13) / v, v2 / v, v13 / v];
        // The analytic values are the published ones to their three decimals.
        for (x, p) in s1
            .iter()
            .chain(&st)
            .zip([0.314, 0.442, 0.0, 0.558, 0.442, 0.244])
        {
            assert!((x - p).abs() < 5e-4, "{x} vs published {p}");
        }
        let y = radial_outputs(ishigami, 1 << 13, 3);
        let idx = sobol_indices(&y, 3, 500, 1).unwrap();
        assert_eq!(idx.rows, 1 << 13);
        for i in 0..3 {
            for (e, want) in [(idx.first[i], s1[i]), (idx.total[i], st[i])] {
                assert!(e.lo <= want && want <= e.hi, "{i}: {e:?} vs {want}");
                assert!((e.value - want).abs() < 0.03, "{i}: {e:?} vs {want}");
            }
        }
    }

    /// For an additive linear model y = sum c_i x_i on uniforms, S_i = ST_i = c_i^2 /
    /// sum c^2; a non-finite output drops its base row only.
    #[test]
    fn linear_model_indices_and_dropped_rows() {
        let c = [1.0, 2.0, 3.0];
        let mut y = radial_outputs(|x| x.iter().zip(&c).map(|(x, c)| x * c).sum(), 4096, 3);
        y[7] = f64::NAN;
        let idx = sobol_indices(&y, 3, 100, 2).unwrap();
        assert_eq!(idx.rows, 4095);
        for i in 0..3 {
            let want = c[i] * c[i] / 14.0;
            // Jansen's total index of an additive model is exact row by row up to the
            // variance estimate; 0.02 covers the first-order estimator's noise at n=4096.
            assert!(
                (idx.first[i].value - want).abs() < 0.02,
                "{:?}",
                idx.first[i]
            );
            assert!(
                (idx.total[i].value - want).abs() < 0.02,
                "{:?}",
                idx.total[i]
            );
        }
        assert!(
            sobol_indices(&[1.0; 10], 3, 10, 0).is_none(),
            "constant output"
        );
    }

    /// The elementary effects of a linear model are its coefficients exactly (mu = mu* =
    /// |c| for c > 0, sigma = 0).
    #[test]
    fn morris_of_a_linear_model_is_exact() {
        let c = [0.5, -2.0, 4.0];
        let ts = morris_trajectories(1, 12, 0, 3, 4);
        let y: Vec<f64> = ts
            .iter()
            .flat_map(|t| {
                t.points
                    .iter()
                    .map(|x| x.iter().zip(&c).map(|(x, c)| x * c).sum())
            })
            .collect();
        let m = morris_indices(&ts, &y, 100, 0).unwrap();
        for i in 0..3 {
            assert!((m.mu[i] - c[i]).abs() < 1e-12);
            assert!((m.mu_star[i].value - c[i].abs()).abs() < 1e-12);
            assert!(m.sigma[i].abs() < 1e-12);
        }
    }

    /// Sobol's g-function with a = (0, 1, 4.5, 9, 99, 99, 99, 99) (Saltelli et al. 2008,
    /// Global Sensitivity Analysis: The Primer, 3.6): importance falls with a_i, so mu*
    /// ranks the first four in order and the last four below a tenth of the first.
    #[test]
    fn morris_ranks_the_g_function() {
        let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
        let g = |x: &[f64]| {
            x.iter()
                .zip(&a)
                .map(|(x, a)| ((4.0 * x - 2.0).abs() + a) / (1.0 + a))
                .product::<f64>()
        };
        let ts = morris_trajectories(7, 40, 160, 8, 4);
        let y: Vec<f64> = ts
            .iter()
            .flat_map(|t| t.points.iter().map(|x| g(x)))
            .collect();
        let m = morris_indices(&ts, &y, 200, 0).unwrap();
        let mu: Vec<f64> = m.mu_star.iter().map(|e| e.value).collect();
        assert!(mu[0] > mu[1] && mu[1] > mu[2] && mu[2] > mu[3], "{mu:?}");
        assert!(mu[4..].iter().all(|&x| x < 0.1 * mu[0]), "{mu:?}");
        assert!(m.mu_star.iter().all(|e| e.lo <= e.value && e.value <= e.hi));
    }
}
