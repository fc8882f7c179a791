// Nor from the mirror pair, arms 1 and 3 folded.
use hinged_quad::states::{FlightContext, TwoArms13};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(folding) = ctx.start().fold_two_arms::<TwoArms13>(0.0, 0.0) else { return };
    let two = folding.complete();
    let _ = two.begin_fold_four();
}
