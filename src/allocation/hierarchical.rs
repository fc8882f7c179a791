//! The paper's hierarchical clamp (`sec:thrustLimits`), generalised.
//!
//! The paper: when a request breaks the (aggregated) folding bound, first reduce `|τ_z|`
//! toward 0, then raise `f_Σ` as far as the propellers allow, then reduce roll and pitch
//! together, keeping their direction. Here the same priority order — roll and pitch before
//! thrust before yaw — enforces *every* bound at once: the per-propeller bounds
//! (`eq:thrustLimsAsCtrlInputs`) and the individual folding bounds of any configuration (the
//! two-arms-folded ones have no aggregate bound). Working in the coordinates `w` of
//! [`AllocationProblem`] (`u = B w`), with the request `r`:
//!
//! 1. If `B r` satisfies every bound, it is returned (exact).
//! 2. **Yaw, then thrust.** Keep `(τ_x, τ_y)`. The feasible pairs `(f_Σ, y)` with
//!    `τ_z = y r_z`, `y ∈ [0, 1]`, form a convex polygon `Q` (12 half-planes clipping a box:
//!    exact). If `Q` is not empty: `f_Σ` is the point of `Q`'s range closest to `r_f` (thrust
//!    moves only if no yaw reduction alone suffices), and `y` the largest on that line (yaw
//!    reduced as little as possible, never reversed).
//! 3. **Roll and pitch.** Only if `Q` is empty — no change of yaw and thrust could keep
//!    the bounds — scale `(τ_x, τ_y)` by `ρ`: the feasible `(f_Σ, ρ)` with `τ_z = 0` form a
//!    polygon that always contains `ρ = 0` (the problem's zero-torque point); take the largest
//!    `ρ` and the `f_Σ` closest to `r_f` there; finally give back as much yaw as fits (1-D).
//!
//! Every step is closed form (a fixed number of half-plane clips and 1-D reductions), and the
//! output satisfies every thrust and folding bound for every finite request. Compared with
//! the paper's sequence it never gives up more yaw or thrust than needed: where the paper
//! zeroes `τ_z` before moving `f_Σ`, this keeps the largest `τ_z` that the moved `f_Σ` allows.

use nalgebra::Vector4;

use super::outcome::Allocation;
use super::polygon::Polygon;
use super::problem::{is_finite_request, AllocationProblem};
use super::Allocator;
use crate::scalar::{c, Real};
use crate::thrust_bounds::feasible_interval;

/// The generalised hierarchical clamp; closed form, no iteration, no heap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchicalAllocator<T> {
    problem: AllocationProblem<T>,
    /// Half-width of the box bounding the first coordinate, from the thrust box.
    span: T,
    /// `R_k`: the largest `|w_k|` any thrusts in the box produce, per coordinate.
    reach: Vector4<T>,
    /// First coordinate of the problem's safe thrusts (the zero-torque fallback).
    safe_first: T,
}

/// Which step decided the output (for tests and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClampStep {
    /// The request was not finite: the safe thrusts were returned.
    NonFiniteRequest,
    /// The request was feasible.
    Exact,
    /// Yaw and/or thrust gave way.
    YawThenThrust,
    /// Roll and pitch had to be reduced.
    RollPitch,
}

impl<T: Real> HierarchicalAllocator<T> {
    /// The clamp for `problem`.
    pub fn new(problem: AllocationProblem<T>) -> Self {
        // |w_0| ≤ Σ_j |(B⁻¹)_{0j}| max(|lo_j|, |hi_j|): bound the first coordinate over the box.
        let inv = problem
            .basis
            .try_inverse()
            .unwrap_or_else(nalgebra::Matrix4::zeros);
        let thrust_reach = problem.bounds.lower.abs().sup(&problem.bounds.upper.abs());
        let reach = Vector4::from_fn(|k, _| {
            (0..4).fold(T::zero(), |s, j| s + inv[(k, j)].abs() * thrust_reach[j])
        });
        let span = reach[0] + T::one();
        let safe_first = (inv * problem.safe_thrusts)[0];
        HierarchicalAllocator {
            problem,
            span,
            reach,
            safe_first,
        }
    }

    /// The allocation and the step that produced it.
    pub fn allocate_with_step(&self, request: &Vector4<T>) -> (Allocation<T>, ClampStep) {
        let p = &self.problem;
        if !is_finite_request(request) {
            return (p.non_finite(), ClampStep::NonFiniteRequest);
        }
        let r = self.within_reach(request);
        let direct = p.basis * r;
        if p.is_feasible(&direct, p.tolerance(&direct)) {
            return (self.finish(request, &direct), ClampStep::Exact);
        }
        let tol = T::default_epsilon() * c(16.0);
        // Step 2: polygon in (f, y), w = (f, r_x, r_y, y r_z).
        let base = Vector4::new(T::zero(), r[1], r[2], T::zero());
        let yaw = Vector4::new(T::zero(), T::zero(), T::zero(), r[3]);
        let q = self.polygon(&base, &Vector4::x(), &yaw, tol);
        if !q.is_empty() {
            let (lo, hi) = q.x_range();
            let f = r[0].max(lo).min(hi);
            let y = q.max_y_at(f).max(T::zero()).min(T::one());
            let w = Vector4::new(f, r[1], r[2], y * r[3]);
            return (
                self.finish(request, &(p.basis * w)),
                ClampStep::YawThenThrust,
            );
        }
        // Step 3: polygon in (f, ρ), w = (f, ρ r_x, ρ r_y, 0).
        let roll_pitch = Vector4::new(T::zero(), r[1], r[2], T::zero());
        let q = self.polygon(&Vector4::zeros(), &Vector4::x(), &roll_pitch, tol);
        let (rho, f) = if q.is_empty() {
            // Unreachable: the zero-torque safe point lies in this polygon. Stay safe anyway.
            (T::zero(), self.safe_first)
        } else {
            let (rho, lo, hi) = q.top(tol);
            (rho.max(T::zero()).min(T::one()), r[0].max(lo).min(hi))
        };
        let w = Vector4::new(f, rho * r[1], rho * r[2], T::zero());
        let u0 = p.basis * w;
        let dir = p.basis * yaw;
        let y = feasible_interval(&p.bounds, Some(&p.folding), p.folding_margin, &u0, &dir)
            .map_or(T::zero(), |(_, hi)| hi.max(T::zero()).min(T::one()));
        (self.finish(request, &(u0 + dir * y)), ClampStep::RollPitch)
    }

    /// The request with each axis limited to what any thrusts can produce: `f_Σ` and `τ_z`
    /// clamped, `(τ_x, τ_y)` scaled together (keeping their direction). No output changes —
    /// the reductions below would cut further anyway — but huge requests stay well scaled.
    fn within_reach(&self, request: &Vector4<T>) -> Vector4<T> {
        let mut r = *request;
        let lim = |x: T, reach: T| x.max(-reach).min(reach);
        r[0] = lim(r[0], self.reach[0]);
        r[3] = lim(r[3], self.reach[3]);
        let mut k = T::one();
        for i in 1..3 {
            if r[i].abs() > self.reach[i] {
                k = k.min(self.reach[i] / r[i].abs());
            }
        }
        r[1] *= k;
        r[2] *= k;
        r
    }

    /// Feasible `(x, y)` with `w = base + x dx + y dy`, `y ∈ [0, 1]`, `|x| ≤ span`.
    fn polygon(&self, base: &Vector4<T>, dx: &Vector4<T>, dy: &Vector4<T>, tol: T) -> Polygon<T> {
        let p = &self.problem;
        let mut poly = Polygon::rectangle(-self.span, self.span, T::zero(), T::one());
        for k in 0..12 {
            let row = p.rows_in_coordinates[k];
            let a = (row * dx)[0];
            let b = (row * dy)[0];
            let c0 = (row * base)[0] - p.rhs[k];
            let scale = T::one() + a.abs() * self.span + b.abs() + c0.abs();
            poly = poly.clip(a, b, c0, tol * scale);
            if poly.is_empty() {
                break;
            }
        }
        poly
    }

    fn finish(&self, request: &Vector4<T>, u: &Vector4<T>) -> Allocation<T> {
        let p = &self.problem;
        // Rounding (in f32 mostly) can leave the chosen point slightly outside a bound. Pull
        // it toward the safe point, which is feasible, just far enough: a 1-D reduction whose
        // accuracy does not depend on the polygon's.
        let u = p.bounds.clamp(u);
        let tol = T::default_epsilon() * c(16.0) * (T::one() + u.amax());
        let u = if p.is_feasible(&u, tol) {
            u
        } else {
            let d = u - p.safe_thrusts;
            let t = feasible_interval(
                &p.bounds,
                Some(&p.folding),
                p.folding_margin,
                &p.safe_thrusts,
                &d,
            )
            .map_or(T::zero(), |(_, hi)| hi.max(T::zero()).min(T::one()));
            p.bounds.clamp(&(p.safe_thrusts + d * t))
        };
        p.finish(request, u, 0)
    }
}

impl<T: Real> Allocator<T> for HierarchicalAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        &self.problem
    }

    fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T> {
        self.allocate_with_step(request).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{AllocationSettings, Status};
    use crate::{Configuration, VehicleModel};

    fn clamp(cfg: Configuration) -> HierarchicalAllocator<f64> {
        let m = VehicleModel::experimental();
        HierarchicalAllocator::new(
            AllocationProblem::new(&m, cfg, &AllocationSettings::default()).unwrap(),
        )
    }

    #[test]
    fn hover_is_exact() {
        let a = clamp(Configuration::Unfolded);
        let (out, step) = a.allocate_with_step(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.0));
        assert_eq!(step, ClampStep::Exact);
        assert_eq!(out.status, Status::Exact);
    }

    #[test]
    fn excess_yaw_at_hover_is_cut_to_the_hinged_authority() {
        // sec:vehicleAgility: at hover the folding bounds allow |τ_z| ≤ 0.0675 N m.
        let a = clamp(Configuration::Unfolded);
        let (out, step) = a.allocate_with_step(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.1));
        assert_eq!(step, ClampStep::YawThenThrust);
        assert!((out.achieved[0] - 0.624 * 9.81).abs() < 1e-9, "thrust kept");
        assert!((out.achieved[3] - 0.0675).abs() < 1e-3, "{}", out.achieved);
        assert!(out.folding_violated == 0);
    }

    #[test]
    fn without_folding_bounds_the_yaw_authority_is_the_conventional_one() {
        // The 36 % reduction of sec:vehicleAgility: 0.0675 N m hinged is 64 % of the
        // thrust-only authority, ≈ 0.105 N m; a conventional quadcopter meets 0.1 N m exactly
        // (and the same request on the hinged vehicle folds an arm if forced through).
        let model = VehicleModel::experimental();
        let problem = AllocationProblem::new(
            &model,
            Configuration::Unfolded,
            &AllocationSettings::default(),
        )
        .unwrap()
        .without_folding_bounds();
        let mut a = HierarchicalAllocator::new(problem);
        let request = Vector4::new(0.624 * 9.81, 0.0, 0.0, 0.1);
        let out = a.allocate(&request);
        assert_eq!(out.status, Status::Exact);
        assert!((out.achieved - request).amax() < 1e-9);
        assert!(out.active.is_empty(), "{:?}", out.active);
        let hinged = clamp(Configuration::Unfolded).problem().folding * out.thrusts;
        assert!(
            hinged.min() < 0.0,
            "the conventional answer would fold an arm: {hinged}"
        );
        let limit = a
            .allocate(&Vector4::new(0.624 * 9.81, 0.0, 0.0, 1.0))
            .achieved[3];
        assert!(
            (limit * 0.641 - 0.0675).abs() < 2e-3,
            "conventional authority {limit}"
        );
    }
}
