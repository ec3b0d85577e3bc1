//! The per-job figures of a [`Summary`]: one table ([`FIGURES`]) with each figure's
//! column name, unit and meaning, how to read it, whether it is a peak that a
//! convergence check compares ([`Summary::peaks`], with its natural scale for
//! [`Summary::peak_scales`]) and whether cells.parquet summarises it per cell
//! ([`CELL_FIGURES`]).
//!
//! The table's order is the column order of jobs.parquet: changing it changes the
//! output files. Conventions (docs/model.md): tyres 1 LF, 2 LR, 3 RF, 4 RR; the RCFs
//! are the paper's (17)-(21).

use crate::simulate::Summary;
use crate::vehicle::Vehicle;

/// One per-job figure of a [`Summary`].
#[derive(Debug, Clone, Copy)]
pub struct Figure {
    /// Column name, ending in its unit's suffix (`_s`, `_deg`, `_dps`, `_mps2`, `_n`,
    /// `_m`) unless it is dimensionless.
    pub name: &'static str,
    /// Unit: `-` (dimensionless), `s`, `deg`, `deg/s`, `m/s^2`, `N` or `m`.
    pub unit: &'static str,
    /// What the figure is, in a few words.
    pub doc: &'static str,
    /// Reads the figure (`None` where the run did not produce it, e.g. no lift-off).
    pub get: fn(&Summary) -> Option<f64>,
    /// `Some` for the peaks a convergence check compares ([`Summary::peaks`]), with
    /// the natural scale a peak near zero is compared on.
    pub peak: Option<PeakScale>,
    /// Whether cells.parquet summarises the figure per cell (see [`CELL_FIGURES`] for
    /// that table's order).
    pub cell: bool,
}

impl Figure {
    /// The figure's value in `summary` (see [`Figure::get`]).
    pub fn value(&self, summary: &Summary) -> Option<f64> {
        (self.get)(summary)
    }
}

/// The natural scale of a peak (see [`Summary::worst_scaled_difference`]): what a
/// difference is measured against when the peak itself sits near zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeakScale {
    /// None: a purely relative comparison (scale 0). RCFs, angles, rates, ay.
    Relative,
    /// RCF1's rest value `g (m + n) / 4` \[m/s^2\] ([`Vehicle::rcf1_reference`]).
    Rcf1Rest,
    /// The static load \[N\] of tyre index `0..4` ([`Vehicle::static_loads_n`]), for
    /// that tyre's loads and lateral forces.
    StaticLoad(usize),
}

impl PeakScale {
    /// The scale for `vehicle`, given its static tyre loads `static_loads` \[N\].
    fn value(self, vehicle: &Vehicle, static_loads: &[f64; 4]) -> f64 {
        match self {
            PeakScale::Relative => 0.0,
            PeakScale::Rcf1Rest => vehicle.rcf1_reference(),
            PeakScale::StaticLoad(i) => static_loads[i],
        }
    }
}

/// Short for one table row.
const fn fig(
    name: &'static str,
    unit: &'static str,
    doc: &'static str,
    get: fn(&Summary) -> Option<f64>,
    peak: Option<PeakScale>,
    cell: bool,
) -> Figure {
    Figure {
        name,
        unit,
        doc,
        get,
        peak,
        cell,
    }
}

const REL: Option<PeakScale> = Some(PeakScale::Relative);
const fn load(i: usize) -> Option<PeakScale> {
    Some(PeakScale::StaticLoad(i))
}

/// Every numeric per-job figure, in jobs.parquet column order.
pub const FIGURES: &[Figure] = &[
    fig(
        "peak_rcf1n",
        "-",
        "peak normalised RCF1n (21)",
        |s| Some(s.peak_rcf1n),
        REL,
        true,
    ),
    fig(
        "t_peak_rcf1n_s",
        "s",
        "time of the peak RCF1n",
        |s| Some(s.t_peak_rcf1n_s),
        None,
        true,
    ),
    fig(
        "min_rcf1_mps2",
        "m/s^2",
        "minimum RCF1 (17)",
        |s| Some(s.min_rcf1_mps2),
        Some(PeakScale::Rcf1Rest),
        false,
    ),
    fig(
        "peak_rcf2",
        "-",
        "peak RCF2, |4 h ay / ((m+n) g)|",
        |s| Some(s.peak_rcf2),
        REL,
        true,
    ),
    fig(
        "peak_rcf3",
        "-",
        "peak RCF3 = LTR, the load transfer ratio",
        |s| Some(s.peak_rcf3),
        REL,
        true,
    ),
    fig(
        "t_peak_rcf3_s",
        "s",
        "time of the peak RCF3",
        |s| Some(s.t_peak_rcf3_s),
        None,
        false,
    ),
    fig(
        "max_abs_alpha_front_deg",
        "deg",
        "max |alpha1|, front slip angle",
        |s| Some(s.max_abs_alpha_front_deg),
        REL,
        false,
    ),
    fig(
        "max_abs_alpha_rear_deg",
        "deg",
        "max |alpha2|, rear slip angle",
        |s| Some(s.max_abs_alpha_rear_deg),
        REL,
        false,
    ),
    fig(
        "max_abs_roll_deg",
        "deg",
        "max |phi|, roll angle",
        |s| Some(s.max_abs_roll_deg),
        REL,
        true,
    ),
    fig(
        "max_abs_roll_rate_dps",
        "deg/s",
        "max |dphi/dt|, roll rate",
        |s| Some(s.max_abs_roll_rate_dps),
        REL,
        false,
    ),
    fig(
        "max_abs_ay_mps2",
        "m/s^2",
        "max |ay|, lateral acceleration",
        |s| Some(s.max_abs_ay_mps2),
        REL,
        true,
    ),
    fig(
        "min_fz1_n",
        "N",
        "minimum load, tyre 1 (LF)",
        |s| Some(s.min_fz_n[0]),
        load(0),
        true,
    ),
    fig(
        "max_fz1_n",
        "N",
        "maximum load, tyre 1 (LF)",
        |s| Some(s.max_fz_n[0]),
        load(0),
        true,
    ),
    fig(
        "min_fy1_n",
        "N",
        "minimum lateral force, tyre 1 (LF)",
        |s| Some(s.min_fy_n[0]),
        load(0),
        true,
    ),
    fig(
        "max_fy1_n",
        "N",
        "maximum lateral force, tyre 1 (LF)",
        |s| Some(s.max_fy_n[0]),
        load(0),
        true,
    ),
    fig(
        "min_fz2_n",
        "N",
        "minimum load, tyre 2 (LR)",
        |s| Some(s.min_fz_n[1]),
        load(1),
        true,
    ),
    fig(
        "max_fz2_n",
        "N",
        "maximum load, tyre 2 (LR)",
        |s| Some(s.max_fz_n[1]),
        load(1),
        true,
    ),
    fig(
        "min_fy2_n",
        "N",
        "minimum lateral force, tyre 2 (LR)",
        |s| Some(s.min_fy_n[1]),
        load(1),
        true,
    ),
    fig(
        "max_fy2_n",
        "N",
        "maximum lateral force, tyre 2 (LR)",
        |s| Some(s.max_fy_n[1]),
        load(1),
        true,
    ),
    fig(
        "min_fz3_n",
        "N",
        "minimum load, tyre 3 (RF)",
        |s| Some(s.min_fz_n[2]),
        load(2),
        true,
    ),
    fig(
        "max_fz3_n",
        "N",
        "maximum load, tyre 3 (RF)",
        |s| Some(s.max_fz_n[2]),
        load(2),
        true,
    ),
    fig(
        "min_fy3_n",
        "N",
        "minimum lateral force, tyre 3 (RF)",
        |s| Some(s.min_fy_n[2]),
        load(2),
        true,
    ),
    fig(
        "max_fy3_n",
        "N",
        "maximum lateral force, tyre 3 (RF)",
        |s| Some(s.max_fy_n[2]),
        load(2),
        true,
    ),
    fig(
        "min_fz4_n",
        "N",
        "minimum load, tyre 4 (RR)",
        |s| Some(s.min_fz_n[3]),
        load(3),
        true,
    ),
    fig(
        "max_fz4_n",
        "N",
        "maximum load, tyre 4 (RR)",
        |s| Some(s.max_fz_n[3]),
        load(3),
        true,
    ),
    fig(
        "min_fy4_n",
        "N",
        "minimum lateral force, tyre 4 (RR)",
        |s| Some(s.min_fy_n[3]),
        load(3),
        true,
    ),
    fig(
        "max_fy4_n",
        "N",
        "maximum lateral force, tyre 4 (RR)",
        |s| Some(s.max_fy_n[3]),
        load(3),
        true,
    ),
    fig(
        "t_lift_off1_s",
        "s",
        "first lift-off, tyre 1 (LF)",
        |s| s.t_lift_off_s[0],
        None,
        false,
    ),
    fig(
        "t_lift_off2_s",
        "s",
        "first lift-off, tyre 2 (LR)",
        |s| s.t_lift_off_s[1],
        None,
        false,
    ),
    fig(
        "t_lift_off3_s",
        "s",
        "first lift-off, tyre 3 (RF)",
        |s| s.t_lift_off_s[2],
        None,
        false,
    ),
    fig(
        "t_lift_off4_s",
        "s",
        "first lift-off, tyre 4 (RR)",
        |s| s.t_lift_off_s[3],
        None,
        false,
    ),
    fig(
        "t_two_wheel_lift_s",
        "s",
        "first two-wheel lift-off (both tyres of one side)",
        |s| s.t_two_wheel_lift_s,
        None,
        false,
    ),
    fig(
        "final_heading_deg",
        "deg",
        "final heading psi",
        |s| Some(s.final_heading_deg),
        None,
        false,
    ),
    fig(
        "final_x_m",
        "m",
        "final ground position X",
        |s| Some(s.final_x_m),
        None,
        false,
    ),
    fig(
        "final_y_m",
        "m",
        "final ground position Y",
        |s| Some(s.final_y_m),
        None,
        false,
    ),
    fig(
        "peak2_rcf1n",
        "-",
        "second-largest local maximum of RCF1n, at least 0.5 s from the largest (Table 6, peak 2)",
        |s| s.peak2_rcf1n,
        None,
        false,
    ),
    fig(
        "t_peak2_rcf1n_s",
        "s",
        "time of peak 2 of RCF1n",
        |s| s.t_peak2_rcf1n_s,
        None,
        false,
    ),
];

/// The figures cells.parquet summarises per cell, in that table's order (grouped by
/// kind, so not the column order of [`FIGURES`]): exactly the figures with
/// [`Figure::cell`] set (checked at compile time).
pub const CELL_FIGURES: [&str; 22] = [
    "peak_rcf1n",
    "t_peak_rcf1n_s",
    "peak_rcf2",
    "peak_rcf3",
    "max_abs_roll_deg",
    "max_abs_ay_mps2",
    "min_fz1_n",
    "min_fz2_n",
    "min_fz3_n",
    "min_fz4_n",
    "max_fz1_n",
    "max_fz2_n",
    "max_fz3_n",
    "max_fz4_n",
    "min_fy1_n",
    "min_fy2_n",
    "min_fy3_n",
    "min_fy4_n",
    "max_fy1_n",
    "max_fy2_n",
    "max_fy3_n",
    "max_fy4_n",
];

/// Number of peaks ([`Summary::peaks`]): the figures with [`Figure::peak`] set.
pub const N_PEAK_FIGURES: usize = count_peaks();

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const fn count_peaks() -> usize {
    let (mut i, mut n) = (0, 0);
    while i < FIGURES.len() {
        if FIGURES[i].peak.is_some() {
            n += 1;
        }
        i += 1;
    }
    n
}

/// Whether [`CELL_FIGURES`] holds exactly the figures flagged [`Figure::cell`], each
/// once.
const fn cell_figures_consistent() -> bool {
    let mut flagged = 0;
    let mut i = 0;
    while i < FIGURES.len() {
        if FIGURES[i].cell {
            flagged += 1;
        }
        i += 1;
    }
    if flagged != CELL_FIGURES.len() {
        return false;
    }
    let mut c = 0;
    while c < CELL_FIGURES.len() {
        let mut hits = 0;
        let mut i = 0;
        while i < FIGURES.len() {
            if str_eq(FIGURES[i].name, CELL_FIGURES[c]) {
                if !FIGURES[i].cell {
                    return false;
                }
                hits += 1;
            }
            i += 1;
        }
        if hits != 1 {
            return false;
        }
        c += 1;
    }
    true
}

const _: () = assert!(
    cell_figures_consistent(),
    "CELL_FIGURES must list exactly the figures flagged `cell`, each once"
);

/// The figure named `name`, if any.
pub fn figure(name: &str) -> Option<&'static Figure> {
    FIGURES.iter().find(|f| f.name == name)
}

/// Whether `name` is a figure of [`FIGURES`].
pub fn is_figure(name: &str) -> bool {
    figure(name).is_some()
}

/// The peaks a convergence check compares, in [`Summary::peaks`] order.
pub fn peak_figures() -> impl Iterator<Item = &'static Figure> {
    FIGURES.iter().filter(|f| f.peak.is_some())
}

/// The figures of [`CELL_FIGURES`], in that order.
pub fn cell_figures() -> impl Iterator<Item = &'static Figure> {
    CELL_FIGURES.iter().filter_map(|name| figure(name))
}

/// The natural scale of each of [`peak_figures`] for `vehicle` (see [`PeakScale`]).
fn peak_scales(vehicle: &Vehicle) -> Vec<f64> {
    let fzs = vehicle.static_loads_n();
    peak_figures()
        .filter_map(|f| f.peak)
        .map(|p| p.value(vehicle, &fzs))
        .collect()
}

/// The comparisons of two Summaries over their peaks. Defined here, with the table they
/// read, so that the figures depend on the Summary and not the other way round.
impl Summary {
    /// Every reported peak, by name (the figures a convergence check compares): the
    /// figures of [`FIGURES`] with a [`Figure::peak`] scale, in table order.
    pub fn peaks(&self) -> Vec<(String, f64)> {
        peak_figures()
            // A peak figure is never None (tested below).
            .map(|f| (f.name.to_string(), f.value(self).unwrap_or(f64::NAN)))
            .collect()
    }

    /// The largest relative difference |self / reference - 1| over [`Summary::peaks`],
    /// and the peak's name.
    pub fn worst_relative_difference(&self, reference: &Summary) -> (f64, String) {
        self.peaks()
            .into_iter()
            .zip(reference.peaks())
            .map(|((name, x), (_, y))| ((x / y - 1.0).abs(), name))
            .fold((0.0, String::new()), |w, p| if p.0 > w.0 { p } else { w })
    }

    /// The natural scale of each of [`Summary::peaks`] for `vehicle`, for peaks that
    /// can sit near zero: a tyre's static load for its loads and lateral forces, RCF1's
    /// rest value `g (m + n) / 4` for min RCF1; 0 (a purely relative comparison) for the
    /// RCFs, angles, rates and ay.
    pub fn peak_scales(vehicle: &Vehicle) -> Vec<f64> {
        peak_scales(vehicle)
    }

    /// The largest `|self - reference| / max(|reference|, scale)` over
    /// [`Summary::peaks`] with [`Summary::peak_scales`], and the peak's name: the
    /// relative difference, except that a peak near zero (a tyre load of a few hundred
    /// newtons, an RCF1 of 0.07 m/s^2 near rollover) is compared on its natural scale.
    pub fn worst_scaled_difference(&self, reference: &Summary, vehicle: &Vehicle) -> (f64, String) {
        self.peaks()
            .into_iter()
            .zip(reference.peaks())
            .zip(Self::peak_scales(vehicle))
            .map(|(((name, x), (_, y)), scale)| ((x - y).abs() / y.abs().max(scale), name))
            .fold((0.0, String::new()), |w, p| if p.0 > w.0 { p } else { w })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column list as crates/study/src/jobs.rs `metrics()` built it before this
    /// table: jobs.parquet's column order.
    fn jobs_rs_columns() -> Vec<String> {
        let mut v: Vec<String> = [
            "peak_rcf1n",
            "t_peak_rcf1n_s",
            "min_rcf1_mps2",
            "peak_rcf2",
            "peak_rcf3",
            "t_peak_rcf3_s",
            "max_abs_alpha_front_deg",
            "max_abs_alpha_rear_deg",
            "max_abs_roll_deg",
            "max_abs_roll_rate_dps",
            "max_abs_ay_mps2",
        ]
        .map(String::from)
        .to_vec();
        for i in 1..=4 {
            v.push(format!("min_fz{i}_n"));
            v.push(format!("max_fz{i}_n"));
            v.push(format!("min_fy{i}_n"));
            v.push(format!("max_fy{i}_n"));
        }
        for i in 1..=4 {
            v.push(format!("t_lift_off{i}_s"));
        }
        v.extend(
            [
                "t_two_wheel_lift_s",
                "final_heading_deg",
                "final_x_m",
                "final_y_m",
                "peak2_rcf1n",
                "t_peak2_rcf1n_s",
            ]
            .map(String::from),
        );
        v
    }

    #[test]
    fn order_is_the_jobs_parquet_column_order() {
        let names: Vec<&str> = FIGURES.iter().map(|f| f.name).collect();
        assert_eq!(names, jobs_rs_columns());
    }

    #[test]
    fn names_are_unique_and_documented() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert!(!f.unit.is_empty() && !f.doc.is_empty(), "{}", f.name);
            assert!(
                FIGURES[..i].iter().all(|g| g.name != f.name),
                "{} twice",
                f.name
            );
        }
    }

    #[test]
    fn names_end_in_their_unit() {
        for f in FIGURES {
            let suffix = match f.unit {
                "-" => None,
                "s" => Some("_s"),
                "deg" => Some("_deg"),
                "deg/s" => Some("_dps"),
                "m/s^2" => Some("_mps2"),
                "N" => Some("_n"),
                "m" => Some("_m"),
                u => panic!("{}: unknown unit {u}", f.name),
            };
            match suffix {
                Some(s) => assert!(f.name.ends_with(s), "{} not in {}", f.name, f.unit),
                None => {
                    let units = ["_s", "_deg", "_dps", "_mps2", "_n", "_m"];
                    assert!(!units.iter().any(|u| f.name.ends_with(u)), "{}", f.name);
                }
            }
        }
    }

    #[test]
    fn peaks_are_the_convergence_set() {
        let names: Vec<&str> = peak_figures().map(|f| f.name).collect();
        let mut want: Vec<String> = [
            "peak_rcf1n",
            "min_rcf1_mps2",
            "peak_rcf2",
            "peak_rcf3",
            "max_abs_alpha_front_deg",
            "max_abs_alpha_rear_deg",
            "max_abs_roll_deg",
            "max_abs_roll_rate_dps",
            "max_abs_ay_mps2",
        ]
        .map(String::from)
        .to_vec();
        for i in 1..=4 {
            for m in ["min_fz", "max_fz", "min_fy", "max_fy"] {
                want.push(format!("{m}{i}_n"));
            }
        }
        assert_eq!(names, want);
        assert_eq!(N_PEAK_FIGURES, want.len());
        // A peak is always produced (a finite or infinite number, never None).
        let s = Summary::new();
        assert!(peak_figures().all(|f| f.value(&s).is_some()));
    }

    /// Every figure reads its own field: the table against the fields by hand (the
    /// list `Summary::peaks` built before the table, then the rest).
    #[test]
    fn figures_read_their_fields() {
        let mut s = Summary::new();
        let mut x = 0.0;
        let mut next = || {
            x += 1.0;
            x
        };
        s.peak_rcf1n = next();
        s.t_peak_rcf1n_s = next();
        s.min_rcf1_mps2 = next();
        s.peak_rcf2 = next();
        s.peak_rcf3 = next();
        s.t_peak_rcf3_s = next();
        s.max_abs_alpha_front_deg = next();
        s.max_abs_alpha_rear_deg = next();
        s.max_abs_roll_deg = next();
        s.max_abs_roll_rate_dps = next();
        s.max_abs_ay_mps2 = next();
        for i in 0..4 {
            s.min_fz_n[i] = next();
            s.max_fz_n[i] = next();
            s.min_fy_n[i] = next();
            s.max_fy_n[i] = next();
        }
        s.t_lift_off_s = [Some(next()), None, Some(next()), None];
        s.t_two_wheel_lift_s = Some(next());
        s.final_heading_deg = next();
        s.final_x_m = next();
        s.final_y_m = next();
        s.peak2_rcf1n = Some(next());
        s.t_peak2_rcf1n_s = Some(next());
        let mut want = vec![
            ("peak_rcf1n".to_string(), s.peak_rcf1n),
            ("min_rcf1_mps2".into(), s.min_rcf1_mps2),
            ("peak_rcf2".into(), s.peak_rcf2),
            ("peak_rcf3".into(), s.peak_rcf3),
            ("max_abs_alpha_front_deg".into(), s.max_abs_alpha_front_deg),
            ("max_abs_alpha_rear_deg".into(), s.max_abs_alpha_rear_deg),
            ("max_abs_roll_deg".into(), s.max_abs_roll_deg),
            ("max_abs_roll_rate_dps".into(), s.max_abs_roll_rate_dps),
            ("max_abs_ay_mps2".into(), s.max_abs_ay_mps2),
        ];
        for i in 0..4 {
            want.push((format!("min_fz{}_n", i + 1), s.min_fz_n[i]));
            want.push((format!("max_fz{}_n", i + 1), s.max_fz_n[i]));
            want.push((format!("min_fy{}_n", i + 1), s.min_fy_n[i]));
            want.push((format!("max_fy{}_n", i + 1), s.max_fy_n[i]));
        }
        assert_eq!(s.peaks(), want);
        let all: Vec<Option<f64>> = FIGURES.iter().map(|f| f.value(&s)).collect();
        let mut want: Vec<Option<f64>> = (1..=27).map(|v| Some(v as f64)).collect();
        want.extend([Some(28.0), None, Some(29.0), None]);
        want.extend((30..=35).map(|v| Some(v as f64)));
        assert_eq!(all, want);
    }

    #[test]
    fn cell_figures_exist_in_the_table() {
        for name in CELL_FIGURES {
            let f = figure(name).unwrap_or_else(|| panic!("{name} is not a figure"));
            assert!(f.cell && is_figure(name), "{name}");
        }
        assert_eq!(cell_figures().count(), CELL_FIGURES.len());
        assert_eq!(
            FIGURES.iter().filter(|f| f.cell).count(),
            CELL_FIGURES.len()
        );
        assert!(!is_figure("amplitude_deg") && figure("nope").is_none());
    }

    #[test]
    fn peak_scales_are_the_static_loads_and_rcf1_rest() {
        let v = Vehicle::default();
        let fzs = v.static_loads_n();
        let scales = peak_scales(&v);
        assert_eq!(scales.len(), N_PEAK_FIGURES);
        assert_eq!(scales[1], v.rcf1_reference());
        assert!(
            scales[..9]
                .iter()
                .enumerate()
                .all(|(i, &s)| i == 1 || s == 0.0)
        );
        for (i, f) in fzs.iter().enumerate() {
            assert!(scales[9 + 4 * i..13 + 4 * i].iter().all(|s| s == f));
        }
    }
}
