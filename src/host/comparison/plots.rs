//! SVG figures of a run, readable at a glance (no plotting dependency: lines, axes, ticks,
//! labels). [`commands_svg`] is the simulated `fig:fig8`: one cycle of the commanded total
//! thrust and torques with the thrust bounds (dashed green) and the folding bounds (dotted
//! red), computed as the paper does for the hierarchical reduction: the bounds on `f_Σ`,
//! `τ_x`, `τ_y` assume `τ_z` can be reduced to zero, those on `τ_z` keep the others.

use std::fmt::Write as _;

use nalgebra::Vector4;

use crate::allocation::AllocationProblem;
use crate::analysis::plot::tick_step;
use crate::thrust_bounds::{feasible_interval, ThrustBounds};

use super::RunResult;

/// One line of a panel.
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

fn panel_svg(out: &mut String, p: &Panel, ox: f64, oy: f64) {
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
    let pw = PANEL_W - MARGIN_L - MARGIN_R;
    let ph = PANEL_H - MARGIN_T - MARGIN_B;
    if p.equal_aspect {
        let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
        (y0, y1) = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
    }
    let px = |x: f64| ox + MARGIN_L + (x - x0) / (x1 - x0) * pw;
    let py = |y: f64| oy + MARGIN_T + (y1 - y) / (y1 - y0) * ph;
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
        ox + MARGIN_L,
        oy + MARGIN_T - 12.0,
        p.title
    );
    for &(a, b) in &p.bands {
        let (a, b) = (a.max(x0), b.min(x1));
        if b > a {
            let _ = writeln!(
                out,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{ph:.1}\" fill=\"#f4e3b5\"/>",
                px(a),
                py(y1),
                px(b) - px(a)
            );
        }
    }
    let _ = writeln!(
        out,
        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{pw:.1}\" height=\"{ph:.1}\" fill=\"none\" stroke=\"#444\"/>",
        px(x0),
        py(y1)
    );
    for t in ticks(x0, x1) {
        let _ = writeln!(
            out,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4}</text>",
            px(t),
            py(y0),
            py(y1),
            py(y0) + 16.0,
            label(t)
        );
    }
    for t in ticks(y0, y1) {
        let _ = writeln!(
            out,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5}</text>",
            px(x0),
            py(t),
            px(x1),
            px(x0) - 6.0,
            py(t) + 4.0,
            label(t)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        px(0.5 * (x0 + x1)),
        oy + PANEL_H - 12.0,
        p.x_label
    );
    let _ = writeln!(
        out,
        r#"<text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        ox + 16.0,
        py(0.5 * (y0 + y1)),
        p.y_label
    );
    for s in &p.series {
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
                px(x),
                py(y)
            );
            pen = true;
        }
        let dash = s
            .dash
            .map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""));
        let _ = writeln!(
            out,
            "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.6\"{dash}/>",
            s.color
        );
    }
    let mut ly = oy + MARGIN_T + 14.0;
    let legend_x = if p.legend_at_left {
        px(x0) + 10.0
    } else {
        px(x1) - 150.0
    };
    let labelled = p.series.iter().filter(|s| !s.label.is_empty()).count();
    if labelled > 0 {
        let _ = writeln!(
            out,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"160\" height=\"{:.1}\" fill=\"white\" fill-opacity=\"0.8\" stroke=\"#ccc\"/>",
            legend_x - 6.0,
            ly - 10.0,
            15.0 * labelled as f64 + 6.0
        );
    }
    for s in p.series.iter().filter(|s| !s.label.is_empty()) {
        let lx = legend_x;
        let dash = s
            .dash
            .map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""));
        let _ = writeln!(
            out,
            "<line x1=\"{lx:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">{}</text>",
            lx + 24.0,
            s.color,
            lx + 30.0,
            ly + 4.0,
            s.label
        );
        ly += 15.0;
    }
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
        r#"<text x="{:.1}" y="26" text-anchor="middle" font-size="16" font-weight="bold">{title}</text>"#,
        w / 2.0
    );
    for (k, p) in panels.iter().enumerate() {
        let (r, c) = (k / columns, k % columns);
        panel_svg(&mut out, p, c as f64 * PANEL_W, 40.0 + r as f64 * PANEL_H);
    }
    out.push_str("</svg>\n");
    out
}

fn line(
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
    }
}

/// Time ranges where the run was in a transition (or an arm moved on purpose).
fn transition_bands(run: &RunResult) -> Vec<(f64, f64)> {
    let mut bands = Vec::new();
    for t in &run.summary.transitions {
        let end = t.arms_settled_after_s.unwrap_or(0.5);
        bands.push((t.commanded_at_s, t.commanded_at_s + end));
    }
    bands
}

/// Top view and height against the reference, and the position and yaw errors.
pub fn trajectory_svg(run: &RunResult) -> String {
    let s = &run.samples;
    let top = Panel {
        title: "top view".into(),
        x_label: "x_E (m)".into(),
        y_label: "y_E (m)".into(),
        series: vec![
            line(
                s.iter().map(|p| (p.reference.x, p.reference.y)).collect(),
                "#888",
                Some("6 4"),
                "reference",
            ),
            line(
                s.iter().map(|p| (p.position.x, p.position.y)).collect(),
                "#1f77b4",
                None,
                "flown",
            ),
        ],
        equal_aspect: true,
        ..Panel::default()
    };
    let height = Panel {
        title: "height".into(),
        x_label: "t (s)".into(),
        y_label: "z_E (m)".into(),
        series: vec![
            line(
                s.iter().map(|p| (p.time, p.reference.z)).collect(),
                "#888",
                Some("6 4"),
                "reference",
            ),
            line(
                s.iter().map(|p| (p.time, p.position.z)).collect(),
                "#1f77b4",
                None,
                "flown",
            ),
        ],
        bands: transition_bands(run),
        ..Panel::default()
    };
    let tracked = |v: f64, on: bool| if on { v } else { f64::NAN };
    let errors = Panel {
        title: "position error (tracked part)".into(),
        x_label: "t (s)".into(),
        y_label: "|p_ref − p| (m)".into(),
        series: vec![line(
            s.iter()
                .map(|p| {
                    (
                        p.time,
                        tracked((p.reference - p.position).norm(), p.tracked),
                    )
                })
                .collect(),
            "#d62728",
            None,
            "",
        )],
        bands: transition_bands(run),
        ..Panel::default()
    };
    let yaw = Panel {
        title: "yaw".into(),
        x_label: "t (s)".into(),
        y_label: "ψ (deg)".into(),
        series: vec![
            line(
                s.iter()
                    .map(|p| (p.time, p.yaw_reference.to_degrees()))
                    .collect(),
                "#888",
                Some("6 4"),
                "target",
            ),
            line(
                s.iter().map(|p| (p.time, p.yaw.to_degrees())).collect(),
                "#1f77b4",
                None,
                "flown",
            ),
        ],
        bands: transition_bands(run),
        ..Panel::default()
    };
    let title = format!(
        "{} — {}: trajectory",
        run.summary.scenario,
        run.summary.label()
    );
    figure_svg(&title, &[top, height, errors, yaw], 2)
}

/// The four hinge angles over the run, transitions shaded.
pub fn hinges_svg(run: &RunResult) -> String {
    const COLORS: [&str; 4] = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"];
    let series = (0..4)
        .map(|i| {
            line(
                run.samples
                    .iter()
                    .map(|p| (p.time, p.hinge_deg[i]))
                    .collect(),
                COLORS[i],
                None,
                &format!("arm {}", i + 1),
            )
        })
        .collect();
    let thrusts = (0..4)
        .map(|i| {
            line(
                run.samples.iter().map(|p| (p.time, p.thrust[i])).collect(),
                COLORS[i],
                None,
                &format!("f{}", i + 1),
            )
        })
        .collect();
    let panels = [
        Panel {
            title: format!(
                "hinge angles (0 unfolded, 90 folded); unintended: {} events, max {:.2}°",
                run.summary.unintended_hinge_events, run.summary.unintended_hinge_max_deg
            ),
            x_label: "t (s)".into(),
            y_label: "β (deg)".into(),
            series,
            bands: transition_bands(run),
            ..Panel::default()
        },
        Panel {
            title: "propeller thrusts (motor output)".into(),
            x_label: "t (s)".into(),
            y_label: "f (N)".into(),
            series: thrusts,
            bands: transition_bands(run),
            ..Panel::default()
        },
    ];
    let title = format!("{} — {}: hinges", run.summary.scenario, run.summary.label());
    figure_svg(&title, &panels, 1)
}

/// The interval of coordinate `k` along the line through `w` (coordinates), or `None`.
fn axis_interval(
    problem: &AllocationProblem<f64>,
    bounds: &ThrustBounds<f64>,
    folding: bool,
    w: &Vector4<f64>,
    k: usize,
) -> Option<(f64, f64)> {
    let u0 = problem.basis * w;
    let dir = problem.basis.column(k).into_owned();
    let g = folding.then_some(&problem.folding);
    feasible_interval(bounds, g, problem.folding_margin, &u0, &dir)
        .map(|(a, b)| (w[k] + a, w[k] + b))
}

/// The simulated `fig:fig8`: the last full cycle of a figure eight, commands with both sets
/// of bounds (`problem` is the unfolded configuration's, with its folding bounds).
pub fn commands_svg(run: &RunResult, problem: &AllocationProblem<f64>) -> String {
    let period = run.spec.scenario.period();
    let t_end = run.samples.last().map_or(0.0, |s| s.time);
    let t0 = (t_end - period).max(0.0);
    let cycle: Vec<_> = run.samples.iter().filter(|s| s.time >= t0).collect();
    let wide = ThrustBounds {
        lower: Vector4::repeat(-1e6),
        upper: Vector4::repeat(1e6),
    };
    const NAMES: [&str; 4] = [
        "total thrust f_Σ",
        "roll torque τ_x",
        "pitch torque τ_y",
        "yaw torque τ_z",
    ];
    const UNITS: [&str; 4] = ["N", "N m", "N m", "N m"];
    let mut panels = Vec::new();
    for k in 0..4 {
        let mut thrust_lo = Vec::new();
        let mut thrust_hi = Vec::new();
        let mut fold_lo = Vec::new();
        let mut fold_hi = Vec::new();
        let mut req = Vec::new();
        let mut ach = Vec::new();
        for s in &cycle {
            let t = s.time - t0;
            let mut w = s.achieved;
            if k < 3 {
                w[3] = 0.0;
            }
            let th = axis_interval(problem, &problem.bounds, false, &w, k);
            let fo = axis_interval(problem, &wide, true, &w, k);
            thrust_lo.push((t, th.map_or(f64::NAN, |i| i.0)));
            thrust_hi.push((t, th.map_or(f64::NAN, |i| i.1)));
            fold_lo.push((
                t,
                fo.map_or(f64::NAN, |i| if i.0 > -1e3 { i.0 } else { f64::NAN }),
            ));
            // The folding bounds put no upper limit on f_Σ (fig:fig8 shows only the lower).
            fold_hi.push((
                t,
                fo.map_or(
                    f64::NAN,
                    |i| if k > 0 && i.1 < 1e3 { i.1 } else { f64::NAN },
                ),
            ));
            req.push((t, s.request[k]));
            ach.push((t, s.achieved[k]));
        }
        panels.push(Panel {
            title: NAMES[k].into(),
            x_label: "t in the last cycle (s)".into(),
            y_label: UNITS[k].into(),
            series: vec![
                line(
                    thrust_lo,
                    "#2ca02c",
                    Some("8 4"),
                    if k == 0 { "thrust bounds" } else { "" },
                ),
                line(thrust_hi, "#2ca02c", Some("8 4"), ""),
                line(
                    fold_lo,
                    "#d62728",
                    Some("2 3"),
                    if k == 0 { "folding bounds" } else { "" },
                ),
                line(fold_hi, "#d62728", Some("2 3"), ""),
                line(req, "#9ecae1", None, if k == 0 { "requested" } else { "" }),
                line(ach, "#1f4e9c", None, if k == 0 { "allocated" } else { "" }),
            ],
            ..Panel::default()
        });
    }
    let title = format!(
        "{} — {}: commands over one cycle with thrust (green) and folding (red) bounds",
        run.summary.scenario,
        run.summary.label()
    );
    figure_svg(&title, &panels, 2)
}

/// The sweep against `ω`, one line per allocator: largest position and yaw errors, largest
/// unintended hinge angle, share of steps with a folding bound active.
pub fn sweep_svg(runs: &[&RunResult]) -> String {
    const COLORS: [&str; 8] = [
        "#1f77b4", "#17becf", "#aec7e8", "#ff7f0e", "#d62728", "#e377c2", "#9467bd", "#2ca02c",
    ];
    let mut series = Vec::new();
    let mut yaw_series = Vec::new();
    let mut hinge_series = Vec::new();
    let mut folding_series = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    for kind in super::Flyer::ALL {
        for r in runs.iter().filter(|r| r.spec.flyer == kind) {
            if !labels.contains(&r.summary.label()) {
                labels.push(r.summary.label());
            }
        }
    }
    for (n, label) in labels.iter().enumerate() {
        let mut pts: Vec<(f64, f64, f64, f64, f64)> = runs
            .iter()
            .filter(|r| r.summary.label() == *label)
            .filter_map(|r| {
                r.summary.omega_rad_s.map(|w| {
                    (
                        w,
                        r.summary.position_error_max_m,
                        r.summary.yaw_error_max_deg,
                        r.summary.unintended_hinge_max_deg,
                        100.0 * r.summary.folding_bound_active_fraction,
                    )
                })
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let color = COLORS[n % COLORS.len()];
        let dash = if n >= COLORS.len() { Some("6 3") } else { None };
        series.push(line(
            pts.iter().map(|p| (p.0, p.1)).collect(),
            color,
            dash,
            label,
        ));
        yaw_series.push(line(
            pts.iter().map(|p| (p.0, p.2)).collect(),
            color,
            dash,
            label,
        ));
        hinge_series.push(line(
            pts.iter().map(|p| (p.0, p.3)).collect(),
            color,
            dash,
            label,
        ));
        folding_series.push(line(
            pts.iter().map(|p| (p.0, p.4)).collect(),
            color,
            dash,
            label,
        ));
    }
    let panels = [
        Panel {
            title: "largest position error".into(),
            x_label: "ω (rad/s)".into(),
            y_label: "m".into(),
            series,
            legend_at_left: true,
            ..Panel::default()
        },
        Panel {
            title: "largest yaw error".into(),
            x_label: "ω (rad/s)".into(),
            y_label: "deg".into(),
            series: yaw_series,
            legend_at_left: true,
            ..Panel::default()
        },
        Panel {
            title: "largest unintended hinge angle (arm off its stop)".into(),
            x_label: "ω (rad/s)".into(),
            y_label: "deg".into(),
            series: hinge_series,
            legend_at_left: true,
            ..Panel::default()
        },
        Panel {
            title: "control steps with a folding bound active (pinv: violated)".into(),
            x_label: "ω (rad/s)".into(),
            y_label: "%".into(),
            series: folding_series,
            legend_at_left: true,
            ..Panel::default()
        },
    ];
    figure_svg("figure-eight sweep (ten cycles per point)", &panels, 2)
}
