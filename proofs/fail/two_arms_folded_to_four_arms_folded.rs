// TwoArmsFolded → FourArmsFolded directly: only Unfolded ↔ FourArmsFolded exists.
use hinged_quad::states::{FlightContext, Sustained, TwoArms24};

fn main() {
    let unfolded = Sustained::start(FlightContext::<f64>::experimental());
    let two = unfolded.fold_two_arms::<TwoArms24>(0.0, 0.0).unwrap();
    let _ = two.begin_fold_four();
}
