// Nor while they unfold.
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::FlightContext;

fn fly(state: &VehicleState<f64>, setpoint: &PositionSetpoint<f64>) {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let four = ctx.start().begin_fold_four().complete();
    let mut unfolding = four.begin_unfold_four();
    let _ = unfolding.control(state, setpoint);
}

fn main() {}
