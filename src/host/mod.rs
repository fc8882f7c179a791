//! The host tools (feature `std`), re-exported at the crate root: they build on the flight
//! core and nothing in the core depends on them.

pub mod analysis;
#[cfg(feature = "certify")]
pub mod certificate;
#[cfg(all(feature = "clarabel", feature = "lqr"))]
pub mod comparison;
#[cfg(feature = "lqr")]
pub mod lqr;
pub mod request_line;
pub mod scenario;
pub mod simulation;
pub mod svg;
#[cfg(feature = "testing")]
pub mod testing;
pub mod vehicle_file;
