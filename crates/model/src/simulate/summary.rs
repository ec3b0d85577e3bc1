//! [`Summary`]: the figures of one run, and how the samples fold into it.

use serde::{Deserialize, Serialize};

use super::peaks::{PeakTracker, peak_signals, peak_signals_l};
use super::run::{Sample, Status};
use crate::dynamics::{Outputs, Rcf, State};
use crate::lanes::Real;
use crate::validity::{Limits, Violation};

/// Peak figures of one run (the `simulate --json` keys). Tyre arrays in order 1..4.
///
/// The peaks are taken over the step points, the samples inside the steps
/// ([`Integration::peak_samples`](super::Integration::peak_samples)) and the steer
/// breakpoints, and refined between them, so a peak can lie between, and beyond, the
/// step samples a [`Recorder`](super::Recorder) sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Peak RCF1n (21) over the run [-].
    pub peak_rcf1n: f64,
    /// Time of the peak RCF1n \[s\].
    pub t_peak_rcf1n_s: f64,
    /// Minimum RCF1 (17) over the run [m/s^2].
    pub min_rcf1_mps2: f64,
    /// Peak RCF2 [-].
    pub peak_rcf2: f64,
    /// Peak RCF3 = LTR [-].
    pub peak_rcf3: f64,
    /// Time of the peak RCF3 \[s\].
    pub t_peak_rcf3_s: f64,
    /// max |alpha1| (front) \[deg\].
    pub max_abs_alpha_front_deg: f64,
    /// max |alpha2| (rear) \[deg\].
    pub max_abs_alpha_rear_deg: f64,
    /// max |phi| \[deg\].
    pub max_abs_roll_deg: f64,
    /// max |dphi/dt| [deg/s].
    pub max_abs_roll_rate_dps: f64,
    /// max |ay| [m/s^2].
    pub max_abs_ay_mps2: f64,
    /// Minimum tyre load per tyre \[N\].
    pub min_fz_n: [f64; 4],
    /// Maximum tyre load per tyre \[N\].
    pub max_fz_n: [f64; 4],
    /// Minimum lateral force per tyre \[N\].
    pub min_fy_n: [f64; 4],
    /// Maximum lateral force per tyre \[N\].
    pub max_fy_n: [f64; 4],
    /// First time each tyre's load reached zero \[s\], if it did.
    pub t_lift_off_s: [Option<f64>; 4],
    /// Whether both tyres of one side were off the ground at once.
    pub two_wheel_lift: bool,
    /// First time of two-wheel lift-off \[s\].
    pub t_two_wheel_lift_s: Option<f64>,
    /// Final heading \[deg\].
    pub final_heading_deg: f64,
    /// Final ground position X \[m\].
    pub final_x_m: f64,
    /// Final ground position Y \[m\].
    pub final_y_m: f64,
    /// The first assumption of the model the run left before any two-wheel lift-off
    /// (None: the run stayed in the model's range; [`crate::validity`]).
    #[serde(default)]
    pub validity: Option<Violation>,
    /// The second-largest local maximum of the RCF1n history at least
    /// [`SECOND_PEAK_SEPARATION_S`] from the largest (Table 6's "peak 2") [-]; None
    /// when there is none.
    #[serde(default)]
    pub peak2_rcf1n: Option<f64>,
    /// Its time \[s\].
    #[serde(default)]
    pub t_peak2_rcf1n_s: Option<f64>,
}

/// Minimum time between Table 6's "peak 1" and "peak 2" \[s\]: about half the roll
/// period (1 / 1.19 Hz = 0.84 s), so the road's ripples on the flanks of the largest
/// peak are not counted as a second one.
pub const SECOND_PEAK_SEPARATION_S: f64 = 0.5;

/// The local maxima of one signal sampled in time order, reduced to the largest and
/// the largest at least [`SECOND_PEAK_SEPARATION_S`] from it, without keeping the
/// history: the record-setting maxima (increasing values, so the best one before any
/// time is the last record before it) and the best maximum after the current best. On
/// [`F64x`](crate::lanes::F64x), one per lane of runs that share their sample times.
#[derive(Debug, Clone)]
pub(super) struct SecondPeak<T = f64> {
    /// The last three samples (t, value), oldest first.
    last: [(f64, T); 3],
    seen: usize,
    /// Per lane: the maxima found so far.
    maxima: Vec<Maxima>,
}

/// One lane's maxima of a [`SecondPeak`].
#[derive(Debug, Clone, Default)]
struct Maxima {
    /// Local maxima that beat every earlier one, in time order.
    records: Vec<(f64, f64)>,
    /// The best local maximum at least the separation after the last record.
    after: Option<(f64, f64)>,
}

impl Maxima {
    /// Folds in the local maximum of the three samples (t, value).
    #[inline(always)]
    fn fold(&mut self, p0: (f64, f64), p1: (f64, f64), p2: (f64, f64)) {
        let (tm, ym) = vertex(p0, p1, p2);
        match self.records.last() {
            Some(&(_, best)) if ym <= best => {
                let t_best = self.records[self.records.len() - 1].0;
                if tm - t_best >= SECOND_PEAK_SEPARATION_S && self.after.is_none_or(|(_, a)| ym > a)
                {
                    self.after = Some((tm, ym));
                }
            }
            _ => {
                self.records.push((tm, ym));
                self.after = None;
            }
        }
    }

    /// (time, value) of the second peak, if there is one.
    fn second(&self) -> Option<(f64, f64)> {
        let &(t_best, _) = self.records.last()?;
        let before = self
            .records
            .iter()
            .rev()
            .find(|(t, _)| t_best - t >= SECOND_PEAK_SEPARATION_S)
            .copied();
        match (before, self.after) {
            (Some(b), Some(a)) => Some(if a.1 > b.1 { a } else { b }),
            (b, a) => b.or(a),
        }
    }
}

impl<T: Real> Default for SecondPeak<T> {
    fn default() -> Self {
        Self {
            last: [(0.0, T::splat(0.0)); 3],
            seen: 0,
            maxima: vec![Maxima::default(); T::LANES],
        }
    }
}

impl<T: Real> SecondPeak<T> {
    /// Folds the next sample (t \[s\], value) in.
    #[inline(always)]
    pub(super) fn fold(&mut self, t: f64, v: T) {
        self.last = [self.last[1], self.last[2], (t, v)];
        self.seen += 1;
        let [(t0, y0), (t1, y1), (t2, y2)] = self.last;
        if self.seen < 3 || !(t0 < t1 && t1 < t2) {
            return;
        }
        let local_max = T::mask_and(y1.gt(y0), y2.le(y1));
        if !T::any(local_max) {
            return;
        }
        for (j, maxima) in self.maxima.iter_mut().enumerate() {
            if T::mask_lane(local_max, j) {
                maxima.fold((t0, y0.lane(j)), (t1, y1.lane(j)), (t2, y2.lane(j)));
            }
        }
    }

    /// (time, value) of lane `j`'s second peak, if there is one.
    pub(super) fn second(&self, j: usize) -> Option<(f64, f64)> {
        self.maxima[j].second()
    }
}

/// The vertex of the parabola through three samples with t0 < t1 < t2 and a middle
/// value not below either side, clamped to [t0, t2] (the middle sample where the three
/// are collinear).
fn vertex((t0, y0): (f64, f64), (t1, y1): (f64, f64), (t2, y2): (f64, f64)) -> (f64, f64) {
    let (d0, d2) = (t0 - t1, t2 - t1);
    let (s0, s2) = ((y0 - y1) / d0, (y2 - y1) / d2);
    // y = y1 + b (t - t1) + a (t - t1)^2 through the three points.
    let a = (s2 - s0) / (d2 - d0);
    let b = s0 - a * d0;
    // Not a downward parabola (collinear samples, or NaN): the middle sample.
    if a.is_nan() || a >= 0.0 {
        return (t1, y1);
    }
    let dt = (-b / (2.0 * a)).clamp(d0, d2);
    (t1 + dt, y1 + b * dt + a * dt * dt)
}

impl Summary {
    pub(crate) fn new() -> Self {
        Self {
            peak_rcf1n: f64::NEG_INFINITY,
            t_peak_rcf1n_s: 0.0,
            min_rcf1_mps2: f64::INFINITY,
            peak_rcf2: 0.0,
            peak_rcf3: f64::NEG_INFINITY,
            t_peak_rcf3_s: 0.0,
            max_abs_alpha_front_deg: 0.0,
            max_abs_alpha_rear_deg: 0.0,
            max_abs_roll_deg: 0.0,
            max_abs_roll_rate_dps: 0.0,
            max_abs_ay_mps2: 0.0,
            min_fz_n: [f64::INFINITY; 4],
            max_fz_n: [f64::NEG_INFINITY; 4],
            min_fy_n: [f64::INFINITY; 4],
            max_fy_n: [f64::NEG_INFINITY; 4],
            t_lift_off_s: [None; 4],
            two_wheel_lift: false,
            t_two_wheel_lift_s: None,
            final_heading_deg: 0.0,
            final_x_m: 0.0,
            final_y_m: 0.0,
            validity: None,
            peak2_rcf1n: None,
            t_peak2_rcf1n_s: None,
        }
    }

    /// The name of the first field that is not finite (a time that is `None` is fine).
    pub fn first_non_finite(&self) -> Option<&'static str> {
        let scalars = [
            ("peak_rcf1n", self.peak_rcf1n),
            ("t_peak_rcf1n_s", self.t_peak_rcf1n_s),
            ("min_rcf1_mps2", self.min_rcf1_mps2),
            ("peak_rcf2", self.peak_rcf2),
            ("peak_rcf3", self.peak_rcf3),
            ("t_peak_rcf3_s", self.t_peak_rcf3_s),
            ("max_abs_alpha_front_deg", self.max_abs_alpha_front_deg),
            ("max_abs_alpha_rear_deg", self.max_abs_alpha_rear_deg),
            ("max_abs_roll_deg", self.max_abs_roll_deg),
            ("max_abs_roll_rate_dps", self.max_abs_roll_rate_dps),
            ("max_abs_ay_mps2", self.max_abs_ay_mps2),
            ("final_heading_deg", self.final_heading_deg),
            ("final_x_m", self.final_x_m),
            ("final_y_m", self.final_y_m),
            ("peak2_rcf1n", self.peak2_rcf1n.unwrap_or(0.0)),
            ("t_peak2_rcf1n_s", self.t_peak2_rcf1n_s.unwrap_or(0.0)),
        ];
        let per_tyre = [
            ("min_fz_n", self.min_fz_n),
            ("max_fz_n", self.max_fz_n),
            ("min_fy_n", self.min_fy_n),
            ("max_fy_n", self.max_fy_n),
        ];
        let times = self.t_lift_off_s.iter().chain([&self.t_two_wheel_lift_s]);
        scalars
            .iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(n, _)| *n)
            .or_else(|| {
                per_tyre
                    .iter()
                    .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
                    .map(|(n, _)| *n)
            })
            .or_else(|| {
                times
                    .flatten()
                    .any(|t| !t.is_finite())
                    .then_some("t_lift_off_s")
            })
    }

    /// Folds one sample's lift-off state in (at `t` \[s\], tyre loads `fz` \[N\]; the
    /// peaks are tracked by [`PeakTracker`]).
    #[inline(always)]
    fn update_lift_off(&mut self, t: f64, fz: &[f64; 4]) {
        let off = fz.map(|f| f <= 0.0);
        // All four on the ground, nearly always: one test instead of six.
        if !(off[0] | off[1] | off[2] | off[3]) {
            return;
        }
        // The earliest time, not the first seen: a refined sample at a parabola's
        // vertex can lie before the last sample folded.
        let earliest = |t0: Option<f64>| Some(t0.map_or(t, |t0| t0.min(t)));
        for (i, &o) in off.iter().enumerate() {
            if o {
                self.t_lift_off_s[i] = earliest(self.t_lift_off_s[i]);
            }
        }
        if (off[0] && off[1]) || (off[2] && off[3]) {
            self.two_wheel_lift = true;
            self.t_two_wheel_lift_s = earliest(self.t_two_wheel_lift_s);
        }
    }

    /// Records the first limit of `limits` that the sample at `t` \[s\] (tyre loads
    /// `fz` \[N\], roll `phi` \[rad\]) breaks, while the run has not lifted two wheels
    /// (call after [`Summary::update_lift_off`]).
    #[inline(always)]
    fn update_validity(&mut self, t: f64, fz: &[f64; 4], phi: f64, limits: &Limits) {
        if self.two_wheel_lift {
            return;
        }
        if let Some((assumption, value)) = limits.check(fz, phi) {
            // The earliest, as for lift-off: a refined vertex can precede the last
            // sample folded.
            if self.validity.is_none_or(|v| t < v.t_s) {
                self.validity = Some(Violation {
                    assumption,
                    t_s: t,
                    value,
                });
            }
        }
    }

    /// Folds a sample's lift-off state and validity in (at `t` \[s\], tyre loads `fz`
    /// \[N\], roll `phi` \[rad\]).
    #[inline(always)]
    fn update_contact(&mut self, t: f64, fz: &[f64; 4], phi: f64, limits: &Limits) {
        self.update_lift_off(t, fz);
        self.update_validity(t, fz, phi, limits);
    }

    /// Writes lane `j`'s tracked peaks and the final state in (angles converted to
    /// degrees).
    pub(super) fn finish<T: Real>(&mut self, peaks: &PeakTracker<T>, j: usize, last: &State) {
        let (v, t) = (
            peaks.best.map(|b| b.lane(j)),
            peaks.t_best.map(|b| b.lane(j)),
        );
        self.peak_rcf1n = v[0];
        self.t_peak_rcf1n_s = t[0];
        self.min_rcf1_mps2 = -v[1];
        self.peak_rcf2 = v[2];
        self.peak_rcf3 = v[3];
        self.t_peak_rcf3_s = t[1];
        self.max_abs_alpha_front_deg = v[4].to_degrees();
        self.max_abs_alpha_rear_deg = v[5].to_degrees();
        self.max_abs_roll_deg = v[6].to_degrees();
        self.max_abs_roll_rate_dps = v[7].to_degrees();
        self.max_abs_ay_mps2 = v[8];
        for i in 0..4 {
            self.max_fz_n[i] = v[9 + i];
            self.min_fz_n[i] = -v[13 + i];
            self.max_fy_n[i] = v[17 + i];
            self.min_fy_n[i] = -v[21 + i];
        }
        self.final_heading_deg = last.psi.to_degrees();
        self.final_x_m = last.x;
        self.final_y_m = last.y;
    }
}

/// What a run folds its samples into: the peaks and the lift-off state. On
/// [`F64x`](crate::lanes::F64x), those of runs in lanes that share their sample times:
/// the peaks' running maxima and the tests for the rare events (a parabola that may beat
/// them, a lifted wheel, a broken limit) run on all lanes at once, the events lane by
/// lane, so each lane folds to the bits of its run alone.
#[derive(Debug, Clone)]
pub(super) struct Reduction<T = f64> {
    /// One per lane.
    summaries: Vec<Summary>,
    peaks: PeakTracker<T>,
    limits: Limits,
    second: SecondPeak<T>,
}

impl<T: Real> Reduction<T> {
    pub(super) fn new(spacing: f64, breakpoints: Vec<f64>, limits: Limits) -> Self {
        Self {
            summaries: vec![Summary::new(); T::LANES],
            peaks: PeakTracker::new(spacing, breakpoints),
            limits,
            second: SecondPeak::default(),
        }
    }

    /// Whether lane `j` has lifted both wheels of one side.
    #[inline(always)]
    pub(super) fn two_wheel_lift(&self, j: usize) -> bool {
        self.summaries[j].two_wheel_lift
    }

    /// Folds in the sample at `t` \[s\] of state `x`, its outputs and its RCFs, with
    /// the samples that `refine(lane, tv)` evaluates at the parabola's vertices (see
    /// [`PeakTracker::fold`]).
    #[inline(always)]
    pub(super) fn fold_l(
        &mut self,
        t: f64,
        (x, out, rcf): (&State<T>, &Outputs<T>, &Rcf<T>),
        refine: &mut impl FnMut(usize, f64) -> Option<Sample>,
    ) {
        let (limits, summaries) = (&self.limits, &mut self.summaries);
        let mut signals = |j: usize, tv: f64| {
            refine(j, tv).map(|at| {
                summaries[j].update_contact(at.t, &at.out.fz, at.state.phi, limits);
                peak_signals(&at)
            })
        };
        let v = peak_signals_l(x, out, rcf);
        self.second.fold(t, v[0]);
        self.peaks.fold(t, v, &mut signals);
        // Lift-off and limits: one test over the lanes, the work on a lane that hit.
        let fz = &out.fz;
        let zero = T::splat(0.0);
        let lifted = (1..4).fold(fz[0].le(zero), |m, i| T::mask_or(m, fz[i].le(zero)));
        let hits = T::mask_or(lifted, self.limits.broken_l(fz, x.phi));
        if T::any(hits) {
            for j in (0..T::LANES).filter(|&j| T::mask_lane(hits, j)) {
                let fz_j = fz.map(|f| f.lane(j));
                self.summaries[j].update_contact(t, &fz_j, x.phi.lane(j), &self.limits);
            }
        }
    }

    /// The Summary of lane `j`'s run, which ended in state `last`.
    pub(super) fn finish_lane(&self, j: usize, last: &State) -> Summary {
        let mut summary = self.summaries[j].clone();
        summary.finish(&self.peaks, j, last);
        if let Some((t, v)) = self.second.second(j) {
            summary.peak2_rcf1n = Some(v);
            summary.t_peak2_rcf1n_s = Some(t);
        }
        summary
    }
}

impl Reduction {
    /// Folds one sample in (step points and dense samples alike), its peaks refined
    /// by the parabola's vertex value.
    #[inline(always)]
    pub(super) fn fold(&mut self, s: &Sample) {
        self.fold_refined(s, &mut |_| None);
    }

    /// [`Reduction::fold`], with the samples that `refine` evaluates at the parabola's
    /// vertices (see [`PeakTracker::fold`]).
    #[inline(always)]
    pub(super) fn fold_refined(
        &mut self,
        s: &Sample,
        refine: &mut impl FnMut(f64) -> Option<Sample>,
    ) {
        self.fold_l(s.t, (&s.state, &s.out, &s.rcf), &mut |_, tv| refine(tv));
    }

    /// The Summary of a run that ended in state `last`.
    pub(super) fn finish(self, last: &State) -> Summary {
        self.finish_lane(0, last)
    }
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// How it ended.
    pub status: Status,
    /// Peaks over the simulated part.
    pub summary: Summary,
}

impl Run {
    /// A run that ended with `status`: a run whose figures are not all finite has left
    /// the model whatever its state did (a parameter of 1e308 gives RCF1 = -inf with
    /// a finite state), so it counts as diverged at `t_end_s` \[s\], naming the first
    /// such figure.
    pub fn new(status: Status, summary: Summary, t_end_s: f64) -> Self {
        let status = match (status, summary.first_non_finite()) {
            (Status::Diverged { t_s, reason }, _) => Status::Diverged { t_s, reason },
            (_, Some(name)) => Status::Diverged {
                t_s: t_end_s,
                reason: format!("figure {name} is not finite"),
            },
            (status, None) => status,
        };
        Self { status, summary }
    }
}

#[cfg(test)]
mod second_peak_tests {
    use super::*;

    fn second_of(samples: &[(f64, f64)]) -> Option<(f64, f64)> {
        let mut p = SecondPeak::<f64>::default();
        for &(t, v) in samples {
            p.fold(t, v);
        }
        p.second(0)
    }

    #[test]
    fn parabola_vertex_is_exact_on_a_parabola() {
        let f = |t: f64| 0.9 - 3.0 * (t - 2.013) * (t - 2.013);
        let (t, v) = vertex((1.99, f(1.99)), (2.0, f(2.0)), (2.02, f(2.02)));
        assert!((t - 2.013).abs() < 1e-12 && (v - 0.9).abs() < 1e-12);
    }

    #[test]
    fn second_peak_is_the_largest_local_maximum_far_enough_from_the_first() {
        // Two humps: 1.0 at 3 s and 0.8 at 6 s, a ripple 0.99 at 3.2 s (too close).
        let signal = |t: f64| {
            let hump = |c: f64, h: f64| h * (-(t - c) * (t - c) / 0.08).exp();
            let ripple = 0.99 * (-(t - 3.2) * (t - 3.2) / 0.0004).exp();
            hump(3.0, 1.0).max(hump(6.0, 0.8)).max(ripple)
        };
        let samples: Vec<(f64, f64)> = (0..1000)
            .map(|i| (i as f64 * 0.01, signal(i as f64 * 0.01)))
            .collect();
        let (t, v) = second_of(&samples).unwrap();
        assert!((t - 6.0).abs() < 0.01 && (v - 0.8).abs() < 1e-4, "{t} {v}");
        // The second peak before the first: the same answer mirrored in time.
        let mirrored: Vec<(f64, f64)> = (0..1000)
            .map(|i| (i as f64 * 0.01, signal(9.99 - i as f64 * 0.01)))
            .collect();
        let (t, v) = second_of(&mirrored).unwrap();
        assert!((t - 3.99).abs() < 0.01 && (v - 0.8).abs() < 1e-4, "{t} {v}");
    }

    #[test]
    fn a_single_hump_has_no_second_peak() {
        let samples: Vec<(f64, f64)> = (0..500)
            .map(|i| {
                let t = i as f64 * 0.01;
                (t, (-(t - 2.5) * (t - 2.5)).exp())
            })
            .collect();
        assert_eq!(second_of(&samples), None);
    }
}
