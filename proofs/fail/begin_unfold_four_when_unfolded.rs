// Unfolding all four arms starts only from four arms folded.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _ = ctx.start().begin_unfold_four();
}
