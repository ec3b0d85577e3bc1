//! The peaks of a run: the signals whose maxima a [`Summary`](super::Summary)
//! reports, their running maxima over the samples, refined at the vertex of the
//! parabola through three consecutive samples, and the Adams loop's last three samples it evaluates the model
//! between.

use super::breakpoints::Breakpoints;
use super::deviation::{Knot, hermite, shift};
use super::run::{Sample, sample_at};
use crate::dynamics::{Inputs, Model, Outputs, Rcf, State};
use crate::lanes::Real;
use crate::manoeuvre::Steer;
use crate::road_response::{Response, WheelFilter};

/// Number of signals whose extremes a [`Summary`](super::Summary) reports.
pub const N_PEAKS: usize = 25;

/// The signals of one sample whose maxima are the Summary's peaks (minima as maxima of
/// the negated signal): RCF1n, -RCF1, RCF2, RCF3, |alpha1|, |alpha2|, |phi|, |phi'|,
/// |ay|, Fz_i, -Fz_i, Fy_i, -Fy_i.
#[inline(always)]
pub fn peak_signals(s: &Sample) -> [f64; N_PEAKS] {
    peak_signals_l(&s.state, &s.out, &s.rcf)
}

/// [`peak_signals`] of a state, its outputs and its RCFs, on any [`Real`].
#[inline(always)]
pub(super) fn peak_signals_l<T: Real>(x: &State<T>, o: &Outputs<T>, r: &Rcf<T>) -> [T; N_PEAKS] {
    let mut v = [T::splat(0.0); N_PEAKS];
    v[..9].copy_from_slice(&[
        r.rcf1n,
        -r.rcf1,
        r.rcf2,
        r.rcf3,
        o.alpha_front.abs(),
        o.alpha_rear.abs(),
        x.phi.abs(),
        x.phi_dot.abs(),
        o.ay.abs(),
    ]);
    for i in 0..4 {
        v[9 + i] = o.fz[i];
        v[13 + i] = -o.fz[i];
        v[17 + i] = o.fy[i];
        v[21 + i] = -o.fy[i];
    }
    v
}

/// A loop's evaluation of every signal at a parabola's vertex: `refine(lane, tv)` gives
/// [`peak_signals`] of lane `lane` at time `tv` \[s\], or `None` where the loop cannot
/// evaluate the model between its samples.
pub(super) trait Refine: FnMut(usize, f64) -> Option<[f64; N_PEAKS]> {}
impl<F: FnMut(usize, f64) -> Option<[f64; N_PEAKS]>> Refine for F {}

/// Running maxima of [`peak_signals`] over samples in time order: the equally spaced
/// ones (`spacing` \[s\] apart) and, between them, the steer breakpoints. A sample
/// that is a local maximum of three consecutive samples also proposes the peak of the
/// parabola through them: for a smooth signal the error of the peak falls from
/// `|f''| d^2 / 8` to `O(d^3)`, or, where the run loop can evaluate the model at the
/// vertex (`refine`), to the error of the vertex's time, squared. The signals have a
/// kink at a breakpoint (the handwheel rate jumps), so three samples with a breakpoint
/// strictly between the outer two propose nothing (nor do three of which two lie within
/// the breakpoints' tolerance of each other); a breakpoint's own sample ends one
/// smooth stretch and starts the next. The times of the RCF1n and RCF3 peaks are kept
/// (the Summary reports them).
///
/// On [`F64x`](crate::lanes::F64x) it tracks runs in lanes that share their sample
/// times: the running maxima and the test whether a parabola can beat them run on all
/// lanes at once, the rare parabolas that can lane by lane, so that each lane gets the
/// bits of its run tracked alone.
#[derive(Debug, Clone)]
pub(super) struct PeakTracker<T = f64> {
    spacing: f64,
    /// Steer breakpoints: refinement does not reach across them.
    cuts: Breakpoints,
    pub(super) best: [T; N_PEAKS],
    /// Times of the RCF1n and RCF3 maxima \[s\].
    pub(super) t_best: [T; 2],
    /// The two previous samples, `prev[newer]` the newer one (a ring: each sample is
    /// written once), their times, and how many samples have been seen.
    prev: [[T; N_PEAKS]; 2],
    t_prev: [f64; 2],
    newer: usize,
    seen: usize,
}

/// A parabola's vertex that beats the best so far by at most this fraction is taken
/// as it is, not evaluated: its error is a fraction of that gain.
pub(super) const REFINE_BELOW: f64 = 1e-4;

/// Signals of [`peak_signals`] whose peak time is kept: RCF1n and RCF3.
pub(super) const TIMED: [usize; 2] = [0, 3];

/// Whether the parabola through `(-1, a)`, `(0, b)`, `(1, c)` may beat `best`: with
/// curvature `k = a - 2b + c < 0` its vertex is `b - (c - a)^2 / (8k) <= b - k/8`.
#[inline(always)]
fn bound_beats<T: Real>(a: T, b: T, c: T, best: T) -> T::Mask {
    let k = a - T::splat(2.0) * b + c;
    (b - T::splat(0.125) * k).gt(best)
}

impl<T: Real> PeakTracker<T> {
    pub(super) fn new(spacing: f64, breakpoints: Vec<f64>) -> Self {
        Self {
            spacing,
            cuts: Breakpoints::new(breakpoints, spacing),
            best: [T::splat(f64::NEG_INFINITY); N_PEAKS],
            t_best: [T::splat(0.0); 2],
            prev: [[T::splat(0.0); N_PEAKS]; 2],
            t_prev: [0.0; 2],
            newer: 0,
            seen: 0,
        }
    }

    /// Proposes value `v` at time `t` for signal `q` of lane `j`.
    #[inline(always)]
    fn propose(&mut self, j: usize, q: usize, v: f64, t: f64) {
        let best = self.best[q].lane(j);
        if let Some(k) = TIMED.iter().position(|&p| p == q)
            && v > best
        {
            self.t_best[k].set_lane(j, t);
        }
        self.best[q].set_lane(j, best.max(v));
    }

    /// Proposes the parabola's peak of signal `q` of lane `j`, at `tv`, whose vertex
    /// value is `vertex`: `refine(j, tv)`'s signals where the loop evaluates them there
    /// and the vertex beats the best so far by more than [`REFINE_BELOW`], else the
    /// vertex value.
    #[inline(always)]
    fn propose_peak(&mut self, j: usize, q: usize, vertex: f64, tv: f64, refine: &mut impl Refine) {
        let best = self.best[q].lane(j);
        if vertex - best <= REFINE_BELOW * best.abs() {
            self.propose(j, q, vertex, tv);
            return;
        }
        match refine(j, tv) {
            Some(at_tv) => {
                for (p, v) in at_tv.into_iter().enumerate() {
                    self.propose(j, p, v, tv);
                }
            }
            None => self.propose(j, q, vertex, tv),
        }
    }

    /// Folds the signals `c` of the sample at `t` in. A signal whose parabola vertex
    /// (at `tv`) would beat its best asks `refine(lane, tv)` for all signals at `tv`: a
    /// loop that can evaluate the model between its samples returns them, and they
    /// count as a sample; one that cannot returns `None`, and the vertex value counts
    /// instead.
    #[inline(always)]
    pub(super) fn fold(&mut self, t: f64, c: [T; N_PEAKS], refine: &mut impl Refine) {
        for (k, &q) in TIMED.iter().enumerate() {
            self.t_best[k] = T::select(c[q].gt(self.best[q]), T::splat(t), self.t_best[k]);
        }
        for (b, v) in self.best.iter_mut().zip(c) {
            *b = b.max(v);
        }
        let (t_older, t_newer) = (self.t_prev[1 - self.newer], self.t_prev[self.newer]);
        if self.seen >= 2 && self.cuts.first_inside(t_older, t).is_none() {
            let uniform = ((t - t_newer) - self.spacing).abs() <= 1e-9 * self.spacing
                && ((t_newer - t_older) - self.spacing).abs() <= 1e-9 * self.spacing;
            if uniform {
                self.fold_uniform(t_newer, &c, refine);
            } else {
                self.fold_uneven([t_older, t_newer, t], &c, refine);
            }
        }
        self.newer = 1 - self.newer;
        self.prev[self.newer] = c;
        self.t_prev[self.newer] = t;
        self.seen += 1;
    }

    /// The parabolas of three equally spaced samples, the middle one at `t_newer`.
    #[inline(always)]
    fn fold_uniform(&mut self, t_newer: f64, c: &[T; N_PEAKS], refine: &mut impl Refine) {
        // Only a signal whose bound ([`bound_beats`]) beats the best so far can propose
        // a vertex. The bound's test alone runs over all signals and lanes at once (a
        // branch-free reduction; hits are rare), the full test only on a lane with a hit.
        let (a, b) = (&self.prev[1 - self.newer], &self.prev[self.newer]);
        let mut hits = bound_beats(a[0], b[0], c[0], self.best[0]);
        for q in 1..N_PEAKS {
            hits = T::mask_or(hits, bound_beats(a[q], b[q], c[q], self.best[q]));
        }
        if !T::any(hits) {
            return;
        }
        let (a, b) = (self.prev[1 - self.newer], self.prev[self.newer]);
        for j in (0..T::LANES).filter(|&j| T::mask_lane(hits, j)) {
            for q in 0..N_PEAKS {
                let (a, b, c) = (a[q].lane(j), b[q].lane(j), c[q].lane(j));
                let k = a - 2.0 * b + c;
                if (b > a) & (b >= c) & (k < 0.0) & bound_beats(a, b, c, self.best[q].lane(j)) {
                    let d = c - a;
                    let tv = t_newer - self.spacing * d / (2.0 * k);
                    self.propose_peak(j, q, b - d * d / (8.0 * k), tv, refine);
                }
            }
        }
    }

    /// The parabolas of three samples at times `ts` that are not equally spaced (next
    /// to a breakpoint's sample; a few per run).
    fn fold_uneven(&mut self, ts: [f64; 3], c: &[T; N_PEAKS], refine: &mut impl Refine) {
        let (a, b) = (self.prev[1 - self.newer], self.prev[self.newer]);
        let (h1, h2) = (ts[1] - ts[0], ts[2] - ts[1]);
        // A breakpoint within a few ulps of a dense sample (the RK4 loop samples both)
        // leaves two samples a rounding error apart: no slope to take between them.
        if h1.min(h2) <= self.cuts.tol {
            return;
        }
        for j in 0..T::LANES {
            for q in 0..N_PEAKS {
                let (a, b, c) = (a[q].lane(j), b[q].lane(j), c[q].lane(j));
                // Newton form through (ts0, a), (ts1, b), (ts2, c): slope s1 of the first
                // pair, curvature w = (s2 - s1) / (h1 + h2). Any vertex of a maximum
                // inside (ts0, ts2) counts, not only one next to the middle sample: the
                // largest of the three can be a breakpoint's sample at an end, with the
                // peak on this stretch just before or after it.
                let (s1, s2) = ((b - a) / h1, (c - b) / h2);
                let w = (s2 - s1) / (h1 + h2);
                if w.is_nan() || w >= 0.0 {
                    continue;
                }
                let tv = 0.5 * (ts[0] + ts[1]) - s1 / (2.0 * w);
                let vertex = a + s1 * (tv - ts[0]) + w * (tv - ts[0]) * (tv - ts[1]);
                if tv > ts[0] && tv < ts[2] && vertex.is_finite() && vertex > self.best[q].lane(j) {
                    self.propose_peak(j, q, vertex, tv, refine);
                }
            }
        }
    }
}

/// The last three peak samples of the Adams loop (time, deviation, its rate, road
/// response), a ring written once per sample: the three whose parabola
/// [`PeakTracker::fold`] refines, the present one newest. `T` is `f64`, or `W` runs in
/// lanes ([`crate::lanes`]), a refinement reading one lane of the two knots around
/// its vertex ([`LastThree::sample_at`]).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct LastThree<T = f64> {
    knots: [(Knot<T>, Response<T>); 3],
    newest: usize,
}

impl<T: Real> LastThree<T> {
    /// Makes the sample at `t` the newest, dropping the oldest.
    #[inline(always)]
    pub(super) fn put(&mut self, t: f64, y: &State<T>, f: &State<T>, r: &Response<T>) {
        self.newest = (self.newest + 1) % 3;
        // Field by field, into the slot: a whole `Knot` built first would be copied twice.
        let (knot, response) = &mut self.knots[self.newest];
        knot.t = t;
        knot.y = *y;
        knot.f = *f;
        *response = *r;
    }

    /// Lane `j`'s sample at `tv` \[s\], between two of the three samples (all on one
    /// smooth stretch): the deviation from the cubic Hermite of its values and rates,
    /// the road response from its own ([`WheelFilter::between`]), the road and
    /// the steer exact, the model evaluated in full. Its error is that of the Hermite,
    /// `O(d^4)` in the knots' spacing `d` (a quarter step with 4 peak samples). Only
    /// the two knots it reads are taken out of the lanes.
    pub(super) fn sample_at<R>(
        &self,
        j: usize,
        (model, steer): (&Model, &Steer),
        (road, filter): (&R, Option<&WheelFilter>),
        tv: f64,
    ) -> Sample
    where
        R: Fn(f64) -> [f64; 4],
    {
        let (newest, middle, oldest) = (
            &self.knots[self.newest],
            &self.knots[(self.newest + 2) % 3],
            &self.knots[(self.newest + 1) % 3],
        );
        let (a, b) = if tv < middle.0.t {
            (oldest, middle)
        } else {
            (middle, newest)
        };
        let knot = |k: &Knot<T>| (k.t, k.y.lane(j), k.f.lane(j));
        let ((ta, ya, fa), (tb, yb, fb)) = (knot(&a.0), knot(&b.0));
        let span = tb - ta;
        let s = (tv - ta) / span;
        let yv = hermite(&ya, &fa, &yb, &fb, span, s);
        let zg = road(tv);
        let r = filter.map_or(Response::zero(), |f| {
            f.between((&a.1.lane(j), &b.1.lane(j)), span, s, &zg)
        });
        let xv = shift(&yv, &r, 1.0);
        let hw = steer.handwheel(tv);
        let inputs = Inputs::new(hw / steer.ratio, zg);
        let (_, out) = model.derivative_at(&xv, &inputs);
        sample_at(model, tv, hw, &inputs, &xv, &out)
    }
}
