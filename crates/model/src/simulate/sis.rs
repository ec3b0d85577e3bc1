//! The slowly increasing steer test (NHTSA): the road-wheel angle of a given lateral
//! acceleration, which sets a manoeuvre's handwheel amplitude.

use crate::ModelError;
use crate::dynamics::{Model, State};
use crate::manoeuvre::ManoeuvreKind;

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
    let steps = (45f64.to_radians() / rate / dt_s).ceil();
    // NaN (a zero or non-finite rate) is refused too.
    if steps.is_nan() || steps > super::integration::MAX_STEPS as f64 {
        return Err(ModelError::Invalid {
            key: "manoeuvre.sis.rate_dps".into(),
            value: format!("{rate_dps} (deg/s at the road wheel)"),
            reason: format!(
                "the ramp (road-wheel rate = manoeuvre.sis.rate_dps / manoeuvre.steering_ratio) would need {steps:.0} steps of {dt_s} s to reach 45 deg, more than {}; raise the rate or lower the ratio",
                super::integration::MAX_STEPS
            ),
        });
    }
    let steps = steps as usize;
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
