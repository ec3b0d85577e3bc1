//! Rollover risk as a probability: the study file's optional `[risk]` table, the event
//! counts behind it, and the adaptive stopping rule.
//!
//! ```toml
//! [risk]
//! metric = "peak_rcf1n"             # default; any per-cell figure of cells.parquet
//! thresholds = [0.8, 0.9, 1.0]      # P(metric > t) per cell, with a 95 % Wilson interval
//! # optional: add realisations in batches until the target's interval is narrow enough
//! adaptive = { target = "peak_rcf1n_gt_0.9", half_width = 0.02, batch = 100, max_replicates = 5000 }
//! # or relative to the estimate:   adaptive = { relative_half_width = 0.1, max_replicates = 100000 }
//! # or until a decision is sure:   adaptive = { decide_below = 0.01, max_replicates = 20000 }
//! ```
//!
//! **Events.** A job counts towards a cell's probabilities when it ran (`ok` or
//! `stopped_at_lift_off`) and stayed in the model's range until it lifted two wheels
//! (`validity = "ok"`, see [`counts`]); for a threshold it must also have a finite
//! metric. The event "metric > t" is strict. Two-wheel lift is the `two_wheel_lift`
//! flag of a counted job, the same count as `p_two_wheel_lift` of every study. Jobs
//! that left the model's range are not events and not non-events: cells.parquet gives
//! their share beside the probabilities (`outside_fraction`), and a probability over
//! the counted jobs, p, bounds the one over all jobs between p (1 - f) and p (1 - f) + f
//! for an outside fraction f.
//!
//! **Adaptive replicates.** A stochastic cell runs its first `replicates` realisations
//! (the study's own count, the minimum), then batches of `batch` more, up to
//! `max_replicates`. The batch boundaries are n = replicates, replicates + batch, ...,
//! max_replicates. After each boundary the 95 % Wilson interval [lo, hi] of the target
//! probability is formed from the cell's jobs 0..n, and the cell stops at the first
//! boundary where ([`decision`]):
//! - `half_width = h`: (hi - lo) / 2 < h;
//! - `relative_half_width = r`: (hi - lo) / 2 < r k / n, with k >= 1 events (a probability
//!   of 1e-3 at r = 0.1 needs about 4 10^5 runs; a cell that never sees an event runs to
//!   its budget);
//! - `decide_below = L`: hi < L ("below") or lo > L ("above"): the decision "is the
//!   probability below L?" is settled at 95 % confidence, one-sided 97.5 %;
//!
//! or at `max_replicates` ("budget"; cells.parquet `adaptive_stop`). A cell that reaches
//! its budget with no event can only bound the probability (Wilson hi ~ 3.84 / n); the
//! run and the report say so and name the rare-event mode (`[rare]`), which estimates
//! probabilities down to 1e-6 in thousands of runs. The decision for a cell reads only
//! that cell's own results in replicate order, each of which is a pure function of
//! (cell, replicate seed), so the set of jobs that run — and every output byte — is a
//! pure function of the study file, whatever the thread count, scheduling or resume
//! history. Cells on a deterministic road run once, as in every study.
//! [`stopping_point`] is the rule as one function; the runner applies it batch by batch
//! and the reducer recomputes it from the results. Stopping at the first boundary where
//! the rule holds makes the interval's coverage a little below its nominal 95 % (a
//! sequential test looked at many times); batches of 100 or more keep the number of
//! looks small.

use crate::spec::risk::{Adaptive, Rule, Target};
use crate::stats::wilson;

/// The `validity` of a run that stayed in the model's range (jobs.parquet).
pub const VALID: &str = "ok";

/// Whether a job counts towards its cell's probabilities: it ran (`ok` or
/// `stopped_at_lift_off`) and stayed in the model's range until it lifted two wheels
/// (`validity` = `ok`, [`rollsweep_model::validity`]). Diverged, failed and invalid
/// jobs are counted apart (cells.parquet `n_diverged`, `n_failed`, `n_invalid`).
pub fn counts(status: Option<&str>, validity: Option<&str>) -> bool {
    matches!(status, Some("ok" | "stopped_at_lift_off")) && validity == Some(VALID)
}

/// The outcome of one job for `target`: `None` when it does not count ([`counts`], or
/// no finite metric), else whether the event happened.
pub fn event(
    target: Target,
    thresholds: &[f64],
    counted: bool,
    lift: bool,
    metric: Option<f64>,
) -> Option<bool> {
    if !counted {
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

/// Why an adaptive cell stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// Its interval became as narrow as asked (`half_width`, `relative_half_width`).
    Precise,
    /// Its interval lies wholly below the decision level.
    Below,
    /// Its interval lies wholly above the decision level.
    Above,
    /// It reached `max_replicates` first.
    Budget,
}

impl Stop {
    /// The cells.parquet `adaptive_stop` value.
    pub fn name(self) -> &'static str {
        match self {
            Stop::Precise => "precise",
            Stop::Below => "below",
            Stop::Above => "above",
            Stop::Budget => "budget",
        }
    }
}

/// Whether a cell with `k` events in `n` counted jobs may stop, and why.
pub fn decision(k: usize, n: usize, a: &Adaptive) -> Option<Stop> {
    let w = wilson(k, n);
    let (lo, hi) = (w.lo?, w.hi?);
    let half = 0.5 * (hi - lo);
    match a.rule() {
        Rule::HalfWidth(h) => (half < h).then_some(Stop::Precise),
        Rule::RelativeHalfWidth(r) => {
            (k > 0 && half < r * k as f64 / n as f64).then_some(Stop::Precise)
        }
        Rule::DecideBelow(level) if hi < level => Some(Stop::Below),
        Rule::DecideBelow(level) if lo > level => Some(Stop::Above),
        Rule::DecideBelow(_) => None,
    }
}

/// The stopping rule applied to a cell's outcomes in replicate order (`events[r]` as
/// from [`event`]): the replicates used and why it stopped. Only the first
/// boundaries' worth of `events` is read, so it may hold more than were run.
pub fn stopping_point(events: &[Option<bool>], replicates: u64, a: &Adaptive) -> (u64, Stop) {
    for &b in &boundaries(replicates, a) {
        let seen = &events[..(b as usize).min(events.len())];
        let n = seen.iter().flatten().count();
        let k = seen.iter().flatten().filter(|e| **e).count();
        if let Some(stop) = decision(k, n, a) {
            return (b, stop);
        }
    }
    (a.max_replicates, Stop::Budget)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::risk::{probability_column, threshold_tag};

    fn a(batch: u64, max: u64) -> Adaptive {
        Adaptive {
            target: "two_wheel_lift".into(),
            half_width: Some(0.05),
            relative_half_width: None,
            decide_below: None,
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
        assert_eq!(stopping_point(&e, 10, &a(10, 1000)), (40, Stop::Precise));
        // p = 1/2 needs n ~ 384: boundaries 10, 20, ..., first above is 390.
        let half: Vec<Option<bool>> = (0..1000).map(|r| Some(r % 2 == 0)).collect();
        assert_eq!(stopping_point(&half, 10, &a(10, 1000)).0, 390);
        assert_eq!(stopping_point(&half, 10, &a(10, 200)), (200, Stop::Budget));
        // Jobs that do not count leave n short.
        assert_eq!(
            stopping_point(&[None; 100], 10, &a(10, 100)),
            (100, Stop::Budget)
        );
    }

    fn rule(half: Option<f64>, rel: Option<f64>, below: Option<f64>) -> Adaptive {
        Adaptive {
            half_width: half,
            relative_half_width: rel,
            decide_below: below,
            ..a(100, 100_000)
        }
    }

    #[test]
    fn relative_rule_needs_events_and_scales_with_p() {
        let r = rule(None, Some(0.1), None);
        // No event: the relative width is undefined however many runs.
        assert_eq!(decision(0, 1_000_000, &r), None);
        // p = 0.01: half-width ~ 1.96 sqrt(p (1-p) / n) < 0.1 p needs n > 38,032.
        let n_needed = (1.96f64.powi(2) * 0.99 / (0.01 * 0.1f64.powi(2))).ceil() as usize;
        assert_eq!(decision(n_needed / 100 - 20, n_needed - 2000, &r), None);
        assert_eq!(
            decision(n_needed / 100 + 20, n_needed + 2000, &r),
            Some(Stop::Precise)
        );
    }

    #[test]
    fn decision_rule_stops_on_either_side_only() {
        let r = rule(None, None, Some(0.01));
        // 0 of n: Wilson hi = 3.84 / (n + 3.84) < 0.01 from n = 381 on.
        assert_eq!(decision(0, 380, &r), None);
        assert_eq!(decision(0, 381, &r), Some(Stop::Below));
        // 20 of 1000 (2 %): lo ~ 1.30 % > 1 %.
        assert_eq!(decision(20, 1000, &r), Some(Stop::Above));
        // 10 of 1000 straddles the level.
        assert_eq!(decision(10, 1000, &r), None);
        // Stopping point over a stream of non-events: the first boundary past 381.
        let e = vec![Some(false); 2000];
        assert_eq!(stopping_point(&e, 100, &r), (400, Stop::Below));
    }

    #[test]
    fn only_jobs_in_the_models_range_count() {
        assert!(counts(Some("ok"), Some("ok")));
        assert!(counts(Some("stopped_at_lift_off"), Some("ok")));
        assert!(!counts(Some("ok"), Some("contact_tension")));
        assert!(!counts(Some("diverged"), Some("ok")));
        assert!(!counts(Some("failed"), None));
        assert_eq!(event(Target::TwoWheelLift, &[], false, true, None), None);
    }
}
