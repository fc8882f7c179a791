#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// Index loops mirror the matrix notation of the paper (rows k, thrusts i); keep them.
#![allow(clippy::needless_range_loop)]
// `!(x > tiny)` is deliberate: it is also true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// ---------------------------------------------------------------------------------------
// The flight core: `no_std`, no heap, f32 or f64. In data-flow order: the vehicle's
// parameters → the geometry of a configuration → its mixer and folding bounds → the thrust
// bounds → the model of every configuration → allocation → control → the typed states.
// ---------------------------------------------------------------------------------------
pub mod allocation;
pub mod arm_swing;
pub mod attitude_gains;
pub mod configuration;
pub mod control;
pub mod folding_bounds;
pub mod geometry;
pub mod inertia_consistency;
pub mod mixer;
pub mod model;
pub mod rederivation;
pub mod riccati;
pub mod scalar;
pub mod states;
pub mod thrust_bounds;
pub mod validation;
pub mod vehicle;

// ---------------------------------------------------------------------------------------
// Host tools (feature `std`, one gate, `src/host/`): vehicle files, analysis, LQR synthesis,
// the multibody simulator, the scenarios, the comparison and its report, plots, and the
// shared test helper. Their paths stay `hinged_quad::simulation` and so on.
// ---------------------------------------------------------------------------------------
#[cfg(feature = "std")]
mod host;
#[cfg(feature = "std")]
pub use host::*;

pub use configuration::{Configuration, FoldPattern, PropellerDirection};
pub use folding_bounds::{AngularVelocityTerms, FoldingBoundSettings, FoldingBounds, ForceModel};
pub use geometry::Geometry;
pub use inertia_consistency::{
    inertia_findings, InertiaFinding, InertiaFindings, InertiaTolerance,
};
pub use mixer::Mixer;
pub use model::{ConfigurationModel, ModelError, VehicleModel};
pub use thrust_bounds::{feasible_interval, ThrustBounds};
pub use validation::{ParameterError, Problem};
pub use vehicle::{InertiaSource, VehicleParams};
