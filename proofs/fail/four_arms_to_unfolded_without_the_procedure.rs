// And four arms folded reaches unfolded only through the unfolding procedure.
use hinged_quad::states::{FlightContext, Sustained, Unfolded};

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let four = ctx.start().begin_fold_four().complete();
    let _: Sustained<'_, f64, _, Unfolded> = four.begin_unfold_four();
}
