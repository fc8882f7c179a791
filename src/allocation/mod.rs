//! Control allocation: from a requested total thrust and torque `v = (f_Σ, τ_x, τ_y, τ_z)`
//! to four propeller thrusts that never fold or unfold an arm and never exceed what a
//! propeller can do (`sec:indivThrustComp`, `sec:thrustLimits`, `eq:thrustLimsAsCtrlInputs`).
//!
//! Every allocator implements [`Allocator`]: it is built once per configuration from an
//! [`AllocationProblem`] (which owns `M`, `G` and the per-propeller bounds), keeps its own
//! workspace and warm start, and answers each request with an [`Allocation`] — optionally
//! under per-call folding offsets `G u ⪰ c + δ` ([`FoldingOffsets`], the exact locked-arm
//! bound of [`crate::folding_bounds`]). The `no_std` ones ([`PseudoinverseAllocator`],
//! [`HierarchicalAllocator`], [`ActiveSetAllocator`]) never touch the heap;
//! [`ClarabelAllocator`] is the host reference.
//!
//! | allocator | enforces thrust bounds | enforces folding bounds | method |
//! |---|---|---|---|
//! | pseudoinverse | by clipping (reported) | no (violations reported) | `u = B v`, closed form |
//! | hierarchical | yes | yes | paper's priority order, exact 2-D/1-D reductions |
//! | QP, active set | yes | yes | dual active set, ≤ [`QpSettings::max_iterations`] |
//! | QP, Clarabel | yes | yes | interior point (host) |
//!
//! One gateway builds them by name ([`method`]): the [`Method`] names the CLI and the
//! comparison use, the `no_std` [`AnyAllocator`] over the three flight allocators, the
//! [`SinglePrecision`] adapter (an `f32` allocator behind the `f64` interface) and, on the
//! host, [`method::boxed`].

pub mod active_set;
#[cfg(feature = "clarabel")]
pub mod clarabel;
pub(crate) mod dual_active_set;
pub mod hierarchical;
pub mod holding_margin;
pub mod method;
mod outcome;
pub mod polygon;
mod problem;
pub mod pseudoinverse;
pub mod qp;

pub use active_set::ActiveSetAllocator;
#[cfg(feature = "clarabel")]
pub use clarabel::ClarabelAllocator;
pub use hierarchical::HierarchicalAllocator;
pub use method::{AnyAllocator, Method, SinglePrecision};
pub use outcome::{Allocation, ArmSet, AxisSet, ConstraintSet, Status, Termination};
pub use problem::{
    is_finite_request, AllocationError, AllocationProblem, AllocationSettings, CallBounds,
    FoldingOffsets,
};
pub use pseudoinverse::PseudoinverseAllocator;
pub use qp::{KktResiduals, QpObjective, QpSettings};

use nalgebra::Vector4;

use crate::scalar::Real;

/// An allocator: created once per configuration, then called once per control step.
pub trait Allocator<T: Real> {
    /// The problem this allocator answers.
    fn problem(&self) -> &AllocationProblem<T>;

    /// Thrusts for `request = (f_Σ [N], τ_x, τ_y, τ_z [N m, frame B])` under the folding
    /// bounds `G_i u ≥ c_i + δ` of the held arms of `offsets`. Never panics; a non-finite
    /// request or offset returns the problem's safe thrusts with
    /// [`Status::NonFiniteRequest`].
    fn allocate_with(&mut self, request: &Vector4<T>, offsets: &FoldingOffsets<T>)
        -> Allocation<T>;

    /// Thrusts for `request` under the paper's folding bounds (`c = 0`, every arm held).
    fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T> {
        self.allocate_with(request, &FoldingOffsets::none())
    }

    /// Forgets any warm start (a no-op for closed-form allocators).
    fn reset(&mut self) {}
}

/// `Allocator` for pointers to allocators (`&mut A`, `Box<A>`, `Box<dyn Allocator<T>>`).
macro_rules! forward_allocator {
    ($($(#[$attr:meta])* $ptr:ty),*) => {$(
        $(#[$attr])*
        impl<T: Real, A: Allocator<T> + ?Sized> Allocator<T> for $ptr {
            fn problem(&self) -> &AllocationProblem<T> {
                (**self).problem()
            }
            fn allocate_with(
                &mut self,
                request: &Vector4<T>,
                offsets: &FoldingOffsets<T>,
            ) -> Allocation<T> {
                (**self).allocate_with(request, offsets)
            }
            fn reset(&mut self) {
                (**self).reset()
            }
        }
    )*};
}

forward_allocator!(&mut A, #[cfg(feature = "std")] Box<A>);
