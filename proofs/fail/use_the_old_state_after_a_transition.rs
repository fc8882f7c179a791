// Transitions take the old state by value: it is gone afterwards.
use hinged_quad::states::{FlightContext, Sustained, TwoArms24};
use nalgebra::Vector4;

fn main() {
    let mut unfolded = Sustained::start(FlightContext::<f64>::experimental());
    let _two = unfolded.fold_two_arms::<TwoArms24>(0.0, 0.0);
    let _ = unfolded.allocate(&Vector4::new(6.0, 0.0, 0.0, 0.0));
}
