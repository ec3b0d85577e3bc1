//! [`Integration`]: the settings of a run's time stepping, and its [`Scheme`].

use serde::{Deserialize, Serialize};

use crate::ModelError;

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    /// Fixed step \[s\]. Default 10 ms: on the reference fishhook every Summary peak
    /// is then within 0.1 % of a run at 1 ms, flat and on a periodic road (worst
    /// 3.0e-5 and 7.0e-5; tests/model/convergence.rs). Wheel hop (12 Hz, |lambda| h = 0.75) is
    /// well inside RK4's stability limit (2.8); the Adams scheme of rough roads steps
    /// at h/4 and is checked when a case is resolved ([`crate::adams`]). A step that
    /// holds a steer breakpoint
    /// ([`Steer::breakpoints`](crate::manoeuvre::Steer::breakpoints)) is split there.
    pub dt_s: f64,
    /// Simulated time \[s\]. Default 10 s (the paper's figures).
    pub duration_s: f64,
    /// Stop at the first two-wheel lift-off (the paper's termination test). Default
    /// false: record and continue, since the paper reports RCF values above 1.
    pub stop_at_two_wheel_lift: bool,
    /// Samples per step folded into the [`Summary`](super::Summary)'s peaks: 1, 2 or
    /// 4, plus one at each steer breakpoint. With 2 or 4 the points inside each step
    /// are, under RK4, read off its dense output (the cubic Hermite of the state through both ends and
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

/// The most steps one run may take: 1e7 is 10 s at 1 us, a hundred times finer than
/// any step the convergence tests need, and about a minute of one core.
pub const MAX_STEPS: u64 = 10_000_000;

impl Integration {
    /// Checks the step and duration: a step in (0, 0.02] s, a duration in (0, 3600] s,
    /// and between 1 and [`MAX_STEPS`] steps.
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
        let steps = (self.duration_s / self.dt_s).round();
        if steps < 1.0 {
            return Err(ModelError::Invalid {
                key: "dt_s".into(),
                value: format!("{}", self.dt_s),
                reason: format!(
                    "is longer than the run (duration_s = {}): the run would take 0 steps",
                    self.duration_s
                ),
            });
        }
        if steps > MAX_STEPS as f64 {
            return Err(ModelError::Invalid {
                key: "dt_s".into(),
                value: format!("{}", self.dt_s),
                reason: format!(
                    "gives {steps:.0} steps over duration_s = {}; a run takes at most {MAX_STEPS} (lengthen dt_s or shorten duration_s)",
                    self.duration_s
                ),
            });
        }
        Ok(())
    }

    /// The settings a rough road needs at the same step: the wheels' road response,
    /// four peak samples per step and the Adams scheme that evaluates the model once per
    /// sample. On the reference fishhook over ISO class C (coh3)
    /// every peak is then within 0.1 % of a run at a ten times smaller step (measured
    /// against its magnitude, or the natural scale of a peak near zero; see
    /// tests/model/convergence.rs), where the plain step misses tyre-load minima by up to 12 %.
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
