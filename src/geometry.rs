//! Geometry of the five bodies in any fold pattern (`sec:sysModel`, `fig:sysModel`).
//!
//! All positions are relative to the central body's centre of mass `B` and written in frame
//! `B`. With `R^{BH_i} = R_z(ψ_i)` (active) and `R^{H_iA_i} = R_y(β_i)`, `β_i = 0` unfolded and
//! `β_i = 90°` folded, the arm frame's axes in `B` are the columns of
//! `R^{BA_i} = R^{BH_i} R^{H_iA_i}`; the paper's `R^{A_iB}` (which maps `B` coordinates to `A_i`
//! coordinates, `v^{A_i} = R^{A_iB} v^B`) is its transpose. Then
//!
//! ```text
//! d_{H_iB}^B = −d_{BH_i}^B
//! d_{A_iB}^B = d_{H_iB}^B − R^{BA_i} d_{HA}^A
//! d_{P_iB}^B = d_{A_iB}^B + R^{BA_i} d_{PA}^A
//! d_{CB}^B   = (m_A Σ_i d_{A_iB}^B + m_D d_{DB}^B) / m_Σ
//! ```

use nalgebra::{Matrix3, Vector3};

use crate::configuration::FoldPattern;
use crate::scalar::{c, Real};
use crate::vehicle::{PayloadParams, VehicleParams};

/// Positions and orientations of every body of the vehicle in one fold pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry<T> {
    /// Which arms are folded.
    pub fold_pattern: FoldPattern,
    /// `d_{H_iB}^B`: hinge points relative to `B`, frame `B`, m.
    pub hinge_from_body_com: [Vector3<T>; 4],
    /// `d_{A_iB}^B`: arm centres of mass relative to `B`, frame `B`, m.
    pub arm_com_from_body_com: [Vector3<T>; 4],
    /// `d_{P_iB}^B`: points on the propellers' thrust axes relative to `B`, frame `B`, m.
    pub propeller_from_body_com: [Vector3<T>; 4],
    /// `d_{DB}^B`: the payload's centre of mass relative to `B` when it is held, m.
    pub payload_from_body_com: Option<Vector3<T>>,
    /// `d_{CB}^B`: the whole vehicle's centre of mass relative to `B`, frame `B`, m.
    pub vehicle_com_from_body_com: Vector3<T>,
    /// `R^{BA_i}`: columns are arm `i`'s frame axes `x_{A_i}, y_{A_i}, z_{A_i}` written in `B`.
    pub body_from_arm: [Matrix3<T>; 4],
    /// `m_Σ`: total mass including the payload when held, kg.
    pub total_mass: T,
}

/// Active rotation about `z` by `a`.
fn rot_z<T: Real>(a: T) -> Matrix3<T> {
    let (s, co) = a.sin_cos();
    Matrix3::new(
        co,
        -s,
        T::zero(),
        s,
        co,
        T::zero(),
        T::zero(),
        T::zero(),
        T::one(),
    )
}

impl<T: Real> Geometry<T> {
    /// Geometry of the vehicle without payload in the given fold pattern.
    pub fn new(params: &VehicleParams<T>, fold_pattern: FoldPattern) -> Self {
        Self::build(params, fold_pattern, None)
    }

    /// Geometry of the vehicle holding `payload` in the given fold pattern.
    pub fn with_payload(
        params: &VehicleParams<T>,
        fold_pattern: FoldPattern,
        payload: &PayloadParams<T>,
    ) -> Self {
        Self::build(params, fold_pattern, Some(payload))
    }

    fn build(
        params: &VehicleParams<T>,
        fold_pattern: FoldPattern,
        payload: Option<&PayloadParams<T>>,
    ) -> Self {
        let zero = Vector3::zeros();
        let mut hinge = [zero; 4];
        let mut arm_com = [zero; 4];
        let mut prop = [zero; 4];
        let mut rot = [Matrix3::identity(); 4];
        // R_y(90°) maps x -> -z and z -> x: the folded arm hangs down and thrusts outward.
        let fold = Matrix3::new(
            T::zero(),
            T::zero(),
            T::one(),
            T::zero(),
            T::one(),
            T::zero(),
            -T::one(),
            T::zero(),
            T::zero(),
        );
        for i in 0..4 {
            let r_bh = rot_z(params.hinge_yaw(i));
            let r_ba = if fold_pattern.is_folded(i) {
                r_bh * fold
            } else {
                r_bh
            };
            hinge[i] = -params.body_com_from_hinge(i);
            arm_com[i] = hinge[i] - r_ba * params.hinge_from_arm_com;
            prop[i] = arm_com[i] + r_ba * params.propeller_from_arm_com;
            rot[i] = r_ba;
        }
        let payload_pos = payload.map(|p| p.com_from_body_com);
        let total_mass = params.total_mass(false) + payload.map_or(T::zero(), |p| p.mass);
        let mut moment: Vector3<T> = arm_com.iter().fold(zero, |s, a| s + a * params.arm_mass);
        if let Some(p) = payload {
            moment += p.com_from_body_com * p.mass;
        }
        Geometry {
            fold_pattern,
            hinge_from_body_com: hinge,
            arm_com_from_body_com: arm_com,
            propeller_from_body_com: prop,
            payload_from_body_com: payload_pos,
            vehicle_com_from_body_com: moment / total_mass,
            body_from_arm: rot,
            total_mass,
        }
    }

    /// `J_Σ` of this geometry at its centre of mass `C`, frame `B` (kg m²), for a central
    /// body of inertia `J_B` (at `B`): `J_B + m_B P(−d_{CB}) + Σ_i (R^{BA_i} J_A R^{A_iB}
    /// + m_A P(d_{A_iB} − d_{CB})) + m_D P(d_{DB} − d_{CB})`, with the parallel-axis term
    /// `P(d) = ‖d‖² I − d dᵀ`; the payload is a point mass (its own inertia is not known).
    pub fn composite_inertia(
        &self,
        params: &VehicleParams<T>,
        body_inertia: &Matrix3<T>,
    ) -> Matrix3<T> {
        let parallel =
            |m: T, d: &Vector3<T>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
        let cm = self.vehicle_com_from_body_com;
        let mut j = body_inertia + parallel(params.body_mass, &(-cm));
        for i in 0..4 {
            let r = self.body_from_arm[i];
            j += r * params.arm_inertia * r.transpose()
                + parallel(params.arm_mass, &(self.arm_com_from_body_com[i] - cm));
        }
        if let (Some(d), Some(p)) = (self.payload_from_body_com, params.payload.as_ref()) {
            j += parallel(p.mass, &(d - cm));
        }
        j
    }

    /// `R^{A_iB}` as the paper defines it: `v^{A_i} = R^{A_iB} v^B`.
    pub fn arm_from_body(&self, i: usize) -> Matrix3<T> {
        self.body_from_arm[i].transpose()
    }

    /// `z_{A_i}^B`: propeller `i`'s positive thrust direction, frame `B`.
    pub fn thrust_axis(&self, i: usize) -> Vector3<T> {
        self.body_from_arm[i].column(2).into_owned()
    }

    /// `y_{A_i}^B`: hinge `i`'s rotation axis, frame `B`.
    pub fn hinge_axis(&self, i: usize) -> Vector3<T> {
        self.body_from_arm[i].column(1).into_owned()
    }

    /// `d_{P_iC}^B`: propeller point relative to the whole vehicle's centre of mass, m.
    pub fn propeller_from_vehicle_com(&self, i: usize) -> Vector3<T> {
        self.propeller_from_body_com[i] - self.vehicle_com_from_body_com
    }

    /// `d_{A_iC}^B`: arm centre of mass relative to the whole vehicle's centre of mass, m.
    pub fn arm_com_from_vehicle_com(&self, i: usize) -> Vector3<T> {
        self.arm_com_from_body_com[i] - self.vehicle_com_from_body_com
    }

    /// Mean distance between adjacent propeller axes in the plane of `B` (the paper's `l`),
    /// measured in this geometry (meaningful for the unfolded pattern).
    pub fn adjacent_propeller_distance(&self) -> T {
        let p = &self.propeller_from_body_com;
        let planar = |a: &Vector3<T>, b: &Vector3<T>| {
            let d = a - b;
            (d.x * d.x + d.y * d.y).sqrt()
        };
        (planar(&p[0], &p[1]) + planar(&p[1], &p[2]) + planar(&p[2], &p[3]) + planar(&p[3], &p[0]))
            / c(4.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::configuration::Configuration;

    fn unfolded() -> Geometry<f64> {
        Geometry::new(&VehicleParams::experimental(), FoldPattern::UNFOLDED)
    }

    #[test]
    fn unfolded_propeller_1_sits_at_the_noted_position() {
        // experimental-vehicle.md: propeller 1 at about (0.1204, -0.1202) m from B.
        let p = unfolded().propeller_from_body_com[0];
        assert!((p.x - 0.1204).abs() < 5e-5, "{p}");
        assert!((p.y + 0.1202).abs() < 5e-5, "{p}");
    }

    #[test]
    fn adjacent_propellers_are_24_cm_apart() {
        // tab:vehicleParams: l = 24 cm.
        assert!((unfolded().adjacent_propeller_distance() - 0.24).abs() < 1e-3);
    }

    #[test]
    fn rotations_are_proper_and_folded_arms_thrust_horizontally_outward() {
        let p = VehicleParams::<f64>::experimental();
        let g = Geometry::new(&p, Configuration::TwoArmsFolded24.fold_pattern());
        for i in 0..4 {
            let r = g.body_from_arm[i];
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
        // Arm 2 folded: thrust axis horizontal, pointing outward along the hinge frame's x.
        let z2 = g.thrust_axis(1);
        let outward = g.hinge_from_body_com[1];
        assert!(z2.z.abs() < 1e-12);
        assert!(z2.dot(&outward) > 0.0);
        // Arm 1 unfolded: thrust along z_B.
        assert!((g.thrust_axis(0) - Vector3::z()).norm() < 1e-12);
        // A folded arm hangs below its hinge.
        assert!(g.arm_com_from_body_com[1].z < g.hinge_from_body_com[1].z);
    }

    #[test]
    fn centre_of_mass_is_on_the_z_axis_by_symmetry_and_drops_with_the_payload() {
        let p = VehicleParams::<f64>::experimental();
        let g = Geometry::new(&p, Configuration::TwoArmsFolded24.fold_pattern());
        let pl = p.payload.unwrap();
        let gd = Geometry::with_payload(&p, Configuration::TwoArmsFolded24.fold_pattern(), &pl);
        let cg = g.vehicle_com_from_body_com;
        assert!(cg.x.abs() < 1e-12 && cg.y.abs() < 1e-12);
        // Hand sum: m_D d_DB,z / m_Σ moves C down by 0.083 * 0.157 / 0.707 relative to the
        // no-payload centre scaled by 0.624 / 0.707.
        let expected = (cg.z * 0.624 + 0.083 * -0.157) / 0.707;
        assert!((gd.vehicle_com_from_body_com.z - expected).abs() < 1e-12);
        assert!((gd.total_mass - 0.707).abs() < 1e-12);
    }
}
