//! The arm angle `θ` and the two-arms hover conditions (`sec:design`, `eq:armAngleIneq`,
//! `eq:armAngleComp`).
//!
//! With arms 2 and 4 folded, hover needs `f_1 + f_3 ≥ m_Σ g` and a balanced yaw torque
//! `−κ⁺ (f_1 + f_3) − (l√2/2) sin θ (f_2 + f_4) = 0`. Hence (`eq:armAngleIneq`)
//!
//! ```text
//! θ ≥ asin(−κ⁺ m_Σ g / (l √2 f_min)),     f_max ≥ m_Σ g / 2
//! ```
//!
//! and the design choice (`eq:armAngleComp`) `θ = asin(−κ⁺ m_Σ g / (l √2 f_des))`. Here `l` is
//! the mean distance between adjacent unfolded propellers measured in the vehicle's geometry.
//!
//! Besides the paper's closed-form conditions this module solves the exact hover
//! `M_2f u = (m_Σ g, 0, 0, 0)` with the full mixer (a unique solution: `M_2f` is invertible) and
//! checks it against the propeller directions, the thrust limits and the folding bounds.

use nalgebra::Vector4;
use serde::Serialize;

use crate::configuration::Configuration;
use crate::geometry::Geometry;
use crate::model::VehicleModel;
use crate::thrust_bounds::ThrustBounds;
use crate::FoldPattern;

/// The closed-form hover conditions `eq:armAngleIneq` for one total mass.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HoverConditions {
    /// Total mass used, kg.
    pub mass_kg: f64,
    /// Smallest arm angle allowing two-arms hover, deg (`None` when no angle does).
    pub min_arm_angle_deg: Option<f64>,
    /// `θ − θ_min`, deg (negative: the condition fails).
    pub arm_angle_margin_deg: Option<f64>,
    /// `f_max − m_Σ g / 2`, N (negative: the condition fails).
    pub thrust_margin_n: f64,
    /// Both conditions hold.
    pub feasible: bool,
    /// The exact hover thrusts `M_2f⁻¹ (m_Σ g, 0, 0, 0)`, N.
    pub exact_hover_thrusts_n: Option<[f64; 4]>,
    /// The exact hover thrusts respect the propeller directions, `[f_min, f_max]` and `G u ⪰ 0`.
    pub exact_hover_feasible: bool,
}

/// The arm-angle section of the analysis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ArmAngleAnalysis {
    /// The vehicle's arm angle `θ`, deg.
    pub vehicle_deg: f64,
    /// `eq:armAngleComp` with the vehicle's `f_des`, deg (`None` when the arcsine's argument
    /// exceeds 1).
    pub design_deg: Option<f64>,
    /// `l`, the mean distance between adjacent unfolded propellers, m.
    pub adjacent_propeller_distance_m: f64,
    /// Hover with arms 2 and 4 folded, without payload.
    pub two_arms: HoverConditions,
    /// The same holding the payload, if the vehicle has one.
    pub two_arms_payload: Option<HoverConditions>,
}

fn asin_deg(x: f64) -> Option<f64> {
    (x.is_finite() && x.abs() <= 1.0).then(|| x.asin().to_degrees())
}

fn conditions(
    model: &VehicleModel<f64>,
    configuration: Configuration,
    l: f64,
) -> Option<HoverConditions> {
    let p = &model.params;
    let cfg = model.configuration(configuration)?;
    let mass = cfg.geometry.total_mass;
    let weight = mass * p.gravity;
    let prop = &p.propeller;
    let min_deg = asin_deg(-prop.kappa_forward * weight / (l * 2f64.sqrt() * prop.thrust_min));
    let margin = min_deg.map(|m| p.arm_angle.to_degrees() - m);
    let thrust_margin = prop.thrust_max - weight / 2.0;
    let exact = cfg
        .mixer_inverse
        .map(|inv| inv * Vector4::new(weight, 0.0, 0.0, 0.0));
    let bounds = ThrustBounds::for_configuration(configuration, prop, 0.0);
    let exact_ok = exact.is_some_and(|u| {
        bounds.contains(&u, 0.0) && cfg.folding_bounds.margins(&u).iter().all(|g| *g >= 0.0)
    });
    Some(HoverConditions {
        mass_kg: mass,
        min_arm_angle_deg: min_deg,
        arm_angle_margin_deg: margin,
        thrust_margin_n: thrust_margin,
        feasible: margin.is_some_and(|m| m >= 0.0) && thrust_margin >= 0.0,
        exact_hover_thrusts_n: exact.map(|u| [u[0], u[1], u[2], u[3]]),
        exact_hover_feasible: exact_ok,
    })
}

/// The arm-angle analysis of a vehicle.
pub fn arm_angle_analysis(model: &VehicleModel<f64>) -> Option<ArmAngleAnalysis> {
    let p = &model.params;
    let l = Geometry::new(p, FoldPattern::UNFOLDED).adjacent_propeller_distance();
    let weight = p.total_mass(false) * p.gravity;
    let prop = &p.propeller;
    Some(ArmAngleAnalysis {
        vehicle_deg: p.arm_angle.to_degrees(),
        design_deg: asin_deg(
            -prop.kappa_forward * weight / (l * 2f64.sqrt() * prop.thrust_design_reverse),
        ),
        adjacent_propeller_distance_m: l,
        two_arms: conditions(model, Configuration::TwoArmsFolded24, l)?,
        two_arms_payload: conditions(model, Configuration::TwoArmsFolded24Payload, l),
    })
}
