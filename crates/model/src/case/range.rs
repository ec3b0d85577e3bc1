//! The documented range of every physical parameter of a [`Case`]: what the model was
//! built for (road vehicles from a small car to a loaded heavy truck, on a road, with a
//! driver's steering), as opposed to what merely keeps the arithmetic finite.
//!
//! [`Case::resolve_on`](crate::Case::resolve_on) refuses a value outside its range
//! unless the case says `allow_out_of_range = true`; the finite / positive checks of
//! [`Vehicle::validate`](crate::Vehicle::validate) and the step bounds of
//! [`Integration::validate`](crate::Integration::validate) hold either way. The limits
//! are wide on purpose: ten to twenty times either side of the paper's sedan for masses
//! and stiffnesses, the span of road vehicles for lengths. docs/model.md section 10
//! lists them with their reasons (a unit test keeps the two in step).

use super::Case;
use crate::ModelError;

/// One parameter's documented range, inclusive.
#[derive(Debug, Clone, Copy)]
pub struct ParamRange {
    /// Dotted key as users write it.
    pub key: &'static str,
    /// Smallest value in range.
    pub lo: f64,
    /// Largest value in range.
    pub hi: f64,
    /// Unit, for messages and docs.
    pub unit: &'static str,
    /// Why the range ends there.
    pub why: &'static str,
    /// The value(s) of this key in a case (four for a per-corner key, none when unset).
    pub values: fn(&Case) -> Vec<f64>,
}

const VEHICLES: &str = "road vehicles from a small car to a loaded heavy truck";

/// Every range, in the order they are checked.
pub const RANGES: &[ParamRange] = &[
    ParamRange {
        key: "speed_kmh",
        lo: 1.0,
        hi: 250.0,
        unit: "km/h",
        why: "road speeds; above, the tyre's Magic Formula fit (Table 2) and the constant-speed assumption lose their meaning",
        values: |c| vec![c.speed_kmh],
    },
    ParamRange {
        key: "tyre_grip_scale",
        lo: 0.2,
        hi: 3.0,
        unit: "-",
        why: "from ice to racing slicks relative to the fitted tyre",
        values: |c| vec![c.tyre_grip_scale],
    },
    ParamRange {
        key: "vehicle.a_m",
        lo: 0.3,
        hi: 5.0,
        unit: "m",
        why: VEHICLES,
        values: |c| vec![c.vehicle.a_m],
    },
    ParamRange {
        key: "vehicle.b_m",
        lo: 0.3,
        hi: 5.0,
        unit: "m",
        why: VEHICLES,
        values: |c| vec![c.vehicle.b_m],
    },
    ParamRange {
        key: "vehicle.track_front_m",
        lo: 0.8,
        hi: 3.0,
        unit: "m",
        why: VEHICLES,
        values: |c| vec![c.vehicle.track_front_m],
    },
    ParamRange {
        key: "vehicle.track_rear_m",
        lo: 0.8,
        hi: 3.0,
        unit: "m",
        why: VEHICLES,
        values: |c| vec![c.vehicle.track_rear_m],
    },
    ParamRange {
        key: "vehicle.cg_height_m",
        lo: 0.2,
        hi: 2.5,
        unit: "m",
        why: VEHICLES,
        values: |c| vec![c.vehicle.cg_height_m],
    },
    ParamRange {
        key: "vehicle.roll_arm_m",
        lo: -0.5,
        hi: 2.0,
        unit: "m",
        why: "a roll axis between half a metre above the CG and the ground of the tallest vehicle",
        values: |c| vec![c.vehicle.roll_arm_m],
    },
    ParamRange {
        key: "vehicle.sprung_mass_kg",
        lo: 100.0,
        hi: 30_000.0,
        unit: "kg",
        why: VEHICLES,
        values: |c| vec![c.vehicle.sprung_mass_kg],
    },
    ParamRange {
        key: "vehicle.total_mass_kg",
        lo: 150.0,
        hi: 35_000.0,
        unit: "kg",
        why: VEHICLES,
        values: |c| vec![c.vehicle.total_mass_kg],
    },
    ParamRange {
        key: "vehicle.unsprung_mass_kg",
        lo: 5.0,
        hi: 2_000.0,
        unit: "kg",
        why: "a wheel, hub and brake of a road vehicle",
        values: |c| c.vehicle.unsprung_mass_kg.0.to_vec(),
    },
    ParamRange {
        key: "vehicle.yaw_inertia_kgm2",
        lo: 50.0,
        hi: 500_000.0,
        unit: "kg m^2",
        why: VEHICLES,
        values: |c| vec![c.vehicle.yaw_inertia_kgm2],
    },
    ParamRange {
        key: "vehicle.pitch_inertia_kgm2",
        lo: 50.0,
        hi: 500_000.0,
        unit: "kg m^2",
        why: VEHICLES,
        values: |c| vec![c.vehicle.pitch_inertia_kgm2],
    },
    ParamRange {
        key: "vehicle.roll_inertia_kgm2",
        lo: 20.0,
        hi: 100_000.0,
        unit: "kg m^2",
        why: VEHICLES,
        values: |c| vec![c.vehicle.roll_inertia_kgm2],
    },
    ParamRange {
        key: "vehicle.suspension_stiffness_n_per_m",
        lo: 1_000.0,
        hi: 2_000_000.0,
        unit: "N/m",
        why: "a body mode between about 0.3 and 10 Hz",
        values: |c| c.vehicle.suspension_stiffness_n_per_m.0.to_vec(),
    },
    ParamRange {
        key: "vehicle.suspension_damping_ns_per_m",
        lo: 0.0,
        hi: 100_000.0,
        unit: "N s/m",
        why: "up to several times critical damping of the heaviest body mode",
        values: |c| c.vehicle.suspension_damping_ns_per_m.0.to_vec(),
    },
    ParamRange {
        key: "vehicle.tyre_vertical_stiffness_n_per_m",
        lo: 20_000.0,
        hi: 5_000_000.0,
        unit: "N/m",
        why: "pneumatic road tyres; stiffer ones put wheel hop beyond the fixed-step schemes' stability",
        values: |c| c.vehicle.tyre_vertical_stiffness_n_per_m.0.to_vec(),
    },
    ParamRange {
        key: "vehicle.gravity_mps2",
        lo: 9.0,
        hi: 10.5,
        unit: "m/s^2",
        why: "the Earth's surface (the paper uses 10)",
        values: |c| vec![c.vehicle.gravity_mps2],
    },
    ParamRange {
        key: "manoeuvre.steering_ratio",
        lo: 5.0,
        hi: 40.0,
        unit: "-",
        why: "road-vehicle steering gears",
        values: |c| vec![c.manoeuvre.steering_ratio],
    },
    ParamRange {
        key: "manoeuvre.amplitude_deg",
        lo: 0.0,
        hi: 1_080.0,
        unit: "deg",
        why: "three turns of the handwheel; more is beyond a steering rack's travel and the small-angle slip equations",
        values: |c| c.manoeuvre.amplitude_deg.into_iter().collect(),
    },
    ParamRange {
        key: "manoeuvre.rate_dps",
        lo: 1.0,
        hi: 2_000.0,
        unit: "deg/s",
        why: "what a driver or a steering robot does at the handwheel",
        values: |c| c.manoeuvre.rate_dps.into_iter().collect(),
    },
    ParamRange {
        key: "manoeuvre.sis.rate_dps",
        lo: 1.0,
        hi: 100.0,
        unit: "deg/s",
        why: "a slowly increasing steer (NHTSA: 13.5); faster is no longer quasi-steady",
        values: |c| vec![c.manoeuvre.sis.rate_dps],
    },
    ParamRange {
        key: "manoeuvre.sis.ay_g",
        lo: 0.05,
        hi: 1.0,
        unit: "g",
        why: "within the linear range of the SIS test (NHTSA: 0.3 g)",
        values: |c| vec![c.manoeuvre.sis.ay_g],
    },
    ParamRange {
        key: "manoeuvre.sis.speed_kmh",
        lo: 10.0,
        hi: 250.0,
        unit: "km/h",
        why: "road speeds (NHTSA: 80.5 km/h)",
        values: |c| vec![c.manoeuvre.sis.speed_kmh],
    },
    ParamRange {
        key: "manoeuvre.sis.multiplier",
        lo: 0.5,
        hi: 20.0,
        unit: "-",
        why: "NHTSA multipliers are 5.0 to 8.0",
        values: |c| c.manoeuvre.sis.multiplier.into_iter().collect(),
    },
];

/// The range of `key`, if it has one.
pub fn range(key: &str) -> Option<&'static ParamRange> {
    RANGES.iter().find(|r| r.key == key)
}

/// Refuses the first value of `case` outside its documented range, naming the key,
/// the value, the range and how to go outside it on purpose.
pub fn check(case: &Case) -> Result<(), ModelError> {
    for r in RANGES {
        for v in (r.values)(case) {
            if !(r.lo..=r.hi).contains(&v) {
                return Err(ModelError::Invalid {
                    key: r.key.into(),
                    value: crate::error::number(v),
                    reason: format!(
                        "outside the model's range [{}, {}] {} ({}); set allow_out_of_range = true to run it anyway",
                        r.lo, r.hi, r.unit, r.why
                    ),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_case_and_every_range_bound_are_in_range() {
        let case = Case::default();
        check(&case).unwrap();
        for r in RANGES {
            assert!(r.lo < r.hi, "{}", r.key);
            // Every key names a real value of the default case or an optional one.
            assert!((r.values)(&case).iter().all(|v| v.is_finite()), "{}", r.key);
        }
    }

    #[test]
    fn a_value_outside_is_refused_with_key_range_and_the_way_out() {
        let mut case = Case::default();
        case.vehicle.cg_height_m = 1e308;
        let e = check(&case).unwrap_err().to_string();
        assert!(
            e.contains("vehicle.cg_height_m = 1e308")
                && e.contains("[0.2, 2.5] m")
                && e.contains("allow_out_of_range"),
            "{e}"
        );
        let mut case = Case::default();
        case.vehicle.suspension_stiffness_n_per_m.0[3] = 10.0;
        let e = check(&case).unwrap_err().to_string();
        assert!(
            e.contains("vehicle.suspension_stiffness_n_per_m = 10"),
            "{e}"
        );
        case.vehicle.suspension_stiffness_n_per_m.0[3] = 20_000.0;
        case.speed_kmh = 1e6;
        assert!(check(&case).unwrap_err().to_string().contains("speed_kmh"));
    }

    #[test]
    fn docs_list_every_range() {
        let doc = include_str!("../../../../docs/model.md");
        for r in RANGES {
            let row = format!("| `{}` | {:?} | {:?} | {} |", r.key, r.lo, r.hi, r.unit);
            assert!(doc.contains(&row), "docs/model.md section 10 lacks {row}");
        }
    }

    #[test]
    fn keys_are_unique_and_names_of_the_case() {
        let tree = toml::Value::try_from(Case::default()).unwrap();
        for (i, r) in RANGES.iter().enumerate() {
            assert!(RANGES[..i].iter().all(|q| q.key != r.key), "{}", r.key);
            let optional = [
                "manoeuvre.amplitude_deg",
                "manoeuvre.rate_dps",
                "manoeuvre.sis.multiplier",
            ];
            let found = r
                .key
                .split('.')
                .try_fold(&tree, |node, part| node.get(part))
                .is_some();
            assert!(
                found || optional.contains(&r.key),
                "{} is not a key of a case",
                r.key
            );
        }
    }
}
