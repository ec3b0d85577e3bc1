//! The white noise of a road: the seeded streams, or a given vector of standard normals.
//!
//! An ISO road is a pure function of its noise, the standard normal deviates its
//! generator reads (from the four streams of [`crate::rng`]). [`Noise::Seed`] reads them
//! from the seeded streams, as every road always has (crude Monte Carlo: the same draws,
//! so the same roads, bit for bit). [`Noise::Vector`] reads them from a given vector `u`,
//! so a road can be moved through its probability space (subset simulation).
//!
//! # Layout of `u`
//!
//! The deviates each stream gives, in stream order, concatenated by stream number
//! (`n` raw grid samples per track, envelope margin included; see
//! [`crate::Road::noise_dimension`]):
//!
//! | stream | deviates | use |
//! |---|---|---|
//! | 0 [`STREAM_LEFT`] | `n` | left track: `z_0 / sigma`, then the AR(1) innovations `N_1..N_{n-1}` |
//! | 1 [`STREAM_INCOHERENT`] | `n` (PSD-preserving mode), else 0 | the independent track `zg1'`, same order |
//! | 2 [`STREAM_INIT_LEFT`] | state dimension of the filters fed by stream 0 | their conditional stationary start (standardised) |
//! | 3 [`STREAM_INIT_INCOHERENT`] | state dimension of the filters fed by stream 1 | likewise |
//!
//! The filters' state dimensions are the orders of the coherence filter (and, with
//! `rear_delay = "pade"`, of the Pade filters) after the bilinear transform.
//!
//! [`STREAM_LEFT`]: crate::rng::STREAM_LEFT
//! [`STREAM_INCOHERENT`]: crate::rng::STREAM_INCOHERENT
//! [`STREAM_INIT_LEFT`]: crate::rng::STREAM_INIT_LEFT
//! [`STREAM_INIT_INCOHERENT`]: crate::rng::STREAM_INIT_INCOHERENT

use crate::rng::NormalStream;

/// Where a road's standard normal deviates come from.
#[derive(Debug, Clone, Copy)]
pub enum Noise<'a> {
    /// The seeded streams of [`crate::rng`] (what [`crate::Road::generate`] reads).
    Seed(u64),
    /// A vector laid out as in the module docs, of exactly the road's
    /// [`crate::Road::noise_dimension`].
    Vector(&'a [f64]),
}

/// A sequence of standard normal deviates, read in order.
pub(crate) trait Normals {
    /// The next deviate.
    fn normal(&mut self) -> f64;
    /// The next `out.len()` deviates, in order.
    fn fill_normals(&mut self, out: &mut [f64]);
}

impl Normals for NormalStream {
    #[inline(always)]
    fn normal(&mut self) -> f64 {
        NormalStream::normal(self)
    }
    #[inline]
    fn fill_normals(&mut self, out: &mut [f64]) {
        NormalStream::fill_normals(self, out)
    }
}

/// Deviates read from a slice of a noise vector (one stream's segment).
#[derive(Debug)]
pub(crate) struct SliceNormals<'a> {
    rest: &'a [f64],
}

impl<'a> SliceNormals<'a> {
    pub(crate) fn new(v: &'a [f64]) -> Self {
        Self { rest: v }
    }
}

impl Normals for SliceNormals<'_> {
    #[inline]
    fn normal(&mut self) -> f64 {
        let (x, rest) = self
            .rest
            .split_first()
            .expect("noise vector segment shorter than the generator reads");
        self.rest = rest;
        *x
    }
    #[inline]
    fn fill_normals(&mut self, out: &mut [f64]) {
        let (now, rest) = self.rest.split_at(out.len());
        out.copy_from_slice(now);
        self.rest = rest;
    }
}
