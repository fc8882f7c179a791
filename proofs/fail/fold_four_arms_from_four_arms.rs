// Folding all four arms starts only from the unfolded state.
use hinged_quad::states::{FlightContext, Sustained};

fn main() {
    let four = Sustained::start(FlightContext::<f64>::experimental()).begin_fold_four().complete();
    let _ = four.begin_fold_four();
}
