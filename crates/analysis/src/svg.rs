//! Minimal SVG charts (line plots, bands, histograms, markers; heat maps), written as
//! text: no fonts, no system libraries, so plots render on any machine built with
//! nothing but cargo.

use std::fmt::Write;

/// Colour cycle (colour-blind-safe Okabe-Ito).
pub const COLOURS: [&str; 7] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
];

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
    /// Named x ticks (position, text) instead of numeric ones (categorical axes).
    pub x_tick_labels: Vec<(f64, String)>,
    /// Colour index per layer (default: the layer's position), e.g. to draw a band in its
    /// line's colour.
    pub colours: Vec<usize>,
}

const W: f64 = 720.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 40.0;
const B: f64 = 55.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Round tick positions covering [lo, hi].
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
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
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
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
            (x0, x1, y0, y1) = (
                cx - 0.5 * s * pw,
                cx + 0.5 * s * pw,
                cy - 0.5 * s * ph,
                cy + 0.5 * s * ph,
            );
        }
        let px = |x: f64| L + (x - x0) / (x1 - x0) * pw;
        let py = |y: f64| T + ph - (y - y0) / (y1 - y0) * ph;
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n"
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>",
            W / 2.0,
            esc(&self.title)
        );
        let x_ticks: Vec<(f64, String)> = if self.x_tick_labels.is_empty() {
            ticks(x0, x1)
                .into_iter()
                .map(|t| (t, fmt_tick(t)))
                .collect()
        } else {
            self.x_tick_labels.clone()
        };
        for (t, text) in x_ticks {
            let x = px(t);
            let _ = writeln!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#e0e0e0\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                T + ph,
                T + ph + 16.0,
                esc(&text)
            );
        }
        for t in ticks(y0, y1) {
            let y = py(t);
            let _ = writeln!(
                s,
                "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#e0e0e0\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                L + pw,
                L - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            s,
            "<rect x=\"{L}\" y=\"{T}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#333\"/>"
        );
        axis_labels(&mut s, pw, ph, &self.x_label, &self.y_label);
        let mut legend = Vec::new();
        for (i, l) in self.layers.iter().enumerate() {
            let c = COLOURS[self.colours.get(i).copied().unwrap_or(i) % COLOURS.len()];
            match l {
                Layer::Line { name, x, y } => {
                    let pts: Vec<String> = x
                        .iter()
                        .zip(y)
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b)))
                        .collect();
                    let _ = writeln!(
                        s,
                        "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\" points=\"{}\"/>",
                        pts.join(" ")
                    );
                    legend.push((name.clone(), c, false));
                }
                Layer::Band { name, x, lo, hi } => {
                    let mut pts: Vec<String> = x
                        .iter()
                        .zip(lo)
                        .map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b)))
                        .collect();
                    pts.extend(
                        x.iter()
                            .zip(hi)
                            .rev()
                            .map(|(a, b)| format!("{:.2},{:.2}", px(*a), py(*b))),
                    );
                    let _ = writeln!(
                        s,
                        "<polygon fill=\"{c}\" fill-opacity=\"0.2\" stroke=\"none\" points=\"{}\"/>",
                        pts.join(" ")
                    );
                    legend.push((name.clone(), c, true));
                }
                Layer::Histogram {
                    name,
                    edges,
                    counts,
                } => {
                    for (k, n) in counts.iter().enumerate() {
                        let (a, b) = (px(edges[k]), px(edges[k + 1]));
                        let (top, base) = (py(*n), py(0.0));
                        let _ = writeln!(
                            s,
                            "<rect x=\"{a:.2}\" y=\"{top:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.6\" stroke=\"{c}\"/>",
                            (b - a).max(0.5),
                            (base - top).max(0.0)
                        );
                    }
                    legend.push((name.clone(), c, true));
                }
                Layer::VLine { name, x } => {
                    let xx = px(*x);
                    let _ = writeln!(
                        s,
                        "<line x1=\"{xx:.2}\" y1=\"{T}\" x2=\"{xx:.2}\" y2=\"{}\" stroke=\"{c}\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>",
                        T + ph
                    );
                    legend.push((name.clone(), c, false));
                }
            }
        }
        legend.retain(|(name, _, _)| !name.is_empty());
        for (k, (name, c, filled)) in legend.iter().enumerate() {
            let y = T + 14.0 + 16.0 * k as f64;
            let x = L + pw - 180.0;
            if *filled {
                let _ = write!(
                    s,
                    "<rect x=\"{x}\" y=\"{}\" width=\"18\" height=\"10\" fill=\"{c}\" fill-opacity=\"0.5\"/>",
                    y - 9.0
                );
            } else {
                let _ = write!(
                    s,
                    "<line x1=\"{x}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{c}\" stroke-width=\"2\"/>",
                    y - 4.0,
                    x + 18.0,
                    y - 4.0
                );
            }
            let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">{}</text>", x + 24.0, esc(name));
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A heat map: one coloured cell per (row, column) category, its value written in it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// Label of the columns' categories (x).
    pub x_label: String,
    /// Label of the rows' categories (y, first row at the top).
    pub y_label: String,
    /// Column categories.
    pub columns: Vec<String>,
    /// Row categories.
    pub rows: Vec<String>,
    /// values[row][column]; None or non-finite: a grey cell.
    pub values: Vec<Vec<Option<f64>>>,
    /// The value at the light end of the colour scale.
    pub lo: f64,
    /// The value at the dark end.
    pub hi: f64,
    /// Values shown as percentages (x 100, "%" in the cells and the scale).
    pub percent: bool,
}

/// A point of the sequential colour scale (viridis stops, reversed: light = low), t in [0, 1].
pub fn scale_colour(t: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, f64, f64); 5] = [
        (253.0, 231.0, 37.0),
        (94.0, 201.0, 98.0),
        (33.0, 145.0, 140.0),
        (59.0, 82.0, 139.0),
        (68.0, 1.0, 84.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl HeatMap {
    fn text(&self, v: f64) -> String {
        if self.percent {
            let p = 100.0 * v;
            if p == 0.0 || p >= 10.0 {
                format!("{p:.0}")
            } else {
                format!("{p:.1}")
            }
        } else {
            format!("{v:.3}")
        }
    }

    /// Renders the heat map as an SVG document.
    pub fn render(&self) -> String {
        let (pw, ph) = (W - L - R - 70.0, H - T - B);
        let (nc, nr) = (
            self.columns.len().max(1) as f64,
            self.rows.len().max(1) as f64,
        );
        let (cw, rh) = (pw / nc, ph / nr);
        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n"
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>",
            W / 2.0,
            esc(&self.title)
        );
        let span = if self.hi > self.lo {
            self.hi - self.lo
        } else {
            1.0
        };
        for (r, row) in self.rows.iter().enumerate() {
            let y = T + r as f64 * rh;
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                L - 6.0,
                y + rh / 2.0 + 4.0,
                esc(row)
            );
            for c in 0..self.columns.len() {
                let x = L + c as f64 * cw;
                let v = self
                    .values
                    .get(r)
                    .and_then(|v| v.get(c))
                    .copied()
                    .flatten()
                    .filter(|v| v.is_finite());
                let (fill, label, dark) = match v {
                    Some(v) => {
                        let t = (v - self.lo) / span;
                        let (cr, cg, cb) = scale_colour(t);
                        (format!("#{cr:02x}{cg:02x}{cb:02x}"), self.text(v), t > 0.55)
                    }
                    None => ("#d0d0d0".into(), "-".into(), false),
                };
                let _ = writeln!(
                    s,
                    "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cw:.1}\" height=\"{rh:.1}\" fill=\"{fill}\" stroke=\"white\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"{}\">{}</text>",
                    x + cw / 2.0,
                    y + rh / 2.0 + 4.0,
                    if dark { "white" } else { "black" },
                    esc(&label)
                );
            }
        }
        for (c, col) in self.columns.iter().enumerate() {
            let _ = writeln!(
                s,
                "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                L + (c as f64 + 0.5) * cw,
                T + ph + 16.0,
                esc(col)
            );
        }
        axis_labels(&mut s, pw, ph, &self.x_label, &self.y_label);
        // Colour bar.
        let bx = L + pw + 20.0;
        let steps = 20;
        for k in 0..steps {
            let t = 1.0 - (k as f64 + 0.5) / steps as f64;
            let (cr, cg, cb) = scale_colour(t);
            let _ = writeln!(
                s,
                "<rect x=\"{bx}\" y=\"{:.1}\" width=\"14\" height=\"{:.1}\" fill=\"#{cr:02x}{cg:02x}{cb:02x}\"/>",
                T + k as f64 * ph / steps as f64,
                ph / steps as f64 + 0.5
            );
        }
        let unit = if self.percent { " %" } else { "" };
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\">{}{unit}</text>",
            bx + 18.0,
            T + 10.0,
            self.text(self.hi)
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\">{}{unit}</text>",
            bx + 18.0,
            T + ph,
            self.text(self.lo)
        );
        s.push_str("</svg>\n");
        s
    }
}

/// Writes the x-axis label under and the y-axis label left of a plot area of `pw` x `ph`.
fn axis_labels(s: &mut String, pw: f64, ph: f64, x_label: &str, y_label: &str) {
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
        L + pw / 2.0,
        H - 12.0,
        esc(x_label)
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        T + ph / 2.0,
        esc(y_label)
    );
}

/// Histogram of `values` with `bins` equal bins over their range.
pub fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, Vec<f64>) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if v.is_empty() {
        return (vec![0.0, 1.0], vec![0.0]);
    }
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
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
                Layer::Histogram {
                    name: "h".into(),
                    edges,
                    counts,
                },
                Layer::VLine {
                    name: "paper".into(),
                    x: 2.2,
                },
                Layer::Line {
                    name: "l".into(),
                    x: vec![1.0, 2.0],
                    y: vec![0.0, f64::NAN],
                },
            ],
            ..Chart::default()
        };
        let svg = c.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("a &lt; b &amp; c") && !svg.contains("NaN"));
    }

    #[test]
    fn heat_map_cells_and_scale() {
        let h = HeatMap {
            title: "P".into(),
            columns: vec!["36".into(), "54".into()],
            rows: vec!["A".into(), "B".into()],
            values: vec![vec![Some(0.0), Some(0.005)], vec![Some(0.5), None]],
            lo: 0.0,
            hi: 1.0,
            percent: true,
            ..HeatMap::default()
        };
        let svg = h.render();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // One rect per cell (4), 20 colour-bar steps, the background.
        assert_eq!(svg.matches("<rect").count(), 4 + 20 + 1);
        assert!(
            svg.contains(">0.5</text>") && svg.contains(">50</text>") && svg.contains("#d0d0d0")
        );
        assert_eq!(scale_colour(0.0), (253, 231, 37));
        assert_eq!(scale_colour(1.0), (68, 1, 84));
    }
}
