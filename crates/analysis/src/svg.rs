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
    /// A scatter: one round marker per point.
    Points {
        /// Legend name.
        name: String,
        /// x values.
        x: Vec<f64>,
        /// y values.
        y: Vec<f64>,
    },
    /// Bars from 0 to `y` centred at `x`, each with an interval whisker `lo..hi`
    /// (non-finite: no whisker, no bar).
    Bars {
        /// Legend name.
        name: String,
        /// Bar centres.
        x: Vec<f64>,
        /// Bar heights.
        y: Vec<f64>,
        /// Lower ends of the intervals.
        lo: Vec<f64>,
        /// Upper ends of the intervals.
        hi: Vec<f64>,
        /// Bar width, in x units.
        width: f64,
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
    /// Named x ticks (position, text) instead of numeric ones (categorical axes); when
    /// they do not fit side by side, every k-th is written.
    pub x_tick_labels: Vec<(f64, String)>,
    /// Colour index per layer (default: the layer's position), e.g. to draw a band in its
    /// line's colour. Indices past the colour cycle get a dash pattern, so no two
    /// series look alike.
    pub colours: Vec<usize>,
    /// Per layer: draw the line dashed (e.g. the second track of a pair in one colour).
    pub dashed: Vec<bool>,
    /// A logarithmic y axis (probabilities near 0); values at or below zero are drawn
    /// at the axis' floor, the decade below the smallest positive value.
    pub log_y: bool,
}

/// The base size of every chart \[px\]; a legend that does not fit inside the plot area
/// without covering data goes right of it, and the image widens.
const W: f64 = 720.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 40.0;
const B: f64 = 55.0;
/// Font sizes \[px\] and the width of one character as a share of the font size: an
/// upper bound for sans-serif text (used to place text, and by tests to check it).
pub const FONT: f64 = 12.0;
/// Title font size \[px\].
pub const TITLE_FONT: f64 = 15.0;
/// Width of a character per px of font size.
pub const CHAR_EM: f64 = 0.6;
/// Dash patterns by style index (see [`Chart::colours`]).
const DASHES: [&str; 4] = ["", "6 3", "2 2", "9 3 2 3"];

/// A box in image pixels: x0 <= x1, y0 <= y1 (y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boxed {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl Boxed {
    /// Whether the two boxes share interior points.
    pub fn overlaps(&self, o: &Boxed) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether the segment (a, b) passes through the box (Liang-Barsky clipping).
    pub fn hit_by_segment(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

/// The box of a text of `chars` characters at (x, y) (the baseline), anchored `anchor`
/// (`start`, `middle`, `end`), with font size `font`.
pub fn text_box(x: f64, y: f64, chars: usize, anchor: &str, font: f64) -> Boxed {
    let w = chars as f64 * CHAR_EM * font;
    let x0 = match anchor {
        "middle" => x - w / 2.0,
        "end" => x - w,
        _ => x,
    };
    Boxed {
        x0,
        y0: y - 0.8 * font,
        x1: x0 + w,
        y1: y + 0.25 * font,
    }
}

/// What a chart drew where: the plotted data, in image pixels (for placing the legend,
/// and for tests).
#[derive(Debug, Clone, Default)]
struct Drawn {
    segments: Vec<((f64, f64), (f64, f64))>,
    boxes: Vec<Boxed>,
}

impl Drawn {
    fn covers(&self, b: &Boxed) -> bool {
        self.boxes.iter().any(|d| d.overlaps(b))
            || self.segments.iter().any(|(p, q)| b.hit_by_segment(*p, *q))
    }
}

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

/// Ticks of a log10 axis spanning [lo, hi] in log10 units: the decades, and 2 and 5
/// times them when there are fewer than three decades.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.floor() as i32, hi.ceil() as i32);
    let mults: &[f64] = if b - a < 3 { &[1.0, 2.0, 5.0] } else { &[1.0] };
    let mut out = Vec::new();
    for k in a..=b {
        for m in mults {
            let t = (m * 10f64.powi(k)).log10();
            if t >= lo - 1e-9 && t <= hi + 1e-9 {
                out.push(t);
            }
        }
    }
    out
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

/// One legend entry: name, colour, filled (a swatch) or a line with a dash pattern.
struct Entry {
    name: String,
    colour: &'static str,
    filled: bool,
    dash: &'static str,
}

impl Chart {
    /// The colour and dash pattern of layer `i`.
    fn style(&self, i: usize) -> (&'static str, &'static str) {
        let c = self.colours.get(i).copied().unwrap_or(i);
        let dashed = self.dashed.get(i).copied().unwrap_or(false);
        let style = (c / COLOURS.len()) * 2 + usize::from(dashed);
        (COLOURS[c % COLOURS.len()], DASHES[style % DASHES.len()])
    }

    /// The floor of a log y axis: the decade below the smallest positive value.
    fn log_floor(&self) -> f64 {
        let mut min = f64::INFINITY;
        let mut see = |y: f64| {
            if y > 0.0 && y.is_finite() {
                min = min.min(y);
            }
        };
        for l in &self.layers {
            match l {
                Layer::Line { y, .. } => y.iter().for_each(|v| see(*v)),
                Layer::Band { lo, hi, .. } => lo.iter().chain(hi).for_each(|v| see(*v)),
                Layer::Histogram { counts, .. } => counts.iter().for_each(|v| see(*v)),
                Layer::VLine { .. } => {}
                Layer::Points { y, .. } => y.iter().for_each(|v| see(*v)),
                Layer::Bars { y, lo, hi, .. } => y.iter().chain(lo).chain(hi).for_each(|v| see(*v)),
            }
        }
        if min.is_finite() {
            10f64.powf(min.log10().floor())
        } else {
            1.0
        }
    }

    /// A y value in axis units (log10 on a log axis).
    fn y_axis(&self, y: f64, floor: f64) -> f64 {
        if self.log_y {
            if y.is_finite() {
                y.max(floor).log10()
            } else {
                y
            }
        } else {
            y
        }
    }

    fn bounds(&self) -> (f64, f64, f64, f64) {
        let floor = self.log_floor();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let mut has_marker = false;
        let mut see = |x: f64, y: Option<f64>| {
            if x.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            if let Some(y) = y.map(|y| self.y_axis(y, floor)).filter(|y| y.is_finite()) {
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
                Layer::VLine { x, .. } => {
                    has_marker = true;
                    see(*x, None);
                }
                Layer::Points { x, y, .. } => x.iter().zip(y).for_each(|(a, b)| see(*a, Some(*b))),
                Layer::Bars {
                    x,
                    y,
                    lo,
                    hi,
                    width,
                    ..
                } => {
                    for i in 0..x.len() {
                        see(x[i] - 0.5 * width, Some(y[i]));
                        see(x[i] + 0.5 * width, Some(lo[i]));
                        see(f64::NAN, Some(hi[i]));
                    }
                    see(f64::NAN, Some(0.0));
                }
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
        // A marker (the paper's value) at the end of the range would sit on the frame.
        let xpad = if has_marker { 0.04 * (x1 - x0) } else { 0.0 };
        let pad = 0.04 * (y1 - y0);
        (x0 - xpad, x1 + xpad, y0 - pad, y1 + pad)
    }

    /// Renders the chart as an SVG document. Text carries a class (`title`,
    /// `axis-label`, `tick`, `legend`), the data `class="data"`, so tests can check the
    /// layout from the document alone.
    pub fn render(&self) -> String {
        let floor = self.log_floor();
        let (mut x0, mut x1, mut y0, mut y1) = self.bounds();
        if !self.x_tick_labels.is_empty() {
            // Categories: half a category's room at either end for their names.
            for (t, _) in &self.x_tick_labels {
                (x0, x1) = (x0.min(*t - 0.5), x1.max(*t + 0.5));
            }
        }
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
        let py = |y: f64| T + ph - (self.y_axis(y, floor) - y0) / (y1 - y0) * ph;
        // The data first, into a buffer, recording where it went.
        let mut body = String::new();
        let mut drawn = Drawn::default();
        let mut legend: Vec<Entry> = Vec::new();
        for (i, l) in self.layers.iter().enumerate() {
            let (c, dash) = self.style(i);
            let dash_attr = if dash.is_empty() {
                String::new()
            } else {
                format!(" stroke-dasharray=\"{dash}\"")
            };
            match l {
                Layer::Line { name, x, y } => {
                    let pts: Vec<(f64, f64)> = x
                        .iter()
                        .zip(y)
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                        .map(|(a, b)| (px(*a), py(*b)))
                        .collect();
                    drawn.segments.extend(pts.windows(2).map(|w| (w[0], w[1])));
                    if let [p] = pts.as_slice() {
                        drawn.segments.push((*p, *p));
                    }
                    let text: Vec<String> =
                        pts.iter().map(|(a, b)| format!("{a:.2},{b:.2}")).collect();
                    let _ = writeln!(
                        body,
                        "<polyline class=\"data\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.5\"{dash_attr} points=\"{}\"/>",
                        text.join(" ")
                    );
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: false,
                        dash,
                    });
                }
                Layer::Band { name, x, lo, hi } => {
                    let low: Vec<(f64, f64)> =
                        x.iter().zip(lo).map(|(a, b)| (px(*a), py(*b))).collect();
                    let high: Vec<(f64, f64)> =
                        x.iter().zip(hi).map(|(a, b)| (px(*a), py(*b))).collect();
                    // Each stretch between two x values, by its bounding box.
                    for k in 0..low.len().saturating_sub(1) {
                        let q = [low[k], low[k + 1], high[k], high[k + 1]];
                        let fin = q.iter().all(|p| p.0.is_finite() && p.1.is_finite());
                        if fin {
                            drawn.boxes.push(Boxed {
                                x0: q.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
                                x1: q.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
                                y0: q.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
                                y1: q.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max),
                            });
                        }
                    }
                    if let ([a], [b]) = (low.as_slice(), high.as_slice()) {
                        drawn.segments.push((*a, *b));
                    }
                    let pts: Vec<String> = low
                        .iter()
                        .chain(high.iter().rev())
                        .map(|(a, b)| format!("{a:.2},{b:.2}"))
                        .collect();
                    let _ = writeln!(
                        body,
                        "<polygon class=\"data\" fill=\"{c}\" fill-opacity=\"0.2\" stroke=\"none\" points=\"{}\"/>",
                        pts.join(" ")
                    );
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: true,
                        dash: "",
                    });
                }
                Layer::Histogram {
                    name,
                    edges,
                    counts,
                } => {
                    for (k, n) in counts.iter().enumerate() {
                        let (a, b) = (px(edges[k]), px(edges[k + 1]));
                        let (top, base) = (py(*n), py(0.0));
                        let (w, h) = ((b - a).max(0.5), (base - top).max(0.0));
                        if *n > 0.0 {
                            drawn.boxes.push(Boxed {
                                x0: a,
                                y0: top,
                                x1: a + w,
                                y1: top + h,
                            });
                        }
                        let _ = writeln!(
                            body,
                            "<rect class=\"data\" x=\"{a:.2}\" y=\"{top:.2}\" width=\"{w:.2}\" height=\"{h:.2}\" fill=\"{c}\" fill-opacity=\"0.45\" stroke=\"{c}\"/>"
                        );
                    }
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: true,
                        dash: "",
                    });
                }
                Layer::VLine { name, x } => {
                    let xx = px(*x);
                    drawn.segments.push(((xx, T), (xx, T + ph)));
                    let _ = writeln!(
                        body,
                        "<line class=\"data\" x1=\"{xx:.2}\" y1=\"{T}\" x2=\"{xx:.2}\" y2=\"{}\" stroke=\"{c}\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>",
                        T + ph
                    );
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: false,
                        dash: "6 3",
                    });
                }
                Layer::Points { name, x, y } => {
                    for (a, b) in x
                        .iter()
                        .zip(y)
                        .filter(|(a, b)| a.is_finite() && b.is_finite())
                    {
                        let (cx, cy) = (px(*a), py(*b));
                        drawn.boxes.push(Boxed {
                            x0: cx - 2.5,
                            y0: cy - 2.5,
                            x1: cx + 2.5,
                            y1: cy + 2.5,
                        });
                        let _ = writeln!(
                            body,
                            "<circle class=\"data\" cx=\"{cx:.2}\" cy=\"{cy:.2}\" r=\"2.5\" fill=\"{c}\" fill-opacity=\"0.6\" stroke=\"none\"/>"
                        );
                    }
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: true,
                        dash: "",
                    });
                }
                Layer::Bars {
                    name,
                    x,
                    y,
                    lo,
                    hi,
                    width,
                } => {
                    for i in 0..x.len() {
                        if !(x[i].is_finite() && y[i].is_finite()) {
                            continue;
                        }
                        let (a, b) = (px(x[i] - 0.5 * width), px(x[i] + 0.5 * width));
                        let (top, base) = (py(y[i]).min(py(0.0)), py(y[i]).max(py(0.0)));
                        drawn.boxes.push(Boxed {
                            x0: a,
                            y0: top,
                            x1: b,
                            y1: base,
                        });
                        let _ = writeln!(
                            body,
                            "<rect class=\"data\" x=\"{a:.2}\" y=\"{top:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{c}\" fill-opacity=\"0.55\" stroke=\"{c}\"/>",
                            (b - a).max(0.5),
                            base - top
                        );
                        if lo[i].is_finite() && hi[i].is_finite() {
                            let (xm, y0w, y1w) = (px(x[i]), py(lo[i]), py(hi[i]));
                            let cap = 0.25 * (b - a);
                            drawn.segments.push(((xm, y0w), (xm, y1w)));
                            let _ = writeln!(
                                body,
                                "<path class=\"data\" d=\"M{xm:.2},{y0w:.2}V{y1w:.2}M{:.2},{y0w:.2}H{:.2}M{:.2},{y1w:.2}H{:.2}\" stroke=\"#202020\" stroke-width=\"1.2\" fill=\"none\"/>",
                                xm - cap,
                                xm + cap,
                                xm - cap,
                                xm + cap
                            );
                        }
                    }
                    legend.push(Entry {
                        name: name.clone(),
                        colour: c,
                        filled: true,
                        dash: "",
                    });
                }
            }
        }
        legend.retain(|e| !e.name.is_empty());
        // The legend: the first corner of the plot area where it covers no data, else
        // right of the plot (the image widens).
        let chars = legend
            .iter()
            .map(|e| e.name.chars().count())
            .max()
            .unwrap_or(0);
        let (lw, lh) = (
            30.0 + chars as f64 * CHAR_EM * FONT + 6.0,
            16.0 * legend.len() as f64 + 6.0,
        );
        let m = 6.0;
        let corners = [
            (L + pw - lw - m, T + m),
            (L + m, T + m),
            (L + pw - lw - m, T + ph - lh - m),
            (L + m, T + ph - lh - m),
        ];
        let fits = |(x, y): (f64, f64)| {
            let b = Boxed {
                x0: x,
                y0: y,
                x1: x + lw,
                y1: y + lh,
            };
            x >= L && x + lw <= L + pw && y >= T && y + lh <= T + ph && !drawn.covers(&b)
        };
        let inside = corners.into_iter().find(|c| fits(*c));
        let (lx, ly, width) = match inside {
            _ if legend.is_empty() => (0.0, 0.0, W),
            Some((x, y)) => (x, y, W),
            None => (L + pw + 12.0, T, (L + pw + 12.0 + lw + m).max(W)),
        };
        let title_w = self.title.chars().count() as f64 * CHAR_EM * TITLE_FONT + 20.0;
        let width = width.max(title_w);
        let height = H.max(ly + lh + m);

        let mut s = String::new();
        let _ = write!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"{FONT}\">\n<rect width=\"{width}\" height=\"{height}\" fill=\"white\"/>\n"
        );
        let _ = writeln!(
            s,
            "<text class=\"title\" x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"{TITLE_FONT}\">{}</text>",
            width / 2.0,
            esc(&self.title)
        );
        let x_ticks: Vec<(f64, String)> = if self.x_tick_labels.is_empty() {
            ticks(x0, x1)
                .into_iter()
                .map(|t| (t, fmt_tick(t)))
                .collect()
        } else {
            // Every k-th name, so that they do not run into each other.
            let widest = self
                .x_tick_labels
                .iter()
                .map(|(_, t)| t.chars().count())
                .max()
                .unwrap_or(1) as f64
                * CHAR_EM
                * FONT
                + 6.0;
            let spacing = pw / self.x_tick_labels.len().max(1) as f64;
            let every = (widest / spacing).ceil().max(1.0) as usize;
            self.x_tick_labels.iter().step_by(every).cloned().collect()
        };
        // A name is kept inside the image, and left out where it would run into the
        // one before.
        let mut last_right = f64::NEG_INFINITY;
        for (t, text) in x_ticks {
            let x = px(t);
            let half = text.chars().count() as f64 * CHAR_EM * FONT / 2.0;
            let tx = x.clamp(half + 2.0, width - half - 2.0);
            let _ = write!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#e0e0e0\"/>",
                T + ph
            );
            if tx - half < last_right + 4.0 {
                s.push('\n');
                continue;
            }
            last_right = tx + half;
            let _ = writeln!(
                s,
                "<text class=\"tick\" x=\"{tx:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                T + ph + 16.0,
                esc(&text)
            );
        }
        let y_ticks: Vec<(f64, String)> = if self.log_y {
            log_ticks(y0, y1)
                .into_iter()
                .map(|t| (t, fmt_tick(10f64.powf(t))))
                .collect()
        } else {
            ticks(y0, y1)
                .into_iter()
                .map(|t| (t, fmt_tick(t)))
                .collect()
        };
        for (t, text) in y_ticks {
            let y = T + ph - (t - y0) / (y1 - y0) * ph;
            let _ = writeln!(
                s,
                "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#e0e0e0\"/><text class=\"tick\" x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                L + pw,
                L - 6.0,
                y + 4.0,
                text
            );
        }
        let _ = writeln!(
            s,
            "<rect x=\"{L}\" y=\"{T}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#333\"/>"
        );
        axis_labels(&mut s, pw, ph, &self.x_label, &self.y_label);
        s.push_str(&body);
        if !legend.is_empty() {
            let _ = writeln!(
                s,
                "<g class=\"legend\"><rect x=\"{lx:.1}\" y=\"{ly:.1}\" width=\"{lw:.1}\" height=\"{lh:.1}\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#bbb\"/>"
            );
            for (k, e) in legend.iter().enumerate() {
                let y = ly + 16.0 * (k + 1) as f64 - 1.0;
                let x = lx + 6.0;
                if e.filled {
                    let _ = write!(
                        s,
                        "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"18\" height=\"10\" fill=\"{}\" fill-opacity=\"0.5\"/>",
                        y - 9.0,
                        e.colour
                    );
                } else {
                    let dash = if e.dash.is_empty() {
                        String::new()
                    } else {
                        format!(" stroke-dasharray=\"{}\"", e.dash)
                    };
                    let _ = write!(
                        s,
                        "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/>",
                        y - 4.0,
                        x + 18.0,
                        y - 4.0,
                        e.colour
                    );
                }
                let _ = writeln!(
                    s,
                    "<text class=\"legend\" x=\"{:.1}\" y=\"{y:.1}\">{}</text>",
                    x + 24.0,
                    esc(&e.name)
                );
            }
            s.push_str("</g>\n");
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
    /// hatched[row][column]: a cell outside the model's range, drawn with diagonal
    /// hatching and explained under the map (empty: none).
    pub hatched: Vec<Vec<bool>>,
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

    fn is_hatched(&self, r: usize, c: usize) -> bool {
        self.hatched.get(r).and_then(|h| h.get(c)) == Some(&true)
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
        if self.hatched.iter().flatten().any(|h| *h) {
            s.push_str("<defs><pattern id=\"outside\" width=\"8\" height=\"8\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\"><line x1=\"0\" y1=\"0\" x2=\"0\" y2=\"8\" stroke=\"#202020\" stroke-width=\"2\" stroke-opacity=\"0.55\"/></pattern></defs>\n");
        }
        let _ = writeln!(
            s,
            "<text class=\"title\" x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"{TITLE_FONT}\">{}</text>",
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
                "<text class=\"tick\" x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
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
                    "<rect class=\"data\" x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cw:.1}\" height=\"{rh:.1}\" fill=\"{fill}\" stroke=\"white\"/>"
                );
                if self.is_hatched(r, c) {
                    let _ = writeln!(
                        s,
                        "<rect class=\"hatched\" x=\"{x:.1}\" y=\"{y:.1}\" width=\"{cw:.1}\" height=\"{rh:.1}\" fill=\"url(#outside)\" stroke=\"white\"/>"
                    );
                }
                let _ = writeln!(
                    s,
                    "<text class=\"cell-value\" x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"{}\">{}</text>",
                    x + cw / 2.0,
                    y + rh / 2.0 + 4.0,
                    if dark { "white" } else { "black" },
                    esc(&label)
                );
            }
        }
        if self.hatched.iter().flatten().any(|h| *h) {
            let _ = writeln!(
                s,
                "<text class=\"note\" x=\"{}\" y=\"37\" text-anchor=\"middle\" font-size=\"11\">hatched: more than 5 % of the cell's jobs outside the model's range (see the report)</text>",
                W / 2.0
            );
        }
        for (c, col) in self.columns.iter().enumerate() {
            let _ = writeln!(
                s,
                "<text class=\"tick\" x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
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
            "<text class=\"tick\" x=\"{}\" y=\"{}\">{}{unit}</text>",
            bx + 18.0,
            T + 10.0,
            self.text(self.hi)
        );
        let _ = writeln!(
            s,
            "<text class=\"tick\" x=\"{}\" y=\"{}\">{}{unit}</text>",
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
        "<text class=\"axis-label\" x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
        L + pw / 2.0,
        H - 12.0,
        esc(x_label)
    );
    let (x, y) = (16.0, T + ph / 2.0);
    let _ = writeln!(
        s,
        "<text class=\"axis-label\" x=\"{x}\" y=\"{y}\" transform=\"rotate(-90 {x} {y})\" text-anchor=\"middle\">{}</text>",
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

/// A histogram that reads at a glance, and what it leaves out.
#[derive(Debug, Clone, PartialEq)]
pub struct Clipped {
    /// Bin edges (bins + 1).
    pub edges: Vec<f64>,
    /// Counts per bin.
    pub counts: Vec<f64>,
    /// Values below the first edge, not drawn.
    pub below: usize,
    /// Values above the last edge, not drawn.
    pub above: usize,
}

/// `v` to four significant digits (`2653`, `0.8144`), for a sentence.
fn sig4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let d = (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{v:.d$}")
}

impl Clipped {
    /// What the legend says: `n realisations`, and how many lie outside the bins.
    pub fn legend(&self, n: usize) -> String {
        let mut s = format!("{n} realisations");
        let last = self.edges.last().copied().unwrap_or(0.0);
        if self.below > 0 {
            s += &format!(
                "; {} below {} not shown",
                self.below,
                fmt_tick(self.edges[0])
            );
        }
        if self.above > 0 {
            s += &format!("; {} above {} not shown", self.above, sig4(last));
        }
        s
    }
}

/// [`histogram`] over the range inside Tukey's far-out fences (3 interquartile ranges
/// past the quartiles) when values lie beyond them: a heavy tail (class E's load
/// transfer reaches 1e6 %) would otherwise squash every other value into one bin. The
/// values outside are counted, for the legend to say.
pub fn histogram_clipped(values: &[f64], bins: usize) -> Clipped {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    if v.len() < 4 {
        let (edges, counts) = histogram(&v, bins);
        return Clipped {
            edges,
            counts,
            below: 0,
            above: 0,
        };
    }
    let q = |p: f64| rollsweep_study::stats::quantile_sorted(&v, p);
    let (q1, q3) = (q(0.25), q(0.75));
    let iqr = q3 - q1;
    let (lo, hi) = (q1 - 3.0 * iqr, q3 + 3.0 * iqr);
    let inside: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| iqr <= 0.0 || (lo..=hi).contains(x))
        .collect();
    let below = v.iter().filter(|x| iqr > 0.0 && **x < lo).count();
    let above = v.iter().filter(|x| iqr > 0.0 && **x > hi).count();
    let (edges, counts) = histogram(&inside, bins);
    Clipped {
        edges,
        counts,
        below,
        above,
    }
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
    fn sentences_round_to_four_significant_digits() {
        assert_eq!(
            (sig4(2652.6484), sig4(0.81443), sig4(-12.345)),
            ("2653".into(), "0.8144".into(), "-12.35".into())
        );
    }

    #[test]
    fn a_heavy_tail_is_clipped_and_counted() {
        let mut v: Vec<f64> = (0..100).map(|i| 1.0 + 0.01 * i as f64).collect();
        v.extend([1e6, 3.9e6]);
        let h = histogram_clipped(&v, 10);
        assert_eq!((h.below, h.above), (0, 2));
        assert_eq!(h.counts.iter().sum::<f64>(), 100.0);
        assert!(*h.edges.last().unwrap() < 2.0, "{:?}", h.edges);
        assert_eq!(
            h.legend(102),
            format!(
                "102 realisations; 2 above {} not shown",
                sig4(*h.edges.last().unwrap())
            )
        );
        // Nothing outside the fences: the plain histogram.
        let plain: Vec<f64> = (0..50).map(f64::from).collect();
        let h = histogram_clipped(&plain, 5);
        assert_eq!(
            (h.below, h.above, h.edges.clone()),
            (0, 0, histogram(&plain, 5).0)
        );
    }

    /// The legend goes where it covers no data: inside when a corner is free, right of
    /// the plot (a wider image) when the data fill every corner.
    #[test]
    fn the_legend_avoids_the_data() {
        let line = |y: Vec<f64>| Layer::Line {
            name: "a fairly long legend entry".into(),
            x: (0..y.len()).map(|i| i as f64).collect(),
            y,
        };
        let falling = Chart {
            layers: vec![line((0..50).map(|i| 50.0 - i as f64).collect())],
            ..Chart::default()
        };
        let svg = falling.render();
        assert!(svg.contains("width=\"720\""), "a free corner: no widening");
        // A line through all four corners.
        let zigzag = Chart {
            layers: vec![line(
                (0..200)
                    .map(|i| if (i / 10) % 2 == 0 { 0.0 } else { 10.0 })
                    .collect(),
            )],
            ..Chart::default()
        };
        let svg = zigzag.render();
        assert!(
            !svg.contains("width=\"720\""),
            "no free corner: the legend goes outside"
        );
    }

    /// A paper value at (or past) the end of the data is drawn inside the frame, not on it.
    #[test]
    fn a_marker_at_the_end_of_the_data_is_inside_the_frame() {
        let (edges, counts) = histogram(&[1.0, 2.0, 3.0], 3);
        let c = Chart {
            layers: vec![
                Layer::Histogram {
                    name: "h".into(),
                    edges,
                    counts,
                },
                Layer::VLine {
                    name: "paper 5".into(),
                    x: 5.0,
                },
            ],
            ..Chart::default()
        };
        let svg = c.render();
        let line = svg
            .lines()
            .find(|l| l.contains("stroke-dasharray=\"6 3\"") && l.starts_with("<line class"))
            .unwrap();
        let x: f64 = line
            .split("x1=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(x > L + 5.0 && x < W - R - 5.0, "{x}");
    }

    #[test]
    fn series_past_the_colour_cycle_are_dashed() {
        let c = Chart {
            dashed: vec![false, true],
            ..Chart::default()
        };
        assert_eq!(c.style(0), (COLOURS[0], ""));
        assert_eq!(c.style(1), (COLOURS[1], "6 3"));
        assert_eq!(c.style(COLOURS.len()), (COLOURS[0], "2 2"));
        assert_ne!(c.style(2), c.style(2 + COLOURS.len()));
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
