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

/// Clips a convex polygon by the half-plane `p f_Σ + q τ_z + r ≥ 0`.
fn clip(poly: &[[f64; 2]], p: f64, q: f64, r: f64) -> Polygon {
    let side = |v: &[f64; 2]| p * v[0] + q * v[1] + r;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let cur = poly[k];
        let next = poly[(k + 1) % poly.len()];
        let (sc, sn) = (side(&cur), side(&next));
        if sc >= 0.0 {
            out.push(cur);
        }
        if (sc >= 0.0) != (sn >= 0.0) {
            let t = sc / (sc - sn);
            out.push([
                cur[0] + t * (next[0] - cur[0]),
                cur[1] + t * (next[1] - cur[1]),
            ]);
        }
    }
    // Drop vertices that coincide after clipping through a corner.
    out.dedup_by(|a, b| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    if out.len() > 1 {
        let (first, last) = (out[0], out[out.len() - 1]);
        if (first[0] - last[0]).abs() < 1e-12 && (first[1] - last[1]).abs() < 1e-12 {
            out.pop();
        }
    }
    out
}

/// The set of `(f_Σ, τ_z)` at `τ_x = τ_y = 0` whose thrusts satisfy `bounds` (and `G u ⪰ 0`).
pub fn feasible_polygon(
    mixer_inverse: &Matrix4<f64>,
    bounds: &ThrustBounds<f64>,
    folding: Option<&Matrix4<f64>>,
) -> Polygon {
    let a: Vector4<f64> = mixer_inverse.column(0).into_owned();
    let b: Vector4<f64> = mixer_inverse.column(3).into_owned();
    // A box that contains every set: the thrust box bounds both coordinates.
    let span = 4.0 * bounds.lower.abs().max().max(bounds.upper.abs().max()) + 1.0;
    let mut poly: Polygon = vec![[-span, -span], [span, -span], [span, span], [-span, span]];
    for i in 0..4 {
        poly = clip(&poly, a[i], b[i], -bounds.lower[i]);
        poly = clip(&poly, -a[i], -b[i], bounds.upper[i]);
    }
    if let Some(g) = folding {
        let (ga, gb) = (g * a, g * b);
        for i in 0..4 {
            poly = clip(&poly, ga[i], gb[i], 0.0);
        }
    }
    poly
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

/// Whether `point` lies in the convex counter-clockwise polygon (with tolerance `tol`).
pub fn polygon_contains(poly: &[[f64; 2]], point: [f64; 2], tol: f64) -> bool {
    (0..poly.len()).all(|k| {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) >= -tol
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_a_square_by_its_diagonal_leaves_a_triangle() {
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        // x ≤ y  ⇔  −x + y ≥ 0
        let tri = clip(&sq, -1.0, 1.0, 0.0);
        assert_eq!(tri.len(), 3, "{tri:?}");
        assert!(polygon_contains(&tri, [0.2, 0.8], 0.0));
        assert!(!polygon_contains(&tri, [0.8, 0.2], 0.0));
    }
}
