//! Periodic road, eqs (22)-(25).
//!
//! `zg1 = G0 sin(2 pi f t - sigma + psi0)` (left front), `zg3 = G0 sin(2 pi f t + psi0)`
//! (right front), `f = vx / lambda`. The left/right difference
//! `zg1 - zg3 = -2 G0 sin(sigma/2) cos(2 pi f t - sigma/2 + psi0)` has the amplitude
//! `2 G0 |sin(sigma/2)|` (25): sigma = 0 excites only bounce and pitch, sigma = 180 deg
//! gives the largest roll input. Rear tyres: in phase with the front (the paper's
//! assumption, `zg2 = zg1`, `zg4 = zg3`) or delayed by `td = L / vx`.

use std::f64::consts::PI;

use crate::spec::{PeriodicRear, PeriodicSpec};

/// A periodic road, precomputed for evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PeriodicRoad {
    /// G0 \[m\].
    amplitude: f64,
    /// 2 pi f [rad/s].
    omega: f64,
    /// `psi0 - sigma` \[rad\].
    phase_left: f64,
    /// `psi0` \[rad\].
    phase_right: f64,
    /// Rear phase offset `-omega td` \[rad\], `None` when in phase.
    rear_offset: Option<f64>,
}

impl PeriodicRoad {
    /// From a validated spec at speed `vx` [m/s] and wheelbase `l` \[m\].
    pub fn new(spec: &PeriodicSpec, vx: f64, l: f64) -> Self {
        let omega = 2.0 * PI * spec.frequency_at(vx);
        let psi0 = spec.road_phase_deg.to_radians();
        Self {
            amplitude: spec.amplitude_m,
            omega,
            phase_left: psi0 - spec.phase_deg.to_radians(),
            phase_right: psi0,
            rear_offset: match spec.rear {
                PeriodicRear::InPhase => None,
                PeriodicRear::WheelbaseDelay => Some(-omega * l / vx),
            },
        }
    }

    /// `[zg1, zg2, zg3, zg4]` \[m\] at `t` \[s\].
    #[inline]
    pub fn heights(&self, t: f64) -> [f64; 4] {
        let wt = self.omega * t;
        let z1 = self.amplitude * (wt + self.phase_left).sin();
        let z3 = self.amplitude * (wt + self.phase_right).sin();
        match self.rear_offset {
            None => [z1, z1, z3, z3],
            Some(d) => {
                let z2 = self.amplitude * (wt + d + self.phase_left).sin();
                let z4 = self.amplitude * (wt + d + self.phase_right).sin();
                [z1, z2, z3, z4]
            }
        }
    }
}
