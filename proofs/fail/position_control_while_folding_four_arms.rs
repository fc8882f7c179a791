// No position control while all four arms fold: only the constant command.
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::FlightContext;

fn fly(state: &VehicleState<f64>, setpoint: &PositionSetpoint<f64>) {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let mut folding = ctx.start().begin_fold_four();
    let _ = folding.control(state, setpoint);
}

fn main() {}
