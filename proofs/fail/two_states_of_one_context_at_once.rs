// A context flies one state at a time: a second state cannot be started while the first
// one holds the context.
use hinged_quad::states::FlightContext;

fn main() {
    let mut ctx = FlightContext::<f64, _>::experimental();
    let first = ctx.start();
    let second = ctx.start();
    let _ = (first.configuration(), second.configuration());
}
