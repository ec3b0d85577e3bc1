//! [`Summary`]: the figures of one run, and how the samples fold into it.

use serde::{Deserialize, Serialize};

use super::peaks::{PeakTracker, peak_signals};
use super::run::{Sample, Status};
use crate::dynamics::State;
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

    /// Folds one sample's lift-off state in (the peaks are tracked by [`PeakTracker`]).
    #[inline(always)]
    pub(super) fn update_lift_off(&mut self, s: &Sample) {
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

    /// Records the first limit of `limits` that sample `s` breaks, while the run has
    /// not lifted two wheels (call after [`Summary::update_lift_off`]).
    #[inline(always)]
    pub(super) fn update_validity(&mut self, s: &Sample, limits: &Limits) {
        if self.two_wheel_lift {
            return;
        }
        if let Some((assumption, value)) = limits.check(&s.out.fz, s.state.phi) {
            // The earliest, as for lift-off: a refined vertex can precede the last
            // sample folded.
            if self.validity.is_none_or(|v| s.t < v.t_s) {
                self.validity = Some(Violation {
                    assumption,
                    t_s: s.t,
                    value,
                });
            }
        }
    }

    /// Writes the tracked peaks and the final state in (angles converted to degrees).
    pub(super) fn finish(&mut self, peaks: &PeakTracker, last: &State) {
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

/// What a run folds its samples into: the peaks and the lift-off state.
#[derive(Debug, Clone)]
pub(super) struct Reduction {
    pub(super) summary: Summary,
    peaks: PeakTracker,
    limits: Limits,
}

impl Reduction {
    pub(super) fn new(spacing: f64, breakpoints: Vec<f64>, limits: Limits) -> Self {
        Self {
            summary: Summary::new(),
            peaks: PeakTracker::new(spacing, breakpoints),
            limits,
        }
    }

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
        let limits = &self.limits;
        let mut signals = |tv: f64| {
            refine(tv).map(|at| {
                self.summary.update_lift_off(&at);
                self.summary.update_validity(&at, limits);
                peak_signals(&at)
            })
        };
        self.peaks.fold(s.t, peak_signals(s), &mut signals);
        self.summary.update_lift_off(s);
        self.summary.update_validity(s, &self.limits);
    }

    /// The Summary of a run that ended in state `last`.
    pub(super) fn finish(mut self, last: &State) -> Summary {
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
