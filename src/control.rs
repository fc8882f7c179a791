//! The cascaded controller of `fig:control` (`sec:contorl`), in the `no_std` core.
//!
//! Position setpoint → (position controller) desired acceleration, hence the desired thrust
//! direction `z_B` and the total thrust `f_Σ` → (attitude controller) the rotation vector from
//! the desired to the current attitude and the LQR torque `τ = −K x` (`sec:attCtrl`) →
//! (allocation) thrusts → (propeller model) speed commands. With four arms folded there is no
//! thrust along `z_B`: the position controller is skipped and a desired attitude is commanded
//! directly.
//!
//! Frames: `E` is the inertial frame with `z_E` up; `B` the body frame; the attitude is the
//! rotation `R^{EB}` taking body coordinates to inertial ones (`v^E = R^{EB} v^B`). Nothing
//! here allocates.

use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3, Vector4};

use crate::attitude_gains::AttitudeGains;
use crate::scalar::{c, Real};

/// The vehicle's estimated state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleState<T: Real> {
    /// Position of the centre of mass, frame `E`, m.
    pub position_e: Vector3<T>,
    /// Velocity, frame `E`, m/s.
    pub velocity_e: Vector3<T>,
    /// Attitude `R^{EB}` (body to inertial).
    pub attitude: UnitQuaternion<T>,
    /// Angular velocity `ω_{BE}^B`, frame `B`, rad/s.
    pub angular_velocity_b: Vector3<T>,
    /// An estimate of the angular acceleration `ω̇`, frame `B`, rad/s² (zero when the
    /// estimator has none). Used only to predict the exact folding bound over the next
    /// control period ([`ControllerSettings::bound_lead_time`](crate::states::ControllerSettings::bound_lead_time)).
    pub angular_acceleration_b: Vector3<T>,
}

/// A position setpoint (with feed-forward) and the desired yaw with its rate and
/// acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionSetpoint<T: Real> {
    /// Desired position, frame `E`, m.
    pub position_e: Vector3<T>,
    /// Desired velocity, frame `E`, m/s.
    pub velocity_e: Vector3<T>,
    /// Feed-forward acceleration, frame `E`, m/s².
    pub acceleration_e: Vector3<T>,
    /// Desired yaw (heading of `x_B` about `z_E`), rad.
    pub yaw: T,
    /// Feed-forward yaw rate `ψ̇` about `z_E`, rad/s (0: regulate to a fixed heading).
    pub yaw_rate: T,
    /// Feed-forward yaw acceleration `ψ̈` about `z_E`, rad/s² (0 by default).
    pub yaw_acceleration: T,
}

impl<T: Real> PositionSetpoint<T> {
    /// Hold `position_e` (frame `E`, m) at heading `yaw` (rad): no velocity, no feed-forward.
    pub fn hold(position_e: Vector3<T>, yaw: T) -> Self {
        PositionSetpoint {
            position_e,
            velocity_e: Vector3::zeros(),
            acceleration_e: Vector3::zeros(),
            yaw,
            yaw_rate: T::zero(),
            yaw_acceleration: T::zero(),
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        let vectors = [&self.position_e, &self.velocity_e, &self.acceleration_e];
        crate::scalar::all_finite(vectors.into_iter().flat_map(|v| v.iter().copied()).chain([
            self.yaw,
            self.yaw_rate,
            self.yaw_acceleration,
        ]))
    }
}

impl<T: Real> VehicleState<T> {
    /// Whether every number is finite (and the attitude a unit quaternion to 1e-3).
    pub fn is_finite(&self) -> bool {
        let vectors = [
            &self.position_e,
            &self.velocity_e,
            &self.angular_velocity_b,
            &self.angular_acceleration_b,
        ];
        // A quaternion with a non-finite entry has a non-finite norm, which fails the test.
        let norm = crate::scalar::norm(&self.attitude.coords);
        crate::scalar::all_finite(vectors.into_iter().flat_map(|v| v.iter().copied()))
            && (norm - T::one()).abs() < c(1e-3)
    }
}

/// Physical limits on what a control step is given, each on every component of its vector
/// (`‖·‖∞`): a finite state estimate or setpoint beyond them is implausible — a diverged
/// estimator, a unit error, a corrupted message — and the step reports a fault with the safe
/// thrusts instead of flying it (a body rate of 1e20 rad/s used to command full asymmetric
/// thrust with no fault). The defaults lie far above what any flight of the comparison and
/// its campaigns reaches (the measured maxima are in each field's doc: `compare` and
/// `compare --monte-carlo 60`) and far below where the arithmetic loses its meaning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputLimits<T> {
    /// Position, state and setpoint, m (default 10⁴; flown: 4.6).
    pub position: T,
    /// Velocity, state and setpoint, m/s (default 100; flown: 9.8).
    pub velocity: T,
    /// The setpoint's feed-forward acceleration, m/s² (default 100, ≈ 10 g; flown: 15).
    pub acceleration: T,
    /// Body rate `ω`, rad/s (default 100: the paper's gyro, a BMI088, reads at most
    /// ±2000 °/s = 35 rad/s; flown: 28, recovering from a 60° tilt).
    pub body_rate: T,
    /// The estimate's angular acceleration `ω̇`, rad/s² (default 10⁵; flown: 2.5·10⁴, the
    /// stop impacts of the paper's immediate two-arms unfold).
    pub angular_acceleration: T,
    /// `|ψ|` of a setpoint and of a transition's yaw arguments, rad (default 10⁴, where an
    /// `f32` yaw still resolves 1e-3 rad; at most 10⁶, so that the re-based yaw offset
    /// `wrap(ψ − ψ_sp)` is always finite).
    pub yaw: T,
    /// The setpoint's yaw rate `|ψ̇|`, rad/s (default 50; flown: 7).
    pub yaw_rate: T,
    /// The setpoint's yaw acceleration `|ψ̈|`, rad/s² (default 10³; flown: 34).
    pub yaw_acceleration: T,
    /// A measured hinge rate `|β̇|`, rad/s (default 500: an arm swung by full thrust hits
    /// its stop at ≈ 38 rad/s; flown: 17). A hinge measurement beyond it, or an angle outside
    /// `[−π/4, 3π/4]`, is not used: the approach law leaves that arm's thrust as allocated,
    /// as for a measurement that is not finite.
    pub hinge_rate: T,
}

impl<T: Real> Default for InputLimits<T> {
    fn default() -> Self {
        InputLimits {
            position: c(1e4),
            velocity: c(100.0),
            acceleration: c(100.0),
            body_rate: c(100.0),
            angular_acceleration: c(1e5),
            yaw: c(1e4),
            yaw_rate: c(50.0),
            yaw_acceleration: c(1e3),
            hinge_rate: c(500.0),
        }
    }
}

/// The largest yaw limit [`InputLimits::validate`] accepts, rad.
pub const MAX_YAW_LIMIT: f64 = 1e6;

impl<T: Real> InputLimits<T> {
    /// Checks every limit: finite and positive, the yaw limit at most [`MAX_YAW_LIMIT`].
    pub fn validate(&self) -> Result<(), crate::validation::ParameterError> {
        use crate::validation::{at_most, positive};
        positive("limits.position", self.position)?;
        positive("limits.velocity", self.velocity)?;
        positive("limits.acceleration", self.acceleration)?;
        positive("limits.body_rate", self.body_rate)?;
        positive("limits.angular_acceleration", self.angular_acceleration)?;
        positive("limits.yaw", self.yaw)?;
        at_most("limits.yaw", self.yaw, MAX_YAW_LIMIT)?;
        positive("limits.yaw_rate", self.yaw_rate)?;
        positive("limits.yaw_acceleration", self.yaw_acceleration)?;
        positive("limits.hinge_rate", self.hinge_rate)
    }

    /// The first field of a (finite) state estimate beyond its limit; `None` if plausible.
    pub fn implausible_state(&self, state: &VehicleState<T>) -> Option<&'static str> {
        if beyond(&state.position_e, self.position) {
            Some("state.position_e")
        } else if beyond(&state.velocity_e, self.velocity) {
            Some("state.velocity_e")
        } else if beyond(&state.angular_velocity_b, self.body_rate) {
            Some("state.angular_velocity_b")
        } else if beyond(&state.angular_acceleration_b, self.angular_acceleration) {
            Some("state.angular_acceleration_b")
        } else {
            None
        }
    }

    /// The first field of a (finite) setpoint beyond its limit; `None` if plausible.
    pub fn implausible_setpoint(&self, setpoint: &PositionSetpoint<T>) -> Option<&'static str> {
        if beyond(&setpoint.position_e, self.position) {
            Some("setpoint.position_e")
        } else if beyond(&setpoint.velocity_e, self.velocity) {
            Some("setpoint.velocity_e")
        } else if beyond(&setpoint.acceleration_e, self.acceleration) {
            Some("setpoint.acceleration_e")
        } else if !self.admits_yaw(setpoint.yaw) {
            Some("setpoint.yaw")
        } else if !(setpoint.yaw_rate.abs() <= self.yaw_rate) {
            Some("setpoint.yaw_rate")
        } else if !(setpoint.yaw_acceleration.abs() <= self.yaw_acceleration) {
            Some("setpoint.yaw_acceleration")
        } else {
            None
        }
    }

    /// Whether a yaw (rad) is finite and within [`InputLimits::yaw`].
    pub fn admits_yaw(&self, yaw: T) -> bool {
        yaw.abs() <= self.yaw
    }

    /// Whether a hinge measurement (rad, rad/s) is finite, its angle in `[−π/4, 3π/4]` and
    /// its rate within [`InputLimits::hinge_rate`].
    pub fn admits_hinge(&self, angle: T, rate: T) -> bool {
        let quarter: T = c(core::f64::consts::FRAC_PI_4);
        angle >= -quarter && angle <= quarter * c(3.0) && rate.abs() <= self.hinge_rate
    }
}

/// Whether a component of `v` exceeds `limit` in magnitude (or is NaN).
fn beyond<T: Real>(v: &Vector3<T>, limit: T) -> bool {
    !(v.x.abs() <= limit && v.y.abs() <= limit && v.z.abs() <= limit)
}

/// Gains and limits of the position controller (a PD law on each axis of `E`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains<T> {
    /// Position gain per axis of `E`, 1/s² (default ω² with ω = 2 rad/s: 4).
    pub kp: Vector3<T>,
    /// Velocity gain per axis, 1/s (default 2ζω with ζ = 0.7: 2.8).
    pub kd: Vector3<T>,
    /// Largest angle between the commanded thrust direction and `z_E`, rad (default 45°).
    pub max_tilt: T,
    /// Smallest commanded vertical acceleration (specific thrust along `z_E`), m/s²
    /// (default 0.5: never command free fall through the position loop).
    pub min_vertical_acceleration: T,
}

impl<T: Real> Default for PositionGains<T> {
    fn default() -> Self {
        PositionGains {
            kp: Vector3::repeat(c(4.0)),
            kd: Vector3::repeat(c(2.8)),
            max_tilt: c(core::f64::consts::FRAC_PI_4),
            min_vertical_acceleration: c(0.5),
        }
    }
}

/// Quadratic propeller model: `f = k⁺ ω²` spinning forward, `f = −k⁻ ω²` in reverse.
///
/// Assumptions: thrust depends on speed alone (no inflow, battery or ground effect), the
/// motor reaches the commanded speed (the ESC tracks it, `sec:contorl`), and the direction of
/// rotation is the sign of the thrust. The defaults put `f_max = 7.8 N` and `f_min = −3.4 N` at
/// the same top speed of 2 000 rad/s (`fig:propCalib`: much less thrust in reverse at equal
/// speed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PropellerModel<T> {
    /// `k⁺`: forward thrust coefficient, N s² / rad² (default 7.8 / 2000²).
    pub forward_coefficient: T,
    /// `k⁻`: reverse thrust coefficient, N s² / rad² (default 3.4 / 2000²).
    pub reverse_coefficient: T,
}

impl<T: Real> Default for PropellerModel<T> {
    fn default() -> Self {
        PropellerModel {
            forward_coefficient: c(7.8 / 4.0e6),
            reverse_coefficient: c(3.4 / 4.0e6),
        }
    }
}

impl<T: Real> PropellerModel<T> {
    /// Signed speed command (rad/s; negative: reverse) for each thrust (N).
    pub fn speeds(&self, thrusts: &Vector4<T>) -> Vector4<T> {
        thrusts.map(|f| {
            if f >= T::zero() {
                (f / self.forward_coefficient).square_root()
            } else {
                -(-f / self.reverse_coefficient).square_root()
            }
        })
    }
}

/// Output of the position controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustCommand<T: Real> {
    /// `f_Σ`, N.
    pub total_thrust: T,
    /// The desired attitude `R^{EB}_d`.
    pub attitude: UnitQuaternion<T>,
    /// The desired (specific) acceleration that produced it, frame `E`, m/s².
    pub acceleration_e: Vector3<T>,
}

/// Position controller: desired acceleration `a = a_ff + K_d (v_d − v) + K_p (p_d − p) + g z_E`,
/// tilt-limited; desired `z_B = a/|a|`; `f_Σ = m a · z_B` (the projection on the current
/// thrust axis, so that a tilted vehicle does not climb while it rotates); desired attitude
/// from `z_B` and the yaw.
pub fn position_control<T: Real>(
    gains: &PositionGains<T>,
    state: &VehicleState<T>,
    setpoint: &PositionSetpoint<T>,
    mass: T,
    gravity: T,
) -> ThrustCommand<T> {
    let mut a = setpoint.acceleration_e
        + gains
            .kd
            .component_mul(&(setpoint.velocity_e - state.velocity_e))
        + gains
            .kp
            .component_mul(&(setpoint.position_e - state.position_e))
        + Vector3::z() * gravity;
    a.z = a.z.larger(gains.min_vertical_acceleration);
    // Tilt limit: |a_xy| ≤ a_z tan(max_tilt), keeping the horizontal direction.
    let horizontal = (a.x * a.x + a.y * a.y).square_root();
    let (sin_tilt, cos_tilt) = gains.max_tilt.sine_cosine();
    let limit = a.z * sin_tilt / cos_tilt;
    if horizontal > limit && horizontal > T::zero() {
        let k = limit / horizontal;
        a.x *= k;
        a.y *= k;
    }
    let z_desired = a / crate::scalar::norm(&a);
    let z_current = state.attitude * Vector3::z();
    ThrustCommand {
        total_thrust: (a.dot(&z_current) * mass).larger(T::zero()),
        attitude: attitude_from_thrust_direction(&z_desired, setpoint.yaw),
        acceleration_e: a,
    }
}

/// The attitude whose `z_B` is `z` and whose `x_B` lies in the vertical plane of heading `yaw`.
pub fn attitude_from_thrust_direction<T: Real>(z: &Vector3<T>, yaw: T) -> UnitQuaternion<T> {
    let (s, co) = yaw.sine_cosine();
    let heading = Vector3::new(co, s, T::zero());
    let y = z.cross(&heading);
    let length = crate::scalar::norm(&y);
    let y = if length > c(1e-6) {
        y / length
    } else {
        // z horizontal along the heading: fall back on the perpendicular heading.
        let y = z.cross(&Vector3::new(-s, co, T::zero()));
        y / crate::scalar::norm(&y)
    };
    let x = y.cross(z);
    unit_quaternion_from_basis(&Rotation3::from_basis_unchecked(&[x, y, *z]))
}

/// The unit quaternion of a rotation matrix `R` (Shepperd's branch on the largest of
/// `tr R`, `R_00`, `R_11`, `R_22`; with `d = 2 √(1 + tr R)` on the first branch,
/// `q = (d/4, (R_21 − R_12)/d, (R_02 − R_20)/d, (R_10 − R_01)/d)`), the same arithmetic as
/// nalgebra's `UnitQuaternion::from_rotation_matrix` but with [`Real::square_root`] (on the
/// Cortex-M4F `VSQRT` instead of libm's software `sqrtf`). Both roots are correctly rounded,
/// so the results are identical bit for bit (tested).
pub fn unit_quaternion_from_basis<T: Real>(r: &Rotation3<T>) -> UnitQuaternion<T> {
    let m = |i: usize, j: usize| r[(i, j)];
    let quarter: T = c(0.25);
    let two: T = c(2.0);
    let tr = m(0, 0) + m(1, 1) + m(2, 2);
    let q = if tr > T::zero() {
        let d = (tr + T::one()).square_root() * two;
        Quaternion::new(
            quarter * d,
            (m(2, 1) - m(1, 2)) / d,
            (m(0, 2) - m(2, 0)) / d,
            (m(1, 0) - m(0, 1)) / d,
        )
    } else if m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2) {
        let d = (T::one() + m(0, 0) - m(1, 1) - m(2, 2)).square_root() * two;
        Quaternion::new(
            (m(2, 1) - m(1, 2)) / d,
            quarter * d,
            (m(0, 1) + m(1, 0)) / d,
            (m(0, 2) + m(2, 0)) / d,
        )
    } else if m(1, 1) > m(2, 2) {
        let d = (T::one() + m(1, 1) - m(0, 0) - m(2, 2)).square_root() * two;
        Quaternion::new(
            (m(0, 2) - m(2, 0)) / d,
            (m(0, 1) + m(1, 0)) / d,
            quarter * d,
            (m(1, 2) + m(2, 1)) / d,
        )
    } else {
        let d = (T::one() + m(2, 2) - m(0, 0) - m(1, 1)).square_root() * two;
        Quaternion::new(
            (m(1, 0) - m(0, 1)) / d,
            (m(0, 2) + m(2, 0)) / d,
            (m(1, 2) + m(2, 1)) / d,
            quarter * d,
        )
    };
    UnitQuaternion::new_unchecked(q)
}

/// The rotation vector `(φ_e, θ_e, ψ_e)` of the rotation from the desired attitude to the
/// current one, in frame `B` (`sec:attCtrl`): `r = log(R_dᵀ R)`. With `q = q_d⁻¹ q` taken
/// the short way (`w ≥ 0`) and `v` its vector part, `r = v · 2 atan2(‖v‖, w) / ‖v‖` (`2v` as
/// `‖v‖ → 0`).
pub fn attitude_error<T: Real>(
    current: &UnitQuaternion<T>,
    desired: &UnitQuaternion<T>,
) -> Vector3<T> {
    let q = desired.inverse() * current;
    let (w, v) = (q.scalar(), q.vector().into_owned());
    let (w, v) = if w < T::zero() { (-w, -v) } else { (w, v) };
    let s = crate::scalar::norm(&v);
    let two = T::one() + T::one();
    if s > T::default_epsilon() {
        v * (two * s.arctangent2(w) / s)
    } else {
        v * two
    }
}

/// The attitude controller: `τ = −K (r, ω − ω_d)` with `r` from [`attitude_error`].
pub fn attitude_control<T: Real>(
    gains: &AttitudeGains<T>,
    state: &VehicleState<T>,
    desired: &UnitQuaternion<T>,
    desired_rate_b: &Vector3<T>,
) -> Vector3<T> {
    let r = attitude_error(&state.attitude, desired);
    gains.torque(&r, &(state.angular_velocity_b - desired_rate_b))
}

/// The yaw feed-forward of a setpoint, frame `B`: the desired body rate
/// `ω_d = ψ̇ R^{BE} z_E` (so that the LQR does not regulate the rate of a turning heading to
/// zero) and the torque `τ_ff = J_Σ ψ̈ R^{BE} z_E` that accelerates the heading. Without it
/// the LQR lags a turning reference by tens of degrees (the figure eight of `eq:figEight`).
pub fn yaw_feedforward<T: Real>(
    setpoint: &PositionSetpoint<T>,
    attitude: &UnitQuaternion<T>,
    vehicle_inertia: &nalgebra::Matrix3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let z_b = attitude.inverse() * Vector3::z();
    (
        z_b * setpoint.yaw_rate,
        vehicle_inertia * z_b * setpoint.yaw_acceleration,
    )
}

/// An angle wrapped to (−π, π], rad.
pub fn wrap_angle<T: Real>(a: T) -> T {
    let (s, c) = a.sine_cosine();
    s.arctangent2(c)
}

/// Yaw (heading of `x_B` about `z_E`) of an attitude, rad.
pub fn yaw_of<T: Real>(attitude: &UnitQuaternion<T>) -> T {
    let x = attitude * Vector3::x();
    x.y.arctangent2(x.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quaternion_of_a_basis_is_nalgebras_bit_for_bit_on_every_branch() {
        // Rotations about every axis by angles up to π reach all four of Shepperd's branches
        // (trace > 0; and R_00, R_11, R_22 the largest diagonal entry).
        let mut branches = [false; 4];
        for axis in [
            Vector3::new(1.0, 0.1, -0.2),
            Vector3::new(0.1, 1.0, 0.3),
            Vector3::new(-0.2, 0.1, 1.0),
            Vector3::new(0.5, -0.5, 0.7),
        ] {
            for k in 0..64 {
                let angle = -3.1 + 6.2 * f64::from(k) / 63.0;
                let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
                let m = r.matrix();
                let tr = m.trace();
                branches[if tr > 0.0 {
                    0
                } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
                    1
                } else if m[(1, 1)] > m[(2, 2)] {
                    2
                } else {
                    3
                }] = true;
                let ours = unit_quaternion_from_basis(&r);
                let theirs = UnitQuaternion::from_rotation_matrix(&r);
                assert_eq!(ours.coords, theirs.coords, "angle {angle}");
                let r32: Rotation3<f32> = nalgebra::convert(r);
                assert_eq!(
                    unit_quaternion_from_basis(&r32).coords,
                    UnitQuaternion::from_rotation_matrix(&r32).coords
                );
            }
        }
        assert_eq!(branches, [true; 4]);
    }

    fn hover_state() -> VehicleState<f64> {
        VehicleState {
            position_e: Vector3::zeros(),
            velocity_e: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity_b: Vector3::zeros(),
            angular_acceleration_b: Vector3::zeros(),
        }
    }

    #[test]
    fn hover_at_the_setpoint_commands_the_weight_and_level_attitude() {
        let sp = PositionSetpoint::hold(Vector3::zeros(), 0.0);
        let cmd = position_control(&PositionGains::default(), &hover_state(), &sp, 0.624, 9.81);
        assert!((cmd.total_thrust - 0.624 * 9.81).abs() < 1e-12);
        assert!(cmd.attitude.angle() < 1e-12);
    }

    #[test]
    fn a_far_setpoint_is_tilt_limited() {
        let sp = PositionSetpoint::hold(Vector3::new(100.0, 0.0, 0.0), 0.0);
        let cmd = position_control(&PositionGains::default(), &hover_state(), &sp, 0.624, 9.81);
        let z = cmd.attitude * Vector3::z();
        assert!((z.z.acos() - core::f64::consts::FRAC_PI_4).abs() < 1e-9);
        assert!(z.x > 0.0, "tilts toward the setpoint");
    }

    #[test]
    fn attitude_error_is_the_rotation_vector_from_desired_to_current() {
        let current = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let desired = UnitQuaternion::identity();
        let r = attitude_error(&current, &desired);
        assert!((r - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        // The LQR pushes back: roll error +0.1 rad gives a negative roll torque.
        let tau = attitude_control(
            &AttitudeGains::experimental(crate::Configuration::Unfolded),
            &VehicleState {
                attitude: current,
                ..hover_state()
            },
            &desired,
            &Vector3::zeros(),
        );
        assert!(tau.x < 0.0);
    }

    #[test]
    fn desired_attitude_has_the_requested_yaw_and_thrust_direction() {
        let z = Vector3::new(0.2, -0.1, 1.0).normalize();
        let q = attitude_from_thrust_direction(&z, 0.7f64);
        assert!(((q * Vector3::z()) - z).norm() < 1e-12);
        assert!((yaw_of(&q) - 0.7).abs() < 0.05);
    }

    #[test]
    fn the_yaw_feedforward_turns_about_the_vertical_seen_from_the_body() {
        // Rolled by 90° about x: y_B points along z_E, so the heading turns about y_B.
        let att = UnitQuaternion::from_euler_angles(core::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let mut sp = PositionSetpoint::hold(Vector3::zeros(), 0.0);
        sp.yaw_rate = 2.0;
        sp.yaw_acceleration = 3.0;
        let j = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 4.0));
        let (rate, torque) = yaw_feedforward(&sp, &att, &j);
        let z_b = att.inverse() * Vector3::z();
        assert!((z_b - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{z_b}");
        assert!((rate - Vector3::new(0.0, 2.0, 0.0)).norm() < 1e-12);
        assert!((torque - Vector3::new(0.0, 6.0, 0.0)).norm() < 1e-12);
        assert!(
            sp.is_finite()
                && !PositionSetpoint {
                    yaw: f64::NAN,
                    ..sp
                }
                .is_finite()
        );
    }

    #[test]
    fn a_state_or_setpoint_is_finite_unless_any_number_is_not() {
        let state = VehicleState {
            position_e: Vector3::new(1.0, -2.0, 3.0),
            velocity_e: Vector3::new(0.1, 0.2, -0.3),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
            angular_velocity_b: Vector3::new(1.0, 2.0, 3.0),
            angular_acceleration_b: Vector3::new(-1.0, 0.5, 0.0),
        };
        assert!(state.is_finite());
        let setpoint = PositionSetpoint {
            acceleration_e: Vector3::new(0.5, 0.0, -0.5),
            yaw_rate: 0.2,
            yaw_acceleration: -0.1,
            ..PositionSetpoint::hold(Vector3::new(0.0, 1.0, 2.0), 0.3)
        };
        assert!(setpoint.is_finite());
        // Every vector field of each, by name.
        type StateField = fn(&mut VehicleState<f64>) -> &mut Vector3<f64>;
        type SetpointField = fn(&mut PositionSetpoint<f64>) -> &mut Vector3<f64>;
        let state_fields: [(&str, StateField); 4] = [
            ("position_e", |s| &mut s.position_e),
            ("velocity_e", |s| &mut s.velocity_e),
            ("angular_velocity_b", |s| &mut s.angular_velocity_b),
            ("angular_acceleration_b", |s| &mut s.angular_acceleration_b),
        ];
        let setpoint_fields: [(&str, SetpointField); 3] = [
            ("position_e", |p| &mut p.position_e),
            ("velocity_e", |p| &mut p.velocity_e),
            ("acceleration_e", |p| &mut p.acceleration_e),
        ];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..3 {
                for (name, field) in state_fields {
                    let mut s = state;
                    field(&mut s)[k] = bad;
                    assert!(!s.is_finite(), "state {name}[{k}] = {bad}");
                }
                for (name, field) in setpoint_fields {
                    let mut p = setpoint;
                    field(&mut p)[k] = bad;
                    assert!(!p.is_finite(), "setpoint {name}[{k}] = {bad}");
                }
            }
            for k in 0..4 {
                let mut coords = state.attitude.coords;
                coords[k] = bad;
                let s = VehicleState {
                    attitude: UnitQuaternion::new_unchecked(nalgebra::Quaternion::from(coords)),
                    ..state
                };
                assert!(!s.is_finite());
            }
            for p in [
                PositionSetpoint {
                    yaw: bad,
                    ..setpoint
                },
                PositionSetpoint {
                    yaw_rate: bad,
                    ..setpoint
                },
                PositionSetpoint {
                    yaw_acceleration: bad,
                    ..setpoint
                },
            ] {
                assert!(!p.is_finite());
            }
        }
        // Finite but not a unit quaternion.
        let s = VehicleState {
            attitude: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.1, 0.0, 0.0, 0.0)),
            ..state
        };
        assert!(!s.is_finite());
    }

    #[test]
    fn angles_wrap_into_minus_pi_to_pi() {
        use core::f64::consts::PI;
        assert!((wrap_angle(1.5 * PI) + 0.5 * PI).abs() < 1e-12);
        assert!((wrap_angle(-2.5 * PI) + 0.5 * PI).abs() < 1e-12);
        assert!((wrap_angle(0.3f64) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn propeller_speeds_follow_the_quadratic_model_in_both_directions() {
        let m = PropellerModel::<f64>::default();
        let w = m.speeds(&Vector4::new(7.8, 0.0, -3.4, 1.95));
        assert!((w[0] - 2000.0).abs() < 1e-9 && w[1] == 0.0 && (w[2] + 2000.0).abs() < 1e-9);
        assert!((w[3] - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn input_limits_bound_every_component_and_refuse_what_is_not_a_limit() {
        let limits = InputLimits::<f64>::default();
        assert!(limits.validate().is_ok());
        let state = hover_state();
        assert_eq!(limits.implausible_state(&state), None);
        let sp = PositionSetpoint::hold(Vector3::zeros(), 0.0);
        assert_eq!(limits.implausible_setpoint(&sp), None);
        // Every component counts, in either sign.
        for k in 0..3 {
            for sign in [1.0, -1.0] {
                let mut s = state;
                s.angular_velocity_b[k] = sign * 100.5;
                assert_eq!(
                    limits.implausible_state(&s),
                    Some("state.angular_velocity_b")
                );
                let mut p = sp;
                p.velocity_e[k] = sign * 100.5;
                assert_eq!(limits.implausible_setpoint(&p), Some("setpoint.velocity_e"));
            }
        }
        assert!(
            limits.admits_yaw(1e4) && !limits.admits_yaw(1.0001e4) && !limits.admits_yaw(f64::NAN)
        );
        let quarter = core::f64::consts::FRAC_PI_4;
        assert!(limits.admits_hinge(-quarter, 500.0) && limits.admits_hinge(3.0 * quarter, -500.0));
        assert!(!limits.admits_hinge(-quarter - 1e-9, 0.0));
        assert!(!limits.admits_hinge(0.0, 500.1) && !limits.admits_hinge(f64::NAN, 0.0));
        assert!(!limits.admits_hinge(0.0, f64::NAN));
        for (field, edit) in [
            (
                "limits.position",
                (|l| l.position = 0.0) as fn(&mut InputLimits<f64>),
            ),
            ("limits.angular_acceleration", |l| {
                l.angular_acceleration = -1.0
            }),
            ("limits.yaw", |l| l.yaw = 1.5e6),
            ("limits.yaw_rate", |l| l.yaw_rate = f64::NAN),
            ("limits.hinge_rate", |l| l.hinge_rate = f64::INFINITY),
        ] {
            let mut l = limits;
            edit(&mut l);
            assert_eq!(l.validate().unwrap_err().field, field);
        }
    }
}
