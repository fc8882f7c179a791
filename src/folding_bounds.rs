//! Folding bounds: the hinge reaction torque must keep its sign (`eq:thrustLimitPerArm`,
//! `eq:foldingLimitIneqs`), in the paper's form and in the exact locked-arm form.
//!
//! **Each arm's balance.** While arm `i` rests on its stop it moves with the body: angular
//! velocity `ω`, angular acceleration `ω̇` (frame `B`), its centre of mass at the fixed
//! `r_i = d_{A_iC}^B`. Its Newton–Euler equations (`eq:armTranslation`, `eq:armRotation`)
//! give the force `f_r` and torque `τ_r` it exerts on the body at the hinge, in the arm frame
//! (`R = R^{AB}`, gravity cancels against the vehicle's own free fall):
//!
//! ```text
//! f_r^A = z_A f_i − m_A R (a + ω̇ × r_i + ω × (ω × r_i))
//! τ_r^A = S(d_{PA}^A) z_A f_i + z_A κ_i f_i − S(d_{HA}^A) f_r^A − J_A R ω̇ − (R ω) × J_A (R ω)
//! ```
//!
//! with `a` the non-gravitational acceleration of the vehicle's centre of mass `C` and, the
//! vehicle being one rigid body while every arm is on its stop,
//!
//! ```text
//! a = Σ_j z_{A_j} f_j / m_Σ,        ω̇ = J_Σ⁻¹ (τ − ω × J_Σ ω),   τ = M_τ u.
//! ```
//!
//! The hinge torque is `h_i = y_A · τ_r^A`. An unfolded arm stays unfolded while `h_i ≤ 0`, a
//! folded arm stays folded while `h_i ≥ 0`; with `s_i = −1` (unfolded) or `+1` (folded) the
//! **holding torque** is `s_i h_i ≥ 0`.
//!
//! **The paper's bound** drops three things (`sec:foldingBounds`): the second-order terms in
//! `ω` — the centripetal acceleration `ω × (ω × r_i)` of each arm, the gyroscopic torque
//! `(Rω) × J_A (Rω)` of each arm, and the gyroscopic part `−J_Σ⁻¹ (ω × J_Σ ω)` of the
//! vehicle's angular acceleration (`eq:angaccCE` has `ω̇ = J_Σ⁻¹ τ`) — and the folded
//! propellers' lateral thrust (`eq:accCE` has `a = z_B f_Σ / m_Σ`). What is left is linear in
//! the thrusts: `s_i h_i = G_i u`, the **thrust-space** bound `G u ⪰ 0`, which exists in
//! every configuration (also with four arms folded, where `M` is singular), and the paper's
//! **command-space** bound `W [f_Σ; τ] ⪰ 0`, `W = G M⁻¹`, wherever `M` is invertible.
//!
//! **The exact locked-arm bound** keeps all of it. The lateral thrust is linear in `u`, so it
//! changes `G` ([`ForceModel::FullThrustVector`]; identical to the paper's `G` wherever every
//! thrust axis is `z_B`, as unfolded). Every `ω` term enters `h_i` through `ω̇`, the
//! centripetal and the gyroscopic terms, each bilinear in `ω`, so it is a quadratic form:
//!
//! ```text
//! s_i h_i = G_i u − c_i(ω),      c_i(ω) = ωᵀ C_i ω     (C_i symmetric 3×3, kg m²)
//! ```
//!
//! and the bound `G u ⪰ c(ω)` stays affine in the thrusts: the allocators take `c(ω)` as
//! per-call offsets of the folding rows. `C_i` is found once, when the model is built, by
//! polarisation of the exact quadratic `q_i(ω) = −s_i h_i(ω)|_{u = 0}`: `(C_i)_{jj} = q_i(e_j)`,
//! `(C_i)_{jk} = (q_i(e_j + e_k) − q_i(e_j) − q_i(e_k)) / 2` — exact up to rounding, since
//! `q_i` has no terms of other orders. `c(0) = 0`: at zero angular velocity the exact bound
//! is `G u ⪰ 0` with the full-thrust `G`, and with [`FoldingBoundSettings::PAPER`] `G`, `W_u`
//! and `W_2f` are the paper's. The only things still neglected, with the arms on their stops:
//! the propellers' own angular momentum (rotor gyroscopic torque) and aerodynamics beyond
//! thrust and reaction torque. `G u` is a torque (N m); `W`'s first column is in m, the others
//! are unitless.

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

/// Whether the second-order angular-velocity terms `c(ω)` are part of the bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AngularVelocityTerms {
    /// `c ≡ 0`: the paper's bound (`eq:angaccCE`, no `ω²` terms).
    #[default]
    Neglected,
    /// `c(ω) = ωᵀ C_i ω`: centripetal, arm gyroscopic and vehicle gyroscopic terms.
    Kept,
}

/// Settings of the folding-bound model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct FoldingBoundSettings {
    /// Acceleration model of the centre of mass (default: the paper's, `eq:accCE`).
    pub force_model: ForceModel,
    /// The angular-velocity terms (default: neglected, as in the paper).
    pub angular_velocity: AngularVelocityTerms,
}

impl FoldingBoundSettings {
    /// The paper's bound: `a = z_B f_Σ / m_Σ`, no angular-velocity terms.
    pub const PAPER: Self = FoldingBoundSettings {
        force_model: ForceModel::ThrustAlongBodyZ,
        angular_velocity: AngularVelocityTerms::Neglected,
    };
    /// The exact locked-arm bound: the full thrust vector and `c(ω)`.
    pub const EXACT: Self = FoldingBoundSettings {
        force_model: ForceModel::FullThrustVector,
        angular_velocity: AngularVelocityTerms::Kept,
    };

    /// `"paper"`, `"exact"`, or `"mixed"` for any other combination.
    pub const fn name(&self) -> &'static str {
        match (self.force_model, self.angular_velocity) {
            (ForceModel::ThrustAlongBodyZ, AngularVelocityTerms::Neglected) => "paper",
            (ForceModel::FullThrustVector, AngularVelocityTerms::Kept) => "exact",
            _ => "mixed",
        }
    }
}

/// The folding bounds of one configuration in thrust space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldingBounds<T> {
    /// `H` (4×4): row `i` maps thrusts to arm `i`'s hinge torque `y_{A_i}·τ_{r_i}` (N m), with
    /// the paper's sign (negative holds an unfolded arm, positive holds a folded one).
    pub hinge_torque: Matrix4<T>,
    /// `G` (4×4): `G u ⪰ c(ω)` keeps every arm where it is; `G u − c(ω)` is each hinge's
    /// holding torque (N m), the margin before the arm starts to move.
    pub thrust_space: Matrix4<T>,
    /// `C_i` (3×3 each, kg m², frame `B`): `c_i(ω) = ωᵀ C_i ω`; zero when the settings
    /// neglect the angular-velocity terms.
    pub angular_velocity: [Matrix3<T>; 4],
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
        let poses = ArmPose::all(geometry, mixer);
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
                let arm = &poses[i];
                let thrust = if i == j { T::one() } else { T::zero() };
                hinge_torque[(i, j)] =
                    arm.hinge_torque(params, thrust, &com_acc, &angular_acc, &Vector3::zeros());
            }
        }
        let mut thrust_space = hinge_torque;
        let mut angular_velocity = [Matrix3::zeros(); 4];
        // Constant-range loops: the indices are provably in bounds (no panic path).
        for i in 0..4 {
            let arm = &poses[i];
            let holding_sign = if geometry.fold_pattern.is_folded(i) {
                T::one()
            } else {
                -T::one()
            };
            if holding_sign < T::zero() {
                thrust_space.row_mut(i).neg_mut();
            }
            if settings.angular_velocity == AngularVelocityTerms::Kept {
                // q_i(ω) = −s_i h_i(ω) at u = 0, polarised.
                let q = |w: &Vector3<T>| {
                    let gyro = -(inertia_inv * w.cross(&(vehicle_inertia * w)));
                    -holding_sign * arm.hinge_torque(params, T::zero(), &Vector3::zeros(), &gyro, w)
                };
                let e =
                    |k: usize| Vector3::from_fn(|r, _| if r == k { T::one() } else { T::zero() });
                let half: T = crate::scalar::c(0.5);
                let c_i = &mut angular_velocity[i];
                for j in 0..3 {
                    c_i[(j, j)] = q(&e(j));
                    for k in 0..j {
                        let x = (q(&(e(j) + e(k))) - q(&e(j)) - q(&e(k))) * half;
                        c_i[(j, k)] = x;
                        c_i[(k, j)] = x;
                    }
                }
            }
        }
        Some(FoldingBounds {
            hinge_torque,
            thrust_space,
            angular_velocity,
        })
    }

    /// `c(ω)`: the holding torque each arm needs beyond `G u` at body angular velocity
    /// `ω` (frame `B`, rad/s), `c_i = ωᵀ C_i ω` (N m). Zero for the paper's bound.
    pub fn offsets(&self, omega_b: &Vector3<T>) -> Vector4<T> {
        Vector4::from_fn(|i, _| omega_b.dot(&(self.angular_velocity[i] * omega_b)))
    }

    /// `ċ(ω, ω̇) = 2 ωᵀ C_i ω̇`: how fast each offset grows at angular velocity `ω` and
    /// angular acceleration `ω̇` (frame `B`), N m/s.
    pub fn offset_rates(
        &self,
        omega_b: &Vector3<T>,
        angular_acceleration_b: &Vector3<T>,
    ) -> Vector4<T> {
        let two = T::one() + T::one();
        Vector4::from_fn(|i, _| {
            two * omega_b.dot(&(self.angular_velocity[i] * angular_acceleration_b))
        })
    }

    /// The offsets a command held for the next control period must meet:
    /// `c_i(ω) + T max(ċ_i, 0)` with lead time `T` (see
    /// [`ControllerSettings::bound_lead_time`](crate::states::ControllerSettings::bound_lead_time)).
    /// A thrust command is held for a period `h` and the propellers follow it with a lag:
    /// the holding torque the propellers give moves towards `G u` with the lag's step
    /// response while `c` grows along its tangent; leading `c` by `T = h / (1 − e^{−h/τ})`
    /// makes the two meet at the end of the period, and the concave step response stays
    /// above the tangent in between. Where `c` shrinks, `c(ω)` itself holds.
    pub fn predicted_offsets(
        &self,
        omega_b: &Vector3<T>,
        angular_acceleration_b: &Vector3<T>,
        lead_time: T,
    ) -> Vector4<T> {
        // `C_i` is symmetric: `ċ_i = 2 ω̇ᵀ (C_i ω)` shares the product `C_i ω` with `c_i`.
        let two = T::one() + T::one();
        Vector4::from_fn(|i, _| {
            let c_omega = self.angular_velocity[i] * omega_b;
            let rate = two * angular_acceleration_b.dot(&c_omega);
            omega_b.dot(&c_omega) + rate.larger(T::zero()) * lead_time
        })
    }

    /// `G u − c(ω)`: each hinge's holding torque (N m) at thrusts `u` and angular velocity
    /// `ω` (frame `B`); all non-negative means no arm moves.
    pub fn holding_torques(&self, thrusts: &Vector4<T>, omega_b: &Vector3<T>) -> Vector4<T> {
        self.margins(thrusts) - self.offsets(omega_b)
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

/// One arm on its stop, as its balance needs it: `R^{AB}`, `r_i = d_{A_iC}^B` and `κ_i`.
#[derive(Clone, Copy)]
struct ArmPose<T> {
    arm_from_body: Matrix3<T>,
    com_from_vehicle_com: Vector3<T>,
    kappa: T,
}

impl<T: Real> ArmPose<T> {
    /// The four arms of a geometry (iterated, not indexed: no bounds check to panic).
    fn all(geometry: &Geometry<T>, mixer: &Mixer<T>) -> [ArmPose<T>; 4] {
        let mut out = [ArmPose {
            arm_from_body: Matrix3::identity(),
            com_from_vehicle_com: Vector3::zeros(),
            kappa: T::zero(),
        }; 4];
        let arms = geometry
            .body_from_arm
            .iter()
            .zip(geometry.arm_com_from_body_com.iter())
            .zip(mixer.kappa.iter());
        for (o, ((r, com), kappa)) in out.iter_mut().zip(arms) {
            *o = ArmPose {
                arm_from_body: r.transpose(),
                com_from_vehicle_com: com - geometry.vehicle_com_from_body_com,
                kappa: *kappa,
            };
        }
        out
    }

    /// `y_A · τ_r^A` of this arm locked to a body turning at `ω` (frame `B`), for thrust
    /// `f_i` on the arm, non-gravitational acceleration `a` of `C` and angular acceleration
    /// `ω̇` (both in `B`): the module's balance, centripetal and gyroscopic terms included.
    fn hinge_torque(
        &self,
        params: &VehicleParams<T>,
        thrust: T,
        com_acc_b: &Vector3<T>,
        angular_acc_b: &Vector3<T>,
        omega_b: &Vector3<T>,
    ) -> T {
        let r_ab = self.arm_from_body;
        let z = Vector3::z();
        let r = self.com_from_vehicle_com;
        let arm_acc_b = com_acc_b + angular_acc_b.cross(&r) + omega_b.cross(&omega_b.cross(&r));
        let reaction_force_a = z * thrust - r_ab * arm_acc_b * params.arm_mass;
        let omega_a = r_ab * omega_b;
        let reaction_torque_a = params.propeller_from_arm_com.cross(&z) * thrust
            + z * (self.kappa * thrust)
            - params.hinge_from_arm_com.cross(&reaction_force_a)
            - params.arm_inertia * (r_ab * angular_acc_b)
            - omega_a.cross(&(params.arm_inertia * omega_a));
        reaction_torque_a.y
    }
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
    fn the_predicted_offsets_are_c_plus_the_lead_times_the_growing_rates() {
        // `predicted_offsets` shares `C_i ω` between `c_i` and `ċ_i` (it needs `C_i`
        // symmetric); checked against `offsets` and `offset_rates` on their own.
        for cfg in Configuration::ALL {
            let p = VehicleParams::experimental();
            let g = Geometry::new(&p, cfg.fold_pattern());
            let m = Mixer::from_geometry(&g, &p.propeller);
            let j = p.vehicle_inertia(cfg).unwrap();
            let b = FoldingBounds::new(&p, &g, &m, &j, &FoldingBoundSettings::EXACT).unwrap();
            for c in &b.angular_velocity {
                assert!((c - c.transpose()).amax() <= 1e-15 * c.amax(), "{cfg}: {c}");
            }
            let omega = Vector3::new(0.7, -1.3, 4.2);
            for alpha in [
                Vector3::new(3.0, 1.0, -20.0),
                Vector3::new(-3.0, -1.0, 20.0),
            ] {
                let lead = 0.004;
                let expected = b.offsets(&omega)
                    + b.offset_rates(&omega, &alpha)
                        .map(|r: f64| r.max(0.0) * lead);
                let got = b.predicted_offsets(&omega, &alpha, lead);
                assert!(
                    (got - expected).amax() < 1e-14,
                    "{cfg}: {got} vs {expected}"
                );
                // Both branches of the lead: `α` and `−α` flip every rate's sign.
                assert!(b.offset_rates(&omega, &alpha).iter().any(|r| *r != 0.0));
            }
        }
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
    fn an_unfolded_arm_is_held_by_its_pair_s_thrust_and_lifted_by_the_other_pair_s() {
        // The README's unfold argument: more thrust on arms 1 and 3, or less on 2 and 4, only
        // adds to the holding margins of arms 1 and 3.
        let (_, b) = bounds(Configuration::Unfolded);
        let g = b.thrust_space;
        let row = [0.0449, -0.0060, 0.0287, -0.0101];
        for (j, x) in row.iter().enumerate() {
            assert!((g[(0, j)] - x).abs() < 5e-5, "{}", g.row(0));
        }
        for i in [0, 2] {
            assert!(g[(i, 0)] + g[(i, 2)] > 0.0);
            assert!(g[(i, 1)] < 0.0 && g[(i, 3)] < 0.0);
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
