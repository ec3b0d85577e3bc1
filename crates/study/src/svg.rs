//! Minimal SVG charts (line plots, histograms, markers), written as text: no fonts, no
//! system libraries, so plots render on any machine built with nothing but cargo.

use std::fmt::Write;

/// Colour cycle (colour-blind-safe Okabe-Ito).
pub const COLOURS: [&str; 7] = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"];

/// What a chart draws.
#[derive(Debug, Clone, PartialEq)]
pub enum Layer {
    /// A polyline.
    Line {
        /// Legend name.
        name: String,
        /// x values.
        x: Vec<f64>,
        /// y values.
        y: Vec<f64>,
    },
    /// A shaded band between two curves (an interval).
    Band {
        /// Legend name.
        name: String,
        /// x values.
        x: Vec<f64>,
        /// Lower curve.
        lo: Vec<f64>,
        /// Upper curve.
        hi: Vec<f64>,
    },
    /// Histogram bars: bin edges (n + 1) and counts (n).
    Histogram {
        /// Legend name.
        name: String,
        /// Bin edges.
        edges: Vec<f64>,
        /// Counts per bin.
        counts: Vec<f64>,
    },
    /// A vertical marker line with a label (e.g. the paper's value).
    VLine {
        /// Label.
        name: String,
        /// Position.
        x: f64,
    },
}

/// A chart with axes, ticks, labels and a legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Layers, drawn in order.
    pub layers: Vec<Layer>,
    /// Equal scales on both axes (trajectories).
    pub equal_aspect: bool,
}

const W: f64 = 720.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 40.0;
const B: f64 = 55.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Round tick positions covering [lo, hi].
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl Chart {
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        let mut see = |x: f64, y: Option<f64>| {
            if x.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            if let Some(y) = y.filter(|y| y.is_finite()) {
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        };
        for l in &self.layers {
            match l {
                Layer::Line { x, y, .. } => x.iter().zip(y).for_each(|(a, b)| see(*a, Some(*b))),
                Layer::Band { x, lo, hi, .. } => {
                    x.iter().zip(lo).for_each(|(a, b)| see(*a, Some(*b)));
                    x.iter().zip(hi).for_each(|(a, b)| see(*a, Some(*b)));
                }
                Layer::Histogram { edges, counts, .. } => {
                    edges.iter().for_each(|e| see(*e, None));
                    counts.iter().for_each(|c| see(f64::NAN, Some(*c)));
                    see(f64::NAN, Some(0.0));
                }
                Layer::VLine { x, .. } => see(*x, None),
            }
        }
        if !x0.is_finite() {
            (x0, x1) = (0.0, 1.0);
        }
        if !y0.is_finite() {
            (y0, y1) = (0.0, 1.0);
        }
        if x1 == x0 {
            (x0, x1) = (x0 - 0.5, x1 + 0.5);
        }
        if y1 == y0 {
            (y0, y1) = (y0 - 0.5, y1 + 0.5);
        }
        let pad = 0.04 * (y1 - y0);
        (x0, x1, y0 - pad, y1 + pad)
    }

    /// Renders the chart as an SVG document.
    pub fn render(&self) -> String {
        let (mut x0, mut x1, mut y0, mut y1) = self.bounds();
        let (pw, ph) = (W - L - R, H - T - B);
        if self.equal_aspect {
            let (sx, sy) = ((x1 - x0) / pw, (y1 - y0) / ph);
            let s = sx.max(sy);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            (x0, x1, y0, y1) = (cx - 0.5 * s * pw, cx + 0.5 * s * pw, cy - 0.5 * s * ph, cy + 0.5 * s * ph);
        }
        let px = |x: f64| L + (x - x0) / (x1 - x0) * pw;
        let py = |y: f64| T + ph - (y - y0) / (y1 - y0) * ph;
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n"
        );
        let _ = writeln!(s, "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>", W / 2.0, esc(&self.title));
        for t in ticks(x0, x1) {
            let x = px(t);
            let _ = writeln!(s, "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#e0e0e0\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>", T + ph, T + ph + 16.0, fmt_tick(t));
        }
        for t in ticks(y0, y1) {
            let y = py(t);
            let _ = writeln!(s, "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#e0e0e0\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>", L + pw, L - 6.0, y + 4.0, fmt_tick(t));
        }
        let _ = writeln!(s, "<rect x=\"{L}\" y=\"{T}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#333\"/>");
        let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>", L + pw / 2.0, H - 12.0, esc(&self.x_label));
        let _ = writeln!(s, "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>", T + ph / 2.0, esc(&self.y_label));
        let mut legend = Vec::new();
        for (i, l) in self.layers.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            match l {
                Layer::Line { name, x, y } => {
                    let pts: Vec<String> = x
                        .iter()
                        .zip(y)
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b)))
                        .collect();
                    let _ = writeln!(s, "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\" points=\"{}\"/>", pts.join(" "));
                    legend.push((name.clone(), c, false));
                }
                Layer::Band { name, x, lo, hi } => {
                    let mut pts: Vec<String> = x.iter().zip(lo).map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b))).collect();
                    pts.extend(x.iter().zip(hi).rev().map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b))));
                    let _ = writeln!(s, "<polygon fill=\"{c}\" fill-opacity=\"0.2\" stroke=\"none\" points=\"{}\"/>", pts.join(" "));
                    legend.push((name.clone(), c, true));
                }
                Layer::Histogram { name, edges, counts } => {
                    for (k, n) in counts.iter().enumerate() {
                        let (a, b) = (px(edges[k]), px(edges[k + 1]));
                        let (top, base) = (py(*n), py(0.0));
                        let _ = writeln!(s, "<rect x=\"{a:.2}\" y=\"{top:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.6\" stroke=\"{c}\"/>", (b - a).max(0.5), (base - top).max(0.0));
                    }
                    legend.push((name.clone(), c, true));
                }
                Layer::VLine { name, x } => {
                    let xx = px(*x);
                    let _ = writeln!(s, "<line x1=\"{xx:.2}\" y1=\"{T}\" x2=\"{xx:.2}\" y2=\"{}\" stroke=\"{c}\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>", T + ph);
                    legend.push((name.clone(), c, false));
                }
            }
        }
        for (k, (name, c, filled)) in legend.iter().enumerate() {
            let y = T + 14.0 + 16.0 * k as f64;
            let x = L + pw - 180.0;
            if *filled {
                let _ = write!(s, "<rect x=\"{x}\" y=\"{}\" width=\"18\" height=\"10\" fill=\"{c}\" fill-opacity=\"0.5\"/>", y - 9.0);
            } else {
                let _ = write!(s, "<line x1=\"{x}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{c}\" stroke-width=\"2\"/>", y - 4.0, x + 18.0, y - 4.0);
            }
            let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">{}</text>", x + 24.0, esc(name));
        }
        s.push_str("</svg>\n");
        s
    }
}

/// Histogram of `values` with `bins` equal bins over their range.
pub fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, Vec<f64>) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if v.is_empty() {
        return (vec![0.0, 1.0], vec![0.0]);
    }
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, hi + 0.5) };
    let w = (hi - lo) / bins as f64;
    let edges: Vec<f64> = (0..=bins).map(|k| lo + k as f64 * w).collect();
    let mut counts = vec![0.0; bins];
    for x in v {
        let k = (((x - lo) / w) as usize).min(bins - 1);
        counts[k] += 1.0;
    }
    (edges, counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(0.63, 0.91);
        assert!(t.len() >= 3 && t[0] >= 0.63 && *t.last().unwrap() <= 0.91);
    }

    #[test]
    fn renders_well_formed_svg() {
        let (edges, counts) = histogram(&[1.0, 2.0, 2.5, 3.0], 3);
        assert_eq!(counts.iter().sum::<f64>(), 4.0);
        let c = Chart {
            title: "a < b & c".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            layers: vec![
                Layer::Histogram { name: "h".into(), edges, counts },
                Layer::VLine { name: "paper".into(), x: 2.2 },
                Layer::Line { name: "l".into(), x: vec![1.0, 2.0], y: vec![0.0, f64::NAN] },
            ],
            equal_aspect: false,
        };
        let svg = c.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("a &lt; b &amp; c") && !svg.contains("NaN"));
    }
}
