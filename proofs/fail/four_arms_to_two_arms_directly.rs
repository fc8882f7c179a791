// Four arms folded reaches two arms folded only through unfolded.
use hinged_quad::states::{FlightContext, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let four = ctx.start().begin_fold_four().complete();
    let _ = four.fold_two_arms::<TwoArms24>(0.0, 0.0);
}
