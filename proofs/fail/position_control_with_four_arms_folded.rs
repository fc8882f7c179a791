// Four arms folded: no thrust along z_B, so no position control (attitude only).
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::{FlightContext, Sustained};
use nalgebra::{UnitQuaternion, Vector3};

fn main() {
    let mut four = Sustained::start(FlightContext::<f64>::experimental()).begin_fold_four().complete();
    let state = VehicleState {
        position_e: Vector3::zeros(),
        velocity_e: Vector3::zeros(),
        attitude: UnitQuaternion::identity(),
        angular_velocity_b: Vector3::zeros(),
    };
    let setpoint = PositionSetpoint {
        position_e: Vector3::zeros(),
        velocity_e: Vector3::zeros(),
        acceleration_e: Vector3::zeros(),
        yaw: 0.0,
    };
    let _ = four.control(&state, &setpoint);
}
