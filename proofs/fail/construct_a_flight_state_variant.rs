// The run-time wrapper is opaque: no variant to build a state from.
use hinged_quad::states::{FlightContext, FlightState};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _ = FlightState::FourArms(ctx.start());
}
