//! A run's time history as a [`Table`]: one row per step, SI units in the column names.

use rollsweep_model::{Recorder, Sample};
use rollsweep_road::Road;

use crate::table::Table;

/// Column-wise recorder of every sample of a run.
#[derive(Debug, Default, Clone)]
pub struct TraceRecorder {
    rows: Vec<Sample>,
}

impl Recorder for TraceRecorder {
    fn record(&mut self, sample: &Sample) {
        self.rows.push(*sample);
    }
}

impl TraceRecorder {
    /// The recorded samples.
    pub fn samples(&self) -> &[Sample] {
        &self.rows
    }

    /// The trace table (columns listed in the README).
    pub fn table(&self) -> Table {
        let mut t = Table::default();
        let col = |f: &dyn Fn(&Sample) -> f64| self.rows.iter().map(f).collect::<Vec<f64>>();
        t.push_f64("t_s", col(&|s| s.t));
        t.push_f64("handwheel_rad", col(&|s| s.handwheel));
        t.push_f64("delta_rad", col(&|s| s.delta));
        t.push_f64("vy_mps", col(&|s| s.state.vy));
        t.push_f64("r_radps", col(&|s| s.state.r));
        t.push_f64("ay_mps2", col(&|s| s.out.ay));
        t.push_f64("z_m", col(&|s| s.state.z));
        t.push_f64("theta_rad", col(&|s| s.state.theta));
        t.push_f64("phi_rad", col(&|s| s.state.phi));
        t.push_f64("phi_rate_radps", col(&|s| s.state.phi_dot));
        t.push_f64("phi_accel_radps2", col(&|s| s.out.phi_ddot));
        for i in 0..4 {
            t.push_f64(format!("zu{}_m", i + 1), col(&|s| s.state.zu[i]));
        }
        for i in 0..4 {
            t.push_f64(format!("zg{}_m", i + 1), col(&|s| s.zg[i]));
        }
        for i in 0..4 {
            t.push_f64(format!("fz{}_n", i + 1), col(&|s| s.out.fz[i]));
        }
        for i in 0..4 {
            t.push_f64(format!("fy{}_n", i + 1), col(&|s| s.out.fy[i]));
        }
        t.push_f64("alpha_front_rad", col(&|s| s.out.alpha_front));
        t.push_f64("alpha_rear_rad", col(&|s| s.out.alpha_rear));
        t.push_f64("rcf1_mps2", col(&|s| s.rcf.rcf1));
        t.push_f64("rcf1n", col(&|s| s.rcf.rcf1n));
        t.push_f64("rcf2", col(&|s| s.rcf.rcf2));
        t.push_f64("rcf3", col(&|s| s.rcf.rcf3));
        t.push_f64("heading_rad", col(&|s| s.state.psi));
        t.push_f64("x_m", col(&|s| s.state.x));
        t.push_f64("y_m", col(&|s| s.state.y));
        t
    }
}

/// A road profile as a table: t_s, distance of the front axle, zg1..zg4 \[m\], sampled
/// at `dt_s` over `duration_s`.
pub fn road_table(road: &Road, dt_s: f64, duration_s: f64) -> Table {
    let n = (duration_s / dt_s).round() as usize;
    let times: Vec<f64> = (0..=n).map(|k| k as f64 * dt_s).collect();
    let heights: Vec<[f64; 4]> = times.iter().map(|&t| road.heights(t)).collect();
    let mut t = Table::default();
    t.push_f64("t_s", times.clone());
    t.push_f64(
        "distance_m",
        times.iter().map(|&x| x * road.speed_mps()).collect(),
    );
    for i in 0..4 {
        t.push_f64(
            format!("zg{}_m", i + 1),
            heights.iter().map(|h| h[i]).collect(),
        );
    }
    t
}
