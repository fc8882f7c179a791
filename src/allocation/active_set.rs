//! The allocation QP of [`qp`](super::qp) solved by the dual active-set method of
//! [`dual_active_set`](super::dual_active_set): `#![no_std]`, no heap, fixed-size algebra,
//! generic over `f32`/`f64`, with a fixed iteration limit.
//!
//! **Set-up** (once, when the allocator is built), in the problem's coordinates `u = B w`
//! ([`AllocationProblem`]), where the Hessian `H_w = (MB)ᵀ S² (MB) + λ BᵀB` is `S² + λ BᵀB`
//! wherever `M` is invertible (nearly diagonal: well conditioned in `f32` as in `f64`) and
//! block diagonal with four arms folded (the collective direction, curved by `λ` alone, is
//! orthogonal to the torque columns). `H_w = L Lᵀ` (Cholesky); in `z = Lᵀ w` the QP is
//! `min ½ ‖z‖² + fᵀ z` with `f = L⁻¹ q_w = P v + f_ref`, `P = −L⁻¹ (MB)ᵀ S²` (with four
//! arms folded its first column `−λ L⁻¹ Bᵀ n`: the collective's pull, [`super::qp`]),
//! `f_ref = −λ L⁻¹ Bᵀ u_ref`, and each of the twelve rows becomes the unit row
//! `â_k = L⁻¹ (a_k B)ᵀ / n_k`, `n_k = ‖L⁻¹ (a_k B)ᵀ‖`, with right-hand side `b_k / n_k`.
//! Thrusts are `u = B L⁻ᵀ z`, multipliers `μ_k = λ_k / n_k` (thrust space, for
//! [`QpObjective::kkt_residuals`]). (Factoring the thrust-space Hessian `Mᵀ S² M + λ I`
//! instead squares the condition number of `S M`: in `f32` that costs three digits.)
//!
//! **Per call.** The request is limited to the box's reach (so no request, however large,
//! can overflow or leave a working set that misleads the next call), `f` is formed, the
//! folding rows take the call's offsets `c + δ` (released arms drop out), and the dual
//! active set runs from the previous call's working set when that is still dual feasible
//! (one solve), else from the unconstrained minimiser.
//!
//! **Every exit is feasible.**
//! - *Optimal*: every row holds to the solver's tolerance (a distance of `16 ε` times the
//!   problem's scale in `z`). The folding rows are solved tightened by that tolerance, so the
//!   thrusts meet `G u ⪰ c + δ` up to the rounding of `u = L⁻ᵀ z`; the thrust box is met
//!   up to the same rounding and then exactly, by the final projection.
//! - *Infeasible* (`c + δ` cannot be met in the box): the thrusts of the margin LP
//!   ([`HoldingMargin`]): the largest common holding margin.
//! - *Iteration limit*: the last dual iterate is pulled back along the segment from a
//!   feasible point (the safe thrusts when they meet the call's bounds, else the margin LP's
//!   point) as far as it stays feasible.
//!
//! **Counts** (the differential and adversarial tests record them; see
//! `tests/allocation_adversarial.rs` and `benches/README.md`): the iteration count of a call
//! is the number of solves with the working set's factors (a warm start that is kept costs
//! one).

use nalgebra::{Matrix4, Vector4};

use super::dual_active_set::{DualOutcome, DualQp, Rows, WorkingSet};
use super::holding_margin::HoldingMargin;
use super::outcome::{Allocation, ConstraintSet, Termination};
use super::problem::{
    is_finite_request, AllocationError, AllocationProblem, CallBounds, FoldingOffsets,
};
use super::qp::{QpObjective, QpSettings};
use super::Allocator;
use crate::scalar::{c, Real};

/// The QP solved by a dual active set; see the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveSetAllocator<T> {
    problem: AllocationProblem<T>,
    settings: QpSettings<T>,
    objective: QpObjective<T>,
    /// The scaled rows `â_k`.
    qp: DualQp<T, 4, 12>,
    /// `1 / n_k`.
    inverse_norm: [T; 12],
    /// `P = −L⁻¹ (MB)ᵀ S²`.
    request_map: Matrix4<T>,
    /// `f_ref = −λ L⁻¹ Bᵀ u_ref`.
    reference_term: Vector4<T>,
    /// `B L⁻ᵀ` (thrusts from `z`).
    from_scaled: Matrix4<T>,
    /// The margin LP for unreachable folding bounds.
    margin: HoldingMargin<T>,
    /// Warm start: the last working set.
    working: WorkingSet<T, 4>,
    /// Whether the last allocation was an optimal exit, whose multipliers are the working
    /// set's (otherwise they are 0).
    multipliers_valid: bool,
    /// `b̂_k = b_k / n_k` of the box rows (their right-hand sides never change).
    box_scaled: [T; 8],
    /// `max(1, max_k |b̂_k|)` over the box rows (part of the solver's scale).
    box_scale: T,
    /// `16 ε^{2/3}` ([`ActiveSetAllocator::accuracy`]).
    accuracy_factor: T,
    /// `‖a_k‖₁` of every row (the accuracy of a row scales with it).
    row_weight: [T; 12],
}

/// `L` with `H = L Lᵀ` (4×4), or `None` if a pivot is not positive. Written out (rather than
/// nalgebra's) so that the set-up has no panic path.
fn cholesky<T: Real>(h: &Matrix4<T>) -> Option<Matrix4<T>> {
    let mut l = Matrix4::zeros();
    for i in 0..4 {
        for j in 0..=i {
            let mut s = h[(i, j)];
            for p in 0..j {
                s -= l[(i, p)] * l[(j, p)];
            }
            if i == j {
                // Each pivot relative to its own diagonal entry: the scales of the
                // coordinates differ by orders of magnitude (λ against S²).
                if !(s > h[(i, i)] * T::default_epsilon() * c(16.0)) {
                    return None;
                }
                l[(i, i)] = s.square_root();
            } else {
                l[(i, j)] = s / l[(j, j)];
            }
        }
    }
    Some(l)
}

/// `L⁻¹` of a lower-triangular `L` with positive diagonal (forward substitution per column).
fn lower_inverse<T: Real>(l: &Matrix4<T>) -> Matrix4<T> {
    let mut inv = Matrix4::zeros();
    for col in 0..4 {
        for i in col..4 {
            let mut s = if i == col { T::one() } else { T::zero() };
            for p in col..i {
                s -= l[(i, p)] * inv[(p, col)];
            }
            inv[(i, col)] = s / l[(i, i)];
        }
    }
    inv
}

impl<T: Real> ActiveSetAllocator<T> {
    /// The solver for `problem` with `settings`.
    ///
    /// Not inlined: set-up code, and inlined into a context's builder its temporaries
    /// would share one frame with every other configuration's (39 KB of stack on the M4F).
    #[inline(never)]
    pub fn new(
        problem: AllocationProblem<T>,
        settings: QpSettings<T>,
    ) -> Result<Self, AllocationError> {
        settings.validate()?;
        let objective = QpObjective::new(&problem, &settings);
        let s2 = Matrix4::from_diagonal(&settings.weights.component_mul(&settings.weights));
        let (b, mb, lam) = (problem.basis, problem.mixer_basis, settings.regularization);
        let hessian_w = mb.transpose() * s2 * mb + b.transpose() * b * lam;
        let l = cholesky(&hessian_w).ok_or(AllocationError::SingularObjective)?;
        let l_inv = lower_inverse(&l);
        let mut rows = [[T::zero(); 4]; 12];
        let mut inverse_norm = [T::one(); 12];
        for k in 0..12 {
            let scaled = l_inv * problem.rows_in_coordinates[k].transpose();
            let n = crate::scalar::norm(&scaled);
            if n > T::zero() {
                inverse_norm[k] = T::one() / n;
                for j in 0..4 {
                    rows[k][j] = scaled[j] / n;
                }
            } else if crate::scalar::amax(&problem.rows[k]) > T::zero() {
                return Err(AllocationError::SingularObjective);
            }
        }
        let check = |m: &Matrix4<T>| m.iter().all(|x| x.is_finite());
        let mut request_map = -(l_inv * mb.transpose() * s2);
        let l_inv_bt = l_inv * b.transpose();
        if !problem.thrust_commanded {
            // The collective's pull `−λ n v₀` ([`QpObjective`]), in `z`: `−λ L⁻¹ Bᵀ n`.
            let n = problem.basis.column(0).into_owned();
            let first = request_map.column(0) - l_inv_bt * n * lam;
            request_map.set_column(0, &first);
        }
        let reference_term = -(l_inv_bt * settings.reference * lam);
        let from_scaled = b * l_inv.transpose();
        if !(check(&request_map)
            && check(&from_scaled)
            && reference_term.iter().all(|x| x.is_finite()))
        {
            return Err(AllocationError::SingularObjective);
        }
        let box_scaled: [T; 8] = core::array::from_fn(|k| problem.rhs[k] * inverse_norm[k]);
        Ok(ActiveSetAllocator {
            margin: HoldingMargin::new(&problem),
            problem,
            settings,
            objective,
            qp: DualQp { rows },
            inverse_norm,
            request_map,
            reference_term,
            from_scaled,
            working: WorkingSet::empty(),
            multipliers_valid: false,
            box_scaled,
            box_scale: box_scaled.iter().fold(T::one(), |m, x| m.larger(x.abs())),
            accuracy_factor: {
                let eps = T::default_epsilon();
                (eps * eps).cbrt() * c(16.0)
            },
            row_weight: core::array::from_fn(|k| {
                problem.rows[k].iter().fold(T::zero(), |s, x| s + x.abs())
            }),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &QpSettings<T> {
        &self.settings
    }

    /// The objective (for KKT checks).
    pub fn objective(&self) -> &QpObjective<T> {
        &self.objective
    }

    /// Lagrange multipliers of the last allocation, thrust space, in constraint order (0 when
    /// inactive or when the last call did not end optimal).
    pub fn multipliers(&self) -> [T; 12] {
        let mut out = [T::zero(); 12];
        if self.multipliers_valid {
            let lambda = DualQp::<T, 4, 12>::multipliers(&self.working);
            for k in 0..12 {
                out[k] = lambda[k] * self.inverse_norm[k];
            }
        }
        out
    }

    /// The working set kept for the next call's warm start.
    pub fn working_set(&self) -> ConstraintSet {
        self.working
            .indices()
            .iter()
            .fold(ConstraintSet::EMPTY, |s, k| s.with(*k as usize))
    }

    /// Forgets the warm start: the next call starts from the unconstrained minimiser.
    pub fn reset(&mut self) {
        self.working = WorkingSet::empty();
    }

    /// The scaled right-hand sides of one call, the enabled rows as a bit mask, and the
    /// scale `max(1, ‖b̂‖∞)` (the box rows' parts are constants).
    fn scaled_bounds(&self, call: &CallBounds<T>) -> ([T; 12], u32, T) {
        let mut b = [T::zero(); 12];
        b[..8].copy_from_slice(&self.box_scaled);
        let mut scale = self.box_scale;
        for k in 8..12 {
            b[k] = call.rhs[k] * self.inverse_norm[k];
            scale = scale.larger(b[k].abs());
        }
        (b, u32::from(call.enabled.bits()), scale)
    }

    /// The accuracy an optimal answer is held to: every row `a_k u ≥ b_k` within
    /// `16 ε^{2/3} (1 + ‖u‖∞) ‖a_k‖₁`, i.e. the thrust box within 5.8e-10 (1 + ‖u‖∞) N in
    /// `f64` and 3.9e-4 (1 + ‖u‖∞) N in `f32`, the folding rows within that times `‖G_i‖₁`
    /// (≈ 0.05 m on the experimental vehicle: 1.7e-4 N m in `f32` at full thrust). The
    /// exponent and factor are set by the worst conditioning the solver meets: with four arms
    /// folded the collective coordinate's curvature `λ` is far below the torques' `S²`, and
    /// in `f32` the answers there are good to ≈ 2e-3 N (measured in the differential test);
    /// elsewhere they are far better. Beyond it the answer is treated as inaccurate and pulled
    /// back into the feasible set ([`Termination::Inaccurate`]), so every answer keeps every
    /// row to this tolerance.
    pub fn accuracy(&self, u: &Vector4<T>) -> T {
        self.accuracy_factor * (T::one() + crate::scalar::amax(u))
    }

    /// The call's slacks at `u` when `u` meets every row to [`ActiveSetAllocator::accuracy`]
    /// (scaled by the row's `‖a_k‖₁`), else `None`.
    fn accurate(&self, u: &Vector4<T>, call: &CallBounds<T>) -> Option<[T; 12]> {
        self.accurate_with(u, self.problem.call_slacks(u, call))
    }

    /// [`ActiveSetAllocator::accurate`] with the call's slacks at `u` given.
    fn accurate_with(&self, u: &Vector4<T>, slacks: [T; 12]) -> Option<[T; 12]> {
        let tol = self.accuracy(u);
        slacks
            .iter()
            .zip(self.row_weight.iter())
            .all(|(s, w)| *s >= -tol * *w)
            .then_some(slacks)
    }

    /// `target` pulled back along the segment from a feasible point as far as it stays
    /// feasible (`termination`), or the margin LP's point when no feasible point exists.
    fn pull_back(
        &self,
        call: &CallBounds<T>,
        target: &Vector4<T>,
        termination: Termination,
    ) -> (Vector4<T>, Termination) {
        let p = &self.problem;
        let (start, feasible) = self.feasible_point(call);
        if !feasible {
            return (start, Termination::MarginsUnreachable);
        }
        let t = p
            .segment_interval(call, &start, &(target - start))
            .map_or(T::zero(), |(_, hi)| hi.larger(T::zero()).smaller(T::one()));
        (start + (target - start) * t, termination)
    }

    /// A point that meets the call's rows: the safe thrusts if they do, else the margin LP's.
    fn feasible_point(&self, call: &CallBounds<T>) -> (Vector4<T>, bool) {
        let p = &self.problem;
        if self.accurate(&p.safe_thrusts, call).is_some() {
            return (p.safe_thrusts, true);
        }
        let (u, _) = self.margin.maximise(p, call);
        (u, self.accurate(&u, call).is_some())
    }
}

impl<T: Real> Allocator<T> for ActiveSetAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        &self.problem
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<T>,
        offsets: &FoldingOffsets<T>,
    ) -> Allocation<T> {
        self.multipliers_valid = false;
        if !is_finite_request(request) || !offsets.is_finite() {
            return self.problem.non_finite();
        }
        let p = &self.problem;
        let v = p.within_reach(request);
        let f = self.request_map * v + self.reference_term;
        let call = p.call_bounds(offsets);
        // The unconstrained minimiser `u* = −B L⁻ᵀ f`, when it keeps every row, is the
        // optimum (the QP is strictly convex): the dual solver's first check, done in thrust
        // space without it. The flight's common case (hover, gentle manoeuvres); tried when
        // the last call ended with no active row (otherwise the warm start is the better
        // guess).
        if self.working.indices().is_empty() {
            let free = -(self.from_scaled * f);
            let free_slacks = p.call_slacks(&free, &call);
            if free_slacks.iter().all(|s| *s >= T::zero()) {
                // Non-negative box slacks `u − lo`, `hi − u` are exact comparisons: `free`
                // is in the box, no projection needed.
                return p.finish_at(request, free, free, &free_slacks, 0, Termination::Optimal);
            }
        }
        let f_arr = [f[0], f[1], f[2], f[3]];
        let (b, enabled, b_scale) = self.scaled_bounds(&call);
        // The solver's row scan in thrust space: `â_k · z − b̂_k = (a_k · u − b_k) / n_k` with
        // `u = B L⁻ᵀ z`, where the box rows are single thrusts and the folding rows `G u`
        // (32 products instead of the dense scan's 48, and the thrusts come with them); the
        // last scan's thrusts and slacks are kept for the accuracy check of an optimal exit.
        let (from_scaled, inverse_norm) = (&self.from_scaled, &self.inverse_norm);
        let mut last_scan: Option<(Vector4<T>, [T; 12])> = None;
        let rows = Rows {
            b: &b,
            scale: b_scale,
            enabled,
        };
        let (z, outcome, iterations) = self.qp.solve_qp_with(
            &f_arr,
            rows,
            &mut self.working,
            self.settings.max_iterations,
            |z| {
                let u = from_scaled * Vector4::new(z[0], z[1], z[2], z[3]);
                let s = p.call_slacks(&u, &call);
                last_scan = Some((u, s));
                core::array::from_fn(|k| s[k] * inverse_norm[k])
            },
        );
        let zv = Vector4::new(z[0], z[1], z[2], z[3]);
        let (u, termination) = match outcome {
            DualOutcome::Optimal => {
                // An optimal exit's last scan was at the returned point.
                let (u, accurate) = match last_scan {
                    Some((u, slacks)) => (u, self.accurate_with(&u, slacks)),
                    None => {
                        let u = self.from_scaled * zv;
                        (u, self.accurate(&u, &call))
                    }
                };
                if let Some(slacks) = accurate {
                    self.multipliers_valid = true;
                    return self.problem.finish_reusing(
                        request,
                        u,
                        &call,
                        iterations,
                        Termination::Optimal,
                        Some(&slacks),
                    );
                } else {
                    self.working.clear();
                    self.pull_back(&call, &u, Termination::Inaccurate)
                }
            }
            DualOutcome::Infeasible => {
                self.working.clear();
                let (u, _) = self.margin.maximise(p, &call);
                (u, Termination::MarginsUnreachable)
            }
            DualOutcome::IterationLimit => {
                self.working.clear();
                let target = self.from_scaled * zv;
                self.pull_back(&call, &target, Termination::IterationLimit)
            }
        };
        self.problem
            .finish(request, u, &call, iterations, termination)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{AllocationSettings, Status};
    use crate::{Configuration, VehicleModel};

    fn solver(cfg: Configuration) -> ActiveSetAllocator<f64> {
        let m = VehicleModel::experimental();
        let p = AllocationProblem::new(&m, cfg, &AllocationSettings::default()).unwrap();
        ActiveSetAllocator::new(p, QpSettings::recommended(cfg)).unwrap()
    }

    #[test]
    fn hover_is_met_exactly_with_no_active_constraint() {
        let mut s = solver(Configuration::Unfolded);
        let v = Vector4::new(0.624 * 9.81, 0.01, -0.02, 0.005);
        let out = s.allocate(&v);
        assert_eq!(out.status, Status::Exact, "{out:?}");
        assert_eq!(out.termination, Termination::Optimal);
        assert!((out.achieved - v).amax() < 1e-7);
        assert!(out.active.is_empty());
        assert_eq!(out.iterations, 0, "the unconstrained minimiser is feasible");
    }

    #[test]
    fn zero_request_lands_on_the_degenerate_vertex_u_equals_zero() {
        // At u = 0 all four lower bounds and all four folding bounds are active.
        let mut s = solver(Configuration::Unfolded);
        let out = s.allocate(&Vector4::zeros());
        assert!(out.thrusts.amax() < 1e-9, "{}", out.thrusts);
        assert_eq!(out.termination, Termination::Optimal);
    }

    #[test]
    fn cholesky_and_inverse_reproduce_the_identity() {
        let h = Matrix4::new(
            4.0, 1.0, 0.5, 0.0, 1.0, 3.0, 0.2, 0.1, 0.5, 0.2, 2.0, 0.3, 0.0, 0.1, 0.3, 1.0,
        );
        let l = cholesky(&h).unwrap();
        assert!((l * l.transpose() - h).amax() < 1e-14);
        assert!((lower_inverse(&l) * l - Matrix4::identity()).amax() < 1e-14);
        assert!(cholesky(&-h).is_none());
    }
}
