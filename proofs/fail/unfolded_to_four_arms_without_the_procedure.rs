// Unfolded reaches four arms folded only through the folding procedure.
use hinged_quad::states::{FlightContext, FourArms, Sustained};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let _: Sustained<'_, f64, _, FourArms> = ctx.start().begin_fold_four();
}
