#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// Index loops mirror the matrix notation of the paper (rows k, thrusts i); keep them.
#![allow(clippy::needless_range_loop)]
// `!(x > tiny)` is deliberate: it is also true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod allocation;
#[cfg(feature = "std")]
pub mod analysis;
pub mod attitude_gains;
#[cfg(all(feature = "clarabel", feature = "lqr"))]
pub mod comparison;
pub mod configuration;
pub mod control;
pub mod folding_bounds;
pub mod geometry;
#[cfg(feature = "lqr")]
pub mod lqr;
pub mod mixer;
pub mod model;
pub mod scalar;
#[cfg(feature = "std")]
pub mod scenario;
#[cfg(feature = "std")]
pub mod simulation;
pub mod states;
#[cfg(feature = "testing")]
pub mod testing;
pub mod thrust_bounds;
pub mod validation;
pub mod vehicle;
#[cfg(feature = "std")]
pub mod vehicle_file;

pub use configuration::{Configuration, FoldPattern, PropellerDirection};
pub use folding_bounds::{FoldingBoundSettings, FoldingBounds, ForceModel};
pub use geometry::Geometry;
pub use mixer::Mixer;
pub use model::{ConfigurationModel, ModelError, VehicleModel};
pub use thrust_bounds::{feasible_interval, ThrustBounds};
pub use validation::{ParameterError, Problem};
pub use vehicle::VehicleParams;
