//! Exact certificates (feature `certify`): a vehicle's design claims and every allocation,
//! proven in rational arithmetic and re-checkable by an independent checker.
//!
//! - [`rational`]: the exact number type, decimal conversions, dense linear algebra and
//!   proven enclosures of `√x`, `sin x`, `π`.
//! - [`exact_model`]: the vehicle model (geometry, mixers `M`, folding bounds `G` at `ω = 0`)
//!   over the rationals, from the vehicle file's decimals.
//! - [`claims`]: each design claim as an exact LP (hover margin `δ*`, hover authority per
//!   axis with and without the folding bounds).
//! - [`lp`]: the producer: exact vertex enumeration with primal, dual and Farkas certificates.
//! - [`design`]: the whole design certificate document (LPs, arm-angle conditions,
//!   `eq:aggregateThrustBound`).
//! - [`vehicle_digest`]: the canonical vehicle and its SHA-256 digest, which binds a
//!   certificate to a vehicle.
//! - [`document`]: the format's limits, strict JSON and the field-naming reader.
//! - [`checker`]: verifies a certificate ([`checker::check_certificate_text`]) without the
//!   producer's solver: it derives the statements from the vehicle and requires exactly
//!   those.
//! - [`report`]: what a verified certificate proves, and its summary.
//! - [`allocation`]: certified distance of an allocation from the QP's true optimum.
//!
//! What is proven, and from which assumptions: the locked-arm rigid-body model of
//! `sec:foldingBounds` at zero angular velocity (the paper's `G`, or the full thrust vector),
//! the vehicle file's decimals taken as exact, and the hinge rotation replaced by a rational
//! rotation within a proven `angle_error_bound_rad` (< 1e-40 rad) of the file's angle.

pub mod allocation;
pub mod checker;
pub mod claims;
pub mod design;
pub mod document;
pub mod exact_model;
pub mod lp;
pub mod rational;
pub mod report;
pub mod vehicle_digest;

/// Why a certificate could not be produced or read.
#[derive(Clone, Debug, PartialEq)]
pub enum CertifyError {
    /// A parameter is NaN or infinite.
    NotFinite {
        /// The vehicle-file field.
        field: &'static str,
    },
    /// The vehicle's whole-body inertias are derived from the geometry; certificates need
    /// the measured ones (`[inertia] source = "measured"`).
    DerivedInertia,
    /// The arm angle is outside `|θ| ≤ 1` rad, where the enclosures are proven.
    ArmAngleRange,
    /// A decimal of the vehicle has more digits than the certificate format allows.
    TooManyDigits {
        /// The vehicle-file field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The digits of its numerator or denominator (the longer).
        digits: usize,
    },
    /// A mass or gravity of the exact parameters is not positive (`ExactParams` field name).
    NotPositive {
        /// The field.
        field: &'static str,
    },
    /// A configuration's `J_Σ` is singular.
    SingularInertia(crate::Configuration),
    /// An internal step found no certificate (a bug or a degenerate vehicle).
    Internal(&'static str),
}

impl core::fmt::Display for CertifyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CertifyError::NotFinite { field } => write!(f, "{field} is not finite"),
            CertifyError::DerivedInertia => write!(
                f,
                "inertia.source is \"derived\": certificates need the measured inertias"
            ),
            CertifyError::ArmAngleRange => {
                write!(f, "body.arm_angle_rad is outside [-1, 1] rad")
            }
            CertifyError::TooManyDigits {
                field,
                value,
                digits,
            } => write!(
                f,
                "{field} = {value}: its exact decimal has {digits} digits, the certificate \
                 format allows {}",
                document::MAX_VEHICLE_DIGITS
            ),
            CertifyError::NotPositive { field } => write!(f, "{field} is not positive"),
            CertifyError::SingularInertia(c) => write!(f, "the inertia of {c} is singular"),
            CertifyError::Internal(what) => write!(f, "no certificate found: {what}"),
        }
    }
}

impl std::error::Error for CertifyError {}
