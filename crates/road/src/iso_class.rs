//! ISO 8608 road classes and the displacement PSD (26): the class table, the ISO line,
//! the generated track's shaped PSD and its standard deviation. The lowest layer of the
//! ISO road: [`crate::spec`] validates against it and [`crate::iso8608`] (which
//! re-exports it) generates tracks from it; it depends on neither. The noise-intensity
//! convention is in [`crate::iso8608`].

use serde::{Deserialize, Serialize};

/// Reference spatial frequency n0 [cycles/m].
pub const N0_CPM: f64 = 0.1;

/// Upper bound of class H, Gd(n0) [m^3].
pub const GD_MAX_M3: f64 = 524_288e-6;

/// ISO 8608 road class (Table 5 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum IsoClass {
    /// Gd(n0) = 16e-6 m^3 (range (0, 32e-6]).
    A,
    /// 64e-6 m^3 (32e-6, 128e-6].
    B,
    /// 256e-6 m^3 (128e-6, 512e-6]. The default.
    #[default]
    C,
    /// 1024e-6 m^3 (512e-6, 2048e-6].
    D,
    /// 4096e-6 m^3 (2048e-6, 8192e-6].
    E,
    /// 16384e-6 m^3 (8192e-6, 32768e-6].
    F,
    /// 65536e-6 m^3 (32768e-6, 131072e-6].
    G,
    /// 262144e-6 m^3 (131072e-6, 524288e-6].
    H,
}

impl IsoClass {
    /// All classes, A to H.
    pub const ALL: [IsoClass; 8] = [
        IsoClass::A,
        IsoClass::B,
        IsoClass::C,
        IsoClass::D,
        IsoClass::E,
        IsoClass::F,
        IsoClass::G,
        IsoClass::H,
    ];

    /// The class's geometric-mean Gd(n0) [m^3]: `16e-6 * 4^k` for class index k.
    pub fn gd_n0_m3(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    /// The class's range of Gd(n0) [m^3], `(lower, upper]`; class A's lower bound is 0.
    pub fn range_m3(self) -> (f64, f64) {
        let g = self.gd_n0_m3();
        let lower = if self == IsoClass::A { 0.0 } else { g / 2.0 };
        (lower, 2.0 * g)
    }
}

/// The ISO line `Gd(n0) (n / n0)^-2` [m^3] at `n` [cycles/m].
pub fn iso_line(gd_n0_m3: f64, n_cpm: f64) -> f64 {
    gd_n0_m3 * (N0_CPM / n_cpm).powi(2)
}

/// The generated track's one-sided PSD `Gd(n0) n0^2 / (n^2 + n00^2)` [m^3].
pub fn shaped_psd(gd_n0_m3: f64, n00_cpm: f64, n_cpm: f64) -> f64 {
    gd_n0_m3 * N0_CPM * N0_CPM / (n_cpm * n_cpm + n00_cpm * n00_cpm)
}

/// Stationary standard deviation of a track, `sqrt(pi Gd(n0) n0^2 / (2 n00))` \[m\].
pub fn track_sigma(gd_n0_m3: f64, n00_cpm: f64) -> f64 {
    (std::f64::consts::PI * gd_n0_m3 * N0_CPM * N0_CPM / (2.0 * n00_cpm)).sqrt()
}
