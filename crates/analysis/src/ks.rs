//! The two-sample Kolmogorov-Smirnov test with exact p-values (ties included), and
//! Holm's step-down procedure: the distribution check of `rollsweep regress`.

use serde::Serialize;

/// Largest n*m for which the KS p-value is computed exactly (O(n m) time, O(m) memory).
pub const KS_EXACT_LIMIT: u64 = 25_000_000;

/// Result of a two-sample Kolmogorov-Smirnov test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ks {
    /// Size of the first sample (finite values).
    pub n: usize,
    /// Size of the second sample.
    pub m: usize,
    /// D = sup |F_n - G_m|.
    pub d: f64,
    /// P(D >= observed) when both samples come from one distribution.
    pub p: f64,
    /// True when `p` is exact (else asymptotic).
    pub exact: bool,
}

/// Two-sided two-sample KS test of `x` against `y` (non-finite values ignored; `None`
/// when a sample is empty).
///
/// Exact p-value: given the pooled sorted sample, under H0 every assignment of the
/// n + m positions to the two samples is equally likely (a random lattice path from
/// (0, 0) to (n, m)). D is read at the end of each block of tied values, so ties are
/// handled exactly (a permutation test; Schröer & Trenkler 1995). The probability that
/// the path stays inside |i m - j n| < D n m at every block end is a dynamic programme
/// over (i, j), in integers for the boundary, so p is exact up to rounding.
pub fn ks_two_sample(x: &[f64], y: &[f64]) -> Option<Ks> {
    let mut pooled: Vec<(f64, bool)> = x
        .iter()
        .filter(|v| v.is_finite())
        .map(|&v| (v, true))
        .chain(y.iter().filter(|v| v.is_finite()).map(|&v| (v, false)))
        .collect();
    let n = pooled.iter().filter(|p| p.1).count();
    let m = pooled.len() - n;
    if n == 0 || m == 0 {
        return None;
    }
    pooled.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total = n + m;
    // checkpoint[k]: the first k pooled values end a block of ties.
    let mut checkpoint = vec![false; total + 1];
    let (mut i, mut j, mut dmax) = (0i64, 0i64, 0i64);
    for k in 0..total {
        if pooled[k].1 {
            i += 1;
        } else {
            j += 1;
        }
        if k + 1 == total || pooled[k + 1].0 != pooled[k].0 {
            checkpoint[k + 1] = true;
            dmax = dmax.max((i * m as i64 - j * n as i64).abs());
        }
    }
    let nm = n as u64 * m as u64;
    let d = dmax as f64 / nm as f64;
    if nm <= KS_EXACT_LIMIT {
        Some(Ks {
            n,
            m,
            d,
            p: ks_exact_p(n, m, &checkpoint, dmax),
            exact: true,
        })
    } else {
        Some(Ks {
            n,
            m,
            d,
            p: ks_asymptotic_p(n, m, d),
            exact: false,
        })
    }
}

#[allow(clippy::needless_range_loop)] // i, j are the lattice coordinates of the maths
fn ks_exact_p(n: usize, m: usize, checkpoint: &[bool], dmax: i64) -> f64 {
    if dmax == 0 {
        return 1.0;
    }
    let total = n + m;
    let outside = |i: usize, j: usize| {
        checkpoint[i + j] && (i as i64 * m as i64 - j as i64 * n as i64).abs() >= dmax
    };
    // row[j] = P(the path reaches (i, j) and stayed inside at every block end so far).
    let mut row = vec![0.0f64; m + 1];
    row[0] = 1.0;
    for j in 1..=m {
        row[j] = if outside(0, j) {
            0.0
        } else {
            row[j - 1] * (m - j + 1) as f64 / (total - j + 1) as f64
        };
    }
    for i in 1..=n {
        let mut left = 0.0;
        for j in 0..=m {
            let rest = (total - i - j + 1) as f64; // values left at (i-1, j) and at (i, j-1)
            let up = row[j] * (n - i + 1) as f64 / rest;
            let from_left = if j > 0 {
                left * (m - j + 1) as f64 / rest
            } else {
                0.0
            };
            let v = if outside(i, j) { 0.0 } else { up + from_left };
            row[j] = v;
            left = v;
        }
    }
    (1.0 - row[m]).clamp(0.0, 1.0)
}

/// Kolmogorov's limit law with Stephens' small-sample correction (Numerical Recipes).
fn ks_asymptotic_p(n: usize, m: usize, d: f64) -> f64 {
    let en = ((n * m) as f64 / (n + m) as f64).sqrt();
    let lambda = (en + 0.12 + 0.11 / en) * d;
    if lambda < 0.2 {
        return 1.0;
    }
    let mut sum = 0.0;
    for k in 1..=100 {
        let kf = k as f64;
        let term = (-2.0 * kf * kf * lambda * lambda).exp();
        sum += if k % 2 == 1 { term } else { -term };
        if term < 1e-17 {
            break;
        }
    }
    (2.0 * sum).clamp(0.0, 1.0)
}

/// Holm's step-down procedure at family-wise level `alpha`: per p-value, its threshold
/// `alpha / (K - rank)` (rank 0 = smallest p) and whether it is rejected (all smaller
/// p-values rejected too). Controls the family-wise error rate under any dependence.
pub fn holm(p: &[f64], alpha: f64) -> Vec<(f64, bool)> {
    let k = p.len();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]).then(a.cmp(&b)));
    let mut out = vec![(0.0, false); k];
    let mut rejecting = true;
    for (rank, &i) in order.iter().enumerate() {
        let threshold = alpha / (k - rank) as f64;
        rejecting = rejecting && p[i] <= threshold;
        out[i] = (threshold, rejecting);
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // tests: a panic is the failure report
    use super::*;

    /// P(D >= d_obs) by enumerating every assignment of the pooled values.
    fn brute_p(x: &[f64], y: &[f64]) -> f64 {
        let pooled: Vec<f64> = x.iter().chain(y).copied().collect();
        let (n, total) = (x.len(), pooled.len());
        let d_obs = ks_two_sample(x, y).unwrap().d;
        let (mut hit, mut all) = (0u64, 0u64);
        for mask in 0u32..(1 << total) {
            if mask.count_ones() as usize != n {
                continue;
            }
            let a: Vec<f64> = (0..total)
                .filter(|i| mask >> i & 1 == 1)
                .map(|i| pooled[i])
                .collect();
            let b: Vec<f64> = (0..total)
                .filter(|i| mask >> i & 1 == 0)
                .map(|i| pooled[i])
                .collect();
            all += 1;
            if ks_two_sample(&a, &b).unwrap().d >= d_obs - 1e-12 {
                hit += 1;
            }
        }
        hit as f64 / all as f64
    }

    #[test]
    fn exact_ks_matches_enumeration_with_and_without_ties() {
        let cases: [(&[f64], &[f64]); 4] = [
            (&[0.1, 0.5, 0.9, 1.3], &[0.2, 0.3, 1.1, 1.2, 1.4]),
            (
                &[1.0, 2.0, 3.0, 4.0, 5.0],
                &[6.0, 7.0, 8.0, 9.0, 10.0, 11.0],
            ),
            (&[0.0, 0.0, 1.0, 2.0], &[0.0, 1.0, 1.0, 3.0, 3.0]),
            (&[5.0, 5.0, 5.0], &[5.0, 5.0, 6.0, 6.0, 5.0]),
        ];
        for (x, y) in cases {
            let ks = ks_two_sample(x, y).unwrap();
            let b = brute_p(x, y);
            assert!(
                (ks.p - b).abs() < 1e-12,
                "{x:?} {y:?}: dp {} brute {b}",
                ks.p
            );
        }
        // Disjoint samples of 5 and 6: p = 2 / C(11, 5).
        let ks = ks_two_sample(
            &[1.0, 2.0, 3.0, 4.0, 5.0],
            &[6.0, 7.0, 8.0, 9.0, 10.0, 11.0],
        )
        .unwrap();
        assert!((ks.p - 2.0 / 462.0).abs() < 1e-15 && ks.d == 1.0);
        assert_eq!(ks_two_sample(&[1.0, 2.0], &[1.0, 2.0]).unwrap().p, 1.0);
    }

    #[test]
    fn asymptotic_ks_is_close_to_exact_for_large_samples() {
        // n = m = 400, D at the 1 % point: both within 20 % of each other.
        let x: Vec<f64> = (0..400).map(|i| i as f64).collect();
        let y: Vec<f64> = (0..400).map(|i| i as f64 + 46.5).collect();
        let ks = ks_two_sample(&x, &y).unwrap();
        let a = ks_asymptotic_p(400, 400, ks.d);
        assert!(ks.p > 1e-3 && ks.p < 0.05, "{}", ks.p);
        assert!(
            (a / ks.p - 1.0).abs() < 0.2,
            "asymptotic {a} exact {}",
            ks.p
        );
    }

    #[test]
    fn holm_steps_down() {
        let d = holm(&[0.004, 0.03, 0.012, 0.5], 0.05);
        // thresholds 0.05/4, 0.05/2, 0.05/3, 0.05/1 by rank.
        assert_eq!(d[0], (0.0125, true));
        assert_eq!(d[2], (0.05 / 3.0, true));
        assert_eq!(d[1], (0.025, false));
        assert_eq!(d[3], (0.05, false));
    }
}
