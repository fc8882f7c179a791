//! Shared test fixtures: the reference vehicle and proptest strategies.
#![allow(dead_code)]

use hinged_quad::{Configuration, VehicleModel, VehicleParams};
use nalgebra::Vector4;
use proptest::prelude::*;

/// The paper's experimental vehicle, built once per test binary.
pub fn reference_model() -> &'static VehicleModel<f64> {
    static MODEL: std::sync::OnceLock<VehicleModel<f64>> = std::sync::OnceLock::new();
    MODEL.get_or_init(VehicleModel::experimental)
}

/// Any configuration.
pub fn configuration() -> impl Strategy<Value = Configuration> {
    prop::sample::select(Configuration::ALL.to_vec())
}

/// Four thrusts anywhere in `[−5, 9]` N (beyond both propeller limits).
pub fn thrusts() -> impl Strategy<Value = Vector4<f64>> {
    prop::array::uniform4(-5.0f64..9.0).prop_map(Vector4::from)
}

/// A command `(f_Σ, τ_x, τ_y, τ_z)` spanning the feasible set and beyond.
pub fn command() -> impl Strategy<Value = Vector4<f64>> {
    (-2.0f64..32.0, -1.0f64..1.0, -1.0f64..1.0, -0.3f64..0.3)
        .prop_map(|(f, x, y, z)| Vector4::new(f, x, y, z))
}

/// The experimental vehicle with every geometric and inertial parameter scaled by a random
/// factor in [0.8, 1.25] (keeping it physical), so properties are not tied to its symmetries.
pub fn perturbed_vehicle() -> impl Strategy<Value = VehicleParams<f64>> {
    (prop::array::uniform16(0.8f64..1.25), -0.3f64..0.3).prop_map(|(k, theta)| {
        let mut p = VehicleParams::<f64>::experimental();
        p.arm_mass *= k[0];
        p.body_mass *= k[1];
        p.arm_inertia *= k[2];
        p.propeller_from_arm_com.x *= k[3];
        p.hinge_from_arm_com.x *= k[4];
        p.hinge_from_arm_com.z *= k[5];
        p.body_com_from_hinge_1.x *= k[6];
        p.body_com_from_hinge_1.y *= k[7];
        p.body_com_from_hinge_1.z *= k[8];
        p.propeller.kappa_forward *= k[9];
        p.propeller.kappa_reverse *= k[10];
        p.inertia.unfolded *= k[11];
        p.inertia.two_arms_folded_24 *= k[12];
        p.inertia.two_arms_folded_13 *= k[13];
        p.inertia.four_arms_folded *= k[14];
        if let Some(pl) = p.payload.as_mut() {
            pl.mass *= k[15];
        }
        p.arm_angle = theta;
        p
    })
}
