// Dropping the payload unfolds the arms: there is no way from the payload configuration to
// arms 2 and 4 folded without it.
use hinged_quad::states::{FlightContext, Progress, Sustained, TwoArms24};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(grasping) = ctx.start().land().grasp() else { return };
    let Progress::Done(holding) = grasping.advance(2.0) else { return };
    let Ok(unfolding) = holding.unfold_two_arms(0.0, 0.0) else { return };
    let _: Sustained<'_, f64, _, TwoArms24> = unfolding.complete();
}
