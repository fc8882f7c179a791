// Four arms folded cannot unfold only two of them.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let four = ctx.start().begin_fold_four().complete();
    let _ = four.unfold_two_arms(0.0, 0.0);
}
