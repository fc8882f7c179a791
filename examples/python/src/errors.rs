//! The library's errors as the Python exceptions of `hinged_quad._errors`: every validation
//! error carries the field, the value and the problem.

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

use crate::rust::{AllocationError, ContextError, ModelError, ParameterError, VehicleFileError};

/// An instance of the exception class `name` of `hinged_quad._errors` built from `args`.
fn raise<'py, A>(py: Python<'py>, name: &str, args: A) -> PyErr
where
    A: pyo3::call::PyCallArgs<'py>,
{
    let made = py
        .import("hinged_quad._errors")
        .and_then(|m| m.getattr(name))
        .and_then(|class| class.call1(args));
    match made {
        Ok(instance) => PyErr::from_value(instance),
        Err(e) => e,
    }
}

/// The snake-case name of a [`crate::rust::ParameterError`]'s problem.
fn problem_name(e: &ParameterError) -> &'static str {
    use hinged_quad::validation::Problem as P;
    match e.problem {
        P::NotFinite => "not_finite",
        P::NotPositive => "not_positive",
        P::NotNegative => "not_negative",
        P::Negative => "negative",
        P::OutOfRange { .. } => "out_of_range",
        P::TooLarge { .. } => "too_large",
        P::NotSymmetric => "not_symmetric",
        P::NotPositiveDefinite => "not_positive_definite",
        P::NotPhysicalInertia => "not_physical_inertia",
        P::Degenerate => "degenerate",
        P::DerivedNotFinite => "derived_not_finite",
        P::Implausible { .. } => "implausible",
    }
}

/// A refused parameter as `class` (`VehicleError` or `ValidationError`).
pub fn parameter(py: Python<'_>, class: &str, e: &ParameterError) -> PyErr {
    raise(
        py,
        class,
        (e.to_string(), e.field, e.value, problem_name(e)),
    )
}

/// A validation error without a single field to blame.
pub fn unnamed(py: Python<'_>, class: &str, message: String) -> PyErr {
    raise(
        py,
        class,
        (message, None::<&str>, None::<f64>, None::<&str>),
    )
}

/// A validation error naming `field` (no numeric value).
pub fn named(py: Python<'_>, class: &str, message: String, field: &str, problem: &str) -> PyErr {
    raise(py, class, (message, field, None::<f64>, problem))
}

/// A vehicle model that could not be derived.
pub fn model(py: Python<'_>, e: &ModelError) -> PyErr {
    match e {
        ModelError::Parameter(p) => parameter(py, "VehicleError", p),
        other => unnamed(py, "VehicleError", other.to_string()),
    }
}

/// The field a vehicle file's format message names: `` `mass.arm_kg` `` in backticks, or
/// the path before ` = ` or ` has ` (`mass.arm_kg = "a": expected a number`).
fn field_of_format_message(message: &str) -> Option<String> {
    if let Some(start) = message.find('`') {
        let rest = &message[start + 1..];
        return rest.find('`').map(|end| rest[..end].to_string());
    }
    let end = [" = ", " has "]
        .iter()
        .filter_map(|sep| message.find(sep))
        .min()?;
    let path = &message[..end];
    let plain = |c: char| c.is_ascii_alphanumeric() || "._[]".contains(c);
    (!path.is_empty() && path.chars().all(plain)).then(|| path.to_string())
}

/// A vehicle file that could not be used.
pub fn vehicle_file(py: Python<'_>, e: &VehicleFileError) -> PyErr {
    match e {
        VehicleFileError::Io { .. } => PyOSError::new_err(e.to_string()),
        VehicleFileError::Invalid(m) => model(py, m),
        VehicleFileError::Format(message) => match field_of_format_message(message) {
            Some(field) => named(py, "VehicleError", e.to_string(), &field, "format"),
            None => unnamed(py, "VehicleError", e.to_string()),
        },
    }
}

/// Misuse of the allocation API (a setting, a missing configuration).
pub fn allocation(py: Python<'_>, e: &AllocationError) -> PyErr {
    match e {
        AllocationError::Setting(p) => parameter(py, "ValidationError", p),
        AllocationError::Model(m) => model(py, m),
        AllocationError::UnreachableMargin { field, value, .. } => raise(
            py,
            "ValidationError",
            (e.to_string(), *field, *value, "unreachable_margin"),
        ),
        other => unnamed(py, "ValidationError", other.to_string()),
    }
}

/// A flight context that could not be built.
pub fn context(py: Python<'_>, e: &ContextError) -> PyErr {
    match e {
        ContextError::Setting(p) => parameter(py, "ValidationError", p),
        ContextError::Allocation(a) => allocation(py, a),
        other => unnamed(py, "ValidationError", other.to_string()),
    }
}

/// A campaign that cannot be flown or merged.
pub fn campaign(py: Python<'_>, message: String) -> PyErr {
    raise(py, "CampaignError", (message,))
}

/// An illegal transition (the state is unchanged): one the state does not have, or
/// (`invalid`) one whose argument is refused, naming it.
pub fn illegal_transition(
    py: Python<'_>,
    requested: &str,
    state: &str,
    invalid: Option<&ParameterError>,
) -> PyErr {
    match invalid {
        None => raise(
            py,
            "IllegalTransitionError",
            (
                format!("{requested} is not a transition of {state}"),
                requested,
                state,
            ),
        ),
        Some(e) => raise(
            py,
            "IllegalTransitionError",
            (
                format!("{requested} refused in {state}: {e}"),
                requested,
                state,
                e.field,
                e.value,
                problem_name(e),
            ),
        ),
    }
}

/// An unknown name among `expected`.
pub fn unknown_name(what: &str, got: &str, expected: &[&str]) -> PyErr {
    PyValueError::new_err(format!(
        "unknown {what} {got:?}; expected one of {}",
        expected.join(", ")
    ))
}
