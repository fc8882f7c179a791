//! The pseudoinverse allocator: `u = M⁻¹ v` where `M` is invertible, and the minimum-norm
//! thrusts `u = M_τ⁺ τ` (plus the requested collective along the null vector) with four arms
//! folded, as the paper does there (`sec:contorl`). Thrusts are clipped to their bounds and the
//! clipping reported; the folding bounds are not enforced, only checked
//! ([`Allocation::folding_violated`]).

use nalgebra::Vector4;

use super::outcome::Allocation;
use super::problem::{is_finite_request, AllocationProblem};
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

    fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T> {
        let p = &self.problem;
        if !is_finite_request(request) {
            return p.non_finite();
        }
        let raw = p.basis * request;
        let u = p.bounds.clamp(&raw);
        let mut clipped = 0u8;
        for i in 0..4 {
            if u[i] != raw[i] {
                clipped |= 1 << i;
            }
        }
        let mut out = p.finish(request, u, 0);
        out.clipped = clipped;
        out
    }
}
