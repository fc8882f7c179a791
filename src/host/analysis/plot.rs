//! The feasible sets of `fig:feasInputs` as an SVG figure (on the library's one SVG helper,
//! [`crate::svg`]): `τ_z` horizontal, `f_Σ` vertical, the sets A ⊃ B ⊃ C filled, the hover
//! thrust dashed.

use super::feasible_set::FeasibleSets;
use crate::svg::{figure_svg, line, polygon, Panel};

/// The SVG document of the three sets.
pub fn feasible_sets_svg(sets: &FeasibleSets, title: &str) -> String {
    let points = |poly: &[[f64; 2]]| poly.iter().map(|v| (v[1], v[0])).collect::<Vec<_>>();
    let (t0, t1) = sets
        .a_thrust_range
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| {
            (lo.min(v[1]), hi.max(v[1]))
        });
    let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (-1.0, 1.0) };
    let panel = Panel {
        title: "feasible (f_Σ, τ_z) at τ_x = τ_y = 0".into(),
        x_label: "yaw torque τ_z [N m]".into(),
        y_label: "total thrust f_Σ [N]".into(),
        series: vec![
            polygon(
                points(&sets.a_thrust_range),
                "#4c72b0",
                "A: thrusts in [f_min, f_max]",
            ),
            polygon(
                points(&sets.b_conventional),
                "#dd8452",
                "B: conventional, [0, f_max]",
            ),
            polygon(points(&sets.c_hinged), "#55a868", "C: B + folding bounds"),
            line(
                vec![(t0, sets.hover_thrust), (t1, sets.hover_thrust)],
                "black",
                Some("5 4"),
                &format!("hover, m g = {:.2} N", sets.hover_thrust),
            ),
        ],
        ..Panel::default()
    };
    figure_svg(title, &[panel], 1)
}
