//! The mass properties the simulator integrates: the central body (its inertia derived from
//! the measured unfolded one), the four arms, the welded payload, and the composite rigid body
//! of a fixed hinge pattern.

use nalgebra::{Matrix3, Vector3};

use super::Spatial;
use crate::vehicle::VehicleParams;

/// The mass properties and geometry the simulator integrates.
#[derive(Clone, Debug)]
pub struct MultibodyModel {
    /// The vehicle's parameters.
    pub params: VehicleParams<f64>,
    /// `J_B`: the central body's inertia at its centre of mass, frame `B`, kg m².
    pub body_inertia: Matrix3<f64>,
    /// A payload welded to the central body, if held.
    pub payload: Option<PayloadBody>,
    pub(super) hinge_b: [Vector3<f64>; 4],
    pub(super) body_from_hinge: [Matrix3<f64>; 4],
}

/// A payload rigidly attached to the central body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadBody {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass relative to the body's, frame `B`, m.
    pub com_from_body_com: Vector3<f64>,
    /// Own inertia at its centre of mass, frame `B`, kg m².
    pub inertia: Matrix3<f64>,
}

pub(super) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

pub(super) fn rot_y(b: f64) -> Matrix3<f64> {
    let (s, c) = b.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

pub(super) fn parallel_axis(m: f64, d: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
}

impl MultibodyModel {
    /// The model of a vehicle; `None` if the derived body inertia is not positive definite.
    pub fn new(params: &VehicleParams<f64>) -> Option<Self> {
        let body_inertia = params.derived_body_inertia();
        body_inertia.cholesky()?;
        let body_from_hinge = core::array::from_fn(|i| {
            let (s, c) = params.hinge_yaw(i).sin_cos();
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
        });
        Some(MultibodyModel {
            params: *params,
            body_inertia,
            payload: None,
            hinge_b: core::array::from_fn(|i| -params.body_com_from_hinge(i)),
            body_from_hinge,
        })
    }

    /// The model holding the vehicle file's payload (arms 2 and 4 folded around it) as a
    /// point mass at its centre of mass. The file's `J_{Σ,2f+D}` is not used here: for the
    /// experimental vehicle it is the authors' approximation `J_{Σ,2f} + diag(1e-3, 1e-3, 0)`,
    /// smaller than the box's own parallel-axis term, and the box's own inertia is unknown.
    /// (The controller keeps using the file's value: a realistic model mismatch.) `None` if
    /// the vehicle has no payload or the body inertia is not positive definite.
    pub fn with_payload(params: &VehicleParams<f64>) -> Option<Self> {
        let mut m = Self::new(params)?;
        let pl = params.payload.as_ref()?;
        m.payload = Some(PayloadBody {
            mass: pl.mass,
            com_from_body_com: pl.com_from_body_com,
            inertia: Matrix3::zeros(),
        });
        Some(m)
    }

    /// Total mass, with the payload if held, kg.
    pub fn total_mass(&self) -> f64 {
        self.params.total_mass(false) + self.payload.map_or(0.0, |p| p.mass)
    }

    /// `R^{BA_i}` at hinge angle `beta`.
    pub fn body_from_arm(&self, i: usize, beta: f64) -> Matrix3<f64> {
        self.body_from_hinge[i] * rot_y(beta)
    }

    /// `d_{A_iB}^B` at hinge angle `beta`.
    pub fn arm_com(&self, i: usize, beta: f64) -> Vector3<f64> {
        self.hinge_b[i] - self.body_from_arm(i, beta) * self.params.hinge_from_arm_com
    }

    /// `d_{CB}^B`: the whole vehicle's centre of mass at hinge angles `beta`.
    pub fn vehicle_com(&self, beta: &[f64; 4]) -> Vector3<f64> {
        let first = (0..4).fold(Vector3::zeros(), |s, i| {
            s + self.arm_com(i, beta[i]) * self.params.arm_mass
        });
        let first = first
            + self
                .payload
                .map_or(Vector3::zeros(), |p| p.com_from_body_com * p.mass);
        first / self.total_mass()
    }

    /// The whole vehicle's inertia at its centre of mass, frame `B`, at hinge angles `beta`.
    pub fn vehicle_inertia(&self, beta: &[f64; 4]) -> Matrix3<f64> {
        let cm = self.vehicle_com(beta);
        let mut j = self.body_inertia + parallel_axis(self.params.body_mass, &(-cm));
        for i in 0..4 {
            let r = self.body_from_arm(i, beta[i]);
            j += r * self.params.arm_inertia * r.transpose()
                + parallel_axis(self.params.arm_mass, &(self.arm_com(i, beta[i]) - cm));
        }
        if let Some(p) = &self.payload {
            j += p.inertia + parallel_axis(p.mass, &(p.com_from_body_com - cm));
        }
        j
    }

    /// The composite rigid body with the hinges fixed at `beta`.
    pub(super) fn composite(&self, beta: &[f64; 4]) -> Option<Composite> {
        let p = &self.params;
        let mut mass = p.body_mass;
        let mut first = Vector3::zeros();
        let mut inertia = self.body_inertia;
        if let Some(pl) = &self.payload {
            mass += pl.mass;
            first += pl.com_from_body_com * pl.mass;
            inertia += pl.inertia + parallel_axis(pl.mass, &pl.com_from_body_com);
        }
        let mut arms = [CompositeArm::default(); 4];
        for i in 0..4 {
            let r = self.body_from_arm(i, beta[i]);
            let com = self.arm_com(i, beta[i]);
            let own = r * p.arm_inertia * r.transpose();
            mass += p.arm_mass;
            first += com * p.arm_mass;
            inertia += own + parallel_axis(p.arm_mass, &com);
            arms[i] = CompositeArm {
                com,
                hinge: self.hinge_b[i],
                axis: self.body_from_hinge[i].column(1).into_owned(),
                thrust_axis: r.column(2).into_owned(),
                propeller: com + r * p.propeller_from_arm_com,
                inertia: own,
            };
        }
        let mut spatial = Spatial::zeros();
        spatial
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * mass));
        spatial
            .fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&first)));
        spatial
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&skew(&first));
        spatial.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia);
        Some(Composite {
            beta: *beta,
            mass,
            first,
            inertia,
            spatial_inverse: spatial.try_inverse()?,
            arms,
        })
    }
}

/// One arm of the composite rigid body, frame `B`, relative to `B`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct CompositeArm {
    pub(super) com: Vector3<f64>,
    pub(super) hinge: Vector3<f64>,
    pub(super) axis: Vector3<f64>,
    pub(super) thrust_axis: Vector3<f64>,
    pub(super) propeller: Vector3<f64>,
    pub(super) inertia: Matrix3<f64>,
}

/// The vehicle as one rigid body at fixed hinge angles (frame `B`, about `B`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Composite {
    pub(super) beta: [f64; 4],
    pub(super) mass: f64,
    pub(super) first: Vector3<f64>,
    pub(super) inertia: Matrix3<f64>,
    pub(super) spatial_inverse: Spatial,
    pub(super) arms: [CompositeArm; 4],
}
