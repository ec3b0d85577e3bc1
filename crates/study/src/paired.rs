//! Paired comparisons on the same roads (`[paired]`, [`PairedSpec`]): every cell against
//! its reference cell, replicate by replicate (replicate r is the same road realisation
//! in every cell, so the differences are free of the road-to-road scatter).
//!
//! - every figure: the mean paired difference `x - y` (cell minus reference) with its
//!   95 % t interval, `d +- t(0.975, n - 1) s_d / sqrt(n)` over the n pairs where both
//!   jobs are ok (Student 1908; the textbook paired t interval);
//! - every event (two-wheel lift; a critical value found in the bracket): McNemar's
//!   exact test on the discordant pairs, `n01` (event in the cell only) and `n10` (in
//!   the reference only): the two-sided binomial test of `n01` in `n01 + n10` trials at
//!   p = 1/2 (McNemar 1947; what `scipy.stats.binomtest(n01, n01 + n10).pvalue` gives);
//! - the critical value: its mean paired difference over the pairs where both searches
//!   found one.
//!
//! The pairing rule is the one of the baseline's relative changes ([`partner`]).

use rollsweep_model::figures::CELL_FIGURES;

use crate::critical::SearchStatus;
use crate::plan::Plan;
use crate::spec::paired::PairedSpec;
use crate::stats::{Describe, describe};
use crate::table::{Table, Values};

/// The partner of replicate `r` in a reference cell's values `base`: a deterministic
/// reference (one job) pairs with every replicate, a stochastic one replicate by
/// replicate (an adaptive reference may have stopped earlier: later replicates have
/// none).
pub fn partner<T: Copy>(base: &[T], r: usize) -> Option<T> {
    if base.len() == 1 {
        base.first().copied()
    } else {
        base.get(r).copied()
    }
}

/// The reference cell of every cell of `plan` ([`crate::spec::paired::references`]).
pub fn references(
    plan: &Plan,
    spec: &PairedSpec,
) -> Result<Vec<Option<usize>>, (&'static str, String)> {
    crate::spec::paired::references(
        &plan.param_paths,
        &crate::plan::cell_view(&plan.cells),
        spec,
    )
}

/// McNemar's exact two-sided p-value for `n01` and `n10` discordant pairs: the
/// two-sided binomial test of `min(n01, n10)` in `n = n01 + n10` trials at p = 1/2,
/// `min(1, 2 P(X <= min))` (1 when there are no discordant pairs).
pub fn mcnemar_exact(n01: u64, n10: u64) -> f64 {
    let n = n01 + n10;
    let k = n01.min(n10);
    if n == 0 || 2 * k == n {
        return 1.0;
    }
    // P(X <= k) = pmf(k) sum_{i <= k} pmf(i)/pmf(k), the ratios built downwards
    // (pmf(i-1)/pmf(i) = i/(n-i+1)) so nothing underflows before the sum; ln pmf(k) =
    // ln C(n, k) - n ln 2.
    let (nf, kf) = (n as f64, k as f64);
    let ln_choose: f64 = (1..=k)
        .map(|j| ((nf - kf + j as f64) / j as f64).ln())
        .sum();
    let ln_pmf_k = ln_choose - nf * std::f64::consts::LN_2;
    let mut ratio = 1.0;
    let mut sum = 1.0;
    for i in (1..=k).rev() {
        ratio *= i as f64 / (nf - i as f64 + 1.0);
        sum += ratio;
        if ratio < 1e-17 * sum {
            break;
        }
    }
    (2.0 * (ln_pmf_k.exp() * sum)).min(1.0)
}

/// Discordant pairs of an event and their McNemar p-value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Discordant {
    /// Pairs with the event in the cell, not in the reference.
    pub n01: u64,
    /// Pairs with the event in the reference, not in the cell.
    pub n10: u64,
    /// McNemar's exact p-value.
    pub p: f64,
}

impl Discordant {
    /// Counts the discordant pairs of `(cell, reference)` events.
    pub fn of(pairs: impl Iterator<Item = (bool, bool)>) -> Self {
        let (mut n01, mut n10) = (0, 0);
        for (x, y) in pairs {
            match (x, y) {
                (true, false) => n01 += 1,
                (false, true) => n10 += 1,
                _ => {}
            }
        }
        Self {
            n01,
            n10,
            p: mcnemar_exact(n01, n10),
        }
    }
}

/// One cell's jobs as the comparison reads them, by replicate.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Per figure of [`CELL_FIGURES`], per replicate (None where not ok).
    pub values: &'a [Vec<Option<f64>>],
    /// Per replicate: two-wheel lift, None where the job was not ok.
    pub lift: &'a [Option<bool>],
    /// Per replicate: the critical search (studies with `[critical]`).
    pub critical: &'a [(Option<f64>, SearchStatus, bool)],
}

/// A cell against its reference.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PairedStats {
    /// The reference cell.
    pub reference: Option<usize>,
    /// Per figure of [`CELL_FIGURES`]: the paired differences `x - y`.
    pub diff: Vec<Describe>,
    /// Two-wheel lift.
    pub lift: Discordant,
    /// Per `[risk]` threshold event (figure > t), in the order given to [`compare`].
    pub exceed: Vec<Discordant>,
    /// The critical value's paired differences and the event "a value in the bracket
    /// or below" (studies with `[critical]`).
    pub critical: Option<(Describe, Discordant)>,
}

/// Compares `x` (a cell) with `y` (its reference cell `reference`). `events` are the
/// threshold events (index into [`CELL_FIGURES`], t) of `[risk]`: "figure > t" on a
/// job that counts (its `lift` is Some) and has a finite figure.
pub fn compare(reference: usize, x: Sample, y: Sample, events: &[(usize, f64)]) -> PairedStats {
    let pairs = |a: &[Option<f64>], b: &[Option<f64>]| -> Vec<f64> {
        (a.iter().enumerate())
            .filter_map(|(r, x)| match (x, partner(b, r).flatten()) {
                (Some(x), Some(y)) => Some(x - y),
                _ => None,
            })
            .collect()
    };
    let diff = (x.values.iter().zip(y.values))
        .map(|(a, b)| describe(&pairs(a, b)))
        .collect();
    let lift = Discordant::of(
        (x.lift.iter().enumerate())
            .filter_map(|(r, a)| Some(((*a)?, partner(y.lift, r).flatten()?))),
    );
    // Replicate r of a cell and its reference's partner replicate, as for the lift.
    let exceeds = |s: &Sample, m: usize, t: f64, r: usize| -> Option<bool> {
        partner(s.lift, r).flatten()?;
        let v = partner(&s.values[m], r).flatten()?;
        v.is_finite().then_some(v > t)
    };
    let exceed = events
        .iter()
        .map(|&(m, t)| {
            Discordant::of(
                (0..x.lift.len())
                    .filter_map(|r| Some((exceeds(&x, m, t, r)?, exceeds(&y, m, t, r)?))),
            )
        })
        .collect();
    let critical = (!x.critical.is_empty() && !y.critical.is_empty()).then(|| {
        let value: Vec<Option<f64>> = x.critical.iter().map(|c| c.0).collect();
        let base: Vec<Option<f64>> = y.critical.iter().map(|c| c.0).collect();
        let reached = |s: SearchStatus| match s {
            SearchStatus::Found | SearchStatus::BelowBracket => Some(true),
            SearchStatus::NoneInBracket => Some(false),
            SearchStatus::Failed => None,
        };
        let events = (x.critical.iter().enumerate())
            .filter_map(|(r, a)| Some((reached(a.1)?, reached(partner(y.critical, r)?.1)?)));
        (describe(&pairs(&value, &base)), Discordant::of(events))
    });
    PairedStats {
        reference: Some(reference),
        diff,
        lift,
        exceed,
        critical,
    }
}

/// The cells.parquet columns of `[paired]` (appended last, so studies without it keep
/// their bytes): `paired_reference` (the reference cell, null for the references),
/// `n_pairs`, per figure `{name}_paired_diff`, `_ci95_lo`, `_ci95_hi`, then
/// `two_wheel_lift_n01`, `_n10`, `_mcnemar_p`, and with `[critical]`
/// `critical_value_paired_diff` (+ interval), `critical_reached_n01`, `_n10`,
/// `_mcnemar_p`, and per `[risk]` threshold event (its column stem `stems[i]`, e.g.
/// `peak_rcf1n_gt_0p9`) `{stem}_n01`, `_n10`, `_mcnemar_p`.
pub fn push_cell_columns(
    t: &mut Table,
    stats: &[Option<PairedStats>],
    critical: bool,
    stems: &[String],
) {
    let get = |f: &dyn Fn(&PairedStats) -> Option<f64>| {
        Values::F64(stats.iter().map(|s| s.as_ref().and_then(f)).collect())
    };
    let count = |f: &dyn Fn(&PairedStats) -> u64| {
        Values::U64(stats.iter().map(|s| s.as_ref().map(f)).collect())
    };
    t.push(
        "paired_reference",
        count(&|s| s.reference.unwrap_or_default() as u64),
    );
    t.push(
        "n_pairs",
        count(&|s| s.diff.first().map_or(0, |d| d.n as u64)),
    );
    for (m, name) in CELL_FIGURES.iter().enumerate() {
        t.push(format!("{name}_paired_diff"), get(&|s| s.diff[m].mean));
        t.push(
            format!("{name}_paired_diff_ci95_lo"),
            get(&|s| s.diff[m].ci95_lo),
        );
        t.push(
            format!("{name}_paired_diff_ci95_hi"),
            get(&|s| s.diff[m].ci95_hi),
        );
    }
    t.push("two_wheel_lift_n01", count(&|s| s.lift.n01));
    t.push("two_wheel_lift_n10", count(&|s| s.lift.n10));
    t.push("two_wheel_lift_mcnemar_p", get(&|s| Some(s.lift.p)));
    if critical {
        let c = |s: &PairedStats| s.critical.unwrap_or_default();
        t.push("critical_value_paired_diff", get(&|s| c(s).0.mean));
        t.push(
            "critical_value_paired_diff_ci95_lo",
            get(&|s| c(s).0.ci95_lo),
        );
        t.push(
            "critical_value_paired_diff_ci95_hi",
            get(&|s| c(s).0.ci95_hi),
        );
        t.push("critical_reached_n01", count(&|s| c(s).1.n01));
        t.push("critical_reached_n10", count(&|s| c(s).1.n10));
        t.push("critical_reached_mcnemar_p", get(&|s| Some(c(s).1.p)));
    }
    for (i, stem) in stems.iter().enumerate() {
        let e = |s: &PairedStats| s.exceed.get(i).copied().unwrap_or_default();
        t.push(format!("{stem}_n01"), count(&|s| e(s).n01));
        t.push(format!("{stem}_n10"), count(&|s| e(s).n10));
        t.push(format!("{stem}_mcnemar_p"), get(&|s| Some(e(s).p)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two-sided binomial p-value at p = 1/2 by its definition, enumerating all 2^n
    /// outcomes: the probability of a count at least as far from n/2 as `k`.
    fn enumerated(k: u64, n: u64) -> f64 {
        let far = |x: u64| (2 * x as i64 - n as i64).abs();
        let hits = (0u64..1 << n)
            .filter(|o| far(o.count_ones() as u64) >= far(k))
            .count();
        hits as f64 / (1u64 << n) as f64
    }

    #[test]
    fn mcnemar_is_the_exact_binomial_test() {
        for n in 0..=16u64 {
            for k in 0..=n {
                let p = mcnemar_exact(k, n - k);
                assert!((p - enumerated(k, n)).abs() < 1e-12, "{k} of {n}: {p}");
            }
        }
        // By hand: 2 (1 + 10 + 45) / 1024 = 0.109375 = binomtest(2, 10).pvalue.
        assert!((mcnemar_exact(2, 8) - 0.109375).abs() < 1e-15);
        // Beyond enumeration, exact rationals: 2 sum_{i<=k} C(n, i) / 2^n with Python's
        // integer math.comb and fractions.Fraction (binomtest(40, 100).pvalue =
        // 0.05688793364098079, and 2^-2000 is below f64's range). Relative 1e-10: the
        // summed ratios lose a few ulps per term.
        let exact = [
            (40, 100, 0.05688793364098079),
            (900, 2000, 8.457089535503927e-06),
        ];
        for (k, n, want) in exact {
            let p = mcnemar_exact(k, n - k);
            assert!((p / want - 1.0).abs() < 1e-10, "{k} of {n}: {p}");
            assert_eq!(p, mcnemar_exact(n - k, k));
        }
        assert_eq!(mcnemar_exact(0, 0), 1.0);
    }

    #[test]
    fn threshold_events_pair_only_jobs_that_count_in_both_cells() {
        // Replicates 0..6; figure 0 in cell x and its reference y, t = 1.
        let x = vec![vec![
            Some(2.0),
            Some(0.5),
            Some(2.0),
            Some(2.0),
            None,
            Some(2.0),
        ]];
        let y = vec![vec![
            Some(0.5),
            Some(2.0),
            Some(2.0),
            Some(0.5),
            Some(2.0),
            Some(0.5),
        ]];
        // Replicate 5 of x left the model's range (does not count): no pair.
        let lx = vec![
            Some(false),
            Some(false),
            Some(false),
            Some(false),
            Some(false),
            None,
        ];
        let ly = vec![Some(false); 6];
        let s = |v, l| Sample {
            values: v,
            lift: l,
            critical: &[],
        };
        let st = compare(1, s(&x, &lx), s(&y, &ly), &[(0, 1.0)]);
        // Pairs 0 (x only), 1 (y only), 2 (both), 3 (x only); 4: x has no figure.
        let e = st.exceed[0];
        assert_eq!((e.n01, e.n10), (2, 1));
        assert_eq!(e.p, mcnemar_exact(2, 1));
    }

    #[test]
    fn paired_difference_interval_is_students_sleep_example() {
        // Student (1908) / Cushny & Peebles: extra hours of sleep under two drugs, ten
        // patients. R's t.test(extra ~ group, data = sleep, paired = TRUE) gives the mean
        // difference -1.58 and the 95 % interval [-2.4598858, -0.7001142].
        let g1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
        let g2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];
        let a = vec![g1.iter().map(|&x| Some(x)).collect::<Vec<_>>()];
        let b = vec![g2.iter().map(|&x| Some(x)).collect::<Vec<_>>()];
        let lift = vec![Some(false); 10];
        let s = |v| Sample {
            values: v,
            lift: &lift,
            critical: &[],
        };
        let d = compare(1, s(&a), s(&b), &[]).diff[0];
        // t(0.975, 9) is tabulated to 1e-6: the ends agree to 1e-6.
        assert!((d.mean.unwrap() + 1.58).abs() < 1e-12);
        assert!((d.ci95_lo.unwrap() + 2.4598858).abs() < 1e-6, "{d:?}");
        assert!((d.ci95_hi.unwrap() + 0.7001142).abs() < 1e-6, "{d:?}");
    }
}
