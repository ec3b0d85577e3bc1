//! Vehicle parameters (the paper's appendix) and the per-corner convention.
//!
//! Corner index i (docs/model.md section 0): 0 = tyre 1 left front, 1 = tyre 2 left rear,
//! 2 = tyre 3 right front, 3 = tyre 4 right rear. Arrays `[f64; 4]` always use this
//! order. Axes: x forward, y left, z up; roll `phi > 0` lifts the left side.

use serde::{Deserialize, Serialize};

use crate::ModelError;

/// Corner indices, in the paper's tyre numbering minus one.
pub const LF: usize = 0;
/// Left rear (tyre 2).
pub const LR: usize = 1;
/// Right front (tyre 3).
pub const RF: usize = 2;
/// Right rear (tyre 4).
pub const RR: usize = 3;

/// True for the front corners (tyres 1 and 3).
#[inline]
pub const fn is_front(corner: usize) -> bool {
    corner.is_multiple_of(2)
}

/// A per-corner quantity. In TOML it is either one number (all four corners) or an
/// array of four in tyre order 1..4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerCorner(pub [f64; 4]);

impl PerCorner {
    /// The same value at all four corners.
    pub const fn all(v: f64) -> Self {
        Self([v; 4])
    }
}

impl Serialize for PerCorner {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let [a, b, c, d] = self.0;
        if a == b && b == c && c == d {
            s.serialize_f64(a)
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for PerCorner {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            One(f64),
            Four([f64; 4]),
        }
        match Repr::deserialize(d).map_err(|_| {
            serde::de::Error::custom("expected a number or an array of four numbers (tyres 1..4)")
        })? {
            Repr::One(v) => Ok(Self::all(v)),
            Repr::Four(a) => Ok(Self(a)),
        }
    }
}

/// Parameters of the 7-DOF ride/roll + 2-DOF steering model. SI units throughout.
/// `Default` is the paper's compact front-wheel-drive sedan (appendix, NHTSA data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// CG to front axle, `a` \[m\]. Default 1.178.
    pub a_m: f64,
    /// CG to rear axle, `b` \[m\]. Default 1.464.
    pub b_m: f64,
    /// Front track width, the paper's `m` \[m\] (a length, not a mass). Default 1.458.
    pub track_front_m: f64,
    /// Rear track width, the paper's `n` \[m\]. Default 1.455.
    pub track_rear_m: f64,
    /// Sprung-mass CG height above ground, `h` \[m\]. Default 0.506.
    pub cg_height_m: f64,
    /// CG to roll axis distance, `d` \[m\]. Default 0.256.
    pub roll_arm_m: f64,
    /// Sprung mass `ms` \[kg\]. Default 1403.3.
    pub sprung_mass_kg: f64,
    /// Total vehicle mass `mv` \[kg\], used by the lateral equations and static loads.
    /// Default 1559.2.
    pub total_mass_kg: f64,
    /// Unsprung mass per corner `mu_i` \[kg\]. Not printed in the paper; the default
    /// (mv - ms)/4 = 38.975 is what mv and ms imply.
    pub unsprung_mass_kg: PerCorner,
    /// Yaw inertia `Iz`, total mass [kg m^2]. Default 2340.
    pub yaw_inertia_kgm2: f64,
    /// Pitch inertia `Iy`, sprung mass [kg m^2]. Default 2131.
    pub pitch_inertia_kgm2: f64,
    /// Roll inertia `Ix`, sprung mass [kg m^2]. Default 522.
    pub roll_inertia_kgm2: f64,
    /// Suspension stiffness `ks_i` [N/m]. Default 20 000 each corner.
    pub suspension_stiffness_n_per_m: PerCorner,
    /// Suspension damping `cs_i` [N s/m]. Default 1 500 each corner.
    pub suspension_damping_ns_per_m: PerCorner,
    /// Tyre vertical stiffness `kt_i` [N/m]. Default 200 000 each corner.
    pub tyre_vertical_stiffness_n_per_m: PerCorner,
    /// Gravity `g` [m/s^2]. The paper uses 10; kept.
    pub gravity_mps2: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        let (ms, mv) = (1403.3, 1559.2);
        Self {
            a_m: 1.178,
            b_m: 1.464,
            track_front_m: 1.458,
            track_rear_m: 1.455,
            cg_height_m: 0.506,
            roll_arm_m: 0.256,
            sprung_mass_kg: ms,
            total_mass_kg: mv,
            unsprung_mass_kg: PerCorner::all((mv - ms) / 4.0),
            yaw_inertia_kgm2: 2340.0,
            pitch_inertia_kgm2: 2131.0,
            roll_inertia_kgm2: 522.0,
            suspension_stiffness_n_per_m: PerCorner::all(20_000.0),
            suspension_damping_ns_per_m: PerCorner::all(1_500.0),
            tyre_vertical_stiffness_n_per_m: PerCorner::all(200_000.0),
            gravity_mps2: 10.0,
        }
    }
}

impl Vehicle {
    /// Wheelbase `a + b` \[m\].
    pub fn wheelbase_m(&self) -> f64 {
        self.a_m + self.b_m
    }

    /// Static tyre loads `Fzs_i` \[N\] (13): `b mv g / (2(a+b))` front, `a mv g / (2(a+b))` rear.
    pub fn static_loads_n(&self) -> [f64; 4] {
        let l = self.wheelbase_m();
        let w = self.total_mass_kg * self.gravity_mps2;
        let front = self.b_m * w / (2.0 * l);
        let rear = self.a_m * w / (2.0 * l);
        [front, rear, front, rear]
    }

    /// Row i of the geometry matrix H (14): `zs_i = H_i . [z, theta, phi]`.
    pub fn corner_geometry(&self, corner: usize) -> [f64; 3] {
        let (x, half_track) = if is_front(corner) {
            (-self.a_m, 0.5 * self.track_front_m)
        } else {
            (self.b_m, 0.5 * self.track_rear_m)
        };
        let side = if corner < 2 { 1.0 } else { -1.0 };
        [1.0, x, side * half_track]
    }

    /// Suspension roll stiffness `sum ks_i (t_i/2)^2` [N m/rad].
    pub fn roll_stiffness_nm_per_rad(&self) -> f64 {
        (0..4)
            .map(|i| {
                let y = self.corner_geometry(i)[2];
                self.suspension_stiffness_n_per_m.0[i] * y * y
            })
            .sum()
    }

    /// Static rollover threshold term `g (m + n) / 4` [m/s^2] of RCF1 (17).
    pub fn rcf1_reference(&self) -> f64 {
        self.gravity_mps2 * (self.track_front_m + self.track_rear_m) / 4.0
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<(), ModelError> {
        let scalars = [
            ("a_m", self.a_m),
            ("b_m", self.b_m),
            ("track_front_m", self.track_front_m),
            ("track_rear_m", self.track_rear_m),
            ("cg_height_m", self.cg_height_m),
            ("sprung_mass_kg", self.sprung_mass_kg),
            ("total_mass_kg", self.total_mass_kg),
            ("yaw_inertia_kgm2", self.yaw_inertia_kgm2),
            ("pitch_inertia_kgm2", self.pitch_inertia_kgm2),
            ("roll_inertia_kgm2", self.roll_inertia_kgm2),
            ("gravity_mps2", self.gravity_mps2),
        ];
        for (key, value) in scalars {
            positive(key, value)?;
        }
        if !self.roll_arm_m.is_finite() {
            return Err(ModelError::invalid(
                "vehicle.roll_arm_m",
                self.roll_arm_m,
                "must be finite",
            ));
        }
        let corners = [
            ("unsprung_mass_kg", self.unsprung_mass_kg),
            (
                "suspension_stiffness_n_per_m",
                self.suspension_stiffness_n_per_m,
            ),
            (
                "tyre_vertical_stiffness_n_per_m",
                self.tyre_vertical_stiffness_n_per_m,
            ),
        ];
        for (key, values) in corners {
            for v in values.0 {
                positive(key, v)?;
            }
        }
        for v in self.suspension_damping_ns_per_m.0 {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::invalid(
                    "vehicle.suspension_damping_ns_per_m",
                    v,
                    "must be finite and >= 0",
                ));
            }
        }
        if self.sprung_mass_kg >= self.total_mass_kg {
            return Err(ModelError::invalid(
                "vehicle.sprung_mass_kg",
                self.sprung_mass_kg,
                "must be below total_mass_kg",
            ));
        }
        Ok(())
    }
}

fn positive(key: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::invalid(
            &format!("vehicle.{key}"),
            value,
            "must be finite and > 0",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_loads_sum_to_weight() {
        let v = Vehicle::default();
        let sum: f64 = v.static_loads_n().iter().sum();
        assert!((sum - v.total_mass_kg * v.gravity_mps2).abs() < 1e-9);
        // docs/model.md: static front wheel load 4.320 kN.
        assert!((v.static_loads_n()[LF] - 4320.0).abs() < 1.0);
    }

    #[test]
    fn per_corner_reads_scalar_or_array() {
        #[derive(Deserialize)]
        struct W {
            k: PerCorner,
        }
        let one: W = toml::from_str("k = 3.0").unwrap();
        assert_eq!(one.k, PerCorner::all(3.0));
        let four: W = toml::from_str("k = [1.0, 2.0, 3.0, 4.0]").unwrap();
        assert_eq!(four.k.0, [1.0, 2.0, 3.0, 4.0]);
        assert!(toml::from_str::<W>("k = [1.0, 2.0]").is_err());
    }

    #[test]
    fn unknown_vehicle_key_is_rejected() {
        let err = toml::from_str::<Vehicle>("a_m = 1.2\nwheel_base = 3.0").unwrap_err();
        assert!(err.to_string().contains("wheel_base"), "{err}");
    }

    #[test]
    fn validation_names_the_key() {
        let v = Vehicle {
            cg_height_m: -0.5,
            ..Vehicle::default()
        };
        let e = v.validate().unwrap_err().to_string();
        assert!(
            e.contains("vehicle.cg_height_m") && e.contains("-0.5"),
            "{e}"
        );
    }
}
