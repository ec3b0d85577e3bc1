//! The rare-event section of the report (`[rare]` studies): per cell the subset
//! simulation's estimate, and the exceedance curve P(metric > t) over the levels'
//! thresholds with its 95 % band (lognormal with the level's CoV, as `rare_p_lo/hi`).

use std::fmt::Write;

use rollsweep_study::StudyError;
use rollsweep_study::rare::outputs::LEVELS;
use rollsweep_study::table::{BatchExt, read_parquet};

use crate::finished::Finished;
use crate::plots::Plots;
use crate::svg::{Chart, Layer};
use crate::text::slug;

/// Two-sided 95 % normal quantile.
const Z975: f64 = 1.959963984540054;

/// One cell's exceedance curve: thresholds, probabilities and their band.
#[derive(Debug, Default)]
struct Curve {
    t: Vec<f64>,
    p: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The section's Markdown (and its plot); empty for a study without `[rare]`.
pub(crate) fn rare_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    let Some(rare) = &f.plan.study.rare else {
        return Ok(String::new());
    };
    let n_cells = f.plan.cells.len();
    let mut curves: Vec<Curve> = (0..n_cells).map(|_| Curve::default()).collect();
    for b in read_parquet(&f.layout.dir().join(LEVELS))? {
        let (cell, t, p, cov) = (
            b.u64_col("cell")?,
            b.f64_col("threshold")?,
            b.f64_col("probability")?,
            b.f64_col("probability_cov")?,
        );
        for i in 0..b.num_rows() {
            let (Some(t), Some(p)) = (t[i], p[i]) else {
                continue;
            };
            let s = cov[i].map_or(0.0, |c| (1.0 + c * c).ln().sqrt());
            let c = &mut curves[cell[i] as usize];
            c.t.push(t);
            c.p.push(p);
            c.lo.push(p * (-Z975 * s).exp());
            c.hi.push(p * (Z975 * s).exp());
        }
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### Rare events: P({} > {})\n",
        rare.metric, rare.threshold
    );
    let _ = writeln!(
        md,
        "Subset simulation (Au & Beck 2001) with adaptive conditional sampling: {} samples per level, level probability {}, at most {} levels. Level 0 is the crude study (jobs.parquet); 95 % intervals are lognormal with the CoV, which includes the chains' correlation. Cells on a deterministic road have no probability to estimate.\n",
        rare.samples_per_level, rare.level_probability, rare.max_levels
    );
    let _ = writeln!(md, "| cell | P | 95 % interval | CoV | levels | runs |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let mut cols: Vec<Vec<Option<f64>>> = vec![Vec::new(); 4];
    let mut counts: Vec<Vec<u64>> = vec![Vec::new(); 2];
    for b in read_parquet(&f.layout.cells())? {
        for (v, name) in cols
            .iter_mut()
            .zip(["rare_p", "rare_p_lo", "rare_p_hi", "rare_cov"])
        {
            v.extend(b.f64_col(name)?);
        }
        for (v, name) in counts.iter_mut().zip(["rare_levels", "rare_runs"]) {
            // Null (a deterministic cell) reads as 0 here; such rows are skipped below.
            v.extend(b.u64_col(name)?);
        }
    }
    let e = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.3e}"));
    for (c, cell) in f.plan.cells.iter().enumerate() {
        if !cell.stochastic {
            continue;
        }
        let _ = writeln!(
            md,
            "| `{}` | {} | [{}, {}] | {} | {} | {} |",
            cell.key,
            e(cols[0][c]),
            e(cols[1][c]),
            e(cols[2][c]),
            cols[3][c].map_or("-".into(), |x| format!("{x:.3}")),
            counts[0][c],
            counts[1][c]
        );
    }
    md.push('\n');

    let mut layers = Vec::new();
    let mut colours = Vec::new();
    for (c, curve) in curves.iter().enumerate().filter(|(_, c)| !c.t.is_empty()) {
        let k = colours.len() / 2;
        layers.push(Layer::Band {
            name: String::new(),
            x: curve.t.clone(),
            lo: curve.lo.clone(),
            hi: curve.hi.clone(),
        });
        layers.push(Layer::Line {
            name: f.plan.cells[c].key.clone(),
            x: curve.t.clone(),
            y: curve.p.clone(),
        });
        colours.extend([k, k]);
    }
    if !layers.is_empty() {
        let chart = Chart {
            title: format!("P({} > t), subset simulation levels", rare.metric),
            x_label: format!("t ({})", rare.metric),
            y_label: "P(metric > t), log axis (95 % band)".into(),
            layers,
            colours,
            log_y: true,
            ..Chart::default()
        };
        let name = format!("{}-rare-exceedance.svg", slug(&f.plan.study.name));
        let link = plots.write(&name, &chart.render())?;
        let _ = writeln!(md, "![exceedance curve]({link})\n");
    }
    Ok(md)
}
