//! The peaks of a run: the signals whose maxima a [`Summary`](super::Summary)
//! reports, their running maxima over the samples, refined at the vertex of the
//! parabola through three consecutive samples, and the Adams loop's last three samples it evaluates the model
//! between.

use super::breakpoints::Breakpoints;
use super::deviation::{Knot, hermite, shift};
use super::run::{Sample, sample_at};
use crate::dynamics::{Inputs, Model, State};
use crate::manoeuvre::Steer;
use crate::road_response::{QuarterGrid, Response};

/// Number of signals whose extremes a [`Summary`](super::Summary) reports.
pub const N_PEAKS: usize = 25;

/// The signals of one sample whose maxima are the Summary's peaks (minima as maxima of
/// the negated signal): RCF1n, -RCF1, RCF2, RCF3, |alpha1|, |alpha2|, |phi|, |phi'|,
/// |ay|, Fz_i, -Fz_i, Fy_i, -Fy_i.
#[inline(always)]
pub fn peak_signals(s: &Sample) -> [f64; N_PEAKS] {
    let (x, o, r) = (&s.state, &s.out, &s.rcf);
    let mut v = [0.0; N_PEAKS];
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
#[derive(Debug, Clone)]
pub(super) struct PeakTracker {
    spacing: f64,
    /// Steer breakpoints: refinement does not reach across them.
    cuts: Breakpoints,
    pub(super) best: [f64; N_PEAKS],
    /// Times of the RCF1n and RCF3 maxima \[s\].
    pub(super) t_best: [f64; 2],
    /// The two previous samples, `prev[newer]` the newer one (a ring: each sample is
    /// written once), their times, and how many samples have been seen.
    prev: [[f64; N_PEAKS]; 2],
    t_prev: [f64; 2],
    newer: usize,
    seen: usize,
}

/// A parabola's vertex that beats the best so far by at most this fraction is taken
/// as it is, not evaluated: its error is a fraction of that gain.
pub(super) const REFINE_BELOW: f64 = 1e-4;

/// Signals of [`peak_signals`] whose peak time is kept: RCF1n and RCF3.
pub(super) const TIMED: [usize; 2] = [0, 3];

impl PeakTracker {
    pub(super) fn new(spacing: f64, breakpoints: Vec<f64>) -> Self {
        Self {
            spacing,
            cuts: Breakpoints::new(breakpoints, spacing),
            best: [f64::NEG_INFINITY; N_PEAKS],
            t_best: [0.0; 2],
            prev: [[0.0; N_PEAKS]; 2],
            t_prev: [0.0; 2],
            newer: 0,
            seen: 0,
        }
    }

    /// Proposes value `v` at time `t` for signal `q`.
    #[inline(always)]
    fn propose(&mut self, q: usize, v: f64, t: f64) {
        if let Some(k) = TIMED.iter().position(|&p| p == q)
            && v > self.best[q]
        {
            self.t_best[k] = t;
        }
        self.best[q] = self.best[q].max(v);
    }

    /// Proposes the parabola's peak of signal `q`, at `tv`, whose vertex value is
    /// `vertex`: `refine(tv)`'s signals where the loop evaluates them there and the
    /// vertex beats the best so far by more than [`REFINE_BELOW`], else the vertex
    /// value.
    #[inline(always)]
    fn propose_peak(
        &mut self,
        q: usize,
        vertex: f64,
        tv: f64,
        refine: &mut impl FnMut(f64) -> Option<[f64; N_PEAKS]>,
    ) {
        if vertex - self.best[q] <= REFINE_BELOW * self.best[q].abs() {
            self.propose(q, vertex, tv);
            return;
        }
        match refine(tv) {
            Some(at_tv) => {
                for (p, v) in at_tv.into_iter().enumerate() {
                    self.propose(p, v, tv);
                }
            }
            None => self.propose(q, vertex, tv),
        }
    }

    /// Folds the signals `c` of the sample at `t` in. A signal whose parabola vertex
    /// (at `tv`) would beat its best asks `refine(tv)` for all signals at `tv`: a loop
    /// that can evaluate the model between its samples returns them, and they count as
    /// a sample; one that cannot returns `None`, and the vertex value counts instead.
    #[inline(always)]
    pub(super) fn fold(
        &mut self,
        t: f64,
        c: [f64; N_PEAKS],
        refine: &mut impl FnMut(f64) -> Option<[f64; N_PEAKS]>,
    ) {
        for (k, &q) in TIMED.iter().enumerate() {
            if c[q] > self.best[q] {
                self.t_best[k] = t;
            }
        }
        for (b, v) in self.best.iter_mut().zip(c) {
            *b = b.max(v);
        }
        let (t_older, t_newer) = (self.t_prev[1 - self.newer], self.t_prev[self.newer]);
        if self.seen >= 2 && self.cuts.first_inside(t_older, t).is_none() {
            let uniform = ((t - t_newer) - self.spacing).abs() <= 1e-9 * self.spacing
                && ((t_newer - t_older) - self.spacing).abs() <= 1e-9 * self.spacing;
            if uniform {
                self.fold_uniform(t_newer, c, refine);
            } else {
                self.fold_uneven([t_older, t_newer, t], c, refine);
            }
        }
        self.newer = 1 - self.newer;
        self.prev[self.newer] = c;
        self.t_prev[self.newer] = t;
        self.seen += 1;
    }

    /// The parabolas of three equally spaced samples, the middle one at `t_newer`.
    #[inline(always)]
    fn fold_uniform(
        &mut self,
        t_newer: f64,
        c: [f64; N_PEAKS],
        refine: &mut impl FnMut(f64) -> Option<[f64; N_PEAKS]>,
    ) {
        // Through (-1, a), (0, b), (1, c) with b the largest and curvature
        // k = a - 2b + c < 0, the vertex is b - (c - a)^2 / (8k) <= b - k/8: only a
        // signal whose bound beats the best so far can propose one. The bound's test
        // alone runs over all signals at once (a branch-free reduction; hits are
        // rare), and the full test only on a hit.
        let bound_beats =
            |a: &[f64; N_PEAKS], b: &[f64; N_PEAKS], best: &[f64; N_PEAKS], q: usize| {
                let k = a[q] - 2.0 * b[q] + c[q];
                b[q] - 0.125 * k > best[q]
            };
        let can_beat = |a: &[f64; N_PEAKS], b: &[f64; N_PEAKS], best: &[f64; N_PEAKS], q: usize| {
            let k = a[q] - 2.0 * b[q] + c[q];
            (b[q] > a[q]) & (b[q] >= c[q]) & (k < 0.0) & bound_beats(a, b, best, q)
        };
        let (a, b) = (&self.prev[1 - self.newer], &self.prev[self.newer]);
        let mut any = false;
        for q in 0..N_PEAKS {
            any |= bound_beats(a, b, &self.best, q);
        }
        if any {
            let (a, b) = (self.prev[1 - self.newer], self.prev[self.newer]);
            for q in 0..N_PEAKS {
                if can_beat(&a, &b, &self.best, q) {
                    let k = a[q] - 2.0 * b[q] + c[q];
                    let d = c[q] - a[q];
                    let tv = t_newer - self.spacing * d / (2.0 * k);
                    self.propose_peak(q, b[q] - d * d / (8.0 * k), tv, refine);
                }
            }
        }
    }

    /// The parabolas of three samples at times `ts` that are not equally spaced (next
    /// to a breakpoint's sample; a few per run).
    fn fold_uneven(
        &mut self,
        ts: [f64; 3],
        c: [f64; N_PEAKS],
        refine: &mut impl FnMut(f64) -> Option<[f64; N_PEAKS]>,
    ) {
        let (a, b) = (self.prev[1 - self.newer], self.prev[self.newer]);
        let (h1, h2) = (ts[1] - ts[0], ts[2] - ts[1]);
        // A breakpoint within a few ulps of a dense sample (the RK4 loop samples both)
        // leaves two samples a rounding error apart: no slope to take between them.
        if h1.min(h2) <= self.cuts.tol {
            return;
        }
        for q in 0..N_PEAKS {
            // Newton form through (ts0, a), (ts1, b), (ts2, c): slope s1 of the first
            // pair, curvature w = (s2 - s1) / (h1 + h2). Any vertex of a maximum inside
            // (ts0, ts2) counts, not only one next to the middle sample: the largest of
            // the three can be a breakpoint's sample at an end, with the peak on this
            // stretch just before or after it.
            let (s1, s2) = ((b[q] - a[q]) / h1, (c[q] - b[q]) / h2);
            let w = (s2 - s1) / (h1 + h2);
            if w.is_nan() || w >= 0.0 {
                continue;
            }
            let tv = 0.5 * (ts[0] + ts[1]) - s1 / (2.0 * w);
            let vertex = a[q] + s1 * (tv - ts[0]) + w * (tv - ts[0]) * (tv - ts[1]);
            if tv > ts[0] && tv < ts[2] && vertex.is_finite() && vertex > self.best[q] {
                self.propose_peak(q, vertex, tv, refine);
            }
        }
    }
}

/// The last three peak samples of the Adams loop (time, deviation, its rate, road
/// response), a ring written once per sample: the three whose parabola
/// [`PeakTracker::fold`] refines, the present one newest.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct LastThree {
    knots: [(Knot, Response); 3],
    newest: usize,
}

impl LastThree {
    /// Makes the sample at `t` the newest, dropping the oldest.
    #[inline(always)]
    pub(super) fn put(&mut self, t: f64, y: &State, f: &State, r: &Response) {
        self.newest = (self.newest + 1) % 3;
        let slot = &mut self.knots[self.newest];
        slot.0 = Knot { t, y: *y, f: *f };
        slot.1 = *r;
    }

    /// The sample at `tv` \[s\], between two of the three samples (all on one smooth
    /// stretch): the deviation from the cubic Hermite of its values and rates, the
    /// road response from its own (see [`QuarterGrid::response_at`]), the road and the
    /// steer exact, the model evaluated in full. Its error is that of the Hermite,
    /// `O(d^4)` in the knots' spacing `d` (a quarter step with 4 peak samples).
    pub(super) fn sample_at<R>(
        &self,
        model: &Model,
        steer: &Steer,
        road: &R,
        grid: &QuarterGrid<'_, R>,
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
        let (ka, kb) = (&a.0, &b.0);
        let span = kb.t - ka.t;
        let s = (tv - ka.t) / span;
        let yv = hermite(&ka.y, &ka.f, &kb.y, &kb.f, span, s);
        let zg = road(tv);
        let xv = shift(&yv, &grid.response_at(&a.1, &b.1, span, s, &zg), 1.0);
        let hw = steer.handwheel(tv);
        let inputs = Inputs::new(hw / steer.ratio, zg);
        let (_, out) = model.derivative_at(&xv, &inputs);
        sample_at(model, tv, hw, &inputs, &xv, &out)
    }
}
