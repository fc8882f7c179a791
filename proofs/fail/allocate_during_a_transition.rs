// No allocator exists while the arms move.
use hinged_quad::states::{FlightContext, Sustained};
use nalgebra::Vector4;

fn main() {
    let folding = Sustained::start(FlightContext::<f64>::experimental()).begin_fold_four();
    let _ = folding.allocate(&Vector4::new(0.0, 0.0, 0.0, 0.0));
}
