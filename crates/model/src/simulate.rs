//! One run: fixed-step RK4 over a manoeuvre and a road, reduced on the fly to a
//! [`Summary`] of peaks, with an optional [`Recorder`] for the full time history.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::dynamics::{Inputs, Model, Outputs, Rcf, State};
use crate::manoeuvre::{ManoeuvreKind, Steer};

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    /// Fixed RK4 step [s]. Default 10 ms: on the reference fishhook every Summary peak
    /// is then within 0.1 % of a run at 1 ms, flat and on a periodic road (worst
    /// 4.4e-4 and 6.2e-4; tests/convergence.rs). Wheel hop (12 Hz, |lambda| h = 0.77) is
    /// well inside RK4's stability limit (2.8).
    pub dt_s: f64,
    /// Simulated time [s]. Default 10 s (the paper's figures).
    pub duration_s: f64,
    /// Stop at the first two-wheel lift-off (the paper's termination test). Default
    /// false: record and continue, since the paper reports RCF values above 1.
    pub stop_at_two_wheel_lift: bool,
}

impl Default for Integration {
    fn default() -> Self {
        Self {
            dt_s: 1e-2,
            duration_s: 10.0,
            stop_at_two_wheel_lift: false,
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
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(ModelError::invalid(
                "duration_s",
                self.duration_s,
                "must be in (0, 3600] s",
            ));
        }
        Ok(())
    }

    /// Number of steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }
}

/// One instant of a run, as handed to a [`Recorder`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Handwheel angle [rad].
    pub handwheel: f64,
    /// Road-wheel angle delta1 [rad].
    pub delta: f64,
    /// Road heights zg_i [m].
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
        /// Time [s].
        t_s: f64,
    },
    /// A state became non-finite or left the model's range (|roll| > 1 rad).
    Diverged {
        /// Time [s].
        t_s: f64,
        /// What happened.
        reason: String,
    },
}

/// Peak figures of one run (the `simulate --json` keys). Tyre arrays in order 1..4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Peak RCF1n (21) over the run [-].
    pub peak_rcf1n: f64,
    /// Time of the peak RCF1n [s].
    pub t_peak_rcf1n_s: f64,
    /// Minimum RCF1 (17) over the run [m/s^2].
    pub min_rcf1_mps2: f64,
    /// Peak RCF2 [-].
    pub peak_rcf2: f64,
    /// Peak RCF3 = LTR [-].
    pub peak_rcf3: f64,
    /// Time of the peak RCF3 [s].
    pub t_peak_rcf3_s: f64,
    /// max |alpha1| (front) [deg].
    pub max_abs_alpha_front_deg: f64,
    /// max |alpha2| (rear) [deg].
    pub max_abs_alpha_rear_deg: f64,
    /// max |phi| [deg].
    pub max_abs_roll_deg: f64,
    /// max |dphi/dt| [deg/s].
    pub max_abs_roll_rate_dps: f64,
    /// max |ay| [m/s^2].
    pub max_abs_ay_mps2: f64,
    /// Minimum tyre load per tyre [N].
    pub min_fz_n: [f64; 4],
    /// Maximum tyre load per tyre [N].
    pub max_fz_n: [f64; 4],
    /// Minimum lateral force per tyre [N].
    pub min_fy_n: [f64; 4],
    /// Maximum lateral force per tyre [N].
    pub max_fy_n: [f64; 4],
    /// First time each tyre's load reached zero [s], if it did.
    pub t_lift_off_s: [Option<f64>; 4],
    /// Whether both tyres of one side were off the ground at once.
    pub two_wheel_lift: bool,
    /// First time of two-wheel lift-off [s].
    pub t_two_wheel_lift_s: Option<f64>,
    /// Final heading [deg].
    pub final_heading_deg: f64,
    /// Final ground position X [m].
    pub final_x_m: f64,
    /// Final ground position Y [m].
    pub final_y_m: f64,
}

impl Summary {
    /// Every reported peak, by name (the figures a convergence check compares).
    pub fn peaks(&self) -> Vec<(String, f64)> {
        let mut v = vec![
            ("peak_rcf1n".to_string(), self.peak_rcf1n),
            ("min_rcf1_mps2".into(), self.min_rcf1_mps2),
            ("peak_rcf2".into(), self.peak_rcf2),
            ("peak_rcf3".into(), self.peak_rcf3),
            (
                "max_abs_alpha_front_deg".into(),
                self.max_abs_alpha_front_deg,
            ),
            ("max_abs_alpha_rear_deg".into(), self.max_abs_alpha_rear_deg),
            ("max_abs_roll_deg".into(), self.max_abs_roll_deg),
            ("max_abs_roll_rate_dps".into(), self.max_abs_roll_rate_dps),
            ("max_abs_ay_mps2".into(), self.max_abs_ay_mps2),
        ];
        for i in 0..4 {
            v.push((format!("min_fz{}_n", i + 1), self.min_fz_n[i]));
            v.push((format!("max_fz{}_n", i + 1), self.max_fz_n[i]));
            v.push((format!("min_fy{}_n", i + 1), self.min_fy_n[i]));
            v.push((format!("max_fy{}_n", i + 1), self.max_fy_n[i]));
        }
        v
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

    fn new() -> Self {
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

    /// Folds one sample in. Angles are kept in rad until [`Summary::finish`].
    #[inline]
    fn update(&mut self, s: &Sample) {
        let (x, o, rcf) = (&s.state, &s.out, &s.rcf);
        if rcf.rcf1n > self.peak_rcf1n {
            self.peak_rcf1n = rcf.rcf1n;
            self.t_peak_rcf1n_s = s.t;
        }
        self.min_rcf1_mps2 = self.min_rcf1_mps2.min(rcf.rcf1);
        self.peak_rcf2 = self.peak_rcf2.max(rcf.rcf2);
        if rcf.rcf3 > self.peak_rcf3 {
            self.peak_rcf3 = rcf.rcf3;
            self.t_peak_rcf3_s = s.t;
        }
        self.max_abs_alpha_front_deg = self.max_abs_alpha_front_deg.max(o.alpha_front.abs());
        self.max_abs_alpha_rear_deg = self.max_abs_alpha_rear_deg.max(o.alpha_rear.abs());
        self.max_abs_roll_deg = self.max_abs_roll_deg.max(x.phi.abs());
        self.max_abs_roll_rate_dps = self.max_abs_roll_rate_dps.max(x.phi_dot.abs());
        self.max_abs_ay_mps2 = self.max_abs_ay_mps2.max(o.ay.abs());
        for i in 0..4 {
            self.min_fz_n[i] = self.min_fz_n[i].min(o.fz[i]);
            self.max_fz_n[i] = self.max_fz_n[i].max(o.fz[i]);
            self.min_fy_n[i] = self.min_fy_n[i].min(o.fy[i]);
            self.max_fy_n[i] = self.max_fy_n[i].max(o.fy[i]);
            if o.fz[i] <= 0.0 && self.t_lift_off_s[i].is_none() {
                self.t_lift_off_s[i] = Some(s.t);
            }
        }
        let off = o.fz.map(|f| f <= 0.0);
        if !self.two_wheel_lift && ((off[0] && off[1]) || (off[2] && off[3])) {
            self.two_wheel_lift = true;
            self.t_two_wheel_lift_s = Some(s.t);
        }
    }

    fn finish(&mut self, last: &State) {
        self.max_abs_alpha_front_deg = self.max_abs_alpha_front_deg.to_degrees();
        self.max_abs_alpha_rear_deg = self.max_abs_alpha_rear_deg.to_degrees();
        self.max_abs_roll_deg = self.max_abs_roll_deg.to_degrees();
        self.max_abs_roll_rate_dps = self.max_abs_roll_rate_dps.to_degrees();
        self.final_heading_deg = last.psi.to_degrees();
        self.final_x_m = last.x;
        self.final_y_m = last.y;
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

/// Largest roll angle [rad] the model is trusted at; beyond it a run counts as diverged.
pub const MAX_ROLL_RAD: f64 = 1.0;

/// Simulates one run from rest (static equilibrium on the road at t = 0) with steer
/// `steer` and road heights `road(t)` [m], sampling every step into `recorder`.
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
    run_steps(model, steer, road, integration, recorder)
}

/// [`simulate`] on the target's baseline instruction set (no runtime dispatch).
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
    run_steps(model, steer, road, integration, recorder)
}

/// The integration loop of [`simulate`]; inlined into each instruction-set copy.
#[inline(always)]
fn run_steps<R, O>(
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
    let h = integration.dt_s;
    let n = integration.steps();
    // Start in static equilibrium on the road under the wheels at t = 0 (on a flat road:
    // the zero state), so a road that does not start at zero height causes no transient.
    let mut x = crate::linear::static_equilibrium(&model.vehicle, &road(0.0));
    let mut summary = Summary::new();
    let mut status = Status::Ok;
    // Time-only inputs at the current step; the end of one step is the next one's start,
    // so steer, cos(steer) and the road are evaluated twice per step, not four times.
    let inputs_at = |t: f64, handwheel: f64| Inputs::new(handwheel / steer.ratio, road(t));
    let mut handwheel = steer.handwheel(0.0);
    let mut now = inputs_at(0.0, handwheel);
    for k in 0..=n {
        let t = k as f64 * h;
        let (k1, out) = model.derivative_at(&x, &now);
        let sample = Sample {
            t,
            handwheel,
            delta: now.delta,
            zg: now.zg,
            state: x,
            out,
            rcf: Rcf::new(&model.vehicle, &x, &out),
        };
        summary.update(&sample);
        recorder.record(&sample);
        if integration.stop_at_two_wheel_lift && summary.two_wheel_lift {
            status = Status::StoppedAtLiftOff { t_s: t };
            break;
        }
        if k == n {
            break;
        }
        let tm = t + 0.5 * h;
        let mid = Inputs::new(steer.road_wheel(tm), road(tm));
        // The next sample's time, computed as the loop computes it.
        let te = (k + 1) as f64 * h;
        let hw_end = steer.handwheel(te);
        let end = inputs_at(te, hw_end);
        let next = model.rk4_step_at(&x, &k1, h, &mid, &end);
        if !next.is_finite() {
            status = Status::Diverged {
                t_s: te,
                reason: "non-finite state".into(),
            };
            break;
        }
        if next.phi.abs() > MAX_ROLL_RAD {
            status = Status::Diverged {
                t_s: te,
                reason: format!(
                    "roll angle {:.1} deg beyond the model's range (rollover)",
                    next.phi.to_degrees()
                ),
            };
            break;
        }
        x = next;
        handwheel = hw_end;
        now = end;
    }
    summary.finish(&x);
    Run { status, summary }
}

/// The slowly increasing steer test: the road-wheel angle [deg] at which |ay| first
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
