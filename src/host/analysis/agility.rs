//! Hover authority: how far each command axis can move from hover (`sec:vehicleAgility`).
//!
//! At hover `v₀ = (m_Σ g, 0, 0, 0)`; moving one axis `k` alone, `v = v₀ + t e_k`, the thrusts
//! are `u(t) = M⁻¹ v₀ + t M⁻¹ e_k`, and the feasible `t` form an interval. This is the small
//! linear programme "maximise `t` subject to the thrust box (and `G u ⪰ 0`)", solved exactly by
//! [`feasible_interval`]. A conventional quadcopter has thrusts in `[0, f_max]`; the hinged
//! vehicle has the same plus the folding bounds.
//!
//! The shortest rest-to-rest rotation by an angle `φ` about `z` with torque at most `τ` is
//! bang-bang: accelerate for half the time, decelerate for the other half, so
//! `φ = (τ / J_zz)(t/2)²` and `t = 2 √(φ J_zz / τ)`.

use nalgebra::Vector4;
use serde::Serialize;

use crate::model::ConfigurationModel;
use crate::thrust_bounds::{feasible_interval, ThrustBounds};

/// The feasible range of one command axis with the others held at hover.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AxisRange {
    /// Lowest value (N for `f_Σ`, N m for torques).
    pub low: f64,
    /// Highest value.
    pub high: f64,
}

impl AxisRange {
    /// Largest magnitude reachable in either direction.
    pub fn max_magnitude(&self) -> f64 {
        self.high.abs().max(self.low.abs())
    }
}

/// Hover authority of one vehicle (conventional or hinged), each axis separately.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HoverAuthority {
    /// Largest `|τ_x|` at hover, N m.
    pub tau_x: f64,
    /// Largest `|τ_y|` at hover, N m.
    pub tau_y: f64,
    /// Largest `|τ_z|` at hover, N m.
    pub tau_z: f64,
    /// Largest `f_Σ` with zero torque, N.
    pub f_sigma_max: f64,
    /// Smallest `f_Σ` with zero torque, N.
    pub f_sigma_min: f64,
    /// The full ranges `[f_Σ, τ_x, τ_y, τ_z]`.
    pub ranges: [AxisRange; 4],
}

/// Hover authority of a conventional quadcopter and of the hinged vehicle in one configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HoverAgility {
    /// Thrusts in `[0, f_max]` only.
    pub conventional: HoverAuthority,
    /// The same plus the folding bounds `G u ⪰ 0`.
    pub hinged: HoverAuthority,
    /// `1 − τ_z,hinged / τ_z,conventional` (paper: 36 %).
    pub yaw_reduction: f64,
    /// Shortest rest-to-rest 180° yaw at hover, conventional, s (paper: 0.96 s).
    pub yaw_180_time_conventional_s: f64,
    /// The same for the hinged vehicle, s (paper: 1.2 s).
    pub yaw_180_time_hinged_s: f64,
}

/// Authority of `model` at hover within `bounds`, with or without its folding bounds; `None`
/// when `M` is singular or hover itself is infeasible.
pub fn hover_authority(
    model: &ConfigurationModel<f64>,
    bounds: &ThrustBounds<f64>,
    with_folding_bounds: bool,
    gravity: f64,
) -> Option<HoverAuthority> {
    let inv = model.mixer_inverse?;
    let hover = Vector4::new(model.geometry.total_mass * gravity, 0.0, 0.0, 0.0);
    let u0 = inv * hover;
    let g = with_folding_bounds.then_some(&model.folding_bounds.thrust_space);
    let mut ranges = [AxisRange {
        low: 0.0,
        high: 0.0,
    }; 4];
    for (k, range) in ranges.iter_mut().enumerate() {
        let w = inv.column(k).into_owned();
        let (lo, hi) = feasible_interval(bounds, g, 0.0, &u0, &w)?;
        *range = AxisRange {
            low: hover[k] + lo,
            high: hover[k] + hi,
        };
    }
    Some(HoverAuthority {
        tau_x: ranges[1].max_magnitude(),
        tau_y: ranges[2].max_magnitude(),
        tau_z: ranges[3].max_magnitude(),
        f_sigma_max: ranges[0].high,
        f_sigma_min: ranges[0].low,
        ranges,
    })
}

/// `t = 2 √(φ J_zz / τ)`: shortest rest-to-rest rotation by `angle` (rad) with torque `torque`.
pub fn rest_to_rest_time(angle: f64, inertia: f64, torque: f64) -> f64 {
    2.0 * (angle * inertia / torque).sqrt()
}

/// The paper's agility comparison for one configuration (`sec:vehicleAgility`).
pub fn hover_agility(
    model: &ConfigurationModel<f64>,
    f_max: f64,
    gravity: f64,
) -> Option<HoverAgility> {
    let conventional_box = ThrustBounds::uniform(0.0, f_max);
    let conventional = hover_authority(model, &conventional_box, false, gravity)?;
    let hinged = hover_authority(model, &conventional_box, true, gravity)?;
    let jzz = model.vehicle_inertia[(2, 2)];
    let pi = core::f64::consts::PI;
    Some(HoverAgility {
        conventional,
        hinged,
        yaw_reduction: 1.0 - hinged.tau_z / conventional.tau_z,
        yaw_180_time_conventional_s: rest_to_rest_time(pi, jzz, conventional.tau_z),
        yaw_180_time_hinged_s: rest_to_rest_time(pi, jzz, hinged.tau_z),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Configuration, VehicleModel};

    #[test]
    fn conventional_hover_yaw_authority_is_kappa_times_weight() {
        // Hand derivation: u = (0, mg/2, 0, mg/2) maximises τ_z = κ⁺ m g while mg/2 < f_max.
        let m = VehicleModel::<f64>::experimental();
        let c = m.configuration(Configuration::Unfolded).unwrap();
        let a = hover_agility(c, 7.8, 9.81).unwrap();
        assert!((a.conventional.tau_z - 0.0172 * 0.624 * 9.81).abs() < 1e-12);
        // Roll: u = (0, 0, mg/2, mg/2) gives τ_x = (l/2) m g with l/2 = 0.1202 m.
        assert!((a.conventional.tau_x - 0.5 * 0.624 * 9.81 * 0.2404).abs() < 2e-3);
    }
}
