//! A generated road realisation and its O(1) evaluation.

use serde::{Deserialize, Serialize};

use crate::error::{RoadError, non_negative, positive};
use crate::iso8608::{PairTrack, generate_tracks, stream_lengths};
use crate::noise::Noise;
use crate::periodic::PeriodicRoad;
use crate::spec::{IsoSpec, RearDelay, RoadSpec};

/// Largest number of samples of a road grid (per track) or of a [`Road::sample`] call.
pub const MAX_SAMPLES: u64 = 1 << 26;

/// The index of distance 0 (`k0 = ceil(L / dx)`) and the number of samples of an ISO
/// road's grid from `-L` to `vx duration + dx` (at most [`MAX_SAMPLES`]).
fn iso_grid(iso: &IsoSpec, vx: f64, l: f64, duration: f64) -> Result<(f64, usize), RoadError> {
    let dx = iso.grid_dx_m;
    let k0 = (l / dx).ceil();
    let ahead = (vx * duration / dx).ceil() + 1.0;
    let n = k0 + ahead + 1.0;
    if n > MAX_SAMPLES as f64 {
        return Err(RoadError::GridTooLarge {
            field: "road.grid_dx_m",
            samples: n as u64,
            limit: MAX_SAMPLES,
        });
    }
    Ok((k0, n as usize))
}

/// One sample of the four tracks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoadSample {
    /// Time \[s\].
    pub t_s: f64,
    /// `[zg1, zg2, zg3, zg4]` \[m\] (left front, left rear, right front, right rear).
    pub heights_m: [f64; 4],
}

/// The four tracks of an ISO road on its own grid, as seen by the vehicle: sample `k` is
/// at front-axle position `k dx` \[m\], time `k dx / vx` \[s\], `k = 0..=floor(vx T / dx)`.
/// Front tracks are the grid values; rear tracks are read exactly as
/// [`Road::heights`] reads them (interpolated for the exact delay line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoadGrid {
    /// Grid step \[m\].
    pub dx_m: f64,
    /// Vehicle speed [m/s]; the time step is `dx_m / speed_mps`.
    pub speed_mps: f64,
    /// `[zg1, zg2, zg3, zg4]` \[m\], one vector per track.
    pub tracks_m: [Vec<f64>; 4],
}

/// A generated road: a pure function of (spec, speed, wheelbase, duration, seed).
///
/// Random roads are generated on their own distance grid from `-L` to
/// `vx * duration + dx` and read by linear interpolation (raw road, `envelope_m = 0`) or
/// by the exact cubic Hermite interpolation of the enveloped road (the raw grid then
/// starts `m dx` earlier and ends `m dx` later, `m dx` the envelope length), so the road
/// does not depend on the vehicle integrator's step. The grid sequence has the prefix
/// property: a longer duration extends the same road.
#[derive(Debug, Clone)]
pub struct Road {
    profile: Profile,
    speed_mps: f64,
    wheelbase_m: f64,
    duration_s: f64,
}

#[derive(Debug, Clone)]
enum Profile {
    Flat,
    Periodic(PeriodicRoad),
    Grid(GridRoad),
}

/// An ISO road on its grid: index `u = t vx/dx + k0` (fractional), grid point `i` at
/// distance `(i - k0) dx`.
#[derive(Debug, Clone)]
struct GridRoad {
    dx: f64,
    /// Grid points per second of travel, `vx / dx` [1/s].
    per_s: f64,
    /// Index of distance 0 (`ceil(L / dx)`).
    k0: f64,
    /// Front `[zg1, zg3]` per grid point.
    front: PairTrack,
    rear: Rear,
    /// Roughness scale: heights multiplied at evaluation ([`crate::IsoSpec::scale`]).
    scale: f64,
}

#[derive(Debug, Clone)]
enum Rear {
    /// Exact delay line: the front arrays at `u - shift`, `shift = L / dx`.
    Shift(f64),
    /// Pade-filtered rear `[zg2, zg4]` per grid point.
    Filtered(PairTrack),
}

/// The grid interval `i` (`0 ..= len - 2`) holding the fractional index `u` clamped to
/// `[0, len - 1]`, and the position `f = u - i` in it (`f = 1` at the last point; a NaN
/// `u` gives `i = 0`, `f = NaN`). `len >= 2`. The clamped `u` is below
/// [`MAX_SAMPLES`] `< 2^63`, so the conversion through `i64` equals the saturating
/// `as usize` and needs no unsigned fix-up.
#[inline(always)]
fn cell(len: usize, u: f64) -> (usize, f64) {
    let last = len - 1;
    let u = u.clamp(0.0, last as f64);
    let i = ((u as i64) as usize).min(last - 1);
    (i, u - i as f64)
}

/// Points `i` and `i + 1` of `v`, with one bounds check.
#[inline(always)]
fn pair<T: Copy>(v: &[T], i: usize) -> [T; 2] {
    match v.get(i..i + 2) {
        Some(&[a, b]) => [a, b],
        _ => unreachable!("cell gives i <= len - 2"),
    }
}

/// Cubic Hermite interpolation of enveloped knots `[yl, yr, dl, dr]` (slopes per index)
/// at fractional index `u`, held constant beyond the ends (a NaN index gives NaN).
/// `v` has at least two points. Exact for the enveloped road (a C^2 cubic spline with
/// these knots, see [`crate::envelope`]).
#[inline(always)]
fn hermite(v: &[[f64; 4]], u: f64) -> [f64; 2] {
    let (i, f) = cell(v.len(), u);
    let [a, b] = pair(v, i);
    // p(f) = y0 + f (d0 + f (c2 + f c3)), the Hermite cubic in power form.
    let cubic = |y0: f64, y1: f64, d0: f64, d1: f64| {
        let dy = y1 - y0;
        let c2 = 3.0 * dy - 2.0 * d0 - d1;
        let c3 = d0 + d1 - 2.0 * dy;
        y0 + f * (d0 + f * (c2 + f * c3))
    };
    [cubic(a[0], b[0], a[2], b[2]), cubic(a[1], b[1], a[3], b[3])]
}

impl PairTrack {
    #[inline(always)]
    fn at(&self, u: f64) -> [f64; 2] {
        match self {
            PairTrack::Linear(v) => lerp(v, u),
            PairTrack::Hermite(v) => hermite(v, u),
        }
    }
}

/// Linear interpolation of a pair track at fractional index `u`, held constant beyond the
/// ends (a NaN index gives NaN). `v` has at least two points.
#[inline]
fn lerp(v: &[[f64; 2]], u: f64) -> [f64; 2] {
    let (i, f) = cell(v.len(), u);
    let [a, b] = pair(v, i);
    [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
}

impl GridRoad {
    #[inline(always)]
    fn at_index(&self, u: f64) -> [f64; 4] {
        let f = self.front.at(u);
        let r = match &self.rear {
            Rear::Shift(shift) => self.front.at(u - shift),
            Rear::Filtered(rear) => rear.at(u),
        };
        let k = self.scale;
        [k * f[0], k * r[0], k * f[1], k * r[1]]
    }
}

impl Road {
    /// A flat road (all heights zero).
    pub fn flat() -> Self {
        Self {
            profile: Profile::Flat,
            speed_mps: 0.0,
            wheelbase_m: 0.0,
            duration_s: 0.0,
        }
    }

    /// Generates the road of `spec` for a vehicle at constant `speed_mps` [m/s] (> 0) with
    /// wheelbase `wheelbase_m` \[m\] (`a + b`, >= 0), covering `duration_s` \[s\] (>= 0), from
    /// `seed` (used by ISO roads only; see [`crate::rng`] for the mapping).
    pub fn generate(
        spec: &RoadSpec,
        speed_mps: f64,
        wheelbase_m: f64,
        duration_s: f64,
        seed: u64,
    ) -> Result<Road, RoadError> {
        Self::generate_from(spec, speed_mps, wheelbase_m, duration_s, Noise::Seed(seed))
    }

    /// [`Road::generate`] from `noise`: the seeded streams (the same road as
    /// `generate`), or a vector of standard normals of length [`Road::noise_dimension`]
    /// laid out as in [`crate::noise`] (a wrong length is an error). Flat and periodic
    /// roads read no noise (their dimension is 0).
    pub fn generate_from(
        spec: &RoadSpec,
        speed_mps: f64,
        wheelbase_m: f64,
        duration_s: f64,
        noise: Noise<'_>,
    ) -> Result<Road, RoadError> {
        spec.validate()?;
        let vx = positive("speed_mps", speed_mps)?;
        let l = non_negative("wheelbase_m", wheelbase_m)?;
        let duration = non_negative("duration_s", duration_s)?;
        let want = Self::noise_dimension(spec, vx, l, duration)?;
        if let Noise::Vector(u) = noise
            && u.len() != want
        {
            return Err(RoadError::NoiseLength {
                len: u.len(),
                dimension: want,
            });
        }
        let profile = match spec {
            RoadSpec::None => Profile::Flat,
            RoadSpec::Periodic(p) => Profile::Periodic(PeriodicRoad::new(p, vx, l)),
            RoadSpec::Iso(iso) => {
                let dx = iso.grid_dx_m;
                let (k0, n) = iso_grid(iso, vx, l, duration)?;
                let tracks = generate_tracks(iso, vx, l / vx, n, noise)?;
                let rear = match (iso.rear_delay, tracks.rear) {
                    (RearDelay::Pade, Some(r)) => Rear::Filtered(r),
                    _ => Rear::Shift(l / dx),
                };
                Profile::Grid(GridRoad {
                    dx,
                    per_s: vx / dx,
                    k0,
                    front: tracks.front,
                    rear,
                    scale: iso.scale,
                })
            }
        };
        Ok(Road {
            profile,
            speed_mps: vx,
            wheelbase_m: l,
            duration_s: duration,
        })
    }

    /// The number `n` of standard normals the road of (spec, speed, wheelbase, duration)
    /// is a function of: the length of its [`Noise::Vector`] (layout in [`crate::noise`]);
    /// 0 for flat and periodic roads, which are deterministic. Errors as
    /// [`Road::generate`].
    pub fn noise_dimension(
        spec: &RoadSpec,
        speed_mps: f64,
        wheelbase_m: f64,
        duration_s: f64,
    ) -> Result<usize, RoadError> {
        spec.validate()?;
        let vx = positive("speed_mps", speed_mps)?;
        let l = non_negative("wheelbase_m", wheelbase_m)?;
        let duration = non_negative("duration_s", duration_s)?;
        match spec {
            RoadSpec::None | RoadSpec::Periodic(_) => Ok(0),
            RoadSpec::Iso(iso) => {
                let (_, n) = iso_grid(iso, vx, l, duration)?;
                Ok(stream_lengths(iso, vx, l / vx, n)?.iter().sum())
            }
        }
    }

    /// The noise vector that [`Road::generate`] reads from `seed`: generating from it
    /// gives the seeded road bit for bit (crude Monte Carlo as a point of the space
    /// subset simulation moves in). Empty for flat and periodic roads.
    pub fn seed_noise(
        spec: &RoadSpec,
        speed_mps: f64,
        wheelbase_m: f64,
        duration_s: f64,
        seed: u64,
    ) -> Result<Vec<f64>, RoadError> {
        let RoadSpec::Iso(iso) = spec else {
            return Ok(Vec::new());
        };
        Self::noise_dimension(spec, speed_mps, wheelbase_m, duration_s)?;
        let (_, n) = iso_grid(iso, speed_mps, wheelbase_m, duration_s)?;
        let lens = stream_lengths(iso, speed_mps, wheelbase_m / speed_mps, n)?;
        let mut u = Vec::with_capacity(lens.iter().sum());
        for (k, len) in (0u64..).zip(lens) {
            let mut s = crate::rng::NormalStream::new(seed, k);
            let at = u.len();
            u.resize(at + len, 0.0);
            s.fill_normals(&mut u[at..]);
        }
        Ok(u)
    }

    /// The same realisation with roughness scale `scale` (heights multiplied by it instead
    /// of the spec's [`crate::IsoSpec::scale`]; no effect on flat and periodic roads):
    /// what a search over `road.scale` runs without generating the road again.
    pub fn with_scale(mut self, scale: f64) -> Self {
        if let Profile::Grid(g) = &mut self.profile {
            g.scale = scale;
        }
        self
    }

    /// `[zg1, zg2, zg3, zg4]` \[m\] at time `t_s` \[s\]: O(1), no allocation, a pure
    /// function of `t_s`. Periodic roads are evaluated analytically at any `t`; flat roads
    /// are zero. ISO roads interpolate their grid (linearly for the raw road, cubic
    /// Hermite, C^2 and exact, for an enveloped one); the grid spans the front-axle
    /// positions `-L ..= vx duration + dx`, and beyond its ends every track holds its end
    /// value (so the front tracks are constant for `t < -L/vx`, and all tracks for
    /// `t > duration + dx/vx`). A NaN time gives NaN heights.
    #[inline(always)]
    pub fn heights(&self, t_s: f64) -> [f64; 4] {
        match &self.profile {
            Profile::Flat => [0.0; 4],
            Profile::Periodic(p) => p.heights(t_s),
            Profile::Grid(g) => g.at_index(t_s * g.per_s + g.k0),
        }
    }

    /// The tracks at times `k dt_s`, `k = 0..=floor(duration_s / dt_s)`.
    pub fn sample(&self, dt_s: f64, duration_s: f64) -> Result<Vec<RoadSample>, RoadError> {
        let dt = positive("dt_s", dt_s)?;
        let duration = non_negative("duration_s", duration_s)?;
        let steps = (duration / dt * (1.0 + 1e-12)).floor();
        if steps + 1.0 > MAX_SAMPLES as f64 {
            return Err(RoadError::GridTooLarge {
                field: "dt_s",
                samples: (steps + 1.0) as u64,
                limit: MAX_SAMPLES,
            });
        }
        Ok((0..=steps as usize)
            .map(|k| {
                let t_s = k as f64 * dt;
                RoadSample {
                    t_s,
                    heights_m: self.heights(t_s),
                }
            })
            .collect())
    }

    /// The ISO road's tracks on its own grid over `[0, duration]` (see [`RoadGrid`]);
    /// `None` for flat and periodic roads (use [`Road::sample`]).
    pub fn grid(&self) -> Option<RoadGrid> {
        let Profile::Grid(g) = &self.profile else {
            return None;
        };
        let steps = (self.speed_mps * self.duration_s / g.dx * (1.0 + 1e-12)).floor() as usize;
        let mut tracks: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(steps + 1));
        for k in 0..=steps {
            let z = g.at_index(g.k0 + k as f64);
            for (t, v) in tracks.iter_mut().zip(z) {
                t.push(v);
            }
        }
        Some(RoadGrid {
            dx_m: g.dx,
            speed_mps: self.speed_mps,
            tracks_m: tracks,
        })
    }

    /// Vehicle speed [m/s] the road was generated for.
    pub fn speed_mps(&self) -> f64 {
        self.speed_mps
    }

    /// Wheelbase \[m\] the road was generated for.
    pub fn wheelbase_m(&self) -> f64 {
        self.wheelbase_m
    }

    /// Duration \[s\] the road covers.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Front-to-rear delay `td = L / vx` \[s\] (0 for a flat road).
    pub fn delay_s(&self) -> f64 {
        if self.speed_mps > 0.0 {
            self.wheelbase_m / self.speed_mps
        } else {
            0.0
        }
    }

    /// The ISO road's grid step \[m\]; `None` for flat and periodic roads.
    pub fn grid_dx_m(&self) -> Option<f64> {
        match &self.profile {
            Profile::Grid(g) => Some(g.dx),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lerp_clamps_and_interpolates() {
        let v = [[0.0, 10.0], [1.0, 20.0], [3.0, 40.0]];
        assert_eq!(lerp(&v, -5.0), [0.0, 10.0]);
        assert_eq!(lerp(&v, 0.5), [0.5, 15.0]);
        assert_eq!(lerp(&v, 1.5), [2.0, 30.0]);
        assert_eq!(lerp(&v, 2.0), [3.0, 40.0]);
        assert_eq!(lerp(&v, 9.0), [3.0, 40.0]);
        assert!(lerp(&v, f64::NAN)[0].is_nan());
    }

    #[test]
    fn scale_multiplies_every_height_of_the_same_realisation() {
        // Linear tracks (eq. 27): the scaled road is exactly k times the unit road, and a
        // road rescaled after generation is the road generated with that scale.
        let unit = crate::IsoSpec::default();
        let half = crate::IsoSpec {
            scale: 0.5,
            ..unit.clone()
        };
        let make = |s: &crate::IsoSpec| {
            Road::generate(&RoadSpec::Iso(s.clone()), 15.0, 2.6, 2.0, 7).unwrap()
        };
        let (a, b) = (make(&unit), make(&half));
        let c = make(&unit).with_scale(0.5);
        for k in 0..50 {
            let t = 0.037 * k as f64;
            let (za, zb, zc) = (a.heights(t), b.heights(t), c.heights(t));
            for w in 0..4 {
                // 0.5 is a power of two: the product is exact.
                assert_eq!(zb[w], 0.5 * za[w]);
                assert_eq!(zc[w], zb[w]);
            }
        }
        assert!(a.heights(1.0).iter().any(|z| *z != 0.0));
        let bad = crate::IsoSpec {
            scale: 0.0,
            ..unit.clone()
        };
        assert!(RoadSpec::Iso(bad).validate().is_err());
        let rough = crate::IsoSpec {
            class: crate::IsoClass::H,
            scale: 2.0,
            ..unit
        };
        assert!(RoadSpec::Iso(rough).validate().is_err(), "above class H");
    }
}
