//! Folding bounds: the hinge reaction torque must keep its sign (`eq:thrustLimitPerArm`,
//! `eq:foldingLimitIneqs`).
//!
//! Under the paper's assumptions — every arm locked to the body, terms of second order in the
//! angular velocity neglected, angular acceleration `ω̇ = J_Σ⁻¹ τ` (`eq:angaccCE`) and
//! acceleration of the centre of mass `d̈_{CE} = g + z_B f_Σ / m_Σ` (`eq:accCE`) — each arm's
//! Newton–Euler equations (`eq:armTranslation`, `eq:armRotation`) give, in the arm frame,
//!
//! ```text
//! f_r^A = z_A^A f_i − m_A R^{AB} (a + ω̇ × d_{A_iC}^B)                (gravity cancels)
//! τ_r^A = S(d_{PA}^A) z_A^A f_i + z_A^A κ_i f_i − S(d_{HA}^A) f_r^A − J_A R^{AB} ω̇
//! ```
//!
//! with `a` the non-gravitational acceleration of `C`. The hinge torque `y_A · τ_r^A` is linear
//! in the thrusts `u`. An unfolded arm stays unfolded while `y_A · τ_r ≤ 0`, a folded arm stays
//! folded while `y_A · τ_r ≥ 0`. Hence the **thrust-space** bound
//!
//! ```text
//! G u ⪰ 0,   G_i u = −y_{A_i}·τ_{r_i} (unfolded arm),  +y_{A_i}·τ_{r_i} (folded arm)
//! ```
//!
//! which exists in every configuration (also with four arms folded, where `M` is singular), and
//! the paper's **command-space** bound `W [f_Σ; τ] ⪰ 0` with `W = G M⁻¹` wherever `M` is
//! invertible. `G u` is a torque (N m); `W`'s first column is in m, the others are unitless.

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use crate::geometry::Geometry;
use crate::mixer::Mixer;
use crate::scalar::Real;
use crate::vehicle::VehicleParams;

/// Which non-gravitational acceleration of the centre of mass the bound assumes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ForceModel {
    /// `a = z_B f_Σ / m_Σ` (`eq:accCE`): the folded propellers' lateral thrust is treated as a
    /// disturbance, as in the paper. Reproduces the published `W_u` and `W_2f`.
    #[default]
    ThrustAlongBodyZ,
    /// `a = Σ_i z_{A_i} f_i / m_Σ`: the full thrust vector, lateral components included.
    FullThrustVector,
}

/// Settings of the folding-bound model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct FoldingBoundSettings {
    /// Acceleration model of the centre of mass (default: the paper's, `eq:accCE`).
    pub force_model: ForceModel,
}

/// The folding bounds of one configuration in thrust space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldingBounds<T> {
    /// `H` (4×4): row `i` maps thrusts to arm `i`'s hinge torque `y_{A_i}·τ_{r_i}` (N m), with
    /// the paper's sign (negative holds an unfolded arm, positive holds a folded one).
    pub hinge_torque: Matrix4<T>,
    /// `G` (4×4): `G u ⪰ 0` keeps every arm where it is; `G u` is each hinge's holding torque
    /// (N m), the margin before the arm starts to move.
    pub thrust_space: Matrix4<T>,
}

impl<T: Real> FoldingBounds<T> {
    /// Builds the bounds from the geometry, the mixer and the configuration's measured inertia
    /// `J_Σ` (at `C`, frame `B`). Returns `None` when `J_Σ` is singular.
    pub fn new(
        params: &VehicleParams<T>,
        geometry: &Geometry<T>,
        mixer: &Mixer<T>,
        vehicle_inertia: &Matrix3<T>,
        settings: &FoldingBoundSettings,
    ) -> Option<Self> {
        let inertia_inv = vehicle_inertia.try_inverse()?;
        let mut hinge_torque = Matrix4::zeros();
        for j in 0..4 {
            // Column j: the response to a unit thrust of propeller j.
            let column = mixer.matrix.column(j);
            let torque = Vector3::new(column[1], column[2], column[3]);
            let angular_acc = inertia_inv * torque;
            let force = match settings.force_model {
                ForceModel::ThrustAlongBodyZ => Vector3::z() * column[0],
                ForceModel::FullThrustVector => geometry.thrust_axis(j),
            };
            let com_acc = force / geometry.total_mass;
            for i in 0..4 {
                let thrust = if i == j { T::one() } else { T::zero() };
                hinge_torque[(i, j)] =
                    arm_hinge_torque(params, geometry, mixer, i, thrust, &com_acc, &angular_acc);
            }
        }
        let mut thrust_space = hinge_torque;
        for i in 0..4 {
            if !geometry.fold_pattern.is_folded(i) {
                thrust_space.row_mut(i).neg_mut();
            }
        }
        Some(FoldingBounds {
            hinge_torque,
            thrust_space,
        })
    }

    /// `W = G M⁻¹` (`eq:foldingLimitIneqs`), given `M⁻¹`.
    pub fn command_space(&self, mixer_inverse: &Matrix4<T>) -> Matrix4<T> {
        self.thrust_space * mixer_inverse
    }

    /// `G u`: each hinge's holding torque (N m); all non-negative means no arm moves.
    pub fn margins(&self, thrusts: &Vector4<T>) -> Vector4<T> {
        self.thrust_space * thrusts
    }
}

/// `y_A · τ_r^A` of arm `i` (eq:armTranslation, eq:armRotation with the arm locked and
/// `ω ≈ 0`) for thrust `f_i` on that arm, non-gravitational acceleration `a` of `C` and angular
/// acceleration `ω̇`, both in `B`.
fn arm_hinge_torque<T: Real>(
    params: &VehicleParams<T>,
    geometry: &Geometry<T>,
    mixer: &Mixer<T>,
    i: usize,
    thrust: T,
    com_acc_b: &Vector3<T>,
    angular_acc_b: &Vector3<T>,
) -> T {
    let r_ab = geometry.arm_from_body(i);
    let z = Vector3::z();
    let arm_acc_b = com_acc_b + angular_acc_b.cross(&geometry.arm_com_from_vehicle_com(i));
    let reaction_force_a = z * thrust - r_ab * arm_acc_b * params.arm_mass;
    let reaction_torque_a = params.propeller_from_arm_com.cross(&z) * thrust
        + z * (mixer.kappa[i] * thrust)
        - params.hinge_from_arm_com.cross(&reaction_force_a)
        - params.arm_inertia * (r_ab * angular_acc_b);
    reaction_torque_a.y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::configuration::Configuration;

    fn bounds(cfg: Configuration) -> (Mixer<f64>, FoldingBounds<f64>) {
        let p = VehicleParams::experimental();
        let g = Geometry::new(&p, cfg.fold_pattern());
        let m = Mixer::from_geometry(&g, &p.propeller);
        let j = p.vehicle_inertia(cfg).unwrap();
        let b = FoldingBounds::new(&p, &g, &m, &j, &FoldingBoundSettings::default()).unwrap();
        (m, b)
    }

    #[test]
    fn unfolded_hover_holds_every_arm_down_with_equal_torque() {
        let (m, b) = bounds(Configuration::Unfolded);
        let hover = m.inverse().unwrap() * Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.0);
        let margins = b.margins(&hover);
        // eq:cf: W_u's first column times m g, identical for the four arms.
        let cf = 0.25 * 0.09 - 0.0756 * 0.067 / 0.624;
        for i in 0..4 {
            assert!((margins[i] - cf * 0.624 * 9.81).abs() < 1e-9, "{margins}");
        }
    }

    #[test]
    fn four_arms_folded_bounds_exist_though_the_mixer_is_singular() {
        let (m, b) = bounds(Configuration::FourArmsFolded);
        assert!(m.inverse().is_none());
        // All four propellers reversed at −1 N (the paper's fold command): every arm is pushed
        // into its folded stop.
        let margins = b.margins(&Vector4::repeat(-1.0));
        assert!(margins.iter().all(|x| *x > 0.0), "{margins}");
    }

    #[test]
    fn forward_thrust_on_a_folded_arm_unfolds_it() {
        let (_, b) = bounds(Configuration::TwoArmsFolded24);
        let margins = b.margins(&Vector4::new(0.0, 1.0, 0.0, 0.0));
        assert!(margins[1] < 0.0, "{margins}");
    }
}
