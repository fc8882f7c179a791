// No allocator exists while all four arms move.
use hinged_quad::allocation::FoldingOffsets;
use hinged_quad::states::FlightContext;
use nalgebra::Vector4;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let mut folding = ctx.start().begin_fold_four();
    let _ = folding.allocate(&Vector4::zeros(), &FoldingOffsets::none());
}
