//! The allocator gateway: every allocation method by one name, built one way.
//!
//! - [`Method`]: the names the CLI (`allocate --method`, `compare --allocator`) and the
//!   comparison use;
//! - [`AnyAllocator`]: a `no_std` enum over the three flight allocators that implements
//!   [`Allocator`] (what a flight controller holds when the method is chosen at run time);
//! - [`SinglePrecision`]: an `f32` allocator behind the `f64` interface (requests rounded to
//!   `f32`, answers widened), so `f64` hosts fly the flight controller's arithmetic;
//! - [`boxed`] (host): any method, including Clarabel and the `f32` active set, as a
//!   `Box<dyn Allocator<f64>>`.

use nalgebra::Vector4;

use super::active_set::ActiveSetAllocator;
use super::hierarchical::HierarchicalAllocator;
use super::outcome::Allocation;
use super::problem::{AllocationError, AllocationProblem, FoldingOffsets};
use super::pseudoinverse::PseudoinverseAllocator;
use super::qp::QpSettings;
use super::Allocator;
use crate::scalar::Real;

/// An allocation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// `u = B v` clipped to the thrust box; folding bounds not enforced.
    Pseudoinverse,
    /// The paper's hierarchical clamp, generalised (`sec:thrustLimits`).
    Hierarchical,
    /// The allocation QP on the `no_std` dual active-set solver, in the scalar type asked for.
    QpActiveSet,
    /// The same solver in `f32` behind an `f64` interface (the flight controller's FPU).
    QpActiveSetF32,
    /// The allocation QP on Clarabel (host reference, `f64`).
    QpClarabel,
}

/// A method name that is not one of [`Method::ALL`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownMethod;

impl core::fmt::Display for UnknownMethod {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(
            "unknown allocator (expected pinv, hierarchical, qp-active-set, qp-active-set-f32 or qp-clarabel)",
        )
    }
}

impl core::error::Error for UnknownMethod {}

impl Method {
    /// Every method, in report order.
    pub const ALL: [Method; 5] = [
        Method::QpActiveSet,
        Method::QpActiveSetF32,
        Method::QpClarabel,
        Method::Hierarchical,
        Method::Pseudoinverse,
    ];

    /// The name in files, tables and on the command line (`pinv`, `hierarchical`,
    /// `qp_active_set`, `qp_active_set_f32`, `qp_clarabel`).
    pub const fn name(self) -> &'static str {
        match self {
            Method::Pseudoinverse => "pinv",
            Method::Hierarchical => "hierarchical",
            Method::QpActiveSet => "qp_active_set",
            Method::QpActiveSetF32 => "qp_active_set_f32",
            Method::QpClarabel => "qp_clarabel",
        }
    }

    /// Parses [`Method::name`] (dashes accepted for underscores, surrounding blanks ignored).
    pub fn parse(text: &str) -> Result<Self, UnknownMethod> {
        let t = text.trim();
        Self::ALL
            .into_iter()
            .find(|m| {
                let name = m.name();
                name.len() == t.len()
                    && name
                        .bytes()
                        .zip(t.bytes())
                        .all(|(a, b)| a == b || (a == b'_' && b == b'-'))
            })
            .ok_or(UnknownMethod)
    }

    /// Whether the method enforces the folding bounds (all but the pseudoinverse).
    pub const fn enforces_folding_bounds(self) -> bool {
        !matches!(self, Method::Pseudoinverse)
    }
}

impl core::fmt::Display for Method {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// One of the `no_std` flight allocators, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyAllocator<T> {
    /// [`PseudoinverseAllocator`].
    Pseudoinverse(PseudoinverseAllocator<T>),
    /// [`HierarchicalAllocator`].
    Hierarchical(HierarchicalAllocator<T>),
    /// [`ActiveSetAllocator`].
    QpActiveSet(ActiveSetAllocator<T>),
}

impl<T: Real> AnyAllocator<T> {
    /// The allocator of `method` for `problem` (`qp` is used by the QP only). The `f32`
    /// adapter and Clarabel are not flight allocators: [`AllocationError::SolverSetup`].
    pub fn new(
        method: Method,
        problem: AllocationProblem<T>,
        qp: QpSettings<T>,
    ) -> Result<Self, AllocationError> {
        Ok(match method {
            Method::Pseudoinverse => {
                AnyAllocator::Pseudoinverse(PseudoinverseAllocator::new(problem))
            }
            Method::Hierarchical => AnyAllocator::Hierarchical(HierarchicalAllocator::new(problem)),
            Method::QpActiveSet => AnyAllocator::QpActiveSet(ActiveSetAllocator::new(problem, qp)?),
            Method::QpActiveSetF32 | Method::QpClarabel => {
                return Err(AllocationError::SolverSetup)
            }
        })
    }
}

impl<T: Real> Allocator<T> for AnyAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        match self {
            AnyAllocator::Pseudoinverse(a) => a.problem(),
            AnyAllocator::Hierarchical(a) => a.problem(),
            AnyAllocator::QpActiveSet(a) => a.problem(),
        }
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
    ) -> Allocation<T> {
        match self {
            AnyAllocator::Pseudoinverse(a) => a.allocate_with(request, offsets),
            AnyAllocator::Hierarchical(a) => a.allocate_with(request, offsets),
            AnyAllocator::QpActiveSet(a) => a.allocate_with(request, offsets),
        }
    }

    fn reset(&mut self) {
        if let AnyAllocator::QpActiveSet(a) = self {
            a.reset()
        }
    }
}

/// An `f32` allocator behind the `f64` interface: requests and offsets rounded to `f32`, the
/// `f32` method's thrusts widened and measured on the `f64` problem of the same configuration
/// ([`Allocator::problem`]: its box, `G` and `M`), so bound checks see the `f32` thrusts
/// against the `f64` model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinglePrecision<A> {
    problem: AllocationProblem<f64>,
    inner: A,
}

impl<A: Allocator<f32>> SinglePrecision<A> {
    /// `inner` (an `f32` allocator) answering for `problem` (the `f64` problem of the same
    /// configuration).
    pub fn new(problem: AllocationProblem<f64>, inner: A) -> Result<Self, AllocationError> {
        let found = inner.problem().configuration;
        if found != problem.configuration {
            return Err(AllocationError::WrongConfiguration {
                expected: problem.configuration,
                found,
            });
        }
        Ok(SinglePrecision { problem, inner })
    }

    /// The `f32` allocator.
    pub fn inner(&self) -> &A {
        &self.inner
    }
}

impl<A: Allocator<f32>> Allocator<f64> for SinglePrecision<A> {
    fn problem(&self) -> &AllocationProblem<f64> {
        &self.problem
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<f64>,
        offsets: &FoldingOffsets<f64>,
    ) -> Allocation<f64> {
        let narrow = FoldingOffsets {
            offsets: offsets.offsets.map(|x| x as f32),
            held: offsets.held,
        };
        let a = self
            .inner
            .allocate_with(&request.map(|x| x as f32), &narrow);
        if a.status == super::Status::NonFiniteRequest {
            return self.problem.non_finite();
        }
        // The answer measured in f64 on the f64 problem (box, G, M): a thrust the f32 box let
        // through as 7.8f32 = 7.80000019 is projected onto the f64 box, and the achieved
        // wrench, shortfall and holding shortfall are the f64 ones. What the solver decided
        // (status, active and violated rows) is classified at the f32 solver's own
        // tolerance: an f64 tolerance would call its rounding (1e-7 relative) a reduced axis
        // or a violated bound.
        let call = self.problem.call_bounds(offsets);
        let mut out = self.problem.finish(
            request,
            a.raw_thrusts.map(f64::from),
            &call,
            a.iterations,
            a.termination,
        );
        out.status = a.status;
        out.active = a.active;
        out.folding_violated = a.folding_violated;
        out.margin_relaxed = a.margin_relaxed;
        out
    }

    fn reset(&mut self) {
        self.inner.reset()
    }
}

/// Any method for one configuration of `model`, boxed (host): the `f32` active set builds its
/// own `f32` model from the same parameters, Clarabel runs in `f64`. Every allocator owns its
/// data, so the box is `Send` (a host can move it to a worker thread).
#[cfg(feature = "clarabel")]
pub fn boxed(
    method: Method,
    model: &crate::VehicleModel<f64>,
    configuration: crate::Configuration,
    settings: &super::AllocationSettings<f64>,
    qp: QpSettings<f64>,
) -> Result<Box<dyn Allocator<f64> + Send>, AllocationError> {
    let problem = AllocationProblem::new(model, configuration, settings)?;
    boxed_for(method, problem, model, settings, qp)
}

/// Any method for a prepared `problem` of `model` (for example one
/// [`without_folding_bounds`](AllocationProblem::without_folding_bounds)), boxed (host).
/// `settings` are the ones `problem` was built with (the `f32` active set rebuilds its
/// problem from them, without folding bounds when `problem` has none).
#[cfg(feature = "clarabel")]
pub fn boxed_for(
    method: Method,
    problem: AllocationProblem<f64>,
    model: &crate::VehicleModel<f64>,
    settings: &super::AllocationSettings<f64>,
    qp: QpSettings<f64>,
) -> Result<Box<dyn Allocator<f64> + Send>, AllocationError> {
    Ok(match method {
        Method::Pseudoinverse => Box::new(PseudoinverseAllocator::new(problem)),
        Method::Hierarchical => Box::new(HierarchicalAllocator::new(problem)),
        Method::QpActiveSet => Box::new(ActiveSetAllocator::new(problem, qp)?),
        Method::QpClarabel => Box::new(super::ClarabelAllocator::new(problem, qp)?),
        Method::QpActiveSetF32 => {
            let model32 =
                crate::VehicleModel::<f32>::with_settings(model.params.cast(), model.settings)?;
            let settings32 = super::AllocationSettings {
                idle_margin: settings.idle_margin as f32,
                folding_margin: settings.folding_margin as f32,
                relax_unreachable_margins: settings.relax_unreachable_margins,
            };
            let mut p32 = AllocationProblem::new(&model32, problem.configuration, &settings32)?;
            if problem.folding_arms.is_empty() {
                p32 = p32.without_folding_bounds();
            }
            let qp32 = QpSettings {
                weights: qp.weights.map(|x| x as f32),
                regularization: qp.regularization as f32,
                reference: qp.reference.map(|x| x as f32),
                max_iterations: qp.max_iterations,
            };
            Box::new(SinglePrecision::new(
                problem,
                ActiveSetAllocator::new(p32, qp32)?,
            )?)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_with_dashes_or_underscores() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.name()), Ok(m));
            assert_eq!(Method::parse(&m.name().replace('_', "-")), Ok(m));
        }
        assert_eq!(Method::parse(" pinv "), Ok(Method::Pseudoinverse));
        assert_eq!(Method::parse("qp"), Err(UnknownMethod));
        assert!(!Method::Pseudoinverse.enforces_folding_bounds());
    }
}
