// The grasp starts only on the ground.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _ = ctx.start().grasp();
}
