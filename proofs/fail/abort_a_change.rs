// There is no abort: a change ends on the stops it was going to.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let folding = ctx.start().begin_fold_four();
    let _ = folding.abort();
}
