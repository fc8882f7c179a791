// A change cannot be reversed midway: folding four arms cannot start unfolding them.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let folding = ctx.start().begin_fold_four();
    let _ = folding.begin_unfold_four();
}
