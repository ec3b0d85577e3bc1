//! Rollover risk as a probability: the study file's optional `[risk]` table, the event
//! counts behind it, and the adaptive stopping rule.
//!
//! ```toml
//! [risk]
//! metric = "peak_rcf1n"             # default; any per-cell figure of cells.parquet
//! thresholds = [0.8, 0.9, 1.0]      # P(metric > t) per cell, with a 95 % Wilson interval
//! # optional: add realisations in batches until the target's interval is narrow enough
//! adaptive = { target = "peak_rcf1n_gt_0.9", half_width = 0.02, batch = 100, max_replicates = 5000 }
//! ```
//!
//! **Events.** A job counts towards a cell's probabilities when it is ok (`ok` or
//! `stopped_at_lift_off`); for a threshold it must also have a finite metric. The event
//! "metric > t" is strict. Two-wheel lift is the `two_wheel_lift` flag of an ok job,
//! the same count as `p_two_wheel_lift` of every study.
//!
//! **Adaptive replicates.** A stochastic cell runs its first `replicates` realisations
//! (the study's own count, the minimum), then batches of `batch` more, up to
//! `max_replicates`. The batch boundaries are n = replicates, replicates + batch, ...,
//! max_replicates. After each boundary the 95 % Wilson interval of the target
//! probability is formed from the cell's jobs 0..n; the cell stops at the first boundary
//! where its half-width (hi - lo) / 2 is below `half_width`, or at `max_replicates`
//! ("hit the budget"). The decision for a cell reads only that cell's own results in
//! replicate order, each of which is a pure function of (cell, replicate seed), so the
//! set of jobs that run — and every output byte — is a pure function of the study file,
//! whatever the thread count, scheduling or resume history. Cells on a deterministic
//! road run once, as in every study. [`stopping_point`] is the rule as one function;
//! the runner applies it batch by batch and the reducer recomputes it from the results.

use crate::spec::risk::{Adaptive, Target};
use crate::stats::wilson;

/// The outcome of one job for `target`: `None` when it does not count (not ok, or no
/// finite metric), else whether the event happened.
pub fn event(
    target: Target,
    thresholds: &[f64],
    ok: bool,
    lift: bool,
    metric: Option<f64>,
) -> Option<bool> {
    if !ok {
        return None;
    }
    match target {
        Target::TwoWheelLift => Some(lift),
        Target::Exceeds(i) => metric.filter(|m| m.is_finite()).map(|m| m > thresholds[i]),
    }
}

/// Half-width (hi - lo) / 2 of the 95 % Wilson interval of k in n (None for n = 0).
pub fn half_width(k: usize, n: usize) -> Option<f64> {
    let w = wilson(k, n);
    Some(0.5 * (w.hi? - w.lo?))
}

/// The batch boundaries (cumulative replicate counts) of an adaptive cell.
pub fn boundaries(replicates: u64, a: &Adaptive) -> Vec<u64> {
    let first = replicates.min(a.max_replicates);
    let mut v = vec![first];
    while let Some(&n) = v.last().filter(|&&n| n < a.max_replicates) {
        v.push(n.saturating_add(a.batch).min(a.max_replicates));
    }
    v
}

/// True when a cell with `k` events in `n` counted jobs may stop.
pub fn converged(k: usize, n: usize, a: &Adaptive) -> bool {
    half_width(k, n).is_some_and(|h| h < a.half_width)
}

/// The stopping rule applied to a cell's outcomes in replicate order (`events[r]` as
/// from [`event`]): the replicates used and whether the budget was hit. Only the first
/// boundaries' worth of `events` is read, so it may hold more than were run.
pub fn stopping_point(events: &[Option<bool>], replicates: u64, a: &Adaptive) -> (u64, bool) {
    for &b in &boundaries(replicates, a) {
        let seen = &events[..(b as usize).min(events.len())];
        let n = seen.iter().flatten().count();
        let k = seen.iter().flatten().filter(|e| **e).count();
        if converged(k, n, a) {
            return (b, false);
        }
    }
    (a.max_replicates, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::risk::{probability_column, threshold_tag};

    fn a(batch: u64, max: u64) -> Adaptive {
        Adaptive {
            target: "two_wheel_lift".into(),
            half_width: 0.05,
            batch,
            max_replicates: max,
        }
    }

    #[test]
    fn tags_and_boundaries() {
        assert_eq!(threshold_tag(0.9), "0p9");
        assert_eq!(threshold_tag(1.0), "1");
        assert_eq!(threshold_tag(-0.25), "m0p25");
        assert_eq!(probability_column("peak_rcf1n", 0.8), "p_peak_rcf1n_gt_0p8");
        assert_eq!(boundaries(50, &a(100, 300)), [50, 150, 250, 300]);
        assert_eq!(boundaries(100, &a(100, 100)), [100]);
    }

    #[test]
    fn stops_at_first_narrow_boundary() {
        // All zeros: half-width z^2 / (2 (n + z^2)) < 0.05 from n = 35 on.
        let e = vec![Some(false); 1000];
        assert_eq!(stopping_point(&e, 10, &a(10, 1000)), (40, false));
        // p = 1/2 needs n ~ 384: boundaries 10, 20, ..., first above is 390.
        let half: Vec<Option<bool>> = (0..1000).map(|r| Some(r % 2 == 0)).collect();
        assert_eq!(stopping_point(&half, 10, &a(10, 1000)).0, 390);
        assert_eq!(stopping_point(&half, 10, &a(10, 200)), (200, true));
        // Jobs that do not count leave n short.
        assert_eq!(stopping_point(&[None; 100], 10, &a(10, 100)), (100, true));
    }
}
