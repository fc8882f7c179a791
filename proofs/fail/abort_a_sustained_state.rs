// Only transitions can be aborted.
use hinged_quad::states::{FlightContext, Sustained};

fn main() {
    let unfolded = Sustained::start(FlightContext::<f64>::experimental());
    let _ = unfolded.abort();
}
