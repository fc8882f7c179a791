// Folding in the air cannot enter the payload configuration (it needs the grasp on the
// ground: `FoldablePair` is not implemented for it).
use hinged_quad::states::{FlightContext, TwoArms24Payload};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _ = ctx.start().fold_two_arms::<TwoArms24Payload>(0.0, 0.0);
}
