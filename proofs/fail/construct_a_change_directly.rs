// Nor can a change be made up (here: the end of a fold that never started).
use hinged_quad::states::{FlightContext, FoldingFourArms};
use std::marker::PhantomData;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let folding: FoldingFourArms<'_, f64, _> = FoldingFourArms {
        ctx: &mut ctx,
        yaw_offset: 0.0,
        elapsed: 10.0,
        _c: PhantomData,
    };
    let _four = folding.complete();
}
