//! The feasible command sets `A ⊃ B ⊃ C` of `fig:feasInputs`, as exact polygons.
//!
//! In the `(f_Σ, τ_z)` plane at `τ_x = τ_y = 0` the thrusts are
//! `u = M⁻¹ (f_Σ, 0, 0, τ_z) = f_Σ a + τ_z b`, so every thrust and folding bound is a
//! half-plane, and each set is the intersection of a bounding box with those half-planes
//! (Sutherland–Hodgman clipping, exact up to rounding):
//!
//! - `A`: thrusts in `[f_min, f_max]` only;
//! - `B`: a conventional quadcopter, thrusts in `[0, f_max]`;
//! - `C`: `B` plus the folding bounds `G u ⪰ 0`.

use nalgebra::{Matrix4, Vector4};
use serde::Serialize;

use crate::allocation::polygon::{clip_all, Polygon as Clipped};
use crate::model::ConfigurationModel;
use crate::thrust_bounds::ThrustBounds;

/// A convex polygon in the `(f_Σ, τ_z)` plane: vertices `[f_Σ (N), τ_z (N m)]`,
/// counter-clockwise, without repetition of the first vertex.
pub type Polygon = Vec<[f64; 2]>;

/// The three sets of `fig:feasInputs` and the hover thrust.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeasibleSets {
    /// `A`: thrusts in `[f_min, f_max]`.
    pub a_thrust_range: Polygon,
    /// `B`: conventional quadcopter, thrusts in `[0, f_max]`.
    pub b_conventional: Polygon,
    /// `C`: `B` plus the folding bounds.
    pub c_hinged: Polygon,
    /// `m_Σ g`, N (the dotted line of the figure).
    pub hover_thrust: f64,
}

/// The set of `(f_Σ, τ_z)` at `τ_x = τ_y = 0` whose thrusts satisfy `bounds` (and `G u ⪰ 0`),
/// clipped by the allocation's own exact half-plane clipper ([`crate::allocation::polygon`]).
pub fn feasible_polygon(
    mixer_inverse: &Matrix4<f64>,
    bounds: &ThrustBounds<f64>,
    folding: Option<&Matrix4<f64>>,
) -> Polygon {
    let a: Vector4<f64> = mixer_inverse.column(0).into_owned();
    let b: Vector4<f64> = mixer_inverse.column(3).into_owned();
    // A box that contains every set: the thrust box bounds both coordinates.
    let span = 4.0 * bounds.lower.abs().max().max(bounds.upper.abs().max()) + 1.0;
    let mut planes = Vec::new();
    for i in 0..4 {
        planes.push((a[i], b[i], -bounds.lower[i], 0.0));
        planes.push((-a[i], -b[i], bounds.upper[i], 0.0));
    }
    if let Some(g) = folding {
        let (ga, gb) = (g * a, g * b);
        for i in 0..4 {
            planes.push((ga[i], gb[i], 0.0, 0.0));
        }
    }
    let mut poly = Clipped::rectangle(-span, span, -span, span);
    let mut scratch = Clipped::empty();
    let poly = clip_all(&mut poly, &mut scratch, planes.into_iter());
    // Drop vertices that coincide after clipping through a corner.
    let mut out: Polygon = poly.vertices().to_vec();
    out.dedup_by(|p, q| (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
    if out.len() > 1 {
        let (first, last) = (out[0], out[out.len() - 1]);
        if (first[0] - last[0]).abs() < 1e-12 && (first[1] - last[1]).abs() < 1e-12 {
            out.pop();
        }
    }
    out
}

/// The three sets of `fig:feasInputs` for a configuration with invertible `M`.
pub fn feasible_sets(
    model: &ConfigurationModel<f64>,
    thrust_min: f64,
    thrust_max: f64,
    gravity: f64,
) -> Option<FeasibleSets> {
    let inv = model.mixer_inverse?;
    let conventional = ThrustBounds::uniform(0.0, thrust_max);
    Some(FeasibleSets {
        a_thrust_range: feasible_polygon(
            &inv,
            &ThrustBounds::uniform(thrust_min, thrust_max),
            None,
        ),
        b_conventional: feasible_polygon(&inv, &conventional, None),
        c_hinged: feasible_polygon(
            &inv,
            &conventional,
            Some(&model.folding_bounds.thrust_space),
        ),
        hover_thrust: model.geometry.total_mass * gravity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VehicleModel;

    #[test]
    fn the_hinged_set_lies_inside_the_conventional_one_inside_the_full_thrust_range() {
        // fig:feasInputs: C ⊂ B ⊂ A; at hover (τ_z = 0) all three contain m g.
        let model = VehicleModel::<f64>::experimental();
        let cfg = model.configuration(crate::Configuration::Unfolded).unwrap();
        let sets = feasible_sets(cfg, -3.4, 7.8, 9.81).unwrap();
        // Inside a counter-clockwise convex polygon: left of (or on) every edge.
        let contains = |poly: &Polygon, p: [f64; 2]| {
            let n = poly.len();
            (0..n).all(|k| {
                let (a, b) = (poly[k], poly[(k + 1) % n]);
                (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-9
            })
        };
        for v in &sets.c_hinged {
            assert!(contains(&sets.b_conventional, *v), "{v:?}");
        }
        for v in &sets.b_conventional {
            assert!(contains(&sets.a_thrust_range, *v), "{v:?}");
        }
        assert!(contains(&sets.c_hinged, [sets.hover_thrust, 0.0]));
        assert!(sets.c_hinged.len() >= 3 && sets.c_hinged.len() < sets.a_thrust_range.len() + 4);
    }
}
