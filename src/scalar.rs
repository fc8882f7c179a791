//! The scalar type every model computation is generic over.
//!
//! The flight core runs in `f32` on a microcontroller and in `f64` on a host; both implement
//! [`Real`]. Float maths goes through [`nalgebra::RealField`] / [`nalgebra::ComplexField`] so that
//! it works without `std` (nalgebra's `libm` feature supplies the functions).

use nalgebra::RealField;

/// A real scalar usable by the model, allocation and control code (`f32` or `f64`).
///
/// Besides nalgebra's maths it offers the three operations the hot path needs most, in the
/// form the target executes fastest and with IEEE results identical on every target (so
/// that a flight controller and a host agree bit for bit):
/// - [`Real::square_root`]: correctly rounded `√x` — `VSQRT.F32` on the Cortex-M4F (libm's
///   software `sqrtf` there costs tens of instructions), the native instruction elsewhere;
/// - [`Real::larger`] / [`Real::smaller`]: a compare and a select (`if a > b { a } else { b }`),
///   which compile to a compare and a conditional move instead of a call to `fmaxf`/`fminf`
///   on targets without `VMAXNM`. Unlike `f32::max` a NaN is not dropped: if either operand
///   is NaN the result is `other` (the hot path only sees finite numbers; non-finite
///   requests are answered before any arithmetic).
pub trait Real: RealField + Copy {
    /// `√x`, correctly rounded (NaN for negative `x`).
    fn square_root(self) -> Self;
    /// `self` if it is larger than `other`, else `other` (so `other` when either is NaN).
    fn larger(self, other: Self) -> Self;
    /// `self` if it is smaller than `other`, else `other` (so `other` when either is NaN).
    fn smaller(self, other: Self) -> Self;
}

impl Real for f32 {
    #[inline(always)]
    fn square_root(self) -> Self {
        #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
        {
            // SAFETY: `hinged_quad_vsqrtf` (below) is VSQRT.F32 on s0 and a return: it reads
            // its argument and writes its result as the eabihf calling convention says.
            unsafe { hinged_quad_vsqrtf(self) }
        }
        #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
        {
            nalgebra::ComplexField::sqrt(self)
        }
    }

    #[inline(always)]
    fn larger(self, other: Self) -> Self {
        if self > other {
            self
        } else {
            other
        }
    }

    #[inline(always)]
    fn smaller(self, other: Self) -> Self {
        if self < other {
            self
        } else {
            other
        }
    }
}

// VSQRT.F32 as a leaf function (the eabihf convention passes and returns an `f32` in s0):
// inline `asm!` with S registers needs the `vfp2` target feature, which stable Rust cannot
// enable or test for on ARM; the call costs two instructions against libm's software `sqrtf`.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
core::arch::global_asm!(
    ".section .text.hinged_quad_vsqrtf,\"ax\",%progbits",
    ".globl hinged_quad_vsqrtf",
    ".p2align 1",
    ".type hinged_quad_vsqrtf,%function",
    ".thumb_func",
    ".fpu fpv4-sp-d16",
    "hinged_quad_vsqrtf:",
    "vsqrt.f32 s0, s0",
    "bx lr",
    ".size hinged_quad_vsqrtf, . - hinged_quad_vsqrtf",
);

#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
extern "C" {
    fn hinged_quad_vsqrtf(x: f32) -> f32;
}

impl Real for f64 {
    #[inline(always)]
    fn square_root(self) -> Self {
        nalgebra::ComplexField::sqrt(self)
    }

    #[inline(always)]
    fn larger(self, other: Self) -> Self {
        if self > other {
            self
        } else {
            other
        }
    }

    #[inline(always)]
    fn smaller(self, other: Self) -> Self {
        if self < other {
            self
        } else {
            other
        }
    }
}

/// Converts an `f64` constant into the working scalar type.
#[inline]
pub fn c<T: Real>(value: f64) -> T {
    nalgebra::convert(value)
}

/// `‖v‖` with [`Real::square_root`].
#[inline(always)]
pub fn norm<T: Real, const R: usize, const C: usize>(v: &nalgebra::SMatrix<T, R, C>) -> T {
    v.norm_squared().square_root()
}

/// `max_k |v_k|` over every entry with [`Real::larger`] (NaN entries are skipped).
#[inline(always)]
pub fn amax<T: Real, const R: usize, const C: usize>(v: &nalgebra::SMatrix<T, R, C>) -> T {
    v.iter().fold(T::zero(), |m, x| x.abs().larger(m))
}

/// Converts a working scalar into `f64` (for error reports and host output).
#[inline]
pub fn to_f64<T: Real>(value: T) -> f64 {
    // `f32`/`f64` always convert; the fallback only exists for exotic `RealField` types.
    nalgebra::try_convert(value).unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_root_is_the_correctly_rounded_root() {
        for k in 0..2000 {
            let x = (k as f32) * 0.37 + 1e-3 * k as f32 * k as f32;
            assert_eq!(x.square_root().to_bits(), x.sqrt().to_bits(), "{x}");
            let y = f64::from(x) * 1.1;
            assert_eq!(y.square_root().to_bits(), y.sqrt().to_bits(), "{y}");
        }
        assert!((-1.0f32).square_root().is_nan());
        assert_eq!(0.0f64.square_root(), 0.0);
    }

    #[test]
    fn larger_and_smaller_select_and_return_other_for_nan() {
        assert_eq!(2.0f32.larger(1.0), 2.0);
        assert_eq!(1.0f32.larger(2.0), 2.0);
        assert_eq!(2.0f64.smaller(1.0), 1.0);
        assert_eq!(f32::NAN.larger(1.0), 1.0);
        assert!(1.0f32.larger(f32::NAN).is_nan());
        assert_eq!(f64::NAN.smaller(-3.0), -3.0);
        assert_eq!(f64::INFINITY.smaller(5.0), 5.0);
    }

    #[test]
    fn amax_and_norm_of_a_vector() {
        let v = nalgebra::Vector4::new(1.0f64, -7.5, 3.0, f64::NAN);
        assert_eq!(amax(&v), 7.5);
        let w = nalgebra::Vector3::new(3.0f32, 4.0, 0.0);
        assert_eq!(norm(&w), 5.0);
    }
}
