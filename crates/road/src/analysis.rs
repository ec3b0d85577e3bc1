//! Spectral analysis of generated roads: Welch PSD and cross-spectrum, coherence, and the
//! [`check`] behind `rollsweep road --check`.
//!
//! Welch: segments of `segment_samples` (a power of two) with 50 % overlap, each with its
//! mean removed and a Hann window `w_k = 0.5 (1 - cos(2 pi k / N))` (periodic form) applied;
//! the one-sided densities are `2 |X_k|^2 / (fs sum w^2)` (not doubled at DC and Nyquist),
//! `fs = 1 / spacing`, averaged over every segment of every signal added. Frequencies are
//! `k / (N spacing)`: cycles/m for a distance spacing, Hz for a time spacing. The
//! coherence modulus is `|Sxy| / sqrt(Sxx Syy)`, the square root of the magnitude-squared
//! coherence, which is what `|G31|` is compared with. The FFT is our own radix-2 (no extra
//! dependency).

use std::f64::consts::PI;

use serde::Serialize;

use crate::envelope::envelope_psd_gain;
use crate::error::RoadError;
use crate::iso8608::{iso_line, track_sigma};
use crate::road::Road;
use crate::spec::{CoherenceMode, RoadSpec};

/// Iterative radix-2 complex FFT of a fixed power-of-two size.
#[derive(Debug, Clone)]
struct Fft {
    n: usize,
    /// `exp(-2 pi j k / n)` for `k < n/2`, as (cos, sin).
    twiddle: Vec<(f64, f64)>,
    bitrev: Vec<usize>,
}

impl Fft {
    fn new(n: usize) -> Self {
        let bits = n.trailing_zeros();
        let twiddle = (0..n / 2)
            .map(|k| {
                let a = -2.0 * PI * k as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let bitrev = (0..n)
            .map(|i| {
                if bits == 0 {
                    0
                } else {
                    i.reverse_bits() >> (usize::BITS - bits)
                }
            })
            .collect();
        Self { n, twiddle, bitrev }
    }

    /// In-place forward transform `X_k = sum_m x_m exp(-2 pi j k m / n)`.
    fn forward(&self, re: &mut [f64], im: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let j = self.bitrev[i];
            if j > i {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= n {
            let half = len / 2;
            let step = n / len;
            for start in (0..n).step_by(len) {
                for k in 0..half {
                    let (c, s) = self.twiddle[k * step];
                    let (a, b) = (start + k, start + k + half);
                    let (xr, xi) = (re[b] * c - im[b] * s, re[b] * s + im[b] * c);
                    re[b] = re[a] - xr;
                    im[b] = im[a] - xi;
                    re[a] += xr;
                    im[a] += xi;
                }
            }
            len *= 2;
        }
    }
}

/// Welch auto- and cross-spectra of a pair of signals, accumulated over any number of
/// signal pairs (e.g. many seeds) of one sample spacing.
#[derive(Debug, Clone)]
pub struct CrossSpectrum {
    spacing: f64,
    segment_samples: usize,
    segments: usize,
    fft: Fft,
    window: Vec<f64>,
    window_power: f64,
    sxx: Vec<f64>,
    syy: Vec<f64>,
    sxy_re: Vec<f64>,
    sxy_im: Vec<f64>,
}

impl CrossSpectrum {
    /// An empty accumulator for segments of `segment_samples` (a power of two >= 16) of
    /// signals sampled every `spacing` (m or s, > 0).
    pub fn new(segment_samples: usize, spacing: f64) -> Result<Self, RoadError> {
        if segment_samples < 16 || !segment_samples.is_power_of_two() {
            return Err(RoadError::SegmentLength { segment_samples });
        }
        crate::error::positive("spacing", spacing)?;
        let n = segment_samples;
        let window: Vec<f64> = (0..n)
            .map(|k| 0.5 * (1.0 - (2.0 * PI * k as f64 / n as f64).cos()))
            .collect();
        let window_power = window.iter().map(|w| w * w).sum();
        let bins = n / 2 + 1;
        Ok(Self {
            spacing,
            segment_samples: n,
            segments: 0,
            fft: Fft::new(n),
            window,
            window_power,
            sxx: vec![0.0; bins],
            syy: vec![0.0; bins],
            sxy_re: vec![0.0; bins],
            sxy_im: vec![0.0; bins],
        })
    }

    /// Adds every 50 %-overlapping segment of the pair `(x, y)`.
    pub fn add(&mut self, x: &[f64], y: &[f64]) -> Result<(), RoadError> {
        let n = self.segment_samples;
        if x.len() != y.len() {
            return Err(RoadError::LengthMismatch {
                x: x.len(),
                y: y.len(),
            });
        }
        if x.len() < n {
            return Err(RoadError::SignalTooShort {
                samples: x.len(),
                segment_samples: n,
            });
        }
        let mut re = vec![0.0; n];
        let mut im = vec![0.0; n];
        let mut start = 0;
        while start + n <= x.len() {
            let (xs, ys) = (&x[start..start + n], &y[start..start + n]);
            let mx = xs.iter().sum::<f64>() / n as f64;
            let my = ys.iter().sum::<f64>() / n as f64;
            // Both real signals in one complex FFT: z = x + j y.
            for k in 0..n {
                re[k] = (xs[k] - mx) * self.window[k];
                im[k] = (ys[k] - my) * self.window[k];
            }
            self.fft.forward(&mut re, &mut im);
            for k in 0..=n / 2 {
                let m = (n - k) % n;
                // X_k = (Z_k + conj Z_{n-k}) / 2, Y_k = (Z_k - conj Z_{n-k}) / (2j).
                let (xr, xi) = (0.5 * (re[k] + re[m]), 0.5 * (im[k] - im[m]));
                let (yr, yi) = (0.5 * (im[k] + im[m]), -0.5 * (re[k] - re[m]));
                self.sxx[k] += xr * xr + xi * xi;
                self.syy[k] += yr * yr + yi * yi;
                // conj(X) Y
                self.sxy_re[k] += xr * yr + xi * yi;
                self.sxy_im[k] += xr * yi - xi * yr;
            }
            self.segments += 1;
            start += n / 2;
        }
        Ok(())
    }

    /// Segments averaged so far.
    pub fn segments(&self) -> usize {
        self.segments
    }

    /// Frequency of bin `k`, `k / (N spacing)` [1/unit of spacing].
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 / (self.segment_samples as f64 * self.spacing)
    }

    /// Bin spacing [1/unit of spacing].
    pub fn resolution(&self) -> f64 {
        self.frequency(1)
    }

    /// Number of bins, `N/2 + 1` (DC to Nyquist).
    pub fn bins(&self) -> usize {
        self.sxx.len()
    }

    fn density(&self, acc: &[f64], k: usize) -> f64 {
        let fs = 1.0 / self.spacing;
        let one_sided = if k == 0 || k == self.segment_samples / 2 {
            1.0
        } else {
            2.0
        };
        one_sided * acc[k] / (fs * self.window_power * self.segments.max(1) as f64)
    }

    /// One-sided PSD of x per bin [unit^2 x spacing unit].
    pub fn psd_x(&self) -> Vec<f64> {
        (0..self.bins())
            .map(|k| self.density(&self.sxx, k))
            .collect()
    }

    /// One-sided PSD of y per bin.
    pub fn psd_y(&self) -> Vec<f64> {
        (0..self.bins())
            .map(|k| self.density(&self.syy, k))
            .collect()
    }

    /// One-sided cross-spectrum `E[conj(X) Y]` per bin, as (re, im).
    pub fn cross(&self) -> Vec<(f64, f64)> {
        (0..self.bins())
            .map(|k| (self.density(&self.sxy_re, k), self.density(&self.sxy_im, k)))
            .collect()
    }

    /// Coherence modulus `|Sxy| / sqrt(Sxx Syy)` per bin (0 where a PSD is 0).
    pub fn coherence(&self) -> Vec<f64> {
        (0..self.bins())
            .map(|k| {
                let d = (self.sxx[k] * self.syy[k]).sqrt();
                if d > 0.0 {
                    self.sxy_re[k].hypot(self.sxy_im[k]) / d
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// A one-sided Welch PSD estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Psd {
    /// Bin spacing [1/unit of spacing]; bin k is at `k * resolution`.
    pub resolution: f64,
    /// Density per bin [unit^2 x spacing unit], DC to Nyquist.
    pub density: Vec<f64>,
}

/// Welch PSD of `x` sampled every `spacing`, segments of `segment_samples`.
pub fn welch_psd(x: &[f64], spacing: f64, segment_samples: usize) -> Result<Psd, RoadError> {
    let mut cs = CrossSpectrum::new(segment_samples, spacing)?;
    cs.add(x, x)?;
    Ok(Psd {
        resolution: cs.resolution(),
        density: cs.psd_x(),
    })
}

/// Settings of [`check`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckOptions {
    /// First seed; seeds `base_seed .. base_seed + n_seeds` (wrapping) are averaged.
    pub base_seed: u64,
    /// Number of road realisations (>= 1).
    pub n_seeds: u32,
    /// Welch segment length in grid samples (power of two); `None`: the largest power of
    /// two not above half the road's samples, capped at 2^15.
    pub segment_samples: Option<usize>,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self {
            base_seed: 0,
            n_seeds: 32,
            segment_samples: None,
        }
    }
}

/// What the coherence section of a [`CheckReport`] compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CoherenceQuantity {
    /// PSD-preserving mode: estimated coherence modulus vs `|G31|`; deviation absolute.
    Coherence,
    /// Paper mode (`zg3 = G31 zg1` has coherence 1): `PSD3 / PSD1` vs `|G31|^2`;
    /// deviation relative (estimated / expected - 1).
    PsdRatio,
}

/// One octave band of the PSD check (spatial frequency).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PsdBand {
    /// Lower edge [cycles/m].
    pub lo_cpm: f64,
    /// Upper edge [cycles/m].
    pub hi_cpm: f64,
    /// Geometric centre [cycles/m].
    pub centre_cpm: f64,
    /// Centre as a temporal frequency at the check's speed \[Hz\].
    pub centre_hz: f64,
    /// The ISO line `Gd(n0) (n/n0)^-2` at the centre [m^3].
    pub iso_at_centre_m3: f64,
    /// The tyre envelope's PSD gain `sinc^4(pi n a)` at the centre (1 for the raw road).
    pub envelope_gain_at_centre: f64,
    /// The expected PSD of the left tracks at the centre: the ISO line times the
    /// envelope's PSD gain [m^3].
    pub expected_at_centre_m3: f64,
    /// Per track, the band's estimated power over its expected power (sums over the
    /// band's bins), where the expected PSD is the ISO line times the envelope's PSD gain
    /// `sinc^4(pi n a)`, times `|G31|^2` for the right tracks in paper mode (there, where
    /// `|G31|^2` is tiny and steep, e.g. coh3 above ~50 Hz, the bilinear warping shows:
    /// -9 % at 150 Hz for coh3 at 15 m/s). A power ratio rather than a mean of per-bin
    /// ratios, so that a band reaching the envelope's zero at `1/a` is not dominated by
    /// its near-empty bins.
    pub ratio: [f64; 4],
    /// Per track, `(ratio - 1) * 100` [%].
    pub deviation_pct: [f64; 4],
}

/// One octave band of the coherence check (temporal frequency).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoherenceBand {
    /// Lower edge \[Hz\].
    pub lo_hz: f64,
    /// Upper edge \[Hz\].
    pub hi_hz: f64,
    /// Centre \[Hz\].
    pub centre_hz: f64,
    /// `|G31(j 2 pi f)|` at the centre.
    pub g31_at_centre: f64,
    /// Band mean of the expected quantity over the band's bins (`|G31|` or `|G31|^2`).
    pub expected: f64,
    /// Band mean of the estimated quantity (coherence modulus or `PSD3/PSD1`).
    pub estimated: f64,
    /// `estimated - expected` (coherence) or `estimated / expected - 1` (PSD ratio).
    pub deviation: f64,
}

/// Result of [`check`]: generated roads against the ISO PSD and the prescribed coherence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// Speed [m/s].
    pub speed_mps: f64,
    /// Wheelbase \[m\].
    pub wheelbase_m: f64,
    /// Duration of each road \[s\].
    pub duration_s: f64,
    /// Seeds `base_seed .. base_seed + n_seeds`.
    pub base_seed: u64,
    /// Number of roads averaged.
    pub n_seeds: u32,
    /// Welch segment length \[samples\].
    pub segment_samples: usize,
    /// Total Welch segments averaged per track.
    pub segments: usize,
    /// Grid step \[m\].
    pub grid_dx_m: f64,
    /// Gd(n0) [m^3].
    pub gd_n0_m3: f64,
    /// Tyre enveloping length in use, `a = m dx` \[m\] (0: the raw road).
    pub envelope_m: f64,
    /// Spatial cut-off n00 at this speed [cycles/m].
    pub cutoff_cpm: f64,
    /// Stationary standard deviation of a track \[m\].
    pub sigma_m: f64,
    /// Coherence mode of the road.
    pub mode: CoherenceMode,
    /// PSD bands, ascending.
    pub psd_bands: Vec<PsdBand>,
    /// What the coherence bands compare.
    pub coherence_quantity: CoherenceQuantity,
    /// Coherence bands, ascending.
    pub coherence_bands: Vec<CoherenceBand>,
    /// Largest `|deviation_pct|` over tracks and PSD bands [%].
    pub worst_psd_deviation_pct: f64,
    /// Largest `|deviation|` over the coherence bands.
    pub worst_coherence_deviation: f64,
}

/// Highest spatial frequency checked [cycles/m]: 10, or a fifth of the grid's Nyquist.
pub fn check_top_cpm(dx_m: f64) -> f64 {
    (0.1 / dx_m).min(10.0)
}

/// Highest spatial frequency checked on an ISO road [cycles/m]: [`check_top_cpm`], and
/// not beyond the envelope's first zero `1 / a` (above it the enveloped PSD is below
/// 2.3e-3 of the ISO line, sidelobes of no physical meaning).
pub fn check_top_cpm_iso(iso: &crate::spec::IsoSpec) -> f64 {
    let top = check_top_cpm(iso.grid_dx_m);
    let a = iso.effective_envelope_m();
    if a > 0.0 { top.min(1.0 / a) } else { top }
}

/// Highest temporal frequency of the coherence bands \[Hz\].
const COHERENCE_TOP_HZ: f64 = 50.0;

/// Bands start at this multiple of the cut-off (the shaped PSD is then within 4 % of the
/// ISO line) and of the Welch resolution (leakage of the steep low band).
const CUTOFF_FACTOR: f64 = 5.0;
const RESOLUTION_FACTOR: f64 = 4.0;

/// Averages `n_seeds` realisations of the ISO road `spec` and compares, per octave band,
/// each track's Welch PSD with the ISO line times the tyre envelope's PSD gain
/// `sinc^4(pi n a)` (spatial bands whose lower edge is at least 5 x the cut-off and 4 x
/// the resolution, upper edge [`check_top_cpm_iso`]) and the front
/// left/right coherence with `|G31|` (octave bands centred on powers of two Hz, up to
/// 50 Hz); see [`CoherenceQuantity`] for the paper mode.
pub fn check(
    spec: &RoadSpec,
    speed_mps: f64,
    wheelbase_m: f64,
    duration_s: f64,
    options: &CheckOptions,
) -> Result<CheckReport, RoadError> {
    let RoadSpec::Iso(iso) = spec else {
        return Err(RoadError::NotStochastic { kind: spec.kind() });
    };
    spec.validate()?;
    if options.n_seeds == 0 {
        return Err(RoadError::InvalidValue {
            field: "n_seeds",
            value: 0.0,
            requirement: ">= 1",
        });
    }
    let vx = crate::error::positive("speed_mps", speed_mps)?;
    let dx = iso.grid_dx_m;
    let mut front: Option<CrossSpectrum> = None;
    let mut rear: Option<CrossSpectrum> = None;
    for i in 0..options.n_seeds {
        let seed = options.base_seed.wrapping_add(u64::from(i));
        let road = Road::generate(spec, vx, wheelbase_m, duration_s, seed)?;
        let grid = road
            .grid()
            .ok_or(RoadError::NotStochastic { kind: spec.kind() })?;
        let [z1, z2, z3, z4] = &grid.tracks_m;
        let seg = match options.segment_samples {
            Some(s) => s,
            None => auto_segment(z1.len()),
        };
        let f = match &mut front {
            Some(f) => f,
            None => front.insert(CrossSpectrum::new(seg, dx)?),
        };
        f.add(z1, z3)?;
        let r = match &mut rear {
            Some(r) => r,
            None => rear.insert(CrossSpectrum::new(seg, dx)?),
        };
        r.add(z2, z4)?;
    }
    let (Some(front), Some(rear)) = (front, rear) else {
        return Err(RoadError::InvalidValue {
            field: "n_seeds",
            value: 0.0,
            requirement: ">= 1",
        });
    };

    let gd = iso.scaled_gd_n0();
    let n00 = iso.cutoff.spatial_cpm(vx);
    let coh = iso.coherence;
    let paper = iso.mode == CoherenceMode::Paper;
    let g2 = |n: f64| coh.coherence_magnitude(vx * n).powi(2);
    let psd = [front.psd_x(), rear.psd_x(), front.psd_y(), rear.psd_y()];
    let dn = front.resolution();

    // PSD bands: octaves down from the top.
    let envelope = iso.effective_envelope_m();
    let gain = |n: f64| envelope_psd_gain(envelope, n);
    let top = check_top_cpm_iso(iso);
    let lowest = (CUTOFF_FACTOR * n00).max(RESOLUTION_FACTOR * dn);
    let mut psd_bands = Vec::new();
    let mut hi = top;
    while hi / 2.0 >= lowest {
        let lo = hi / 2.0;
        let bins: Vec<usize> = (1..front.bins())
            .filter(|&k| {
                let n = front.frequency(k);
                n >= lo && n < hi
            })
            .collect();
        if !bins.is_empty() {
            let mut ratio = [0.0; 4];
            for (track, r) in ratio.iter_mut().enumerate() {
                let right = track >= 2;
                let (mut estimated, mut expected) = (0.0, 0.0);
                for &k in &bins {
                    let n = front.frequency(k);
                    let coh = if paper && right { g2(n) } else { 1.0 };
                    estimated += psd[track][k];
                    expected += iso_line(gd, n) * gain(n) * coh;
                }
                *r = estimated / expected;
            }
            let centre = (lo * hi).sqrt();
            psd_bands.push(PsdBand {
                lo_cpm: lo,
                hi_cpm: hi,
                centre_cpm: centre,
                centre_hz: centre * vx,
                iso_at_centre_m3: iso_line(gd, centre),
                envelope_gain_at_centre: gain(centre),
                expected_at_centre_m3: iso_line(gd, centre) * gain(centre),
                ratio,
                deviation_pct: ratio.map(|r| (r - 1.0) * 100.0),
            });
        }
        hi = lo;
    }
    psd_bands.reverse();
    if psd_bands.is_empty() {
        return Err(RoadError::NoBands {
            what: "psd",
            lo: lowest,
            hi: top,
        });
    }

    // Coherence bands: octaves centred on 2^k Hz.
    let coh_est = front.coherence();
    let psd_ratio: Vec<f64> = psd[0].iter().zip(&psd[2]).map(|(a, b)| b / a).collect();
    let lowest_hz = lowest * vx;
    let top_hz = (top * vx).min(COHERENCE_TOP_HZ);
    let mut coherence_bands = Vec::new();
    for k in -10..=10 {
        let centre = 2f64.powi(k);
        let (lo, hi) = (centre / 2f64.sqrt(), centre * 2f64.sqrt());
        if lo < lowest_hz || hi > top_hz {
            continue;
        }
        let bins: Vec<usize> = (1..front.bins())
            .filter(|&b| {
                let f = front.frequency(b) * vx;
                f >= lo && f < hi
            })
            .collect();
        if bins.is_empty() {
            continue;
        }
        let mean =
            |g: &dyn Fn(usize) -> f64| bins.iter().map(|&b| g(b)).sum::<f64>() / bins.len() as f64;
        let (expected, estimated) = if paper {
            (mean(&|b| g2(front.frequency(b))), mean(&|b| psd_ratio[b]))
        } else {
            (
                mean(&|b| coh.coherence_magnitude(vx * front.frequency(b))),
                mean(&|b| coh_est[b]),
            )
        };
        let deviation = if paper {
            estimated / expected - 1.0
        } else {
            estimated - expected
        };
        coherence_bands.push(CoherenceBand {
            lo_hz: lo,
            hi_hz: hi,
            centre_hz: centre,
            g31_at_centre: coh.coherence_magnitude(centre),
            expected,
            estimated,
            deviation,
        });
    }
    if coherence_bands.is_empty() {
        return Err(RoadError::NoBands {
            what: "coherence",
            lo: lowest_hz,
            hi: top_hz,
        });
    }

    let worst_psd_deviation_pct = psd_bands
        .iter()
        .flat_map(|b| b.deviation_pct)
        .fold(0.0, |m: f64, d| m.max(d.abs()));
    let worst_coherence_deviation = coherence_bands
        .iter()
        .fold(0.0, |m: f64, b| m.max(b.deviation.abs()));
    Ok(CheckReport {
        speed_mps: vx,
        wheelbase_m,
        duration_s,
        base_seed: options.base_seed,
        n_seeds: options.n_seeds,
        segment_samples: front.segment_samples,
        segments: front.segments(),
        grid_dx_m: dx,
        gd_n0_m3: gd,
        envelope_m: envelope,
        cutoff_cpm: n00,
        sigma_m: track_sigma(gd, n00),
        mode: iso.mode,
        psd_bands,
        coherence_quantity: if paper {
            CoherenceQuantity::PsdRatio
        } else {
            CoherenceQuantity::Coherence
        },
        coherence_bands,
        worst_psd_deviation_pct,
        worst_coherence_deviation,
    })
}

/// Default Welch segment: the largest power of two `<= samples / 2`, in `[16, 2^15]`.
fn auto_segment(samples: usize) -> usize {
    let half = (samples / 2).max(16);
    let p = 1usize << (usize::BITS - 1 - half.leading_zeros());
    p.clamp(16, 1 << 15)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::NormalStream;

    #[test]
    fn fft_matches_direct_dft() {
        let n = 32;
        let x: Vec<f64> = (0..n).map(|k| ((k * k) % 7) as f64 - 3.0).collect();
        let y: Vec<f64> = (0..n).map(|k| (k as f64 * 0.3).sin()).collect();
        let (mut re, mut im) = (x.clone(), y.clone());
        Fft::new(n).forward(&mut re, &mut im);
        for k in 0..n {
            let (mut sr, mut si) = (0.0, 0.0);
            for m in 0..n {
                let a = -2.0 * PI * (k * m) as f64 / n as f64;
                sr += x[m] * a.cos() - y[m] * a.sin();
                si += x[m] * a.sin() + y[m] * a.cos();
            }
            assert!((re[k] - sr).abs() < 1e-10 && (im[k] - si).abs() < 1e-10);
        }
    }

    #[test]
    fn white_noise_psd_level_and_coherence_of_a_copy() {
        // Unit-variance white noise sampled every 0.01: one-sided PSD 2 * 0.01 = 0.02.
        let mut rng = NormalStream::new(3, 0);
        let x: Vec<f64> = (0..1 << 17).map(|_| rng.normal()).collect();
        let y: Vec<f64> = x.iter().map(|v| -0.5 * v).collect();
        let mut cs = CrossSpectrum::new(256, 0.01).expect("valid");
        cs.add(&x, &y).expect("same length");
        let p = cs.psd_x();
        let mean = p[1..128].iter().sum::<f64>() / 127.0;
        assert!((mean / 0.02 - 1.0).abs() < 0.02, "level {mean}");
        let py = cs.psd_y();
        assert!((py[10] / p[10] - 0.25).abs() < 1e-9);
        assert!(
            cs.coherence()[1..128]
                .iter()
                .all(|c| (c - 1.0).abs() < 1e-9)
        );
        let (re, im) = cs.cross()[10];
        assert!(
            re < 0.0 && (im / re).abs() < 1e-9,
            "y = -x/2 has real negative Sxy"
        );
        assert_eq!(
            CrossSpectrum::new(100, 1.0).err(),
            Some(RoadError::SegmentLength {
                segment_samples: 100
            })
        );
    }

    #[test]
    fn auto_segment_is_a_capped_power_of_two() {
        assert_eq!(auto_segment(15_000), 4096);
        assert_eq!(auto_segment(10), 16);
        assert_eq!(auto_segment(10_000_000), 1 << 15);
    }
}
