//! Every plot of the paper studies, the Monte Carlo study and a study without a
//! `[report]` table reads at a glance (issue 25): text inside the image, the legend and
//! the title and axis labels off the plotted data and off each other, no two legend
//! entries drawn alike. Checked from the SVG documents alone (roxmltree), with the text
//! extent of `svg::text_box` (an upper bound of a sans-serif character's width).

use std::path::{Path, PathBuf};

use rollsweep_analysis::report::write_report;
use rollsweep_analysis::svg::{Boxed, FONT, text_box};
use rollsweep_study::run::execute;
use rollsweep_study::{Plan, RunOptions, Silent, StudyFile};

/// What one SVG draws, in image pixels.
struct Page {
    file: String,
    width: f64,
    height: f64,
    /// (class, text, box) of every text element.
    texts: Vec<(String, String, Boxed)>,
    /// Data segments (polylines, polygon edges, marker lines).
    segments: Vec<((f64, f64), (f64, f64))>,
    /// Data boxes (histogram bars, heat-map cells).
    boxes: Vec<Boxed>,
    /// Data polygons (bands), by their vertices.
    polygons: Vec<Vec<(f64, f64)>>,
    /// The legend's frame, and its entries' (stroke, dash) for line entries.
    legend: Option<Boxed>,
    legend_styles: Vec<(String, String)>,
}

fn num(n: &roxmltree::Node, a: &str) -> f64 {
    n.attribute(a)
        .unwrap_or_else(|| panic!("<{}> without {a}", n.tag_name().name()))
        .parse()
        .unwrap()
}

fn points(text: &str) -> Vec<(f64, f64)> {
    text.split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

fn read_page(path: &Path) -> Page {
    let text = std::fs::read_to_string(path).unwrap();
    let doc =
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let root = doc.root_element();
    let mut page = Page {
        file: path.file_name().unwrap().to_string_lossy().into_owned(),
        width: num(&root, "width"),
        height: num(&root, "height"),
        texts: Vec::new(),
        segments: Vec::new(),
        boxes: Vec::new(),
        polygons: Vec::new(),
        legend: None,
        legend_styles: Vec::new(),
    };
    for n in doc.descendants().filter(|n| n.is_element()) {
        let class = n.attribute("class").unwrap_or("");
        let in_legend = n
            .ancestors()
            .any(|a| a.attribute("class") == Some("legend") && a.tag_name().name() == "g");
        match n.tag_name().name() {
            "text" => {
                let content: String = n
                    .children()
                    .filter(|c| c.is_text())
                    .filter_map(|c| c.text())
                    .collect();
                let font = n
                    .attribute("font-size")
                    .map_or(FONT, |f| f.parse().unwrap());
                let (x, y) = (num(&n, "x"), num(&n, "y"));
                let anchor = n.attribute("text-anchor").unwrap_or("start");
                let mut b = text_box(x, y, content.chars().count(), anchor, font);
                if let Some(t) = n.attribute("transform") {
                    assert!(t.starts_with("rotate(-90"), "{}: transform {t}", page.file);
                    // Rotated a quarter turn about (x, y): its extent along y.
                    let (half, up, down) = ((b.x1 - b.x0) / 2.0, y - b.y0, b.y1 - y);
                    b = Boxed {
                        x0: x - up,
                        x1: x + down,
                        y0: y - half,
                        y1: y + half,
                    };
                }
                page.texts.push((class.to_string(), content, b));
            }
            "g" if class == "legend" => {
                let frame = n
                    .children()
                    .find(|c| c.tag_name().name() == "rect")
                    .unwrap();
                let (x, y) = (num(&frame, "x"), num(&frame, "y"));
                page.legend = Some(Boxed {
                    x0: x,
                    y0: y,
                    x1: x + num(&frame, "width"),
                    y1: y + num(&frame, "height"),
                });
            }
            "line" if in_legend => page.legend_styles.push((
                n.attribute("stroke").unwrap_or("").into(),
                n.attribute("stroke-dasharray").unwrap_or("").into(),
            )),
            _ if class != "data" => {}
            "polyline" => {
                let p = points(n.attribute("points").unwrap());
                page.segments.extend(p.windows(2).map(|w| (w[0], w[1])));
            }
            "polygon" => page.polygons.push(points(n.attribute("points").unwrap())),
            "line" => page.segments.push((
                (num(&n, "x1"), num(&n, "y1")),
                (num(&n, "x2"), num(&n, "y2")),
            )),
            "rect" => {
                let (x, y, w, h) = (
                    num(&n, "x"),
                    num(&n, "y"),
                    num(&n, "width"),
                    num(&n, "height"),
                );
                if w > 0.0 && h > 0.0 {
                    page.boxes.push(Boxed {
                        x0: x,
                        y0: y,
                        x1: x + w,
                        y1: y + h,
                    });
                }
            }
            other => panic!("{}: unexpected data element <{other}>", page.file),
        }
    }
    page
}

fn inside_polygon(p: (f64, f64), poly: &[(f64, f64)]) -> bool {
    let mut inside = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) / (b.1 - a.1) * (b.0 - a.0) {
            inside = !inside;
        }
    }
    inside
}

/// What of the data `b` covers, if anything.
fn covers_data(page: &Page, b: &Boxed) -> Option<String> {
    // A hair inside, so that touching an edge is not covering.
    let b = Boxed {
        x0: b.x0 + 0.5,
        y0: b.y0 + 0.5,
        x1: b.x1 - 0.5,
        y1: b.y1 - 0.5,
    };
    if let Some(s) = page.segments.iter().find(|(p, q)| b.hit_by_segment(*p, *q)) {
        return Some(format!("the segment {s:?}"));
    }
    if let Some(d) = page.boxes.iter().find(|d| d.overlaps(&b)) {
        return Some(format!("the bar or cell {d:?}"));
    }
    for poly in &page.polygons {
        let edge = (0..poly.len()).any(|i| b.hit_by_segment(poly[i], poly[(i + 1) % poly.len()]));
        let corners = [(b.x0, b.y0), (b.x1, b.y0), (b.x0, b.y1), (b.x1, b.y1)];
        if edge || corners.iter().any(|c| inside_polygon(*c, poly)) {
            return Some("a band".into());
        }
    }
    None
}

fn check_page(page: &Page) -> Vec<String> {
    let mut bad = Vec::new();
    let f = &page.file;
    let image = Boxed {
        x0: -0.5,
        y0: -0.5,
        x1: page.width + 0.5,
        y1: page.height + 0.5,
    };
    let within =
        |b: &Boxed| b.x0 >= image.x0 && b.y0 >= image.y0 && b.x1 <= image.x1 && b.y1 <= image.y1;
    for (class, text, b) in &page.texts {
        if !within(b) {
            bad.push(format!(
                "{f}: {class} `{text}` {b:?} leaves the {} x {} image",
                page.width, page.height
            ));
        }
    }
    // Labels: the title, the axis labels, the legend (as one box).
    let mut labels: Vec<(String, Boxed)> = page
        .texts
        .iter()
        .filter(|(c, _, _)| c == "title" || c == "axis-label")
        .map(|(c, t, b)| (format!("{c} `{t}`"), *b))
        .collect();
    if let Some(l) = page.legend {
        if !within(&l) {
            bad.push(format!("{f}: the legend {l:?} leaves the image"));
        }
        labels.push(("the legend".into(), l));
    }
    for (name, b) in &labels {
        if let Some(what) = covers_data(page, b) {
            bad.push(format!("{f}: {name} covers {what}"));
        }
    }
    for (i, (a, ba)) in labels.iter().enumerate() {
        for (b, bb) in &labels[i + 1..] {
            if ba.overlaps(bb) {
                bad.push(format!("{f}: {a} and {b} overlap"));
            }
        }
        for (c, t, bt) in page.texts.iter().filter(|(c, _, _)| c == "tick") {
            if ba.overlaps(bt) {
                bad.push(format!("{f}: {a} and {c} `{t}` overlap"));
            }
        }
    }
    let ticks: Vec<&(String, String, Boxed)> =
        page.texts.iter().filter(|(c, _, _)| c == "tick").collect();
    for (i, a) in ticks.iter().enumerate() {
        for b in &ticks[i + 1..] {
            if a.2.overlaps(&b.2) {
                bad.push(format!("{f}: tick labels `{}` and `{}` overlap", a.1, b.1));
            }
        }
    }
    let mut styles = page.legend_styles.clone();
    styles.sort();
    if styles.windows(2).any(|w| w[0] == w[1]) {
        bad.push(format!(
            "{f}: two legend entries drawn alike: {:?}",
            page.legend_styles
        ));
    }
    bad
}

fn check_folder(plots: &Path) -> usize {
    let mut files: Vec<PathBuf> = std::fs::read_dir(plots)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    files.sort();
    let bad: Vec<String> = files
        .iter()
        .flat_map(|p| check_page(&read_page(p)))
        .collect();
    assert!(
        bad.is_empty(),
        "{} problem(s):\n{}",
        bad.len(),
        bad.join("\n")
    );
    files.len()
}

fn run_into(study: StudyFile, name: &str, replicates: Option<u64>) -> PathBuf {
    let plan = Plan::new(study, name, replicates).unwrap();
    let dir = crate::common::fresh("plots", name);
    execute(&plan, &dir, &RunOptions::default(), &Silent).unwrap();
    write_report(&dir).unwrap();
    dir
}

#[test]
fn every_paper_plot_keeps_its_labels_and_legend_off_the_data() {
    let mut n = 0;
    for name in ["table6", "table7", "table8", "tyres", "periodic"] {
        let dir = crate::report::run_small(name, 40);
        write_report(&dir).unwrap();
        n += check_folder(&dir.join("plots"));
    }
    assert!(n >= 25, "{n} plots");
}

#[test]
fn every_monte_carlo_plot_keeps_its_labels_and_legend_off_the_data() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/montecarlo/road-roughness.toml");
    let mut study = StudyFile::read(&path).unwrap();
    // Both tyres, two speeds, every coherence, classes B-E: 64 cells.
    for a in &mut study.axes {
        match a.path.as_str() {
            "speed_kmh" => a.values.truncate(2),
            "road.class" => a.values = a.values[1..5].to_vec(),
            _ => {}
        }
    }
    let dir = run_into(study, "montecarlo", Some(6));
    let n = check_folder(&dir.join("plots"));
    assert!(n >= 40, "{n} plots");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // Tyre A against B on one chart, and the probabilities on a log axis too.
    assert!(
        md.contains("Tyres side by side") && md.contains("-tyres-p-two-wheel-lift-"),
        "{md}"
    );
    assert!(md.contains("-log.svg"), "no log-axis curves");
}

/// A study without `[report]` gets a table and a plot of every per-cell figure by cell,
/// and the trace plots of its kept traces (it used to get a heading and one sentence).
#[test]
fn a_study_without_a_report_table_gets_every_figure_by_cell() {
    let text = r#"
name = "mine"
seed = 3
replicates = 5
[keep]
traces = 1
[base]
duration_s = 4.0
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "road.class"
values = ["B", "C"]
[[axis]]
path = "speed_kmh"
values = [50.0, 60.0]
"#;
    let study = StudyFile::from_toml(text, "mine.toml").unwrap();
    let dir = run_into(study, "no-report", None);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("has no `[report]` table"), "{md}");
    for m in rollsweep_model::CELL_FIGURES {
        assert!(md.contains(&format!("(`{m}`)")), "no table of {m}");
        assert!(
            md.contains(&format!("mine-cells-{}.svg", m.replace('_', "-"))),
            "no plot of {m}"
        );
    }
    for p in ["rcf1n", "slip", "roll_phase", "trajectory", "road", "tyre4"] {
        assert!(md.contains(&format!("mine-{p}.svg")), "no {p} trace plot");
    }
    check_folder(&dir.join("plots"));
}
