//! SVG figures without a plotting dependency: panels of lines and filled polygons with
//! axes, round-number ticks, shaded ranges and a legend, laid out in a grid. The one helper
//! behind every figure of the library (the comparison's runs and sweep, the feasible sets of
//! `fig:feasInputs`).

use std::fmt::Write as _;

/// One line (or filled polygon) of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Points `(x, y)`; a NaN `y` breaks the line.
    pub points: Vec<(f64, f64)>,
    /// SVG colour.
    pub color: &'static str,
    /// SVG dash pattern (`None`: solid).
    pub dash: Option<&'static str>,
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// Draw the points as a closed polygon filled with the colour.
    pub filled: bool,
}

/// A line.
pub fn line(
    points: Vec<(f64, f64)>,
    color: &'static str,
    dash: Option<&'static str>,
    label: &str,
) -> Series {
    Series {
        points,
        color,
        dash,
        label: label.to_string(),
        filled: false,
    }
}

/// A filled polygon.
pub fn polygon(points: Vec<(f64, f64)>, color: &'static str, label: &str) -> Series {
    Series {
        filled: true,
        ..line(points, color, None, label)
    }
}

/// Round-number tick step for a span (1, 2 or 5 times a power of ten, about six ticks).
pub fn tick_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// Escapes text for an SVG document.
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// One panel: axes, series and shaded x ranges.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Shaded `[x0, x1]` ranges (e.g. transitions).
    pub bands: Vec<(f64, f64)>,
    /// Same scale on both axes (for top views).
    pub equal_aspect: bool,
    /// Legend in the upper left corner instead of the upper right.
    pub legend_at_left: bool,
}

const PANEL_W: f64 = 560.0;
const PANEL_H: f64 = 300.0;
const MARGIN_L: f64 = 75.0;
const MARGIN_R: f64 = 20.0;
const MARGIN_T: f64 = 40.0;
const MARGIN_B: f64 = 55.0;

fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let step = tick_step(hi - lo);
    let mut t = (lo / step).ceil() * step;
    let mut v = Vec::new();
    while t <= hi + 1e-9 * step && v.len() < 40 {
        v.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    v
}

fn label(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The data range of a panel, padded, with equal scales if asked: `(x0, x1, y0, y1)`.
fn extent(p: &Panel) -> (f64, f64, f64, f64) {
    let finite = p
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in finite {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    (y0, y1) = (y0 - pad, y1 + pad);
    if p.equal_aspect {
        let (pw, ph) = plot_size();
        let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
        (y0, y1) = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
    }
    (x0, x1, y0, y1)
}

/// Width and height of a panel's plotting area.
fn plot_size() -> (f64, f64) {
    (PANEL_W - MARGIN_L - MARGIN_R, PANEL_H - MARGIN_T - MARGIN_B)
}

/// The mapping from data to the page of one panel.
struct Frame {
    ox: f64,
    oy: f64,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        self.ox + MARGIN_L + (x - self.x0) / (self.x1 - self.x0) * plot_size().0
    }
    fn py(&self, y: f64) -> f64 {
        self.oy + MARGIN_T + (self.y1 - y) / (self.y1 - self.y0) * plot_size().1
    }
}

/// Title, shaded bands, frame, grid with ticks, axis labels.
fn axes_svg(out: &mut String, p: &Panel, f: &Frame) {
    let (pw, ph) = plot_size();
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
        f.ox + MARGIN_L,
        f.oy + MARGIN_T - 12.0,
        xml_escape(&p.title)
    );
    for &(a, b) in &p.bands {
        let (a, b) = (a.max(f.x0), b.min(f.x1));
        if b > a {
            let _ = writeln!(
                out,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{ph:.1}\" fill=\"#f4e3b5\"/>",
                f.px(a),
                f.py(f.y1),
                f.px(b) - f.px(a)
            );
        }
    }
    let _ = writeln!(
        out,
        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{pw:.1}\" height=\"{ph:.1}\" fill=\"none\" stroke=\"#444\"/>",
        f.px(f.x0),
        f.py(f.y1)
    );
    for t in ticks(f.x0, f.x1) {
        let _ = writeln!(
            out,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4}</text>",
            f.px(t),
            f.py(f.y0),
            f.py(f.y1),
            f.py(f.y0) + 16.0,
            label(t)
        );
    }
    for t in ticks(f.y0, f.y1) {
        let _ = writeln!(
            out,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5}</text>",
            f.px(f.x0),
            f.py(t),
            f.px(f.x1),
            f.px(f.x0) - 6.0,
            f.py(t) + 4.0,
            label(t)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        f.px(0.5 * (f.x0 + f.x1)),
        f.oy + PANEL_H - 12.0,
        xml_escape(&p.x_label)
    );
    let _ = writeln!(
        out,
        r#"<text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        f.ox + 16.0,
        f.py(0.5 * (f.y0 + f.y1)),
        xml_escape(&p.y_label)
    );
}

fn dash_attribute(s: &Series) -> String {
    s.dash
        .map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""))
}

/// The lines and polygons.
fn series_svg(out: &mut String, p: &Panel, f: &Frame) {
    for s in &p.series {
        if s.filled {
            let pts: Vec<String> = s
                .points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| format!("{:.2},{:.2}", f.px(x), f.py(y)))
                .collect();
            let _ = writeln!(
                out,
                "<polygon points=\"{}\" fill=\"{c}\" fill-opacity=\"0.55\" stroke=\"{c}\" stroke-width=\"1.5\"/>",
                pts.join(" "),
                c = s.color
            );
            continue;
        }
        let mut d = String::new();
        let mut pen = false;
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) {
                pen = false;
                continue;
            }
            let _ = write!(
                d,
                "{}{:.1},{:.1} ",
                if pen { "L" } else { "M" },
                f.px(x),
                f.py(y)
            );
            pen = true;
        }
        let _ = writeln!(
            out,
            "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.6\"{}/>",
            s.color,
            dash_attribute(s)
        );
    }
}

/// The legend of the labelled series, in a corner of the plotting area.
fn legend_svg(out: &mut String, p: &Panel, f: &Frame) {
    let labelled: Vec<&Series> = p.series.iter().filter(|s| !s.label.is_empty()).collect();
    if labelled.is_empty() {
        return;
    }
    let width = 12.0
        + 6.5
            * labelled
                .iter()
                .map(|s| s.label.chars().count())
                .max()
                .unwrap_or(0) as f64
        + 30.0;
    let lx = if p.legend_at_left {
        f.px(f.x0) + 10.0
    } else {
        f.px(f.x1) - width - 4.0
    };
    let mut ly = f.oy + MARGIN_T + 14.0;
    let _ = writeln!(
        out,
        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{width:.1}\" height=\"{:.1}\" fill=\"white\" fill-opacity=\"0.8\" stroke=\"#ccc\"/>",
        lx - 6.0,
        ly - 10.0,
        15.0 * labelled.len() as f64 + 6.0
    );
    for s in labelled {
        let mark = if s.filled {
            format!(
                "<rect x=\"{lx:.1}\" y=\"{:.1}\" width=\"24\" height=\"9\" fill=\"{c}\" fill-opacity=\"0.55\" stroke=\"{c}\"/>",
                ly - 4.5,
                c = s.color
            )
        } else {
            format!(
                "<line x1=\"{lx:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"{}\" stroke-width=\"2\"{}/>",
                lx + 24.0,
                s.color,
                dash_attribute(s)
            )
        };
        let _ = writeln!(
            out,
            "{mark}<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">{}</text>",
            lx + 30.0,
            ly + 4.0,
            xml_escape(&s.label)
        );
        ly += 15.0;
    }
}

fn panel_svg(out: &mut String, p: &Panel, ox: f64, oy: f64) {
    let (x0, x1, y0, y1) = extent(p);
    let frame = Frame {
        ox,
        oy,
        x0,
        x1,
        y0,
        y1,
    };
    axes_svg(out, p, &frame);
    series_svg(out, p, &frame);
    legend_svg(out, p, &frame);
}

/// A figure of `panels` in `columns` columns under `title`.
pub fn figure_svg(title: &str, panels: &[Panel], columns: usize) -> String {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let w = PANEL_W * columns as f64;
    let h = PANEL_H * rows as f64 + 40.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="26" text-anchor="middle" font-size="16" font-weight="bold">{}</text>"#,
        w / 2.0,
        xml_escape(title)
    );
    for (k, p) in panels.iter().enumerate() {
        let (r, c) = (k / columns, k % columns);
        panel_svg(&mut out, p, c as f64 * PANEL_W, 40.0 + r as f64 * PANEL_H);
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_numbers_and_text_is_escaped() {
        assert_eq!(tick_step(1.0), 0.2);
        assert_eq!(tick_step(30.0), 5.0);
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(label(-0.00001), "0");
        assert_eq!(xml_escape("a<b & c>d"), "a&lt;b &amp; c&gt;d");
    }

    #[test]
    fn a_figure_holds_its_lines_polygons_and_legend() {
        let panel = Panel {
            title: "t < 1".into(),
            series: vec![
                line(
                    vec![(0.0, 0.0), (1.0, f64::NAN), (2.0, 1.0)],
                    "#123",
                    None,
                    "broken",
                ),
                polygon(vec![(0.0, 0.0), (1.0, 0.0), (0.5, 1.0)], "#456", "area"),
            ],
            ..Panel::default()
        };
        let svg = figure_svg("figure & co", &[panel], 1);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<polygon").count(), 1);
        assert_eq!(svg.matches("<path").count(), 1);
        assert!(svg.contains("figure &amp; co") && svg.contains("t &lt; 1"));
        assert!(svg.contains(">broken</text>") && svg.contains(">area</text>"));
    }
}
