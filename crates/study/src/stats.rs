//! Summary statistics of a cell: moments, quantiles, confidence intervals.
//!
//! Conventions: the standard deviation is the sample one (n - 1); quantiles interpolate
//! linearly between order statistics (Hyndman & Fan type 7, numpy's default); the 95 %
//! interval of a mean is mean +- t(0.975, n - 1) s / sqrt(n); a proportion's 95 %
//! interval is Wilson's score interval, which stays inside [0, 1] and is not degenerate
//! at 0 of n or n of n.

use serde::Serialize;

/// Statistics of one metric over a cell's ok jobs. Undefined entries are NaN-free
/// `None`s (e.g. the interval of a single value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Describe {
    /// Number of finite values.
    pub n: usize,
    /// Mean.
    pub mean: Option<f64>,
    /// Sample standard deviation.
    pub std: Option<f64>,
    /// Minimum.
    pub min: Option<f64>,
    /// 5 % quantile.
    pub p05: Option<f64>,
    /// Median.
    pub p50: Option<f64>,
    /// 95 % quantile.
    pub p95: Option<f64>,
    /// Maximum.
    pub max: Option<f64>,
    /// Lower end of the 95 % interval of the mean.
    pub ci95_lo: Option<f64>,
    /// Upper end of the 95 % interval of the mean.
    pub ci95_hi: Option<f64>,
}

/// Describes `values` (non-finite values are ignored).
pub fn describe(values: &[f64]) -> Describe {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    describe_sorted(v.len(), || v.iter().copied(), &[]).0
}

/// [`describe`] of `n` finite values that `pass` yields in ascending [`f64::total_cmp`]
/// order, with the type-7 quantiles at `extra` probabilities too. `pass` is called at
/// most twice (the mean, order statistics, then the spread), and every figure is the
/// same arithmetic on the same sequence as for sorted data in memory: the sums run in
/// the sorted order, so a spilled cell ([`crate::spill`]) gives the same bits.
pub fn describe_sorted<I: Iterator<Item = f64>>(
    n: usize,
    mut pass: impl FnMut() -> I,
    extra: &[f64],
) -> (Describe, Vec<f64>) {
    if n == 0 {
        return (Describe::default(), Vec::new());
    }
    let probabilities: Vec<f64> = [0.05, 0.50, 0.95].iter().chain(extra).copied().collect();
    // The order statistics every figure reads: min, max and both sides of each quantile.
    let mut wanted: Vec<usize> = vec![0, n - 1];
    for &p in &probabilities {
        let (lo, hi, _) = quantile_position(n, p);
        wanted.extend([lo, hi]);
    }
    wanted.sort_unstable();
    wanted.dedup();
    let mut picked = vec![0.0; wanted.len()];
    let mut next = 0;
    let mut seen = 0;
    let sum = pass()
        .inspect(|&x| {
            while next < wanted.len() && wanted[next] == seen {
                picked[next] = x;
                next += 1;
            }
            seen += 1;
        })
        .sum::<f64>();
    let at = |i: usize| picked[wanted.partition_point(|&w| w < i)];
    let mean = sum / n as f64;
    let std =
        (n > 1).then(|| (pass().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
    let half = std.map(|s| t975(n - 1) * s / (n as f64).sqrt());
    let q = |p: f64| {
        let (lo, hi, frac) = quantile_position(n, p);
        at(lo) + frac * (at(hi) - at(lo))
    };
    let d = Describe {
        n,
        mean: Some(mean),
        std,
        min: Some(at(0)),
        p05: Some(q(0.05)),
        p50: Some(q(0.50)),
        p95: Some(q(0.95)),
        max: Some(at(n - 1)),
        ci95_lo: half.map(|h| mean - h),
        ci95_hi: half.map(|h| mean + h),
    };
    (d, extra.iter().map(|&p| q(p)).collect())
}

/// Arithmetic mean, summed in the given order (callers pass sorted data, so the result
/// does not depend on how the values arrived).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Where the type-7 quantile `p` of `n` sorted values sits: the order statistics
/// (0-based) below and above it and the weight of the upper one.
pub fn quantile_position(n: usize, p: f64) -> (usize, usize, f64) {
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    (lo, hi, h - lo as f64)
}

/// Type-7 quantile of sorted data.
pub fn quantile_sorted(v: &[f64], p: f64) -> f64 {
    let (lo, hi, frac) = quantile_position(v.len(), p);
    v[lo] + frac * (v[hi] - v[lo])
}

/// Empirical percentile rank [%] of `x` among `values`: the share below `x`, counting
/// ties half.
pub fn percentile_of(values: &[f64], x: f64) -> Option<f64> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let below = v.iter().filter(|&&y| y < x).count() as f64;
    let equal = v.iter().filter(|&&y| y == x).count() as f64;
    Some(100.0 * (below + 0.5 * equal) / v.len() as f64)
}

/// Two-sided 95 % quantile of Student's t with `df` degrees of freedom (t(0.975, df)).
/// Exact table to df = 30, then the Cornish-Fisher expansion (error < 1e-5 there).
pub fn t975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004, 2.262157,
        2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905, 2.109816, 2.100922,
        2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899, 2.059539, 2.055529, 2.051831,
        2.048407, 2.045230, 2.042272,
    ];
    if df == 0 {
        return f64::INFINITY;
    }
    if df <= 30 {
        return TABLE[df - 1];
    }
    let z: f64 = 1.959963984540054;
    let d = df as f64;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * d)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * d * d)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * d * d * d)
}

/// A proportion with its 95 % Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Proportion {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// k / n.
    pub p: Option<f64>,
    /// Lower end of the 95 % Wilson interval.
    pub lo: Option<f64>,
    /// Upper end.
    pub hi: Option<f64>,
}

/// Wilson's 95 % score interval for k successes in n trials.
pub fn wilson(k: usize, n: usize) -> Proportion {
    if n == 0 {
        return Proportion {
            k,
            n,
            p: None,
            lo: None,
            hi: None,
        };
    }
    let z: f64 = 1.959963984540054;
    let (kf, nf) = (k as f64, n as f64);
    let p = kf / nf;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * nf)) / (1.0 + z2 / nf);
    let half = z / (1.0 + z2 / nf) * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    // At k = 0 and k = n the ends are exactly 0 and 1.
    let lo = if k == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    Proportion {
        k,
        n,
        p: Some(p),
        lo: Some(lo),
        hi: Some(hi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn describe_matches_hand_values() {
        let d = describe(&[4.0, 1.0, 3.0, 2.0, f64::NAN]);
        assert_eq!(d.n, 4);
        assert_eq!(d.mean, Some(2.5));
        assert!((d.std.unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(d.p50, Some(2.5));
        // numpy.quantile([1,2,3,4], 0.05) = 1.15
        assert!((d.p05.unwrap() - 1.15).abs() < 1e-12);
        assert!((d.p95.unwrap() - 3.85).abs() < 1e-12);
        let half = 3.182446 * d.std.unwrap() / 2.0;
        assert!((d.ci95_hi.unwrap() - (2.5 + half)).abs() < 1e-12);
        let one = describe(&[7.0]);
        assert_eq!(
            (one.mean, one.std, one.ci95_lo, one.p95),
            (Some(7.0), None, None, Some(7.0))
        );
        assert_eq!(describe(&[]).n, 0);
    }

    #[test]
    fn t_quantiles() {
        assert!((t975(1) - 12.706205).abs() < 1e-6);
        // Continuity at the switch and the normal limit.
        assert!((t975(31) - 2.039513).abs() < 1e-5, "{}", t975(31));
        assert!((t975(60) - 2.000298).abs() < 1e-5, "{}", t975(60));
        assert!((t975(1000) - 1.962339).abs() < 1e-5);
    }

    #[test]
    fn wilson_known_values() {
        // 0 of 10: [0, 0.2775]; 10 of 10: [0.7225, 1]; 5 of 10: [0.2366, 0.7634].
        let w = wilson(0, 10);
        assert_eq!((w.p, w.lo), (Some(0.0), Some(0.0)));
        assert!((w.hi.unwrap() - 0.277533).abs() < 1e-5);
        let w = wilson(10, 10);
        assert_eq!(w.hi, Some(1.0));
        assert!((w.lo.unwrap() - 0.722467).abs() < 1e-5);
        let w = wilson(5, 10);
        assert!((w.lo.unwrap() - 0.236593).abs() < 1e-5 && (w.hi.unwrap() - 0.763407).abs() < 1e-5);
        assert_eq!(wilson(0, 0).p, None);
    }

    #[test]
    fn percentile_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile_of(&v, 0.0), Some(0.0));
        assert_eq!(percentile_of(&v, 2.0), Some(37.5));
        assert_eq!(percentile_of(&v, 9.0), Some(100.0));
    }
}
