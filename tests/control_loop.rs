//! The cascaded controller closes the loop: on a rigid body driven by the thrusts it
//! commands (torque `M_τ u`, the full thrust vector `Σ z_{A_i} u_i` including the folded
//! propellers' sideways push, inertia `J_Σ`), it brings the vehicle from an offset back to the
//! setpoint, in the unfolded and two-arms-folded configurations, in f64 and f32; with four
//! arms folded the attitude loop levels the vehicle. (The full five-body simulator is another
//! issue; a rigid body is what the controller's model assumes.) Every case flies the
//! default context (the paper's bound, `c ≡ 0`) and the exact locked-arm bound (`c(ω)` and
//! its lead term, what the comparison flies).

use hinged_quad::allocation::{ActiveSetAllocator, AllocationSettings};
use hinged_quad::attitude_gains::AttitudeGains;
use hinged_quad::control::{yaw_of, PositionSetpoint, VehicleState};
use hinged_quad::scalar::{c, Real};
use hinged_quad::states::{FlightContext, FlightState};
use hinged_quad::{Configuration, FoldingBoundSettings, VehicleModel, VehicleParams};
use nalgebra::{UnitQuaternion, Vector3};

type Flight<'c, T> = FlightState<'c, T, ActiveSetAllocator<T>>;

/// Integrates the rigid body for `seconds` under the flight state's commands (1 kHz control,
/// semi-implicit Euler at 1 ms).
fn fly<'c, T: Real>(
    mut st: Flight<'c, T>,
    mut s: VehicleState<T>,
    sp: &PositionSetpoint<T>,
    seconds: f64,
) -> (Flight<'c, T>, VehicleState<T>) {
    let dt = 1e-3;
    let cfg = st.configuration().unwrap();
    let m = *st.context().model().configuration(cfg).unwrap();
    let mass = m.geometry.total_mass;
    let j = m.vehicle_inertia;
    let j_inv = j.try_inverse().unwrap();
    let g = st.context().model().params.gravity;
    for _ in 0..(seconds / dt) as usize {
        let out = st.control(&s, sp);
        let wrench = m.mixer.matrix * out.thrusts;
        // The full thrust vector: folded propellers push sideways too (the paper's
        // unmodelled disturbance, sec:indivThrustComp).
        let force_b = (0..4).fold(Vector3::zeros(), |f, i| {
            f + m.geometry.thrust_axis(i) * out.thrusts[i]
        });
        let tau = Vector3::new(wrench[1], wrench[2], wrench[3]);
        let acc = s.attitude * force_b / mass - Vector3::z() * g;
        let w = s.angular_velocity_b;
        let wdot = j_inv * (tau - w.cross(&(j * w)));
        let h: T = c(dt);
        s.velocity_e += acc * h;
        s.position_e += s.velocity_e * h;
        s.angular_velocity_b += wdot * h;
        s.attitude *= UnitQuaternion::from_scaled_axis(s.angular_velocity_b * h);
        st = st.advance(h);
    }
    (st, s)
}

fn start<T: Real>(offset: f64, yaw: f64) -> VehicleState<T> {
    VehicleState {
        position_e: Vector3::new(c(offset), c(-offset), c(offset)),
        velocity_e: Vector3::zeros(),
        attitude: UnitQuaternion::from_euler_angles(c(0.2), c(-0.15), c(yaw)),
        angular_velocity_b: Vector3::new(c(0.5), c(-0.3), c(0.2)),
        angular_acceleration_b: Vector3::new(c(2.0), c(-1.0), c(3.0)),
    }
}

fn setpoint<T: Real>() -> PositionSetpoint<T> {
    PositionSetpoint::hold(Vector3::zeros(), T::zero())
}

/// The experimental vehicle's flight context with `bounds`.
fn context<T: Real>(bounds: FoldingBoundSettings) -> FlightContext<T, ActiveSetAllocator<T>> {
    let params = VehicleParams::<f64>::experimental().cast::<T>();
    let model = VehicleModel::with_settings(params, bounds).unwrap();
    let gains = Configuration::ALL.map(AttitudeGains::experimental);
    FlightContext::with_qp(model, gains, &AllocationSettings::default()).unwrap()
}

const BOUNDS: [FoldingBoundSettings; 2] =
    [FoldingBoundSettings::PAPER, FoldingBoundSettings::EXACT];

fn recovers<T: Real>(cfg: Configuration) {
    for bounds in BOUNDS {
        recovers_with::<T>(cfg, bounds);
    }
}

fn recovers_with<T: Real>(cfg: Configuration, bounds: FoldingBoundSettings) {
    let mut ctx = context::<T>(bounds);
    let h: T = c(core::f64::consts::FRAC_PI_2);
    // The configuration as a restarting controller would resume it from its hinge angles.
    let angles = cfg.fold_pattern().0.map(|f| if f { h } else { T::zero() });
    let st = ctx.resume(angles, cfg.holds_payload()).unwrap();
    assert_eq!(st.configuration(), Some(cfg));
    let (_, s) = fly(st, start(0.5, 0.3), &setpoint(), 8.0);
    let pos = hinged_quad::scalar::to_f64(s.position_e.norm());
    let vel = hinged_quad::scalar::to_f64(s.velocity_e.norm());
    let yaw = hinged_quad::scalar::to_f64(yaw_of(&s.attitude));
    assert!(
        pos < 0.02 && vel < 0.02,
        "{cfg} ({bounds:?}): position error {pos} m, speed {vel} m/s after 8 s"
    );
    assert!(yaw.abs() < 0.02, "{cfg} ({bounds:?}): yaw {yaw}");
}

#[test]
fn unfolded_recovers_from_an_offset_in_f64_and_f32() {
    recovers::<f64>(Configuration::Unfolded);
    recovers::<f32>(Configuration::Unfolded);
}

#[test]
fn two_arms_folded_recovers_from_an_offset_and_the_payload_too() {
    recovers::<f64>(Configuration::TwoArmsFolded24);
    recovers::<f64>(Configuration::TwoArmsFolded13);
    recovers::<f32>(Configuration::TwoArmsFolded24Payload);
}

#[test]
fn four_arms_folded_attitude_control_levels_the_vehicle() {
    for bounds in BOUNDS {
        four_arms_level(bounds);
    }
}

fn four_arms_level(bounds: FoldingBoundSettings) {
    let mut ctx = context::<f64>(bounds);
    let mut st = FlightState::start(&mut ctx)
        .begin_fold_four()
        .unwrap()
        .complete()
        .unwrap();
    let mut s = start::<f64>(0.0, 0.0);
    // Attitude only: integrate rotation (the vehicle falls; position is not controlled).
    let m = *st
        .context()
        .model()
        .configuration(Configuration::FourArmsFolded)
        .unwrap();
    let j = m.vehicle_inertia;
    let j_inv = j.try_inverse().unwrap();
    for _ in 0..1500 {
        let out = st.control(&s, &setpoint());
        let wrench = m.mixer.matrix * out.thrusts;
        let tau = Vector3::new(wrench[1], wrench[2], wrench[3]);
        assert!(
            out.thrusts.iter().all(|u| *u <= 0.0),
            "folded propellers stay reversed"
        );
        let w = s.angular_velocity_b;
        s.angular_velocity_b += j_inv * (tau - w.cross(&(j * w))) * 1e-3;
        s.attitude *= UnitQuaternion::from_scaled_axis(s.angular_velocity_b * 1e-3);
    }
    let z = s.attitude * Vector3::z();
    assert!(z.z > 0.999, "z_B not vertical after 1.5 s: {z}");
}
