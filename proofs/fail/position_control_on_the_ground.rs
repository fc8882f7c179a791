// Landed, the motors are off: no control step but the motors-off command.
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::FlightContext;

fn fly(state: &VehicleState<f64>, setpoint: &PositionSetpoint<f64>) {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let mut landed = ctx.start().land();
    let _ = landed.control(state, setpoint);
}

fn main() {}
