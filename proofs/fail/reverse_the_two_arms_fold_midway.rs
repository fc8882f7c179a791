// Nor can folding two arms start unfolding them.
use hinged_quad::states::{FlightContext, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(folding) = ctx.start().fold_two_arms::<TwoArms24>(0.0, 0.0) else { return };
    let _ = folding.unfold_two_arms(0.0, 0.0);
}
