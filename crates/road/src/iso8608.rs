//! ISO 8608 random tracks, eqs (26)-(30).
//!
//! # Noise-intensity convention
//!
//! `Gd(n)` is the **one-sided** displacement PSD in spatial frequency `n` [cycles/m]
//! (`var z = integral_0^inf Gd(n) dn`), in m^3. The generated track is the
//! Ornstein-Uhlenbeck process whose one-sided PSD is
//!
//! `Gd(n) = Gd(n0) n0^2 / (n^2 + n00^2)`, n0 = 0.1 cycles/m,
//!
//! i.e. the ISO line `Gd(n0) (n / n0)^-2` for `n >> n00`, flattened below the cut-off
//! `n00`. Its stationary variance is `sigma^2 = integral_0^inf Gd dn = pi Gd(n0) n0^2 / (2 n00)`
//! and its autocovariance `sigma^2 exp(-alpha |ds|)` with `alpha = 2 pi n00` [1/m]. In time
//! at speed vx (`f = vx n`, `f0 = vx n00`) this is
//! `dz/dt = -2 pi f0 z + 2 pi n0 sqrt(Gd(n0) vx) w(t)` with `w` a white noise of unit
//! **one-sided** PSD (`E[w(t) w(t')] = delta(t - t') / 2`); with a unit-intensity Wiener
//! increment (`E[w w'] = delta`) the gain is `pi n0 sqrt(2 Gd(n0) vx)`. The paper prints the
//! gain without the factor n0, which would make the PSD `1 / n0^2 = 100` times too large;
//! docs/model.md (section 6.3) restores it, and so do we.
//!
//! # Exact discretisation
//!
//! On the distance grid `s_k = s_start + k dx` the track is the AR(1) sequence
//! `z_{k+1} = rho z_k + sigma sqrt(1 - rho^2) N_k`, `rho = exp(-alpha dx)`, with
//! `z_0 = sigma N_0`: the OU process sampled exactly, so the distribution of the samples
//! does not depend on `dx` (only their spacing does).
//!
//! # Tracks
//!
//! Left front: the AR(1) track above (stream 0). Right front: `G31 zg1` (paper mode) or
//! `G31 zg1 + H zg1'` (PSD-preserving, `zg1'` from stream 1), see [`crate::coherence`].
//! Rear: the exact delay line or the Pade filter, see [`crate::delay`].
//!
//! # Tyre enveloping
//!
//! With `envelope_m > 0` every track is then smoothed along distance by the triangular
//! window of [`crate::envelope`] (after the coherence filter, before the rear delay);
//! the raw grid is generated longer by the window's half-length at each end.

use crate::envelope::smooth_pairs;
use crate::error::RoadError;
use crate::filter::Biquad;
use crate::noise::{Noise, Normals, SliceNormals};
use crate::rng::{
    NormalStream, STREAM_INCOHERENT, STREAM_INIT_INCOHERENT, STREAM_INIT_LEFT, STREAM_LEFT,
};
use crate::spec::{CoherenceMode, IsoSpec, RearDelay};
use crate::stationary::{Chain, Input, Node};

// The class table and PSD lines live below this module (spec needs them too); their
// public path stays rollsweep_road::iso8608::*.
pub use crate::iso_class::{GD_MAX_M3, IsoClass, N0_CPM, iso_line, shaped_psd, track_sigma};

/// A `[left, right]` pair of tracks on the road grid.
#[derive(Debug, Clone)]
pub(crate) enum PairTrack {
    /// Raw samples `[zl, zr]`, read by linear interpolation.
    Linear(Vec<[f64; 2]>),
    /// Enveloped knots `[yl, yr, dx yl', dx yr']`, read by cubic Hermite interpolation
    /// (exact, see [`crate::envelope`]).
    Hermite(Vec<[f64; 4]>),
}

impl PairTrack {
    /// The raw pairs `[left, right]` of `m` steps' envelope: unchanged for `m = 0`, else
    /// smoothed, `m` samples shorter at each end.
    fn new(pairs: Vec<[f64; 2]>, m: usize) -> Self {
        if m == 0 {
            return PairTrack::Linear(pairs);
        }
        PairTrack::Hermite(smooth_pairs(&pairs, m))
    }
}

/// The four grid tracks of a generated ISO road: front `[left, right]` per grid point,
/// and the rear tracks when they are filtered (Pade); `None` for the exact delay line.
#[derive(Debug, Clone)]
pub(crate) struct IsoTracks {
    pub front: PairTrack,
    pub rear: Option<PairTrack>,
}

/// The filter chains of a spec's tracks at speed `vx` [m/s] for `n` raw samples: what
/// the generator runs, and so how many deviates it reads per stream.
struct Chains {
    /// Raw grid samples per track (envelope margins included).
    n: usize,
    /// Envelope half-length in grid steps.
    m: usize,
    /// Fed by the left track: `[G31, Pade(left), Pade(G31 left)]` (Pade with that mode).
    a: Chain,
    /// PSD-preserving mode: fed by the independent track, `[H, Pade(H zg1')]`.
    b: Option<Chain>,
}

impl Chains {
    /// The chains of `spec` for `n` enveloped samples at speed `vx`, Pade delay `td` \[s\].
    fn new(spec: &IsoSpec, vx: f64, td: f64, n: usize) -> Result<Self, RoadError> {
        let m = spec.envelope_steps();
        let n = n + 2 * m;
        let dx = spec.grid_dx_m;
        let dt = dx / vx;
        let n00 = spec.cutoff.spatial_cpm(vx);
        let sigma = track_sigma(spec.gd_n0(), n00);
        let rho = (-2.0 * std::f64::consts::PI * n00 * dx).exp();
        // sqrt(1 - rho^2) without cancellation: 1 - rho^2 = -expm1(-2 alpha dx).
        let q = sigma * (-(-4.0 * std::f64::consts::PI * n00 * dx).exp_m1()).sqrt();

        let g31 = spec.coherence.tf("road.coherence")?.bilinear(dt);
        let pade: Option<Biquad> = match spec.rear_delay {
            RearDelay::Exact => None,
            RearDelay::Pade => Some(crate::delay::pade_tf(td).bilinear(dt)),
        };
        let node = |input, filter| Node { input, filter };
        let chain = |nodes| Chain {
            rho,
            q,
            sigma,
            nodes,
        };
        let mut nodes_a = vec![node(Input::Source, g31)];
        if let Some(p) = pade {
            nodes_a.push(node(Input::Source, p));
            nodes_a.push(node(Input::Node(0), p));
        }
        let b = if spec.mode == CoherenceMode::PsdPreserving {
            let h = spec
                .coherence
                .complementary_tf("road.coherence")?
                .bilinear(dt);
            let mut nodes_b = vec![node(Input::Source, h)];
            if let Some(p) = pade {
                nodes_b.push(node(Input::Node(0), p));
            }
            Some(chain(nodes_b))
        } else {
            None
        };
        Ok(Self {
            n,
            m,
            a: chain(nodes_a),
            b,
        })
    }

    /// Deviates read from streams 0..=3 (the layout of [`crate::noise`]).
    fn stream_lengths(&self) -> [usize; 4] {
        let b = self.b.as_ref();
        [
            self.n,
            b.map_or(0, |_| self.n),
            self.a.state_dimension(),
            b.map_or(0, Chain::state_dimension),
        ]
    }

    /// Runs the chains on the deviates of streams `s[0..4]` (stream `k` is `s[k]`).
    fn tracks<S: Normals>(&self, s: [S; 4]) -> IsoTracks {
        let [mut s0, mut s1, mut s2, mut s3] = s;
        let (mut front, rest_a) = run_chain(&self.a, self.n, &mut s0, &mut s2);
        // Pade rear [Pade zg1, Pade G zg1] from nodes 1 and 2 of chain A.
        let mut rear: Option<Vec<[f64; 2]>> = (rest_a.len() == 2).then(|| {
            rest_a[0]
                .iter()
                .zip(&rest_a[1])
                .map(|(&l, &r)| [l, r])
                .collect()
        });
        // Chain B is added to the right tracks (front: G zg1 + H zg1', rear:
        // Pade G zg1 + Pade H zg1').
        if let Some(chain_b) = &self.b {
            let (b, rest_b) = run_chain(chain_b, self.n, &mut s1, &mut s3);
            add_right(&mut front, b.iter().map(|p| p[1]));
            if let Some(rear) = &mut rear {
                add_right(rear, rest_b[0].iter().copied());
            }
        }
        let front = PairTrack::new(front, self.m);
        let rear = rear.map(|r| PairTrack::new(r, self.m));
        IsoTracks { front, rear }
    }
}

/// Deviates per stream 0..=3 that the tracks of `n` samples read (the layout of
/// [`crate::noise`]). The spec must be valid.
pub(crate) fn stream_lengths(
    spec: &IsoSpec,
    vx: f64,
    td: f64,
    n: usize,
) -> Result<[usize; 4], RoadError> {
    Ok(Chains::new(spec, vx, td, n)?.stream_lengths())
}

/// Generates `n` grid samples spaced `dx` \[m\] of the spec's tracks at speed `vx` [m/s],
/// with the Pade delay `td` \[s\] if that mode is chosen, from `noise`. The spec must be
/// valid, and a noise vector as long as the sum of [`stream_lengths`].
///
/// With an envelope of `m` grid steps, `n + 2 m` raw samples are generated (the first
/// `m` before the enveloped grid's first point, the last `m` after its last) and all
/// tracks (front, and the Pade rear) are smoothed by the same window, so the result has
/// `n` complete enveloped samples. The Pade filter and the window are both linear and
/// shift-invariant, so they commute: the smoothed Pade rear is (for the stationary
/// processes, exactly) the Pade filter of the enveloped front.
pub(crate) fn generate_tracks(
    spec: &IsoSpec,
    vx: f64,
    td: f64,
    n: usize,
    noise: Noise<'_>,
) -> Result<IsoTracks, RoadError> {
    let chains = Chains::new(spec, vx, td, n)?;
    Ok(match noise {
        Noise::Seed(seed) => chains.tracks(
            [
                STREAM_LEFT,
                STREAM_INCOHERENT,
                STREAM_INIT_LEFT,
                STREAM_INIT_INCOHERENT,
            ]
            .map(|k| NormalStream::new(seed, k)),
        ),
        Noise::Vector(u) => {
            let mut rest = u;
            let segments = chains.stream_lengths().map(|len| {
                let (seg, tail) = rest.split_at(len);
                rest = tail;
                SliceNormals::new(seg)
            });
            chains.tracks(segments)
        }
    })
}

/// Adds `b` to the right (second) track of `pairs`, `r <- r + b`.
fn add_right(pairs: &mut [[f64; 2]], b: impl Iterator<Item = f64>) {
    for (p, y) in pairs.iter_mut().zip(b) {
        p[1] += y;
    }
}

/// Deviates drawn at a time by [`run_chain`].
const NORMAL_CHUNK: usize = 256;

/// Runs a chain for `n` samples (at least one): the source's deviates from `rng`, the
/// filters' initial states' from `init`. Node 0 must be fed by the source; it is run in the
/// same pass as the AR(1) recurrence. Returns `[source, node 0]` per sample and the
/// outputs of the later nodes.
fn run_chain(
    chain: &Chain,
    n: usize,
    rng: &mut impl Normals,
    init: &mut impl Normals,
) -> (Vec<[f64; 2]>, Vec<Vec<f64>>) {
    debug_assert_eq!(chain.nodes[0].input, Input::Source);
    let z0 = chain.sigma * rng.normal();
    let states = chain.initial_states(z0, init);

    let (rho, q) = (chain.rho, chain.q);
    let first = chain.nodes[0].filter;
    let mut s = first.start(states[0]);
    let mut pairs = vec![[0.0; 2]; n.max(1)];
    let mut z = z0;
    pairs[0] = [z, first.step(z, &mut s)];
    // The deviates in chunks, consumed in stream order: the ziggurat's loop and this
    // latency-bound recurrence each run free of the other's branches and calls (so the
    // recurrences' states stay in registers).
    let mut w = [0.0; NORMAL_CHUNK];
    for chunk in pairs[1..].chunks_mut(NORMAL_CHUNK) {
        let w = &mut w[..chunk.len()];
        rng.fill_normals(w);
        for (p, &x) in chunk.iter_mut().zip(w.iter()) {
            z = rho * z + q * x;
            *p = [z, first.step(z, &mut s)];
        }
    }

    let mut rest: Vec<Vec<f64>> = Vec::with_capacity(chain.nodes.len() - 1);
    for (node, &st) in chain.nodes.iter().zip(&states).skip(1) {
        let y = match node.input {
            Input::Source => node.filter.filter_iter(pairs.iter().map(|p| p[0]), st),
            Input::Node(0) => node.filter.filter_iter(pairs.iter().map(|p| p[1]), st),
            Input::Node(i) => node.filter.filter(&rest[i - 1], st),
        };
        rest.push(y);
    }
    (pairs, rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_table_matches_model_md() {
        let gm: Vec<f64> = IsoClass::ALL.iter().map(|c| c.gd_n0_m3() * 1e6).collect();
        let want = [
            16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0,
        ];
        for (g, w) in gm.iter().zip(want) {
            assert!((g - w).abs() < 1e-9 * w, "{g} vs {w}");
        }
        assert_eq!(IsoClass::A.range_m3().0, 0.0);
        assert!((IsoClass::A.range_m3().1 - 32e-6).abs() < 1e-18);
        assert!((IsoClass::H.range_m3().1 - GD_MAX_M3).abs() < 1e-12);
        assert!((IsoClass::D.range_m3().0 - 512e-6).abs() < 1e-15);
    }

    #[test]
    fn sigma_is_the_integral_of_the_shaped_psd() {
        // Trapezoid on a log grid from 1e-7 to 1e5 cycles/m (tails: n00^2/n and 1/n).
        let (gd, n00) = (256e-6, 0.011);
        let m = 200_000;
        let (lo, hi) = (1e-7f64.ln(), 1e5f64.ln());
        let mut s = 0.0;
        for i in 0..m {
            let (a, b) = (
                lo + (hi - lo) * i as f64 / m as f64,
                lo + (hi - lo) * (i + 1) as f64 / m as f64,
            );
            let fa = shaped_psd(gd, n00, a.exp()) * a.exp();
            let fb = shaped_psd(gd, n00, b.exp()) * b.exp();
            s += 0.5 * (fa + fb) * (b - a);
        }
        let sig = track_sigma(gd, n00);
        assert!((s / (sig * sig) - 1.0).abs() < 1e-4, "{s} vs {}", sig * sig);
    }
}
