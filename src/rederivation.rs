//! Re-deriving one configuration on board after a parameter change (a payload's mass and
//! offset, an estimated inertia): its model (geometry, `J_Σ`, mixer `M`, folding bounds
//! `G`), its allocation problem and active-set allocator, and its attitude gains from the
//! on-board Riccati solver ([`crate::riccati`], `eq:inputCost`). `no_std`, no heap, no panic;
//! every step's failure is a [`RederivationError`] and nothing changes then.
//!
//! [`rederive`] computes the parts from a model (it borrows nothing else);
//! [`FlightContext::install`] puts them in place; [`FlightContext::rederive`] does both. The
//! states borrow the context for a flight, so a flight stack either ends the state, calls
//! [`FlightContext::rederive`] and resumes ([`FlightContext::resume`]) — one call of
//! ≈ 0.2 M instructions on the Cortex-M4F, more than a 1 kHz tick — or spreads the work:
//! [`rederive`] runs in a lower-priority task, preempted by the control ticks, from a copy
//! of the model ([`Sustained::context`]), and only the install (copies, no arithmetic)
//! happens between two ticks (end the state, [`FlightContext::install`], resume). Its phases
//! are [`VehicleModel::rederive`] (the model), [`crate::riccati::attitude_lqr`] (the gains,
//! the longest: one 12×12 inversion per sign iteration) and [`ActiveSetAllocator::new`]; the
//! counts of each on the Cortex-M4F are in the firmware's log.
//!
//! [`FlightContext::rederive`]: crate::states::FlightContext::rederive
//! [`FlightContext::install`]: crate::states::FlightContext::install
//! [`FlightContext::resume`]: crate::states::FlightContext::resume
//! [`Sustained::context`]: crate::states::Sustained::context

use crate::allocation::{
    ActiveSetAllocator, AllocationError, AllocationProblem, AllocationSettings, QpSettings,
};
use crate::attitude_gains::AttitudeGains;
use crate::configuration::Configuration;
use crate::model::{ModelError, VehicleModel};
use crate::riccati::{attitude_lqr, RiccatiError, RiccatiSettings};
use crate::scalar::Real;
use crate::vehicle::VehicleParams;

/// Why a configuration could not be re-derived (the context is left unchanged).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RederivationError {
    /// The new parameters are invalid, or a derived quantity is singular or not finite.
    Model(ModelError),
    /// The vehicle has no such configuration with these parameters (the payload
    /// configuration without a payload).
    MissingConfiguration(Configuration),
    /// The Riccati equation of the configuration's attitude LQR has no accepted solution.
    Riccati(Configuration, RiccatiError),
    /// The allocation problem or the allocator could not be built.
    Allocation(AllocationError),
}

impl From<ModelError> for RederivationError {
    fn from(e: ModelError) -> Self {
        RederivationError::Model(e)
    }
}

impl From<AllocationError> for RederivationError {
    fn from(e: AllocationError) -> Self {
        RederivationError::Allocation(e)
    }
}

impl core::fmt::Display for RederivationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RederivationError::Model(e) => write!(f, "model: {e}"),
            RederivationError::MissingConfiguration(c) => {
                write!(f, "the vehicle has no configuration {c}")
            }
            RederivationError::Riccati(c, e) => write!(f, "attitude LQR of {c}: {e}"),
            RederivationError::Allocation(e) => write!(f, "allocator: {e}"),
        }
    }
}

impl core::error::Error for RederivationError {}

/// A configuration re-derived: the model with the new parameters adopted and the
/// configuration derived from them, its allocator and its gains.
#[derive(Clone, Debug)]
pub struct Rederived<T: Real> {
    /// `model` with the new parameters and the configuration re-derived.
    pub model: VehicleModel<T>,
    /// The configuration's active-set allocator ([`QpSettings::recommended`]).
    pub allocator: ActiveSetAllocator<T>,
    /// The configuration's attitude gains from the on-board Riccati solver.
    pub gains: AttitudeGains<T>,
}

/// Re-derives `configuration` of `model` for `params` (see the module docs).
pub fn rederive<T: Real>(
    model: &VehicleModel<T>,
    params: &VehicleParams<T>,
    configuration: Configuration,
    allocation: &AllocationSettings<T>,
    riccati: &RiccatiSettings<T>,
) -> Result<Rederived<T>, RederivationError> {
    let mut model = *model;
    model.rederive(*params, configuration)?;
    let m = model
        .configuration(configuration)
        .ok_or(RederivationError::MissingConfiguration(configuration))?;
    let (gains, _) = attitude_lqr(m, &params.attitude_costs, riccati)
        .map_err(|e| RederivationError::Riccati(configuration, e))?;
    let allocator = ActiveSetAllocator::new(
        AllocationProblem::new(&model, configuration, allocation)?,
        QpSettings::recommended(configuration),
    )?;
    Ok(Rederived {
        model,
        allocator,
        gains,
    })
}
