// A transition consumes the state it starts from.
use hinged_quad::states::{FlightContext, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let unfolded = ctx.start();
    let _folding = unfolded.fold_two_arms::<TwoArms24>(0.0, 0.0);
    let _ = unfolded.begin_fold_four();
}
