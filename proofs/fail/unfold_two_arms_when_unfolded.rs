// Unfolding two arms exists only in a two-arms-folded state.
use hinged_quad::states::{FlightContext, Sustained};

fn main() {
    let unfolded = Sustained::start(FlightContext::<f64>::experimental());
    let _ = unfolded.unfold_two_arms(0.0, 0.0);
}
