//! SVG figures of a run, readable at a glance (no plotting dependency: lines, axes, ticks,
//! labels). [`commands_svg`] is the simulated `fig:fig8`: one cycle of the commanded total
//! thrust and torques with the thrust bounds (dashed green) and the folding bounds (dotted
//! red), computed as the paper does for the hierarchical reduction: the bounds on `f_Σ`,
//! `τ_x`, `τ_y` assume `τ_z` can be reduced to zero, those on `τ_z` keep the others.

use nalgebra::Vector4;

use crate::allocation::AllocationProblem;
use crate::svg::{figure_svg, line, Panel};
use crate::thrust_bounds::{feasible_interval, ThrustBounds};

use super::RunResult;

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
