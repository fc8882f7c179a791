// Nor while holding the payload.
use hinged_quad::states::{FlightContext, Progress};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let Ok(grasping) = ctx.start().land().grasp() else { return };
    let Progress::Done(holding) = grasping.advance(2.0) else { return };
    let _ = holding.begin_fold_four();
}
