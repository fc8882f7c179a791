// A transition completes once: completing consumes it.
use hinged_quad::states::{FlightContext, Sustained};

fn main() {
    let folding = Sustained::start(FlightContext::<f64>::experimental()).begin_fold_four();
    let _first = folding.complete();
    let _second = folding.complete();
}
