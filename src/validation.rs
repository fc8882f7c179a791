//! The one shape of a refused value, shared by every part of the library that validates
//! input: which field (by its path in the vehicle file or the name of the setting), which
//! value, and what is wrong with it ([`ParameterError`]). Vehicle parameters, allocation and
//! QP settings, controller settings and the comparison's run settings all report it.
//!
//! `no_std`, no heap: the field is a `&'static str` and the value an `f64`.

use crate::scalar::{to_f64, Real};

/// What is wrong with a value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Problem {
    /// NaN or infinite.
    NotFinite,
    /// Must be strictly positive.
    NotPositive,
    /// Must be strictly negative.
    NotNegative,
    /// Must not be negative.
    Negative,
    /// Must lie in the open interval `(low, high)`.
    OutOfRange {
        /// Lower end (excluded).
        low: f64,
        /// Upper end (excluded).
        high: f64,
    },
    /// Must not exceed `limit` in magnitude.
    TooLarge {
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// A matrix that must be symmetric is not; `value` is the largest asymmetry `|J_ij − J_ji|`.
    NotSymmetric,
    /// A matrix that must be positive definite is not; `value` is its smallest eigenvalue.
    NotPositiveDefinite,
    /// Principal moments of inertia violate the triangle inequality `J_1 + J_2 ≥ J_3` (no rigid
    /// body has them); `value` is the violation `J_3 − J_1 − J_2`.
    NotPhysicalInertia,
    /// A geometric quantity is degenerate (for example a zero-length arm); `value` says how.
    Degenerate,
    /// A quantity derived from valid-looking inputs is not finite (the inputs' magnitudes are
    /// too far apart for the arithmetic); `value` is the offending derived number.
    DerivedNotFinite,
    /// Finite, but outside the physically plausible closed range `[low, high]` (in the
    /// field's unit; for a signed quantity the range of its magnitude when `magnitude`; for
    /// an inertia `value` is the principal moment outside it): no vehicle or flight the
    /// library models has it (see [`crate::vehicle::plausible`]).
    Implausible {
        /// Smallest plausible value.
        low: f64,
        /// Largest plausible value.
        high: f64,
        /// Whether the range bounds the magnitude `|value|`.
        magnitude: bool,
    },
}

/// A closed range `[low, high]` of physically plausible values of one quantity, in its unit;
/// with `magnitude`, the range of `|x|` (a signed quantity such as a length along an axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plausible {
    /// Smallest plausible value (or magnitude).
    pub low: f64,
    /// Largest plausible value (or magnitude).
    pub high: f64,
    /// Whether the range bounds `|x|`.
    pub magnitude: bool,
}

impl Plausible {
    /// `[low, high]` for the value itself.
    pub const fn new(low: f64, high: f64) -> Self {
        Plausible {
            low,
            high,
            magnitude: false,
        }
    }

    /// `[low, high]` for the magnitude `|x|`.
    pub const fn magnitude(low: f64, high: f64) -> Self {
        Plausible {
            low,
            high,
            magnitude: true,
        }
    }

    /// Whether `x` (finite) lies in the range.
    pub fn contains(&self, x: f64) -> bool {
        let v = if self.magnitude { x.abs() } else { x };
        v >= self.low && v <= self.high
    }

    /// `Ok` when `x` is finite and in the range, else the error naming `field`.
    pub fn check<T: Real>(&self, field: &'static str, x: T) -> Result<(), ParameterError> {
        finite(field, x)?;
        if self.contains(to_f64(x)) {
            Ok(())
        } else {
            Err(ParameterError::new(
                field,
                x,
                Problem::Implausible {
                    low: self.low,
                    high: self.high,
                    magnitude: self.magnitude,
                },
            ))
        }
    }
}

/// A value that fails validation: which field, which value, and what is wrong with it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterError {
    /// The field's path in the vehicle file (e.g. `"mass.arm_kg"`) or the setting's name
    /// (e.g. `"qp.regularization"`).
    pub field: &'static str,
    /// The offending value (or, for matrices, the number that shows the problem).
    pub value: f64,
    /// What is wrong.
    pub problem: Problem,
}

impl ParameterError {
    /// An error for `field` with `value` (converted to `f64`).
    pub fn new<T: Real>(field: &'static str, value: T, problem: Problem) -> Self {
        ParameterError {
            field,
            value: to_f64(value),
            problem,
        }
    }
}

impl core::fmt::Display for ParameterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let (field, v) = (self.field, self.value);
        match self.problem {
            Problem::NotFinite => write!(f, "{field} = {v}: must be a finite number"),
            Problem::NotPositive => write!(f, "{field} = {v}: must be positive"),
            Problem::NotNegative => write!(f, "{field} = {v}: must be negative"),
            Problem::Negative => write!(f, "{field} = {v}: must not be negative"),
            Problem::OutOfRange { low, high } => {
                write!(f, "{field} = {v}: must lie strictly between {low} and {high}")
            }
            Problem::TooLarge { limit } => {
                write!(f, "{field} = {v}: must not exceed {limit} in magnitude")
            }
            Problem::NotSymmetric => {
                write!(f, "{field}: matrix is not symmetric (|J_ij - J_ji| = {v:e})")
            }
            Problem::NotPositiveDefinite => write!(
                f,
                "{field}: matrix is not positive definite (smallest eigenvalue {v:e})"
            ),
            Problem::NotPhysicalInertia => write!(
                f,
                "{field}: principal moments violate J1 + J2 >= J3 (excess {v:e}); no rigid body has this inertia"
            ),
            Problem::Degenerate => write!(f, "{field} = {v}: degenerate geometry"),
            Problem::Implausible {
                low,
                high,
                magnitude,
            } => {
                let what = if magnitude { "its magnitude" } else { "it" };
                let (v, low, high) = (Compact(v), Compact(low), Compact(high));
                write!(
                    f,
                    "{field} = {v}: physically implausible ({what} must lie in [{low}, {high}])"
                )
            }
            Problem::DerivedNotFinite => write!(
                f,
                "{field}: a quantity derived from it is not finite ({v}); its magnitude is out of proportion with the other parameters"
            ),
        }
    }
}

impl core::error::Error for ParameterError {}

/// A number written plainly between 10⁻³ and 10⁶ and in exponent form outside (`1e300`,
/// `5e-324`): exact either way (the shortest text that reads back as it).
#[derive(Clone, Copy, Debug)]
pub struct Compact(pub f64);

impl core::fmt::Display for Compact {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// `Ok` when `x` is finite.
pub(crate) fn finite<T: Real>(field: &'static str, x: T) -> Result<(), ParameterError> {
    if to_f64(x).is_finite() {
        Ok(())
    } else {
        Err(ParameterError::new(field, x, Problem::NotFinite))
    }
}

/// `Ok` when `x` is finite and positive.
pub(crate) fn positive<T: Real>(field: &'static str, x: T) -> Result<(), ParameterError> {
    finite(field, x)?;
    if x > T::zero() {
        Ok(())
    } else {
        Err(ParameterError::new(field, x, Problem::NotPositive))
    }
}

/// `Ok` when `x` is finite and not negative.
pub(crate) fn non_negative<T: Real>(field: &'static str, x: T) -> Result<(), ParameterError> {
    finite(field, x)?;
    if x >= T::zero() {
        Ok(())
    } else {
        Err(ParameterError::new(field, x, Problem::Negative))
    }
}

/// `Ok` when `x` is finite and in the open interval `(low, high)`.
pub(crate) fn in_range<T: Real>(
    field: &'static str,
    x: T,
    low: f64,
    high: f64,
) -> Result<(), ParameterError> {
    finite(field, x)?;
    let v = to_f64(x);
    if v > low && v < high {
        Ok(())
    } else {
        Err(ParameterError::new(
            field,
            x,
            Problem::OutOfRange { low, high },
        ))
    }
}

/// `Ok` when `x` is finite and `|x| ≤ limit`.
pub(crate) fn at_most<T: Real>(
    field: &'static str,
    x: T,
    limit: f64,
) -> Result<(), ParameterError> {
    finite(field, x)?;
    if to_f64(x).abs() <= limit {
        Ok(())
    } else {
        Err(ParameterError::new(field, x, Problem::TooLarge { limit }))
    }
}

/// `Ok` when every entry of a derived quantity is finite; else [`Problem::DerivedNotFinite`]
/// naming the input `field` it was derived from.
pub(crate) fn derived_finite<'a, T: Real + 'a>(
    field: &'static str,
    values: impl IntoIterator<Item = &'a T>,
) -> Result<(), ParameterError> {
    for x in values {
        if !to_f64(*x).is_finite() {
            return Err(ParameterError::new(field, *x, Problem::DerivedNotFinite));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_field_and_the_value() {
        assert_eq!(
            positive("a", -1.0f64).unwrap_err().problem,
            Problem::NotPositive
        );
        assert_eq!(finite("b", f64::NAN).unwrap_err().field, "b");
        assert_eq!(non_negative("c", -0.5f32).unwrap_err().value, -0.5);
        assert!(matches!(
            in_range("d", 2.0f64, 0.0, 1.0).unwrap_err().problem,
            Problem::OutOfRange { .. }
        ));
        assert!(at_most("e", 1e9f64, 1e6).is_err() && at_most("e", -1e6f64, 1e6).is_ok());
        let r = Plausible::new(0.1, 100.0);
        assert!(r.check("g", 9.81f64).is_ok() && r.check("g", 0.1f32).is_ok());
        for bad in [1e300, 5e-324, 0.0, -9.81, 100.5] {
            let e = r.check("g", bad).unwrap_err();
            assert_eq!((e.field, e.value), ("g", bad));
            assert!(e.to_string().contains("implausible"), "{e}");
        }
        assert_eq!(
            r.check("g", f64::NAN).unwrap_err().problem,
            Problem::NotFinite
        );
        let m = Plausible::magnitude(0.0, 10.0);
        assert!(m.check("x", -9.0f64).is_ok() && m.check("x", -11.0f64).is_err());
        let e = derived_finite("f", &[1.0f64, f64::INFINITY]).unwrap_err();
        assert_eq!(e.problem, Problem::DerivedNotFinite);
        assert!(e.to_string().starts_with("f: a quantity derived"));
    }
}
