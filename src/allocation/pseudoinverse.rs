//! The pseudoinverse allocator: `u = M⁻¹ v` where `M` is invertible, and the minimum-norm
//! thrusts `u = M_τ⁺ τ` (plus the requested collective along the null vector) with four arms
//! folded, as the paper does there (`sec:contorl`). Thrusts are clipped to their bounds and the
//! clipping reported; the folding bounds are not enforced, only checked
//! ([`Allocation::folding_violated`]).

use nalgebra::Vector4;

use super::outcome::{Allocation, Termination};
use super::problem::{is_finite_request, AllocationProblem, FoldingOffsets};
use super::Allocator;
use crate::scalar::Real;

/// `u = clip(B v)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PseudoinverseAllocator<T> {
    problem: AllocationProblem<T>,
}

impl<T: Real> PseudoinverseAllocator<T> {
    /// The allocator for `problem`.
    pub fn new(problem: AllocationProblem<T>) -> Self {
        PseudoinverseAllocator { problem }
    }
}

impl<T: Real> Allocator<T> for PseudoinverseAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        &self.problem
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
    ) -> Allocation<T> {
        let p = &self.problem;
        if !is_finite_request(request) || !offsets.is_finite() {
            return p.non_finite();
        }
        let raw = p.basis * p.within_reach(request);
        let call = p.call_bounds(offsets);
        // The clipped thrusts are the ones `finish` moved (`Allocation::clipped`).
        p.finish(request, raw, &call, 0, Termination::ClosedForm)
    }
}
