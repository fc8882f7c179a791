// The payload is grasped on the ground: arms 2 and 4 folded in the air cannot take it.
use hinged_quad::states::{FlightContext, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(folding) = ctx.start().fold_two_arms::<TwoArms24>(0.0, 0.0) else { return };
    let two = folding.complete();
    let _ = two.grasp();
}
