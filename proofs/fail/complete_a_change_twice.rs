// Completing consumes the change.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let folding = ctx.start().begin_fold_four();
    let _four = folding.complete();
    let _ = folding.complete();
}
