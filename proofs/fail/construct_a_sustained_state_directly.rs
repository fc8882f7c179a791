// A state exists only through a transition: its fields are private and it has no
// constructor.
use hinged_quad::states::{FlightContext, FourArms, Sustained};
use std::marker::PhantomData;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _: Sustained<'_, f64, _, FourArms> = Sustained {
        ctx: &mut ctx,
        yaw_offset: 0.0,
        _c: PhantomData,
    };
}
