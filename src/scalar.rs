//! The scalar type every model computation is generic over.
//!
//! The flight core runs in `f32` on a microcontroller and in `f64` on a host; both implement
//! [`Real`]. Float maths goes through [`nalgebra::RealField`] / [`nalgebra::ComplexField`] so that
//! it works without `std` (nalgebra's `libm` feature supplies the functions).

use nalgebra::RealField;

/// A real scalar usable by the model, allocation and control code (`f32` or `f64`).
pub trait Real: RealField + Copy {}

impl<T: RealField + Copy> Real for T {}

/// Converts an `f64` constant into the working scalar type.
#[inline]
pub fn c<T: Real>(value: f64) -> T {
    nalgebra::convert(value)
}

/// Converts a working scalar into `f64` (for error reports and host output).
#[inline]
pub fn to_f64<T: Real>(value: T) -> f64 {
    // `f32`/`f64` always convert; the fallback only exists for exotic `RealField` types.
    nalgebra::try_convert(value).unwrap_or(f64::NAN)
}
