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
    /// `√ε` (machine epsilon), correctly rounded: a constant where the hot path needs it.
    const SQRT_EPSILON: Self;
    /// `√x`, correctly rounded (NaN for negative `x`).
    fn square_root(self) -> Self;
    /// `self` if it is larger than `other`, else `other` (so `other` when either is NaN).
    #[inline(always)]
    fn larger(self, other: Self) -> Self {
        if self > other {
            self
        } else {
            other
        }
    }
    /// `self` if it is smaller than `other`, else `other` (so `other` when either is NaN).
    #[inline(always)]
    fn smaller(self, other: Self) -> Self {
        if self < other {
            self
        } else {
            other
        }
    }
    /// `(sin x, cos x)`. In `f32`, Cephes' single-precision kernels after a three-part
    /// Cody–Waite reduction by π/4, all in `f32` (within 2 ulp of the correctly rounded
    /// values for |x| ≤ 8192, libm beyond): libm's `sinf`/`cosf` evaluate their kernels in
    /// `f64`, which the Cortex-M4F emulates in software (≈ 40 instructions per operation).
    fn sine_cosine(self) -> (Self, Self);
    /// `atan2(self, x)`, the angle of `(x, self)` in (−π, π]. In `f32`, Cephes' `atanf`
    /// kernel in `f32` (within 3 ulp: the quotient `y/x` and the quadrant's `±π` each round).
    fn arctangent2(self, x: Self) -> Self;
}

/// `(sin x, cos x)` in `f32` arithmetic only (see [`Real::sine_cosine`]).
fn sine_cosine_f32(x: f32) -> (f32, f32) {
    if !(x.abs() <= 8192.0) {
        return nalgebra::ComplexField::sin_cos(x);
    }
    const FOUR_OVER_PI: f32 = 1.273_239_5;
    const DP1: f32 = 0.785_156_25;
    const DP2: f32 = 2.418_756_5e-4;
    const DP3: f32 = 3.774_895e-8;
    let a = x.abs();
    // The octant j (even: the reduction is about the nearest multiple of π/4 with j even).
    let mut j = (a * FOUR_OVER_PI) as u32;
    let mut y = j as f32;
    if j & 1 == 1 {
        j += 1;
        y += 1.0;
    }
    let r = ((a - y * DP1) - y * DP2) - y * DP3;
    let z = r * r;
    let sin_r = ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r;
    let cos_r =
        ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    let (mut s, mut c) = match (j >> 1) & 3 {
        0 => (sin_r, cos_r),
        1 => (cos_r, -sin_r),
        2 => (-sin_r, -cos_r),
        _ => (-cos_r, sin_r),
    };
    if x < 0.0 {
        s = -s;
    }
    if c == 0.0 {
        c = 0.0;
    }
    (s, c)
}

/// `atan(x)` in `f32` arithmetic only (Cephes `atanf`).
fn arctangent_f32(x: f32) -> f32 {
    const T3P8: f32 = 2.414_213_6;
    const TP8: f32 = 0.414_213_57;
    let a = x.abs();
    let (offset, t) = if a > T3P8 {
        (core::f32::consts::FRAC_PI_2, -1.0 / a)
    } else if a > TP8 {
        (core::f32::consts::FRAC_PI_4, (a - 1.0) / (a + 1.0))
    } else {
        (0.0, a)
    };
    let z = t * t;
    let r =
        (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t
            + t
            + offset;
    if x < 0.0 {
        -r
    } else {
        r
    }
}

/// `atan2(y, x)` in `f32` arithmetic only.
fn arctangent2_f32(y: f32, x: f32) -> f32 {
    use core::f32::consts::{FRAC_PI_2, PI};
    if !(x.is_finite() && y.is_finite()) {
        return nalgebra::RealField::atan2(y, x);
    }
    if x == 0.0 {
        return if y > 0.0 {
            FRAC_PI_2
        } else if y < 0.0 {
            -FRAC_PI_2
        } else {
            nalgebra::RealField::atan2(y, x)
        };
    }
    let base = arctangent_f32(y / x);
    if x > 0.0 {
        base
    } else if y >= 0.0 {
        base + PI
    } else {
        base - PI
    }
}

impl Real for f32 {
    /// `2^{−11.5}`.
    const SQRT_EPSILON: f32 = 3.452_669_8e-4;

    #[inline]
    fn sine_cosine(self) -> (Self, Self) {
        sine_cosine_f32(self)
    }

    #[inline]
    fn arctangent2(self, x: Self) -> Self {
        arctangent2_f32(self, x)
    }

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
    /// `2^{−26}`.
    const SQRT_EPSILON: f64 = 1.490_116_119_384_765_6e-8;

    #[inline(always)]
    fn square_root(self) -> Self {
        nalgebra::ComplexField::sqrt(self)
    }

    #[inline(always)]
    fn sine_cosine(self) -> (Self, Self) {
        nalgebra::ComplexField::sin_cos(self)
    }

    #[inline(always)]
    fn arctangent2(self, x: Self) -> Self {
        nalgebra::RealField::atan2(self, x)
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

/// Whether every value is finite: `Σ 0 · x = 0` (`0 · x` is `±0` for finite `x` and NaN for
/// `±∞` and NaN, and NaN spreads through the sum): a product and a sum per value and one
/// compare, without the branches of a classification per value.
#[inline(always)]
pub fn all_finite<T: Real>(values: impl IntoIterator<Item = T>) -> bool {
    let zero = T::zero();
    values.into_iter().fold(zero, |s, x| s + x * zero) == zero
}

/// Converts a working scalar into `f64` (for error reports and host output).
#[inline]
pub fn to_f64<T: Real>(value: T) -> f64 {
    // `f32`/`f64` always convert; the fallback only exists for exotic `RealField` types.
    nalgebra::try_convert(value).unwrap_or(f64::NAN)
}

/// Deterministic pseudo-random numbers in `[−0.5, 0.5)` for the core's unit tests
/// (xorshift64; the seed must not be 0). The host's `testing::RequestGenerator` needs the
/// `testing` feature, which the `no_std` core's tests do not assume.
#[cfg(test)]
pub(crate) fn test_numbers(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_is_false_exactly_when_a_value_is_not_finite() {
        assert!(all_finite([0.0, -0.0, f64::MAX, -f64::MAX, 5e-324]));
        assert!(all_finite::<f32>([]));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..3 {
                let mut v = [1.0, f64::MAX, -2.0];
                v[k] = bad;
                assert!(!all_finite(v), "{v:?}");
                assert!(!all_finite(v.map(|x| x as f32)));
            }
        }
    }

    #[test]
    fn sqrt_epsilon_is_the_root_of_epsilon() {
        assert_eq!(f32::SQRT_EPSILON, f32::EPSILON.sqrt());
        assert_eq!(f64::SQRT_EPSILON, f64::EPSILON.sqrt());
        assert_eq!(f64::SQRT_EPSILON, 2f64.powi(-26));
    }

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

    /// Units in the last place between `a` and `b` (same sign assumed near 0 by the offset).
    fn ulps(a: f32, b: f32) -> u32 {
        let k = |x: f32| {
            let i = x.to_bits() as i32;
            if i < 0 {
                i32::MIN - i
            } else {
                i
            }
        };
        k(a).abs_diff(k(b))
    }

    #[test]
    fn sine_cosine_is_within_two_ulp_of_the_correctly_rounded_values() {
        let mut worst = 0;
        for k in -200_000..=200_000 {
            let x = k as f32 * 1.0e-4 * 3.3; // −66 … 66 rad, through every octant
            let (s, c) = x.sine_cosine();
            let (ds, dc) = f64::from(x).sin_cos();
            // Near a zero of sin or cos an ulp of the result is tiny: compare absolutely there.
            for (got, exact) in [(s, ds), (c, dc)] {
                if exact.abs() > 1e-3 {
                    worst = worst.max(ulps(got, exact as f32));
                } else {
                    assert!(
                        (f64::from(got) - exact).abs() < 1e-9,
                        "{x}: {got} vs {exact}"
                    );
                }
            }
        }
        assert!(worst <= 2, "{worst} ulp");
        assert_eq!(
            9000.0f32.sine_cosine(),
            nalgebra::ComplexField::sin_cos(9000.0f32)
        );
        let (s, c) = f32::NAN.sine_cosine();
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn arctangent2_is_within_three_ulp_and_has_the_quadrants() {
        let mut worst = 0;
        for i in -300..=300 {
            for j in -300..=300 {
                let (y, x) = (i as f32 * 0.0173, j as f32 * 0.0291);
                let got = y.arctangent2(x);
                let exact = f64::from(y).atan2(f64::from(x));
                if exact.abs() > 1e-3 {
                    worst = worst.max(ulps(got, exact as f32));
                } else {
                    assert!((f64::from(got) - exact).abs() < 1e-9, "{y}, {x}");
                }
            }
        }
        assert!(worst <= 3, "{worst} ulp");
        assert_eq!(1.0f32.arctangent2(0.0), core::f32::consts::FRAC_PI_2);
        assert_eq!((-1.0f32).arctangent2(0.0), -core::f32::consts::FRAC_PI_2);
        assert!(f32::NAN.arctangent2(1.0).is_nan());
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
