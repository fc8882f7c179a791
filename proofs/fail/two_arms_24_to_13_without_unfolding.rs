// One pair reaches the other only through unfolded.
use hinged_quad::states::{FlightContext, TwoArms13, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(folding) = ctx.start().fold_two_arms::<TwoArms24>(0.0, 0.0) else { return };
    let two = folding.complete();
    let _ = two.fold_two_arms::<TwoArms13>(0.0, 0.0);
}
