//! Control allocation: from a requested total thrust and torque `v = (f_Σ, τ_x, τ_y, τ_z)`
//! to four propeller thrusts that never fold or unfold an arm and never exceed what a
//! propeller can do (`sec:indivThrustComp`, `sec:thrustLimits`, `eq:thrustLimsAsCtrlInputs`).
//!
//! Every allocator implements [`Allocator`]: it is built once per configuration from an
//! [`AllocationProblem`] (which owns `M`, `G` and the per-propeller bounds), keeps its own
//! workspace and warm start, and answers each request with an [`Allocation`]. The `no_std`
//! ones ([`PseudoinverseAllocator`], [`HierarchicalAllocator`], [`ActiveSetAllocator`]) never
//! touch the heap; [`ClarabelAllocator`] is the host reference.
//!
//! | allocator | enforces thrust bounds | enforces folding bounds | method |
//! |---|---|---|---|
//! | pseudoinverse | by clipping (reported) | no (violations reported) | `u = B v`, closed form |
//! | hierarchical | yes | yes | paper's priority order, exact 2-D/1-D reductions |
//! | QP, active set | yes | yes | primal active set, ≤ [`QpSettings::max_iterations`] |
//! | QP, Clarabel | yes | yes | interior point (host) |

mod outcome;
mod polygon;
mod problem;

pub mod active_set;
#[cfg(feature = "clarabel")]
pub mod clarabel;
pub mod hierarchical;
pub mod pseudoinverse;
pub mod qp;

pub use active_set::ActiveSetAllocator;
#[cfg(feature = "clarabel")]
pub use clarabel::ClarabelAllocator;
pub use hierarchical::HierarchicalAllocator;
pub use outcome::{Allocation, AxisSet, ConstraintSet, Status};
pub use problem::{is_finite_request, AllocationError, AllocationProblem, AllocationSettings};
pub use pseudoinverse::PseudoinverseAllocator;
pub use qp::{KktResiduals, QpObjective, QpSettings};

use nalgebra::Vector4;

use crate::scalar::Real;

/// An allocator: created once per configuration, then called once per control step.
pub trait Allocator<T: Real> {
    /// The problem this allocator answers.
    fn problem(&self) -> &AllocationProblem<T>;

    /// Thrusts for `request = (f_Σ [N], τ_x, τ_y, τ_z [N m, frame B])`. Never panics; a
    /// non-finite request returns the problem's safe thrusts with
    /// [`Status::NonFiniteRequest`].
    fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T>;
}
