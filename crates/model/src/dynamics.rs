//! Equations of motion: the 2-DOF steering model (2)-(6) coupled to the 7-DOF
//! ride/roll model (7)-(15) through the per-tyre loads (13), and one RK4 step.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::lanes::{F64x, Real};
use crate::tyre::MagicFormula;
use crate::vehicle::{LF, LR, RF, RR, Vehicle, is_front};

/// Tyre/road vertical contact (docs/model.md section 4.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Contact {
    /// The paper's linear tyre spring (it can pull on the road); the tyre force model
    /// sees max(Fz, 0).
    #[default]
    Linear,
    /// The vertical tyre force is also max(Fz, 0) - Fzs in the unsprung equation: a
    /// lifted wheel leaves the road.
    Unilateral,
}

/// Roll equation form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RollEquation {
    /// The paper's (8): ms ay d + ms g d phi.
    #[default]
    SmallAngle,
    /// (7): ms ay d cos(phi) + ms g d sin(phi).
    Full,
}

/// Slip-angle kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SlipAngle {
    /// alpha1 = delta1 - (vy + a r)/vx, alpha2 = -(vy - b r)/vx (the paper's form).
    #[default]
    SmallAngle,
    /// The same with atan((vy +- .. r)/vx).
    Atan,
}

/// Model options (all default to the paper's choices).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelOptions {
    /// Vertical contact.
    pub contact: Contact,
    /// Roll equation (7) or (8).
    pub roll_equation: RollEquation,
    /// Slip-angle kinematics.
    pub slip_angle: SlipAngle,
}

/// Number of integrated states.
pub const N_STATES: usize = 19;

/// `[f(0), .., f(N-1)]`. Used instead of `std::array::from_fn` in the hot loop, whose
/// closure the compiler does not always inline (measured: 4 % of a run in `try_from_fn`).
#[inline(always)]
fn lanes<T: Copy, const N: usize>(f: impl Fn(usize) -> T) -> [T; N] {
    let mut a = [f(0); N];
    for (i, v) in a.iter_mut().enumerate().skip(1) {
        *v = f(i);
    }
    a
}

/// `State { c: e }` for every component `c`, with `e` over the names `v..` bound to
/// component `c` of the states `s..`: field by field, so that no state is copied into
/// an array first (in lanes a state is 19 vectors, and the copies cost as much as the
/// arithmetic).
macro_rules! state_map {
    // The four corners of field `$f`, written out: a closure here would be compiled
    // apart from, and without the instruction set of, a lane kernel that does not
    // inline it.
    (@corners $f:ident |$($v:ident),+| $e:expr; $($s:expr),+) => {
        [
            { let ($($v,)+) = ($($s.$f[0],)+); $e },
            { let ($($v,)+) = ($($s.$f[1],)+); $e },
            { let ($($v,)+) = ($($s.$f[2],)+); $e },
            { let ($($v,)+) = ($($s.$f[3],)+); $e },
        ]
    };
    (|$($v:ident),+| $e:expr; $($s:expr),+) => {{
        State {
            vy: { let ($($v,)+) = ($($s.vy,)+); $e },
            r: { let ($($v,)+) = ($($s.r,)+); $e },
            psi: { let ($($v,)+) = ($($s.psi,)+); $e },
            x: { let ($($v,)+) = ($($s.x,)+); $e },
            y: { let ($($v,)+) = ($($s.y,)+); $e },
            z: { let ($($v,)+) = ($($s.z,)+); $e },
            z_dot: { let ($($v,)+) = ($($s.z_dot,)+); $e },
            theta: { let ($($v,)+) = ($($s.theta,)+); $e },
            theta_dot: { let ($($v,)+) = ($($s.theta_dot,)+); $e },
            phi: { let ($($v,)+) = ($($s.phi,)+); $e },
            phi_dot: { let ($($v,)+) = ($($s.phi_dot,)+); $e },
            zu: state_map!(@corners zu |$($v),+| $e; $($s),+),
            zu_dot: state_map!(@corners zu_dot |$($v),+| $e; $($s),+),
        }
    }};
}

/// The integrated state. SI units; angles in rad. `T` is `f64`, or `W` runs in lanes
/// ([`crate::lanes`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State<T = f64> {
    /// Lateral velocity of the CG in the body frame [m/s].
    pub vy: T,
    /// Yaw rate r [rad/s] (the paper's gamma-dot).
    pub r: T,
    /// Heading psi \[rad\].
    pub psi: T,
    /// Ground position X \[m\].
    pub x: T,
    /// Ground position Y \[m\] (left positive).
    pub y: T,
    /// Sprung-mass bounce z \[m\], up positive, from static equilibrium.
    pub z: T,
    /// dz/dt [m/s].
    pub z_dot: T,
    /// Pitch theta \[rad\] (front down for theta > 0, since zs_front = z - a theta).
    pub theta: T,
    /// d theta/dt [rad/s].
    pub theta_dot: T,
    /// Roll phi \[rad\], > 0 lifts the left side.
    pub phi: T,
    /// d phi/dt [rad/s].
    pub phi_dot: T,
    /// Unsprung displacements zu_i \[m\], up positive, from static equilibrium.
    pub zu: [T; 4],
    /// dzu_i/dt [m/s].
    pub zu_dot: [T; 4],
}

impl<T: Real> State<T> {
    /// Flattens to the integrator's vector.
    #[inline(always)]
    pub fn to_array(&self) -> [T; N_STATES] {
        let [u0, u1, u2, u3] = self.zu;
        let [w0, w1, w2, w3] = self.zu_dot;
        [
            self.vy,
            self.r,
            self.psi,
            self.x,
            self.y,
            self.z,
            self.z_dot,
            self.theta,
            self.theta_dot,
            self.phi,
            self.phi_dot,
            u0,
            u1,
            u2,
            u3,
            w0,
            w1,
            w2,
            w3,
        ]
    }

    /// Inverse of [`State::to_array`].
    #[inline(always)]
    pub fn from_array(a: &[T; N_STATES]) -> Self {
        Self {
            vy: a[0],
            r: a[1],
            psi: a[2],
            x: a[3],
            y: a[4],
            z: a[5],
            z_dot: a[6],
            theta: a[7],
            theta_dot: a[8],
            phi: a[9],
            phi_dot: a[10],
            zu: [a[11], a[12], a[13], a[14]],
            zu_dot: [a[15], a[16], a[17], a[18]],
        }
    }

    /// Lane `j`'s state.
    #[inline(always)]
    pub(crate) fn lane(&self, j: usize) -> State {
        state_map!(|a| a.lane(j); self)
    }

    /// `self + h * rate`, component-wise.
    #[inline(always)]
    pub(crate) fn add_scaled(&self, rate: &Self, h: f64) -> Self {
        let h = T::splat(h);
        state_map!(|a, b| a + h * b; self, rate)
    }
}

impl<const W: usize> State<F64x<W>> {
    /// The states `x(j)` of lanes `j = 0..W` as one.
    #[inline(always)]
    pub(crate) fn gather(x: impl Fn(usize) -> State) -> Self {
        let xs: [[f64; N_STATES]; W] = std::array::from_fn(|j| x(j).to_array());
        Self::from_array(&std::array::from_fn(|i| F64x::from_fn(|j| xs[j][i])))
    }
}

impl<T: Real> State<T> {
    /// Per lane, whether every component is finite and `|phi| <= max_abs_roll` (NaN
    /// compares false): the divergence test of all lanes in one pass.
    #[inline(always)]
    pub(crate) fn within_l(&self, max_abs_roll: f64) -> T::Mask {
        (self.zero_if_finite() + self.phi.abs()).le(T::splat(max_abs_roll))
    }

    /// The sum of `v * 0` over the components: 0 for a finite `v` and NaN for an
    /// infinite or NaN one, so 0 exactly when all are finite (one branch-free pass
    /// instead of 19 tests).
    #[inline(always)]
    fn zero_if_finite(&self) -> T {
        let a = self.to_array();
        let mut zeros = a[0] * T::splat(0.0);
        for v in &a[1..] {
            zeros = zeros + *v * T::splat(0.0);
        }
        zeros
    }
}

impl State {
    /// True when every component is finite.
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        self.zero_if_finite() == 0.0
    }
}

/// Quantities computed with the state derivative, at one instant (`T` as for [`State`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs<T = f64> {
    /// Lateral acceleration ay = dvy/dt + vx r [m/s^2] (4).
    pub ay: T,
    /// Front slip angle alpha1 \[rad\] (tyres 1 and 3).
    pub alpha_front: T,
    /// Rear slip angle alpha2 \[rad\] (tyres 2 and 4).
    pub alpha_rear: T,
    /// Tyre loads Fz_i \[N\] (13), as the linear spring gives them (may be < 0).
    pub fz: [T; 4],
    /// Lateral tyre forces Fy_i \[N\].
    pub fy: [T; 4],
    /// Roll acceleration d2phi/dt2 [rad/s^2].
    pub phi_ddot: T,
}

/// The coupled model at one forward speed, with every constant precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Vehicle parameters.
    pub vehicle: Vehicle,
    /// Tyre (all four corners).
    pub tyre: MagicFormula,
    /// Options.
    pub options: ModelOptions,
    /// Forward speed vx [m/s], constant.
    pub speed_mps: f64,
    fzs: [f64; 4],
    geometry: [[f64; 3]; 4],
    inv_mu: [f64; 4],
    ms_d: f64,
    /// 1/mv, 1/Iz, 1/ms, 1/Iy, 1/Ix: the hot loop multiplies instead of dividing.
    inv_mass: f64,
    inv_yaw: f64,
    inv_ms: f64,
    inv_pitch: f64,
    inv_roll: f64,
    inv_vx: f64,
    rcf: RcfConstants,
}

/// The inputs of one derivative evaluation that depend on time only: road-wheel steer
/// delta1 \[rad\], its cosine, and the four road heights \[m\]. Computed once per distinct
/// time of an RK4 step (the end of one step is the start of the next). The steer is
/// shared by runs in lanes, the road heights (`T` as for [`State`]) are per run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs<T = f64> {
    /// Road-wheel angle delta1 \[rad\].
    pub delta: f64,
    /// cos(delta1).
    pub cos_delta: f64,
    /// Road heights zg_i \[m\].
    pub zg: [T; 4],
}

impl<T> Inputs<T> {
    /// Inputs at steer `delta` \[rad\] and road heights `zg` \[m\] (of one run, or of
    /// `W` runs in lanes).
    #[inline(always)]
    pub fn new(delta: f64, zg: [T; 4]) -> Self {
        Self {
            delta,
            cos_delta: crate::math::cos(delta),
            zg,
        }
    }
}

impl Model {
    /// Builds the model; validates the vehicle, the tyre and the speed.
    pub fn new(
        vehicle: Vehicle,
        tyre: MagicFormula,
        options: ModelOptions,
        speed_mps: f64,
    ) -> Result<Self, ModelError> {
        vehicle.validate()?;
        tyre.validate("tyre")?;
        if !(speed_mps.is_finite() && speed_mps > 0.0) {
            return Err(ModelError::invalid(
                "speed_kmh",
                speed_mps * 3.6,
                "must be > 0",
            ));
        }
        Ok(Self {
            vehicle,
            tyre,
            options,
            speed_mps,
            fzs: vehicle.static_loads_n(),
            geometry: std::array::from_fn(|i| vehicle.corner_geometry(i)),
            inv_mu: vehicle.unsprung_mass_kg.0.map(|m| 1.0 / m),
            ms_d: vehicle.sprung_mass_kg * vehicle.roll_arm_m,
            inv_mass: 1.0 / vehicle.total_mass_kg,
            inv_yaw: 1.0 / vehicle.yaw_inertia_kgm2,
            inv_ms: 1.0 / vehicle.sprung_mass_kg,
            inv_pitch: 1.0 / vehicle.pitch_inertia_kgm2,
            inv_roll: 1.0 / vehicle.roll_inertia_kgm2,
            inv_vx: 1.0 / speed_mps,
            rcf: RcfConstants::new(&vehicle),
        })
    }

    /// The same model at another forward speed [m/s].
    pub fn at_speed(&self, speed_mps: f64) -> Result<Self, ModelError> {
        Self::new(self.vehicle, self.tyre, self.options, speed_mps)
    }

    /// The rollover critical factors at state `x` with outputs `out` (same as
    /// [`Rcf::new`] with this model's vehicle).
    #[inline(always)]
    pub fn rcf(&self, x: &State, out: &Outputs) -> Rcf {
        self.rcf.factors(x, out)
    }

    /// [`Model::rcf`] on any [`Real`].
    #[inline(always)]
    pub fn rcf_l<T: Real>(&self, x: &State<T>, out: &Outputs<T>) -> Rcf<T> {
        self.rcf.factors_l(x, out)
    }

    /// Static tyre loads Fzs_i \[N\].
    pub fn static_loads_n(&self) -> [f64; 4] {
        self.fzs
    }

    /// State derivative and outputs at road-wheel steer `delta` \[rad\] and road heights
    /// `zg` \[m\].
    #[inline]
    pub fn derivative(&self, x: &State, delta: f64, zg: &[f64; 4]) -> (State, Outputs) {
        self.derivative_at(x, &Inputs::new(delta, *zg))
    }

    /// [`Model::derivative`] with the time-only inputs precomputed. Always inlined, so
    /// that it is compiled for the instruction set of the loop that calls it.
    #[inline(always)]
    pub fn derivative_at(&self, x: &State, inputs: &Inputs) -> (State, Outputs) {
        self.derivative_l(x, inputs)
    }

    /// [`Model::derivative_at`] on any [`Real`]: lane `j` has the bits of the run of
    /// lane `j` alone.
    #[inline(always)]
    pub fn derivative_l<T: Real>(
        &self,
        x: &State<T>,
        inputs: &Inputs<T>,
    ) -> (State<T>, Outputs<T>) {
        let v = &self.vehicle;
        let s = T::splat;
        let vx = self.speed_mps;
        let (delta, zg) = (inputs.delta, &inputs.zg);

        // Tyre loads (13) and slip angles.
        let kt = &v.tyre_vertical_stiffness_n_per_m.0;
        let fz: [T; 4] = lanes(|i| s(self.fzs[i]) + s(kt[i]) * (zg[i] - x.zu[i]));
        let (front_kin, rear_kin) = (
            (x.vy + s(v.a_m) * x.r) * s(self.inv_vx),
            (x.vy - s(v.b_m) * x.r) * s(self.inv_vx),
        );
        let (alpha_front, alpha_rear) = match self.options.slip_angle {
            SlipAngle::SmallAngle => (s(delta) - front_kin, -rear_kin),
            SlipAngle::Atan => (
                s(delta) - front_kin.map(f64::atan),
                -rear_kin.map(f64::atan),
            ),
        };
        let alpha: [T; 4] = lanes(|i| if is_front(i) { alpha_front } else { alpha_rear });
        let fy = self.tyre.lateral_forces_l(alpha, fz);

        // Steering model (2)-(4).
        let front = (fy[LF] + fy[RF]) * s(inputs.cos_delta);
        let rear = fy[LR] + fy[RR];
        let ay = (front + rear) * s(self.inv_mass);
        let vy_dot = ay - s(vx) * x.r;
        let r_dot = (s(v.a_m) * front - s(v.b_m) * rear) * s(self.inv_yaw);
        let (sin_psi, cos_psi) = crate::math::sin_cos_l(x.psi);

        // Suspension forces on the body (9), with zs = H [z theta phi] (14).
        let ks = &v.suspension_stiffness_n_per_m.0;
        let cs = &v.suspension_damping_ns_per_m.0;
        let mut fs = [s(0.0); 4];
        for i in 0..4 {
            let [hz, ht, hp] = self.geometry[i].map(s);
            let zs = hz * x.z + ht * x.theta + hp * x.phi;
            let zs_dot = hz * x.z_dot + ht * x.theta_dot + hp * x.phi_dot;
            fs[i] = s(cs[i]) * (x.zu_dot[i] - zs_dot) + s(ks[i]) * (x.zu[i] - zs);
        }
        let z_ddot = (fs[LF] + fs[LR] + fs[RF] + fs[RR]) * s(self.inv_ms);
        let theta_ddot =
            ((fs[LR] + fs[RR]) * s(v.b_m) - (fs[LF] + fs[RF]) * s(v.a_m)) * s(self.inv_pitch);
        let g = s(v.gravity_mps2);
        let roll_moment = match self.options.roll_equation {
            RollEquation::SmallAngle => s(self.ms_d) * (ay + g * x.phi),
            RollEquation::Full => {
                s(self.ms_d) * (ay * x.phi.map(f64::cos) + g * x.phi.map(f64::sin))
            }
        };
        let phi_ddot = ((fs[LF] - fs[RF]) * s(0.5) * s(v.track_front_m)
            + (fs[LR] - fs[RR]) * s(0.5) * s(v.track_rear_m)
            + roll_moment)
            * s(self.inv_roll);

        // Unsprung masses: tyre force up, suspension force (reaction of fs) down.
        let zu_ddot: [T; 4] = lanes(|i| {
            // Tyre force minus its static part: kt (zg - zu), or for a lifted wheel
            // under unilateral contact max(Fz, 0) - Fzs = -Fzs (a select).
            let spring = s(kt[i]) * (zg[i] - x.zu[i]);
            let tyre = match self.options.contact {
                Contact::Unilateral => T::select(fz[i].le(s(0.0)), s(-self.fzs[i]), spring),
                Contact::Linear => spring,
            };
            (tyre - fs[i]) * s(self.inv_mu[i])
        });

        let rate = State {
            vy: vy_dot,
            r: r_dot,
            psi: x.r,
            x: s(vx) * cos_psi - x.vy * sin_psi,
            y: s(vx) * sin_psi + x.vy * cos_psi,
            z: x.z_dot,
            z_dot: z_ddot,
            theta: x.theta_dot,
            theta_dot: theta_ddot,
            phi: x.phi_dot,
            phi_dot: phi_ddot,
            zu: x.zu_dot,
            zu_dot: zu_ddot,
        };
        (
            rate,
            Outputs {
                ay,
                alpha_front,
                alpha_rear,
                fz,
                fy,
                phi_ddot,
            },
        )
    }

    /// One classical RK4 step of size `h` from `(t, x)`, given the derivative `k1`
    /// already evaluated there. `steer(t)` is the road-wheel angle \[rad\], `road(t)` the
    /// four road heights \[m\].
    #[inline]
    pub fn rk4_step<S, R>(
        &self,
        t: f64,
        x: &State,
        k1: &State,
        h: f64,
        steer: &S,
        road: &R,
    ) -> State
    where
        S: Fn(f64) -> f64,
        R: Fn(f64) -> [f64; 4],
    {
        let tm = t + 0.5 * h;
        let mid = Inputs::new(steer(tm), road(tm));
        let te = t + h;
        let end = Inputs::new(steer(te), road(te));
        self.rk4_step_at(x, k1, h, &mid, &end)
    }

    /// [`Model::rk4_step`] with the inputs at the midpoint and the end of the step
    /// precomputed (the caller reuses `end` for the next step's first stage).
    #[inline(always)]
    pub fn rk4_step_at(&self, x: &State, k1: &State, h: f64, mid: &Inputs, end: &Inputs) -> State {
        self.rk4_step_l(x, k1, h, mid, end)
    }

    /// [`Model::rk4_step_at`] on any [`Real`] (one step size for every lane).
    #[inline(always)]
    pub fn rk4_step_l<T: Real>(
        &self,
        x: &State<T>,
        k1: &State<T>,
        h: f64,
        mid: &Inputs<T>,
        end: &Inputs<T>,
    ) -> State<T> {
        let (k2, _) = self.derivative_l(&x.add_scaled(k1, 0.5 * h), mid);
        let (k3, _) = self.derivative_l(&x.add_scaled(&k2, 0.5 * h), mid);
        let (k4, _) = self.derivative_l(&x.add_scaled(&k3, h), end);
        rk4_combine(x, h, [k1, &k2, &k3, &k4])
    }
}

/// The RK4 update `x + h/6 (k1 + 2 (k2 + k3) + k4)`.
#[inline(always)]
pub(crate) fn rk4_combine<T: Real>(x: &State<T>, h: f64, k: [&State<T>; 4]) -> State<T> {
    let (h6, two) = (T::splat(h / 6.0), T::splat(2.0));
    let [k1, k2, k3, k4] = k;
    state_map!(|a, b1, b2, b3, b4| a + h6 * (b1 + two * (b2 + b3) + b4); x, k1, k2, k3, k4)
}

/// Adams-Bashforth's combination `y + c (w0 f0 + w1 f1 + w2 f2 + w3 f3)`,
/// component-wise ([`crate::adams`]).
#[inline(always)]
pub(crate) fn ab4_combine<T: Real>(
    y: &State<T>,
    c: f64,
    w: [f64; 4],
    f: [&State<T>; 4],
) -> State<T> {
    let (c, [w0, w1, w2, w3]) = (T::splat(c), w.map(T::splat));
    let [f0, f1, f2, f3] = f;
    state_map!(|a, b0, b1, b2, b3| a + c * (w0 * b0 + w1 * b1 + w2 * b2 + w3 * b3); y, f0, f1, f2, f3)
}

/// Rollover critical factors (17)-(21) at one instant (`T` as for [`State`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rcf<T = f64> {
    /// RCF1 (17) [m/s^2]: g(m+n)/4 - |phi| d g - |ay| (h + z) - |phi''| Ix/ms.
    pub rcf1: T,
    /// RCF1n (21): 1 / (0.5 RCF1 / (g(m+n)/4) + 0.5) - 1; 0 at rest, 1 at RCF1 = 0.
    pub rcf1n: T,
    /// RCF2: |4 h ay / ((m+n) g)|.
    pub rcf2: T,
    /// RCF3 = LTR: |(Fz1 + Fz2 - Fz3 - Fz4) / sum Fz|.
    pub rcf3: T,
}

impl Rcf {
    /// Evaluates the factors from the state and the outputs of [`Model::derivative`].
    #[inline(always)]
    pub fn new(v: &Vehicle, x: &State, out: &Outputs) -> Self {
        RcfConstants::new(v).factors(x, out)
    }
}

/// The vehicle constants of the rollover critical factors, with their divisions done
/// once (the factors are evaluated at every peak sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RcfConstants {
    /// g (m + n) / 4 [m/s^2], RCF1 at rest.
    reference: f64,
    /// 0.5 / reference [s^2/m].
    half_inv_reference: f64,
    /// d g [m^2/s^2], h \[m\], Ix / ms [m^2].
    roll_arm_g: f64,
    cg_height: f64,
    roll_inertia_per_mass: f64,
    /// 4 h / ((m + n) g) [s^2/m].
    rcf2_gain: f64,
}

impl RcfConstants {
    pub(crate) fn new(v: &Vehicle) -> Self {
        let g = v.gravity_mps2;
        let reference = v.rcf1_reference();
        Self {
            reference,
            half_inv_reference: 0.5 / reference,
            roll_arm_g: v.roll_arm_m * g,
            cg_height: v.cg_height_m,
            roll_inertia_per_mass: v.roll_inertia_kgm2 / v.sprung_mass_kg,
            rcf2_gain: 4.0 * v.cg_height_m / ((v.track_front_m + v.track_rear_m) * g),
        }
    }

    /// RCF1-3 (17)-(21) at state `x` with outputs `out`.
    #[inline(always)]
    pub(crate) fn factors(&self, x: &State, out: &Outputs) -> Rcf {
        self.factors_l(x, out)
    }

    /// [`RcfConstants::factors`] on any [`Real`] (lane by lane the same bits).
    #[inline(always)]
    pub(crate) fn factors_l<T: Real>(&self, x: &State<T>, out: &Outputs<T>) -> Rcf<T> {
        let s = T::splat;
        let rcf1 = s(self.reference)
            - x.phi.abs() * s(self.roll_arm_g)
            - out.ay.abs() * (s(self.cg_height) + x.z)
            - out.phi_ddot.abs() * s(self.roll_inertia_per_mass);
        let rcf1n = s(1.0) / (rcf1 * s(self.half_inv_reference) + s(0.5)) - s(1.0);
        let rcf2 = (s(self.rcf2_gain) * out.ay).abs();
        let f = &out.fz;
        let rcf3 = ((f[LF] + f[LR] - f[RF] - f[RR]) / (f[LF] + f[LR] + f[RF] + f[RR])).abs();
        Rcf {
            rcf1,
            rcf1n,
            rcf2,
            rcf3,
        }
    }
}
