//! [`Summary`]: the figures of one run, and how the samples fold into it.

use serde::{Deserialize, Serialize};

use super::Sample;
use super::peaks::PeakTracker;
use crate::dynamics::State;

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
}

impl Summary {
    /// Every reported peak, by name (the figures a convergence check compares): the
    /// figures of [`crate::figures::FIGURES`] with a
    /// [`Figure::peak`](crate::figures::Figure::peak) scale, in table order.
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
