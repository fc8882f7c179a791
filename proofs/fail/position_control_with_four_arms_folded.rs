// With four arms folded there is no thrust along z_B: no position control (`control` needs
// a `Hovering` configuration), only `hold_level`.
use hinged_quad::control::{PositionSetpoint, VehicleState};
use hinged_quad::states::FlightContext;

fn fly(state: &VehicleState<f64>, setpoint: &PositionSetpoint<f64>) {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let mut four = ctx.start().begin_fold_four().complete();
    let _ = four.control(state, setpoint);
}

fn main() {}
