//! One run: fixed steps (RK4, or Adams-Bashforth 4 on rough roads) over a manoeuvre
//! and a road, reduced on the fly to a [`Summary`] of peaks, with an optional
//! [`Recorder`] for the full time history.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::dynamics::{Inputs, Model, Outputs, Rcf, State};
use crate::manoeuvre::{ManoeuvreKind, Steer};
use crate::road_response::{QuarterGrid, Response, StepGrid, WheelFilter, grid_time};

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    /// Fixed step \[s\]. Default 10 ms: on the reference fishhook every Summary peak
    /// is then within 0.1 % of a run at 1 ms, flat and on a periodic road (worst
    /// 3.0e-5 and 7.0e-5; tests/convergence.rs). Wheel hop (12 Hz, |lambda| h = 0.75) is
    /// well inside RK4's stability limit (2.8); the Adams scheme of rough roads steps
    /// at h/4 and is checked when a case is resolved ([`crate::adams`]). A step that
    /// holds a steer breakpoint ([`Steer::breakpoints`]) is split there.
    pub dt_s: f64,
    /// Simulated time \[s\]. Default 10 s (the paper's figures).
    pub duration_s: f64,
    /// Stop at the first two-wheel lift-off (the paper's termination test). Default
    /// false: record and continue, since the paper reports RCF values above 1.
    pub stop_at_two_wheel_lift: bool,
    /// Samples per step folded into the [`Summary`]'s peaks: 1, 2 or 4, plus one at
    /// each steer breakpoint. With 2 or 4 the points inside each step are, under RK4,
    /// read off its dense output (the cubic Hermite of the state through both ends and
    /// their derivatives); under Adams-Bashforth they are the scheme's own quarter-step
    /// points, each evaluated in full. Each peak is refined at the vertex of the
    /// parabola through it and its two neighbours (not across a steer breakpoint,
    /// whose own sample ends one smooth stretch and starts the next): the Adams scheme
    /// evaluates the model there (from the cubic Hermite of its samples) when the
    /// vertex beats the best so far by more than 1e-4 of it, and otherwise, like the
    /// RK4 loops, takes the vertex's value. Default 1; rough (ISO) roads need 4, see
    /// [`Integration::for_rough_road`].
    pub peak_samples: u32,
    /// Integrate the deviation from the wheels' road response (see
    /// [`crate::road_response`]) instead of the state itself. Default false.
    pub road_response: bool,
    /// The integration scheme. Default RK4; rough roads use Adams-Bashforth 4 on the
    /// quarter-step grid, see [`Integration::for_rough_road`].
    pub scheme: Scheme,
}

/// How a run advances in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Classical RK4 at the step `dt_s` (stable up to `|lambda| dt_s = 2.79`).
    #[default]
    Rk4,
    /// Adams-Bashforth 4 at `dt_s / 4`, one model evaluation per quarter-step sample,
    /// restarted with RK4 at each steer breakpoint ([`crate::adams`]). Needs
    /// `|lambda| dt_s / 4` well inside 0.3 (checked when a case is resolved).
    Adams4,
}

impl Default for Integration {
    fn default() -> Self {
        Self {
            dt_s: 1e-2,
            duration_s: 10.0,
            stop_at_two_wheel_lift: false,
            peak_samples: 1,
            road_response: false,
            scheme: Scheme::Rk4,
        }
    }
}

impl Integration {
    /// Checks the step and duration.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.dt_s.is_finite() && self.dt_s > 0.0 && self.dt_s <= 0.02) {
            return Err(ModelError::invalid(
                "dt_s",
                self.dt_s,
                "must be in (0, 0.02] s (RK4 stability at wheel hop)",
            ));
        }
        if ![1, 2, 4].contains(&self.peak_samples) {
            return Err(ModelError::invalid(
                "peak_samples",
                self.peak_samples as f64,
                "must be 1, 2 or 4",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(ModelError::invalid(
                "duration_s",
                self.duration_s,
                "must be in (0, 3600] s",
            ));
        }
        Ok(())
    }

    /// The settings a rough road needs at the same step: the wheels' road response,
    /// four peak samples per step and the Adams scheme that evaluates the model once per
    /// sample. On the reference fishhook over ISO class C (coh3)
    /// every peak is then within 0.1 % of a run at a ten times smaller step (measured
    /// against its magnitude, or the natural scale of a peak near zero; see
    /// tests/convergence.rs), where the plain step misses tyre-load minima by up to 12 %.
    pub fn for_rough_road(self) -> Self {
        Self {
            peak_samples: 4,
            road_response: true,
            scheme: Scheme::Adams4,
            ..self
        }
    }

    /// Number of steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }
}

/// One instant of a run, as handed to a [`Recorder`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Handwheel angle \[rad\].
    pub handwheel: f64,
    /// Road-wheel angle delta1 \[rad\].
    pub delta: f64,
    /// Road heights zg_i \[m\].
    pub zg: [f64; 4],
    /// State.
    pub state: State,
    /// Forces, accelerations, slip angles.
    pub out: Outputs,
    /// Rollover critical factors.
    pub rcf: Rcf,
}

/// Receives every sample of a run (a trace writer, a plot, a test). `()` ignores them.
pub trait Recorder {
    /// Called once per step, in time order, including t = 0 and the last step.
    fn record(&mut self, sample: &Sample);
}

impl Recorder for () {
    #[inline]
    fn record(&mut self, _: &Sample) {}
}

impl Recorder for Vec<Sample> {
    fn record(&mut self, sample: &Sample) {
        self.push(*sample);
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// Ran to the end.
    Ok,
    /// Stopped at two-wheel lift-off because `stop_at_two_wheel_lift` was set.
    StoppedAtLiftOff {
        /// Time \[s\].
        t_s: f64,
    },
    /// A state became non-finite or left the model's range (|roll| > 1 rad).
    Diverged {
        /// Time \[s\].
        t_s: f64,
        /// What happened.
        reason: String,
    },
}

/// Peak figures of one run (the `simulate --json` keys). Tyre arrays in order 1..4.
///
/// The peaks are taken over the step points, the samples inside the steps
/// ([`Integration::peak_samples`]) and the steer breakpoints, and refined between them,
/// so a peak can lie between, and beyond, the step samples a [`Recorder`] sees.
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
}

impl Summary {
    /// Every reported peak, by name (the figures a convergence check compares): the
    /// figures of [`crate::figures::FIGURES`] with a [`Figure::peak`](crate::figures::Figure::peak)
    /// scale, in table order.
    pub fn peaks(&self) -> Vec<(String, f64)> {
        crate::figures::peak_figures()
            // A peak figure is never None (tested in crate::figures).
            .map(|f| (f.name.to_string(), f.value(self).unwrap_or(f64::NAN)))
            .collect()
    }

    /// The largest relative difference |self / reference - 1| over [`Summary::peaks`],
    /// and the peak's name.
    pub fn worst_relative_difference(&self, reference: &Summary) -> (f64, String) {
        self.peaks()
            .into_iter()
            .zip(reference.peaks())
            .map(|((name, x), (_, y))| ((x / y - 1.0).abs(), name))
            .fold((0.0, String::new()), |w, p| if p.0 > w.0 { p } else { w })
    }

    /// The natural scale of each of [`Summary::peaks`] for `vehicle`, for peaks that
    /// can sit near zero: a tyre's static load for its loads and lateral forces, RCF1's
    /// rest value `g (m + n) / 4` for min RCF1; 0 (a purely relative comparison) for the
    /// RCFs, angles, rates and ay.
    pub fn peak_scales(vehicle: &crate::Vehicle) -> Vec<f64> {
        crate::figures::peak_scales(vehicle)
    }

    /// The largest `|self - reference| / max(|reference|, scale)` over
    /// [`Summary::peaks`] with [`Summary::peak_scales`], and the peak's name: the
    /// relative difference, except that a peak near zero (a tyre load of a few hundred
    /// newtons, an RCF1 of 0.07 m/s^2 near rollover) is compared on its natural scale.
    pub fn worst_scaled_difference(
        &self,
        reference: &Summary,
        vehicle: &crate::Vehicle,
    ) -> (f64, String) {
        self.peaks()
            .into_iter()
            .zip(reference.peaks())
            .zip(Self::peak_scales(vehicle))
            .map(|(((name, x), (_, y)), scale)| ((x - y).abs() / y.abs().max(scale), name))
            .fold((0.0, String::new()), |w, p| if p.0 > w.0 { p } else { w })
    }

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
        }
    }

    /// Folds one sample's lift-off state in (the peaks are tracked by [`PeakTracker`]).
    #[inline(always)]
    fn update_lift_off(&mut self, s: &Sample) {
        let off = s.out.fz.map(|f| f <= 0.0);
        // All four on the ground, nearly always: one test instead of six.
        if !(off[0] | off[1] | off[2] | off[3]) {
            return;
        }
        // The earliest time, not the first seen: a refined sample at a parabola's
        // vertex can lie before the last sample folded.
        let earliest = |t0: Option<f64>| Some(t0.map_or(s.t, |t0| t0.min(s.t)));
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

    /// Writes the tracked peaks and the final state in (angles converted to degrees).
    fn finish(&mut self, peaks: &PeakTracker, last: &State) {
        let (v, t) = (&peaks.best, &peaks.t_best);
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

/// Number of signals whose extremes a [`Summary`] reports.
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
struct PeakTracker {
    spacing: f64,
    /// Steer breakpoints: refinement does not reach across them.
    cuts: Breakpoints,
    best: [f64; N_PEAKS],
    /// Times of the RCF1n and RCF3 maxima \[s\].
    t_best: [f64; 2],
    /// The two previous samples, `prev[newer]` the newer one (a ring: each sample is
    /// written once), their times, and how many samples have been seen.
    prev: [[f64; N_PEAKS]; 2],
    t_prev: [f64; 2],
    newer: usize,
    seen: usize,
}

/// A parabola's vertex that beats the best so far by at most this fraction is taken
/// as it is, not evaluated: its error is a fraction of that gain.
const REFINE_BELOW: f64 = 1e-4;

/// Signals of [`peak_signals`] whose peak time is kept: RCF1n and RCF3.
const TIMED: [usize; 2] = [0, 3];

impl PeakTracker {
    fn new(spacing: f64, breakpoints: Vec<f64>) -> Self {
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
    fn fold(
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

/// What a run folds its samples into: the peaks and the lift-off state.
#[derive(Debug, Clone)]
struct Reduction {
    summary: Summary,
    peaks: PeakTracker,
}

impl Reduction {
    fn new(spacing: f64, breakpoints: Vec<f64>) -> Self {
        Self {
            summary: Summary::new(),
            peaks: PeakTracker::new(spacing, breakpoints),
        }
    }

    /// Folds one sample in (step points and dense samples alike), its peaks refined
    /// by the parabola's vertex value.
    #[inline(always)]
    fn fold(&mut self, s: &Sample) {
        self.fold_refined(s, &mut |_| None);
    }

    /// [`Reduction::fold`], with the samples that `refine` evaluates at the parabola's
    /// vertices (see [`PeakTracker::fold`]).
    #[inline(always)]
    fn fold_refined(&mut self, s: &Sample, refine: &mut impl FnMut(f64) -> Option<Sample>) {
        let mut signals = |tv: f64| {
            refine(tv).map(|at| {
                self.summary.update_lift_off(&at);
                peak_signals(&at)
            })
        };
        self.peaks.fold(s.t, peak_signals(s), &mut signals);
        self.summary.update_lift_off(s);
    }

    /// The Summary of a run that ended in state `last`.
    fn finish(mut self, last: &State) -> Summary {
        self.summary.finish(&self.peaks, last);
        self.summary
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

/// Largest roll angle \[rad\] the model is trusted at; beyond it a run counts as diverged.
pub const MAX_ROLL_RAD: f64 = 1.0;

/// Simulates one run from rest (static equilibrium on the road at t = 0) with steer
/// `steer` and road heights `road(t)` \[m\], sampling every step into `recorder`.
///
/// On x86-64 CPUs with AVX2 the loop runs in a copy compiled for AVX2 (four tyres per
/// vector instead of two); it gives the same bits as [`simulate_portable`], since both
/// use only IEEE `+ - * /` and Rust never fuses a multiply and an add (tested).
pub fn simulate<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of
        // calling a `#[target_feature(enable = "avx2")]` function.
        #[allow(unsafe_code)]
        return unsafe { simulate_avx2(model, steer, road, integration, recorder) };
    }
    simulate_portable(model, steer, road, integration, recorder)
}

/// [`simulate`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn simulate_avx2<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    simulate_portable(model, steer, road, integration, recorder)
}

/// [`simulate`] on the target's baseline instruction set (no run-time dispatch). Always
/// inlined, so that each instruction-set copy compiles the whole loop for itself.
#[inline(always)]
pub fn simulate_portable<R, O>(
    model: &Model,
    steer: &Steer,
    road: R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    if integration.scheme == Scheme::Adams4 {
        run_adams_steps(model, steer, &road, integration, recorder)
    } else if integration.road_response || integration.peak_samples > 1 {
        run_quarter_steps(model, steer, &road, integration, recorder)
    } else {
        run_plain_steps(model, steer, &road, integration, recorder)
    }
}

/// `Some(status)` when the state after a step at `t` has left the model.
#[inline(always)]
fn divergence(next: &State, t: f64) -> Option<Status> {
    if !next.is_finite() {
        return Some(Status::Diverged {
            t_s: t,
            reason: "non-finite state".into(),
        });
    }
    if next.phi.abs() > MAX_ROLL_RAD {
        return Some(Status::Diverged {
            t_s: t,
            reason: format!(
                "roll angle {:.1} deg beyond the model's range (rollover)",
                next.phi.to_degrees()
            ),
        });
    }
    None
}

/// The sample at `t` of state `x` with inputs `inputs` and its outputs `out`.
#[inline(always)]
fn sample_at(
    model: &Model,
    t: f64,
    handwheel: f64,
    inputs: &Inputs,
    x: &State,
    out: &Outputs,
) -> Sample {
    Sample {
        t,
        handwheel,
        delta: inputs.delta,
        zg: inputs.zg,
        state: *x,
        out: *out,
        rcf: model.rcf(x, out),
    }
}

/// Steer breakpoints ([`Steer::breakpoints`]) walked in time order: which one, if any,
/// lies strictly inside an interval. One within `tol` of an end counts as on it (a
/// sub-step that short gains nothing, and a sample there is on the breakpoint).
#[derive(Debug, Clone)]
struct Breakpoints {
    times: Vec<f64>,
    next: usize,
    tol: f64,
}

impl Breakpoints {
    /// `times` increasing [s], tolerance `1e-6 * spacing` [s].
    fn new(times: Vec<f64>, spacing: f64) -> Self {
        Self {
            times,
            next: 0,
            tol: 1e-6 * spacing,
        }
    }

    /// The first breakpoint strictly inside `(t0, t1)`, if any; `t0` must not decrease
    /// from call to call.
    #[inline(always)]
    fn first_inside(&mut self, t0: f64, t1: f64) -> Option<f64> {
        while self.next < self.times.len() && self.times[self.next] <= t0 + self.tol {
            self.next += 1;
        }
        self.times
            .get(self.next)
            .copied()
            .filter(|&t| t < t1 - self.tol)
    }
}

/// Plain RK4 on the state, one (refined) peak sample per step: smooth roads. A step across a
/// steer breakpoint is split there, and the breakpoint is sampled.
#[inline(always)]
fn run_plain_steps<R, O>(
    model: &Model,
    steer: &Steer,
    road: &R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    let h = integration.dt_s;
    let n = integration.steps();
    // Start in static equilibrium on the road under the wheels at t = 0 (on a flat road:
    // the zero state), so a road that does not start at zero height causes no transient.
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &road(0.0));
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction = Reduction::new(h, breakpoints.times.clone());
    let mut status = Status::Ok;
    // Time-only inputs at the current step; the end of one step is the next one's start,
    // so steer, cos(steer) and the road are evaluated twice per step, not four times.
    let inputs_at = |t: f64, handwheel: f64| Inputs::new(handwheel / steer.ratio, road(t));
    let mut handwheel = steer.handwheel(0.0);
    let mut now = inputs_at(0.0, handwheel);
    'steps: for k in 0..=n {
        let t = k as f64 * h;
        let (k1, out) = model.derivative_at(&x, &now);
        let sample = sample_at(model, t, handwheel, &now, &x, &out);
        reduction.fold(&sample);
        recorder.record(&sample);
        if integration.stop_at_two_wheel_lift && reduction.summary.two_wheel_lift {
            status = Status::StoppedAtLiftOff { t_s: t };
            break;
        }
        if k == n {
            break;
        }
        // The next sample's time, computed as the loop computes it.
        let te = (k + 1) as f64 * h;
        let hw_end = steer.handwheel(te);
        let end = inputs_at(te, hw_end);
        // Sub-steps up to each breakpoint inside the step, sampled there.
        let (mut xa, mut fa, mut ta) = (x, k1, t);
        while let Some(tc) = breakpoints.first_inside(ta, te) {
            let hs = tc - ta;
            let tm = ta + 0.5 * hs;
            let mid = Inputs::new(steer.road_wheel(tm), road(tm));
            let hw_c = steer.handwheel(tc);
            let at_c = inputs_at(tc, hw_c);
            let xc = model.rk4_step_at(&xa, &fa, hs, &mid, &at_c);
            if let Some(s) = divergence(&xc, tc) {
                status = s;
                break 'steps;
            }
            let (fc, oc) = model.derivative_at(&xc, &at_c);
            reduction.fold(&sample_at(model, tc, hw_c, &at_c, &xc, &oc));
            (xa, fa, ta) = (xc, fc, tc);
        }
        let hs = if ta == t { h } else { te - ta };
        let tm = ta + 0.5 * hs;
        let mid = Inputs::new(steer.road_wheel(tm), road(tm));
        let next = model.rk4_step_at(&xa, &fa, hs, &mid, &end);
        if let Some(s) = divergence(&next, te) {
            status = s;
            break;
        }
        x = next;
        handwheel = hw_end;
        now = end;
    }
    Run {
        status,
        summary: reduction.finish(&x),
    }
}

/// `x` with the road response `r` added to (`sign` 1) or taken from (`sign` -1) its
/// unsprung components.
#[inline(always)]
fn shift(x: &State, r: &Response, sign: f64) -> State {
    let mut s = *x;
    for i in 0..4 {
        s.zu[i] += sign * r.p[i];
        s.zu_dot[i] += sign * r.pv[i];
    }
    s
}

/// A state derivative minus the road response's derivative (at the same instant as `r`).
#[inline(always)]
fn minus_response_rate(f: &State, r: &Response) -> State {
    let mut s = *f;
    for i in 0..4 {
        s.zu[i] -= r.pv[i];
        s.zu_dot[i] -= r.pa[i];
    }
    s
}

/// `y'` of the deviation `y` where the road response is `r` (a function, not a closure,
/// so that it is inlined into, and compiled for the instruction set of, the loop).
#[inline(always)]
fn deviation_rate(model: &Model, y: &State, r: &Response, inputs: &Inputs) -> State {
    let (f, _) = model.derivative_at(&shift(y, r, 1.0), inputs);
    minus_response_rate(&f, r)
}

/// One RK4 step of the deviation `y`, whose rate `f` at the start is known, over `h`
/// [s], with the road response and inputs at the midpoint and at the end.
#[inline(always)]
fn deviation_step(
    model: &Model,
    y: &State,
    f: &State,
    h: f64,
    (r_mid, mid): (&Response, &Inputs),
    (r_end, end): (&Response, &Inputs),
) -> State {
    let k2 = deviation_rate(model, &y.add_scaled(f, 0.5 * h), r_mid, mid);
    let k3 = deviation_rate(model, &y.add_scaled(&k2, 0.5 * h), r_mid, mid);
    let k4 = deviation_rate(model, &y.add_scaled(&k3, h), r_end, end);
    crate::dynamics::rk4_combine(y, h, [f, &k2, &k3, &k4])
}

/// The cubic Hermite dense output at fraction `s` of a step `h` from `(y0, f0)` to
/// `(y1, f1)`.
#[inline(always)]
fn hermite(y0: &State, f0: &State, y1: &State, f1: &State, h: f64, s: f64) -> State {
    let [h00, h10, h01, h11] = crate::math::hermite_basis(s);
    let (h10, h11) = (h10 * h, h11 * h);
    let (a, b, c, d) = (y0.to_array(), f0.to_array(), y1.to_array(), f1.to_array());
    let mut r = [0.0; crate::dynamics::N_STATES];
    for i in 0..r.len() {
        r[i] = h00 * a[i] + h10 * b[i] + h01 * c[i] + h11 * d[i];
    }
    State::from_array(&r)
}

/// The quarter-step grid of a run (its road samples and, with `road_response`, the
/// wheels' road response) and the stride of its peak samples (4 / `peak_samples`).
#[inline(always)]
fn quarter_grid<'a, R>(
    model: &Model,
    road: &'a R,
    integration: &Integration,
) -> (QuarterGrid<'a, R>, usize)
where
    R: Fn(f64) -> [f64; 4],
{
    let (h, d) = (integration.dt_s, 0.25 * integration.dt_s);
    let filter = integration
        .road_response
        .then(|| WheelFilter::new(&model.vehicle, d));
    let stride = (4 / integration.peak_samples.clamp(1, 4)) as usize;
    (
        QuarterGrid::new(road, h, integration.steps(), filter),
        stride,
    )
}

/// The inputs and the road response at `tq` \[s\], off the grid points of step `g`
/// (starting at `t_step` \[s\]): for the sub-steps to steer breakpoints and the Adams
/// loop's RK4 restarts, a few per run.
fn off_grid<R>(
    grid: &QuarterGrid<'_, R>,
    g: &StepGrid,
    steer: &Steer,
    t_step: f64,
    tq: f64,
) -> (Inputs, Response)
where
    R: Fn(f64) -> [f64; 4],
{
    let (zg, r) = grid.between(g, t_step, tq);
    (Inputs::new(steer.road_wheel(tq), zg), r)
}

/// RK4 of the deviation from `(ta, ya, fa)` (time \[s\], deviation, its rate) to the
/// steer breakpoint `tc` \[s\], with the inputs and road response off the grid points
/// from `at`: the deviation, its rate and the road response at `tc` and the
/// breakpoint's sample, or how
/// the run ended if the state left the model.
#[inline(always)]
fn deviation_to_breakpoint<A>(
    model: &Model,
    steer: &Steer,
    at: &A,
    (ta, ya, fa): (f64, &State, &State),
    tc: f64,
) -> Result<(State, State, Response, Sample), Status>
where
    A: Fn(f64) -> (Inputs, Response),
{
    let ((mid, r_mid), (at_c, r_c)) = (at(ta + 0.5 * (tc - ta)), at(tc));
    let yc = deviation_step(model, ya, fa, tc - ta, (&r_mid, &mid), (&r_c, &at_c));
    let xc = shift(&yc, &r_c, 1.0);
    if let Some(s) = divergence(&xc, tc) {
        return Err(s);
    }
    let (fc, oc) = model.derivative_at(&xc, &at_c);
    let sample = sample_at(model, tc, steer.handwheel(tc), &at_c, &xc, &oc);
    Ok((yc, minus_response_rate(&fc, &r_c), r_c, sample))
}

/// Sub-steps from `(t, y, f)` (time \[s\], deviation, its rate) to each steer breakpoint
/// strictly inside `(t, te)` (a short phase can put several in one step), each sampled
/// and handed to `at_breakpoint` with the deviation, its rate and the road response
/// there: the last
/// breakpoint's `(time, deviation, rate)`, `None` when none lies inside (the common
/// case: nothing is copied), or how the run ended if the state left the model.
#[inline(always)]
fn to_breakpoints<A>(
    model: &Model,
    steer: &Steer,
    at: &A,
    breakpoints: &mut Breakpoints,
    (t, y, f): (f64, &State, &State),
    te: f64,
    mut at_breakpoint: impl FnMut(&State, &State, &Response, Sample),
) -> Result<Option<(f64, State, State)>, Status>
where
    A: Fn(f64) -> (Inputs, Response),
{
    let mut last: Option<(f64, State, State)> = None;
    let mut ta = t;
    while let Some(tc) = breakpoints.first_inside(ta, te) {
        let (ya, fa) = last.as_ref().map_or((y, f), |(_, ya, fa)| (ya, fa));
        let (yc, fc, rc, sample) = deviation_to_breakpoint(model, steer, at, (ta, ya, fa), tc)?;
        at_breakpoint(&yc, &fc, &rc, sample);
        ta = tc;
        last = Some((tc, yc, fc));
    }
    Ok(last)
}

/// A point of the dense output inside a step split at steer breakpoints: time \[s\],
/// the deviation `y` and its rate `y'`.
#[derive(Debug, Clone, Copy, Default)]
struct Knot {
    t: f64,
    y: State,
    f: State,
}

/// The last three peak samples of the Adams loop (time, deviation, its rate, road
/// response), a ring written once per sample: the three whose parabola
/// [`PeakTracker::fold`] refines, the present one newest.
#[derive(Debug, Clone, Copy, Default)]
struct LastThree {
    knots: [(Knot, Response); 3],
    newest: usize,
}

impl LastThree {
    /// Makes the sample at `t` the newest, dropping the oldest.
    #[inline(always)]
    fn put(&mut self, t: f64, y: &State, f: &State, r: &Response) {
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
    fn sample_at<R>(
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

/// RK4 on the quarter-step grid: optionally on the deviation `y = x - p(t)` from the
/// wheels' road response ([`crate::road_response`]), with 1, 2 or 4 peak samples per
/// step read off the dense output (`scheme = "rk4"` with `peak_samples` > 1 or
/// `road_response`; the rough-road default is [`run_adams_steps`]). A step across a steer breakpoint is
/// split there (the road response between grid points from
/// [`QuarterGrid::response_between`]), the breakpoint is sampled, and the step's dense
/// samples come from the sub-step they fall in.
#[inline(always)]
fn run_quarter_steps<R, O>(
    model: &Model,
    steer: &Steer,
    road: &R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    let (h, n, d) = (
        integration.dt_s,
        integration.steps(),
        0.25 * integration.dt_s,
    );
    let (mut grid, stride) = quarter_grid(model, road, integration);
    // This step's grid and the previous one's, swapped each step (no copies).
    let (mut g, mut g_prev) = (StepGrid::default(), StepGrid::default());
    grid.next_step(&mut g);
    // Time of point m of step k on the quarter grid.
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &g.zg[0]);
    let mut y = shift(&x, &g.r[0], -1.0);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), h);
    let mut reduction = Reduction::new(stride as f64 * d, breakpoints.times.clone());
    let mut status = Status::Ok;
    let mut handwheel = steer.handwheel(0.0);
    let mut now = Inputs::new(handwheel / steer.ratio, g.zg[0]);
    // The previous step's start (y, y'), for its inner samples (its grid is g_prev); and
    // when it was split, its breakpoints' knots and samples too.
    let mut previous: Option<(State, State)> = None;
    let (mut knots, mut breaks): (Vec<Knot>, Vec<Sample>) =
        (Vec::with_capacity(8), Vec::with_capacity(8));
    'steps: for k in 0..=n {
        let t = time(k, 0);
        let (f, out) = model.derivative_at(&x, &now);
        let ky = minus_response_rate(&f, &g.r[0]);
        if let Some((y0, k0)) = &previous {
            let gp = &g_prev;
            let mut pending = breaks.iter().peekable();
            for m in (stride..4).step_by(stride) {
                let tq = time(k - 1, m);
                while let Some(b) = pending.next_if(|b| b.t < tq) {
                    reduction.fold(b);
                }
                let hw = steer.handwheel(tq);
                let inputs = Inputs::new(hw / steer.ratio, gp.zg[m]);
                let yq = if knots.is_empty() {
                    hermite(y0, k0, &y, &ky, h, m as f64 * 0.25)
                } else {
                    // The sub-step [a, b] that holds tq.
                    let start = Knot {
                        t: time(k - 1, 0),
                        y: *y0,
                        f: *k0,
                    };
                    let stop = Knot { t, y, f: ky };
                    let i = knots.partition_point(|kn| kn.t <= tq);
                    let a = if i == 0 { &start } else { &knots[i - 1] };
                    let b = knots.get(i).unwrap_or(&stop);
                    hermite(&a.y, &a.f, &b.y, &b.f, b.t - a.t, (tq - a.t) / (b.t - a.t))
                };
                let xq = shift(&yq, &gp.r[m], 1.0);
                let (_, oq) = model.derivative_at(&xq, &inputs);
                reduction.fold(&sample_at(model, tq, hw, &inputs, &xq, &oq));
            }
            for b in pending {
                reduction.fold(b);
            }
        }
        let sample = sample_at(model, t, handwheel, &now, &x, &out);
        reduction.fold(&sample);
        recorder.record(&sample);
        if integration.stop_at_two_wheel_lift && reduction.summary.two_wheel_lift {
            status = Status::StoppedAtLiftOff { t_s: t };
            break;
        }
        if k == n {
            break;
        }
        let te = time(k, 4);
        let hw_end = steer.handwheel(te);
        let end = Inputs::new(hw_end / steer.ratio, g.zg[4]);
        knots.clear();
        breaks.clear();
        // Sub-steps up to each breakpoint inside the step, sampled there.
        // Inputs and road response off the grid points (at breakpoints only).
        let at = |tq: f64| off_grid(&grid, &g, steer, t, tq);
        let keep = |yc: &State, fc: &State, _: &Response, sample: Sample| {
            knots.push(Knot {
                t: sample.t,
                y: *yc,
                f: *fc,
            });
            breaks.push(sample);
        };
        let last = match to_breakpoints(model, steer, &at, &mut breakpoints, (t, &y, &ky), te, keep)
        {
            Ok(last) => last,
            Err(s) => {
                status = s;
                break 'steps;
            }
        };
        let y_next = if let Some((ta, ya, fa)) = last {
            let (mid, r_mid) = at(ta + 0.5 * (te - ta));
            deviation_step(model, &ya, &fa, te - ta, (&r_mid, &mid), (&g.r[4], &end))
        } else {
            let mid = Inputs::new(steer.road_wheel(time(k, 2)), g.zg[2]);
            deviation_step(model, &y, &ky, h, (&g.r[2], &mid), (&g.r[4], &end))
        };
        let x_next = shift(&y_next, &g.r[4], 1.0);
        if let Some(s) = divergence(&x_next, te) {
            status = s;
            break;
        }
        previous = Some((y, ky));
        std::mem::swap(&mut g, &mut g_prev);
        grid.next_step(&mut g);
        y = y_next;
        x = x_next;
        handwheel = hw_end;
        now = end;
    }
    Run {
        status,
        summary: reduction.finish(&x),
    }
}

/// Adams-Bashforth 4 ([`crate::adams`]) at `d = h/4` on the quarter-step grid,
/// optionally on the deviation from the wheels' road response: rough roads. Each grid
/// point is evaluated once, and that evaluation is both the peak sample and the
/// method's rate (1, 2 or 4 of every 4 points are folded into the peaks, by
/// `peak_samples`). The first three points, and the three after each steer breakpoint,
/// are advanced by RK4 over `d` (the history must be smooth); a quarter step that holds
/// a breakpoint is split there by RK4, and the breakpoint is sampled. A candidate peak
/// is evaluated at its parabola's vertex ([`LastThree::sample_at`]), about 75 extra
/// evaluations in a 10 s run on class C.
#[inline(always)]
fn run_adams_steps<R, O>(
    model: &Model,
    steer: &Steer,
    road: &R,
    integration: &Integration,
    recorder: &mut O,
) -> Run
where
    R: Fn(f64) -> [f64; 4],
    O: Recorder + ?Sized,
{
    let (h, n, d) = (
        integration.dt_s,
        integration.steps(),
        0.25 * integration.dt_s,
    );
    let (mut grid, stride) = quarter_grid(model, road, integration);
    let mut g = StepGrid::default();
    grid.next_step(&mut g);
    let time = |k: usize, m: usize| grid_time(h, 4 * k + m);
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &g.zg[0]);
    let mut y = shift(&x, &g.r[0], -1.0);
    let mut breakpoints = Breakpoints::new(steer.breakpoints(), d);
    let mut reduction = Reduction::new(stride as f64 * d, breakpoints.times.clone());
    let mut status = Status::Ok;
    // The deviation's last rates, and how many of the previous points lie on the
    // present smooth stretch (since the start or the last breakpoint).
    let mut history = crate::adams::History::new();
    let mut smooth = 0usize;
    // The last three peak samples, for the peaks' refinement.
    let mut sampled = LastThree::default();
    'steps: for k in 0..=n {
        if k > 0 {
            grid.next_step(&mut g);
        }
        let t_step = time(k, 0);
        for m in 0..4 {
            let t = time(k, m);
            let hw = steer.handwheel(t);
            let inputs = Inputs::new(hw / steer.ratio, g.zg[m]);
            let (f, out) = model.derivative_at(&x, &inputs);
            let fy = minus_response_rate(&f, &g.r[m]);
            if m % stride == 0 {
                let sample = sample_at(model, t, hw, &inputs, &x, &out);
                sampled.put(t, &y, &fy, &g.r[m]);
                let mut refine = |tv: f64| Some(sampled.sample_at(model, steer, road, &grid, tv));
                reduction.fold_refined(&sample, &mut refine);
                if m == 0 {
                    recorder.record(&sample);
                }
                if integration.stop_at_two_wheel_lift && reduction.summary.two_wheel_lift {
                    status = Status::StoppedAtLiftOff { t_s: t };
                    break 'steps;
                }
            }
            if k == n {
                break 'steps;
            }
            let te = time(k, m + 1);
            // The end's inputs only for an RK4 (re)start: AB4 needs none.
            let end = || Inputs::new(steer.road_wheel(te), g.zg[m + 1]);
            // Inputs and road response off the grid points (restarts only).
            let at = |tq: f64| off_grid(&grid, &g, steer, t_step, tq);
            let fold_breakpoint = |yc: &State, fc: &State, rc: &Response, sample: Sample| {
                sampled.put(sample.t, yc, fc, rc);
                let mut refine = |tv: f64| Some(sampled.sample_at(model, steer, road, &grid, tv));
                reduction.fold_refined(&sample, &mut refine);
            };
            let last = match to_breakpoints(
                model,
                steer,
                &at,
                &mut breakpoints,
                (t, &y, &fy),
                te,
                fold_breakpoint,
            ) {
                Ok(last) => last,
                Err(s) => {
                    status = s;
                    break 'steps;
                }
            };
            let y_next = if let Some((ta, ya, fa)) = last {
                // A breakpoint (or several) inside the quarter step: the history
                // restarts from the last one.
                let (mid, r_mid) = at(ta + 0.5 * (te - ta));
                smooth = 0;
                deviation_step(
                    model,
                    &ya,
                    &fa,
                    te - ta,
                    (&r_mid, &mid),
                    (&g.r[m + 1], &end()),
                )
            } else {
                history.push(&fy);
                if smooth < 3 {
                    let (mid, r_mid) = at(t + 0.5 * d);
                    smooth += 1;
                    deviation_step(model, &y, &fy, d, (&r_mid, &mid), (&g.r[m + 1], &end()))
                } else {
                    history.step(&y, d)
                }
            };
            let x_next = shift(&y_next, &g.r[m + 1], 1.0);
            if let Some(s) = divergence(&x_next, te) {
                status = s;
                break 'steps;
            }
            y = y_next;
            x = x_next;
        }
    }
    Run {
        status,
        summary: reduction.finish(&x),
    }
}

/// The slowly increasing steer test: the road-wheel angle \[deg\] at which |ay| first
/// reaches `ay_g` g, for a steer ramp at `rate_dps` (road-wheel deg/s), on a flat road, at the model's
/// speed. Linear interpolation between steps.
pub fn sis_road_wheel_deg(
    model: &Model,
    ay_g: f64,
    rate_dps: f64,
    dt_s: f64,
) -> Result<f64, ModelError> {
    let rate = rate_dps.to_radians();
    let steer = |t: f64| rate * t;
    let target = ay_g * model.vehicle.gravity_mps2;
    // Give up past 45 deg of road-wheel angle (no car needs that for 0.3 g).
    let steps = (45f64.to_radians() / rate / dt_s).ceil() as usize;
    let mut x = State::default();
    let mut prev_ay = 0.0;
    for k in 0..=steps {
        let t = k as f64 * dt_s;
        let (k1, out) = model.derivative(&x, steer(t), &[0.0; 4]);
        let ay = out.ay.abs();
        if ay >= target && k > 0 {
            // Linear interpolation of the crossing between the last two steps.
            let f = (target - prev_ay) / (ay - prev_ay);
            return Ok(((t - dt_s + f * dt_s) * rate).to_degrees());
        }
        prev_ay = ay;
        x = model.rk4_step(t, &x, &k1, dt_s, &steer, &|_| [0.0; 4]);
        if !x.is_finite() {
            break;
        }
    }
    Err(ModelError::SisUnreached {
        ay_g,
        speed_kmh: model.speed_mps * 3.6,
    })
}

/// True when `kind` needs an amplitude.
pub fn needs_amplitude(kind: ManoeuvreKind) -> bool {
    kind != ManoeuvreKind::Sis
}
