//! A primal active-set solver for exactly the allocation QP's shape: 4 variables, 8 box rows,
//! 4 folding rows. `#![no_std]`, no heap, generic over `f32`/`f64`, fixed-size algebra.
//!
//! Method (Nocedal & Wright, *Numerical Optimization*, Alg. 16.3) in the problem's
//! coordinates `w` (`u = B w`, see [`qp`](super::qp)):
//!
//! 1. Start from a feasible point with a working set `W` of active, linearly independent
//!    constraints: the previous call's solution and working set (warm start: the constraints
//!    do not change between calls, so the previous solution is feasible), or the problem's
//!    zero-torque safe point with `W = ∅` on the first call.
//! 2. Solve the equality-constrained QP on `W`. Where `M` is invertible, `H_w ≈ S²` is well
//!    conditioned: the solver works in coordinates scaled to a unit-diagonal Hessian
//!    (`z = D⁻¹ w`) and solves through the Schur complement `A_W H⁻¹ A_Wᵀ` (Cholesky, at most
//!    4×4) with the precomputed `H⁻¹`. With four arms folded, where `λ` alone curves the
//!    collective direction, it factorises the KKT system
//!    `[H −A_Wᵀ; A_W 0] [z*; μ] = [−q; b_W]` instead (Gaussian elimination with partial
//!    pivoting, at most 8×8). Both take one step of iterative refinement. Constraint rows are
//!    scaled to unit length, so slacks and tolerances are distances.
//! 3. If `w* = w`: stop if every `μ ≥ 0` (optimal), else drop the most negative multiplier's
//!    constraint. Otherwise step toward `w*` until the first blocking constraint, and add it.
//!    A blocking constraint is never in the span of `W` (its normal has `a·p < 0` while
//!    `A_W p = 0`), so `W` stays independent and has at most 4 rows.
//!
//! Degenerate vertices (more than four constraints active, as at `u = 0`) are handled by
//! Bland's rule after a zero-length step: the lowest-index negative multiplier is dropped and
//! ties between blocking constraints go to the lowest index, which rules out cycling. Every
//! iterate is feasible, so even at the hard iteration limit ([`QpSettings::max_iterations`])
//! the thrusts satisfy every bound; the status then says so. The multipliers of the last
//! solve are returned for KKT checks.
//!
//! **Worst case.** Each iteration costs one equality-constrained solve (≈ 0.25 µs on the
//! benchmark machine). In the differential run (10⁵ requests per configuration, warm and cold,
//! f64 and f32, requests inside, on faces and vertices, far outside and at the degenerate
//! vertex `u = 0`) no call needed more than 16; a warm start that has not converged after
//! four solves restarts cold, so warm calls cost at most four more than cold ones. The
//! default limit of 40 is a safety net; tests drive the solver through redundant rows and
//! the degenerate vertex and check the flagged, still feasible output at the limit.

use nalgebra::{Matrix4, RowVector4, Vector4};

use super::outcome::{Allocation, ConstraintSet};
use super::problem::{is_finite_request, AllocationError, AllocationProblem};
use super::qp::{QpObjective, QpSettings};
use super::Allocator;
use crate::scalar::{c, Real};

/// Solves a warm start may spend before restarting cold.
const WARM_BUDGET: u16 = 4;

/// The working set in insertion order (at most four independent rows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
struct WorkingSet {
    idx: [u8; 4],
    len: usize,
}

impl WorkingSet {
    fn contains(&self, k: usize) -> bool {
        self.idx[..self.len].iter().any(|i| *i as usize == k)
    }
    fn push(&mut self, k: usize) {
        if self.len < 4 && !self.contains(k) {
            self.idx[self.len] = k as u8;
            self.len += 1;
        }
    }
    fn remove_at(&mut self, pos: usize) {
        for j in pos..self.len.saturating_sub(1) {
            self.idx[j] = self.idx[j + 1];
        }
        self.len = self.len.saturating_sub(1);
    }
    fn as_set(&self) -> ConstraintSet {
        self.idx[..self.len]
            .iter()
            .fold(ConstraintSet::default(), |s, k| s.with(*k as usize))
    }
}

/// The QP solved by a primal active set; see the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveSetAllocator<T> {
    problem: AllocationProblem<T>,
    settings: QpSettings<T>,
    objective: QpObjective<T>,
    /// `H = D H_w D`, the Hessian in the solver's scaled coordinates `z = D⁻¹ w`.
    hessian: Matrix4<T>,
    /// `H⁻¹`.
    hessian_inverse: Matrix4<T>,
    /// `D` (diagonal): `w = D z`.
    scaling: Vector4<T>,
    /// Solve equality-constrained steps through the Schur complement (`H_w` well
    /// conditioned) rather than the full KKT matrix.
    use_schur: bool,
    /// Coordinates of the safe point (cold start).
    safe_w: Vector4<T>,
    /// Warm start: last solution and working set.
    w: Vector4<T>,
    working: WorkingSet,
    /// Multipliers of the last solve, in constraint order.
    multipliers: [T; 12],
    /// Constraint rows in coordinates, scaled to unit length (`a_k B / σ_k`).
    rows: [RowVector4<T>; 12],
    /// Right-hand sides scaled alike (`b_k / σ_k`), relaxed by `ε_k` for the iteration.
    rhs: [T; 12],
    /// The exact scaled right-hand sides.
    rhs_exact: [T; 12],
    /// The largest relaxation `ε_12`.
    relax_max: T,
    /// `σ_k = ‖a_k B‖`.
    row_norm: [T; 12],
}

impl<T: Real> ActiveSetAllocator<T> {
    /// The solver for `problem` with `settings`.
    pub fn new(
        problem: AllocationProblem<T>,
        settings: QpSettings<T>,
    ) -> Result<Self, AllocationError> {
        settings.validate()?;
        let objective = QpObjective::new(&problem, &settings);
        let h_w = objective.hessian_in_coordinates;
        // Scale the coordinates to a unit-diagonal Hessian (z = D⁻¹ w). Where M is
        // invertible H_w ≈ S², and with four arms folded H_w is block diagonal (the collective
        // direction, curved by λ alone, is orthogonal to the torque columns), so the scaled
        // Hessian is close to the identity in every configuration and the Schur complement is
        // accurate in f32 too.
        let diag = h_w.diagonal();
        if !(diag.min() > T::zero()) {
            return Err(AllocationError::SettingOutOfRange {
                field: "regularization",
                value: 0.0,
            });
        }
        let unit = diag.map(|d| T::one() / d.sqrt());
        let d = Matrix4::from_diagonal(&unit);
        let eig = nalgebra::SymmetricEigen::new(d * h_w * d).eigenvalues;
        // A very uneven scaling (λ ≪ S², as with four arms folded at λ = 1e-9) makes the scaled
        // constraint rows nearly parallel: there the solver keeps the unscaled coordinates and
        // factorises the full KKT matrix.
        let use_schur = eig.min() > T::zero()
            && eig.max() < eig.min() * c(1e3)
            && unit.max() < unit.min() * c(1e4);
        let scaling = if use_schur {
            unit
        } else {
            Vector4::repeat(T::one())
        };
        let d = Matrix4::from_diagonal(&scaling);
        let hessian = d * h_w * d;
        let hessian_inverse = hessian.cholesky().map(|ch| ch.inverse()).ok_or(
            AllocationError::SettingOutOfRange {
                field: "regularization",
                value: 0.0,
            },
        )?;
        let basis_inverse = problem
            .basis
            .try_inverse()
            .ok_or(AllocationError::DegenerateMixer(problem.configuration))?;
        let safe_w = (basis_inverse * problem.safe_thrusts).component_div(&scaling);
        let mut rows = problem.rows_in_coordinates;
        let mut rhs = problem.rhs;
        let mut row_norm = [T::one(); 12];
        for k in 0..12 {
            rows[k] *= d;
            let n = rows[k].norm();
            if n > T::zero() {
                row_norm[k] = n;
                rows[k] /= n;
                rhs[k] /= n;
            }
        }
        // Relax constraint k by ε_k = 32 (k + 1) ε (a distance: rows are unit vectors):
        // distinct, and far below any tolerance (≤ 9·10⁻¹⁴ in f64, 5·10⁻⁵ in f32). Degenerate
        // vertices such as u = 0, where eight constraints meet, become nearby simple vertices,
        // so the iteration cannot stall on ties.
        let rhs_exact = rhs;
        let relax = T::default_epsilon() * c(32.0);
        let rhs: [T; 12] = core::array::from_fn(|k| rhs_exact[k] - relax * c((k + 1) as f64));
        Ok(ActiveSetAllocator {
            rows,
            rhs,
            rhs_exact,
            relax_max: relax * c(12.0),
            row_norm,
            problem,
            settings,
            objective,
            hessian,
            hessian_inverse,
            scaling,
            use_schur,
            safe_w,
            w: safe_w,
            working: WorkingSet::default(),
            multipliers: [T::zero(); 12],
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

    /// Lagrange multipliers of the last allocation, in constraint order (0 when inactive).
    pub fn multipliers(&self) -> &[T; 12] {
        &self.multipliers
    }

    /// The working set kept for the next call's warm start.
    pub fn working_set(&self) -> ConstraintSet {
        self.working.as_set()
    }

    /// Forgets the warm start: the next call starts from the safe point with `W = ∅`.
    pub fn reset(&mut self) {
        self.w = self.safe_w;
        self.working = WorkingSet::default();
    }

    /// Slack of constraint `k` at coordinates `w`.
    fn slack(&self, k: usize, w: &Vector4<T>) -> T {
        (self.rows[k] * w)[0] - self.rhs[k]
    }

    /// Minimiser on the working set and its multipliers (`None` if the KKT system is
    /// numerically singular).
    fn solve_eqp(
        &self,
        q: &Vector4<T>,
        ws: &WorkingSet,
        b: &[T; 12],
    ) -> Option<(Vector4<T>, [T; 4])> {
        if ws.len == 0 {
            return Some((-(self.hessian_inverse * q), [T::zero(); 4]));
        }
        if self.use_schur {
            return self.solve_eqp_schur(q, ws, b);
        }
        let n = 4 + ws.len;
        let mut a = [[T::zero(); 8]; 8];
        let mut rhs = [T::zero(); 8];
        let h = &self.hessian;
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] = h[(i, j)];
            }
            rhs[i] = -q[i];
        }
        for (r, k) in ws.idx[..ws.len].iter().enumerate() {
            let row = &self.rows[*k as usize];
            for j in 0..4 {
                a[4 + r][j] = row[j];
                a[j][4 + r] = -row[j];
            }
            rhs[4 + r] = b[*k as usize];
        }
        solve_refined(&a, &mut rhs, n)?;
        let w = Vector4::new(rhs[0], rhs[1], rhs[2], rhs[3]);
        let mut mu = [T::zero(); 4];
        mu[..ws.len].copy_from_slice(&rhs[4..n]);
        Some((w, mu))
    }

    /// The same through the Schur complement `S = A_W H⁻¹ A_Wᵀ` (`k × k`, Cholesky) with the
    /// precomputed `H⁻¹`, plus one step of iterative refinement on the full KKT residual. Used
    /// where `H_w` is well conditioned (every configuration with invertible `M`, where
    /// `H_w ≈ S²`): a fraction of the cost of factorising the KKT matrix.
    fn solve_eqp_schur(
        &self,
        q: &Vector4<T>,
        ws: &WorkingSet,
        b: &[T; 12],
    ) -> Option<(Vector4<T>, [T; 4])> {
        let k = ws.len;
        let hinv = &self.hessian_inverse;
        let h = &self.hessian;
        let rows: [RowVector4<T>; 4] = core::array::from_fn(|r| {
            if r < k {
                self.rows[ws.idx[r] as usize]
            } else {
                RowVector4::zeros()
            }
        });
        let y: [Vector4<T>; 4] = core::array::from_fn(|r| hinv * rows[r].transpose());
        let mut s = [[T::zero(); 4]; 4];
        for i in 0..k {
            for j in 0..k {
                s[i][j] = (rows[i] * y[j])[0];
            }
        }
        let chol = cholesky4(&s, k)?;
        let hq = hinv * q;
        let mut mu = [T::zero(); 4];
        for i in 0..k {
            mu[i] = b[ws.idx[i] as usize] + (rows[i] * hq)[0];
        }
        let mu = chol_solve4(&chol, &mu, k);
        let mut w = -hq;
        for i in 0..k {
            w += y[i] * mu[i];
        }
        // One refinement step: r1 = −q − (H w − Aᵀ μ), r2 = b − A w.
        let mut r1 = -q - h * w;
        for i in 0..k {
            r1 += rows[i].transpose() * mu[i];
        }
        let hr1 = hinv * r1;
        let mut dmu = [T::zero(); 4];
        for i in 0..k {
            let r2 = b[ws.idx[i] as usize] - (rows[i] * w)[0];
            dmu[i] = r2 - (rows[i] * hr1)[0];
        }
        let dmu = chol_solve4(&chol, &dmu, k);
        let mut dw = hr1;
        for i in 0..k {
            dw += y[i] * dmu[i];
        }
        let w = w + dw;
        let mu: [T; 4] = core::array::from_fn(|i| mu[i] + dmu[i]);
        (w.iter().chain(mu.iter()).all(|v| v.is_finite())).then_some((w, mu))
    }

    /// The iteration runs on constraints relaxed by tiny, distinct amounts (see
    /// [`ActiveSetAllocator::new`]), which breaks the ties of degenerate vertices. At the end
    /// the working set's equality-constrained QP is solved once more with the exact right-hand
    /// sides; that point is returned if it is feasible (to the largest relaxation) and its
    /// multipliers are non-negative (the usual case), otherwise the relaxed solution. Either
    /// breaks a bound by at most the largest relaxation, below 10⁻¹³ in f64. The warm start
    /// keeps the relaxed point.
    fn polish(
        &mut self,
        q: &Vector4<T>,
        ws: &WorkingSet,
        w: &Vector4<T>,
        feas_tol: T,
        mu_tol: T,
    ) -> Vector4<T> {
        if let Some((z, mu)) = self.solve_eqp(q, ws, &self.rhs_exact) {
            // At a degenerate vertex the exact point may break a constraint outside W by the
            // difference of two relaxations: allow what the relaxed solution allows anyway.
            let tol = feas_tol + self.relax_max;
            let feasible = (0..12).all(|k| (self.rows[k] * z)[0] - self.rhs_exact[k] >= -tol);
            if feasible && mu[..ws.len].iter().all(|m| *m >= -mu_tol) {
                self.store_multipliers(ws, &mu);
                return z;
            }
        }
        *w
    }

    /// Multipliers of the working set in constraint order (thrust-space scaling).
    fn store_multipliers(&mut self, ws: &WorkingSet, mu: &[T; 4]) {
        self.multipliers = [T::zero(); 12];
        for pos in 0..ws.len {
            let k = ws.idx[pos] as usize;
            self.multipliers[k] = mu[pos] / self.row_norm[k];
        }
    }

    /// Runs the active-set iteration from the warm start; returns the final coordinates,
    /// the iteration count and whether the limit was hit.
    fn iterate(&mut self, q: &Vector4<T>) -> (Vector4<T>, u16, bool) {
        let eps = T::default_epsilon();
        let mut w = self.w;
        let mut ws = self.working;
        // The warm start must be feasible with W active: otherwise start cold.
        // Rows are unit vectors, so slacks are distances in coordinates.
        let feas_tol = eps * c(8.0) * (T::one() + w.amax());
        let warm_ok = (0..12).all(|k| self.slack(k, &w) >= -feas_tol)
            && ws.idx[..ws.len]
                .iter()
                .all(|k| self.slack(*k as usize, &w).abs() <= feas_tol);
        if !warm_ok {
            w = self.safe_w;
            ws = WorkingSet::default();
        }
        let mu_tol = eps * c(32.0) * (T::one() + q.amax());
        let mut iterations: u16 = 0;
        // Warm start: continue from the previous solution and working set, which in a control
        // loop are usually optimal or one change away. A warm start that has not converged
        // after WARM_BUDGET solves (the previous request was unrelated) restarts from the safe
        // point with an empty working set, so a warm call costs at most WARM_BUDGET more
        // iterations than a cold one.
        let mut restart_pending = warm_ok && w != self.safe_w;
        let mut degenerate = false;
        while iterations < self.settings.max_iterations {
            if restart_pending && iterations == WARM_BUDGET {
                restart_pending = false;
                w = self.safe_w;
                ws = WorkingSet::default();
                degenerate = false;
            }
            iterations += 1;
            let Some((target, mu)) = self.solve_eqp(q, &ws, &self.rhs) else {
                // Numerically dependent working set: drop the newest row and retry.
                ws.remove_at(ws.len.saturating_sub(1));
                continue;
            };
            let p = target - w;
            let step_tol = eps * c(16.0) * (T::one() + w.amax() + target.amax());
            let mut full_step = true;
            if ws.len == 4 || p.amax() <= step_tol {
                // Four independent equalities fix the point, or the step is rounding: w is
                // the minimiser on W.
                w = target;
            } else {
                let mut alpha = T::one();
                let mut block = None;
                for k in 0..12 {
                    if ws.contains(k) {
                        continue;
                    }
                    let d = (self.rows[k] * p)[0];
                    // Only a constraint the full step would break beyond tolerance blocks.
                    if d >= T::zero() || self.slack(k, &target) >= -feas_tol {
                        continue;
                    }
                    let ak = self.slack(k, &w).max(T::zero()) / -d;
                    if ak < alpha {
                        alpha = ak;
                        block = Some(k);
                    }
                }
                match block {
                    Some(k) => {
                        w += p * alpha;
                        degenerate = alpha <= T::zero();
                        ws.push(k);
                        full_step = false;
                    }
                    None => {
                        w = target;
                        degenerate = false;
                    }
                }
            }
            if full_step {
                // w is the minimiser on W: check the multipliers.
                let mut drop: Option<(usize, T)> = None;
                for pos in 0..ws.len {
                    if mu[pos] < -mu_tol {
                        let better = match drop {
                            None => true,
                            // Bland's rule after a degenerate step: lowest constraint index.
                            Some((dp, _)) if degenerate => ws.idx[pos] < ws.idx[dp],
                            Some((_, dm)) => mu[pos] < dm,
                        };
                        if better {
                            drop = Some((pos, mu[pos]));
                        }
                    }
                }
                self.store_multipliers(&ws, &mu);
                match drop {
                    None => {
                        self.w = w;
                        self.working = ws;
                        return (self.polish(q, &ws, &w, feas_tol, mu_tol), iterations, false);
                    }
                    Some((pos, _)) => ws.remove_at(pos),
                }
            }
        }
        self.w = w;
        self.working = ws;
        (w, iterations, true)
    }
}

/// Cholesky factor of the leading `k × k` block of a symmetric positive definite matrix;
/// `None` if a pivot is not positive (a dependent working set).
fn cholesky4<T: Real>(s: &[[T; 4]; 4], k: usize) -> Option<[[T; 4]; 4]> {
    let scale = (0..k).fold(T::zero(), |m, i| m.max(s[i][i].abs()));
    let tiny = scale * T::default_epsilon() * T::default_epsilon();
    let mut l = [[T::zero(); 4]; 4];
    for i in 0..k {
        for j in 0..=i {
            let mut sum = s[i][j];
            for p in 0..j {
                sum -= l[i][p] * l[j][p];
            }
            if i == j {
                if !(sum > tiny) {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    Some(l)
}

/// Solves `L Lᵀ x = b` for the leading `k` entries.
fn chol_solve4<T: Real>(l: &[[T; 4]; 4], b: &[T; 4], k: usize) -> [T; 4] {
    let mut x = [T::zero(); 4];
    for i in 0..k {
        let mut s = b[i];
        for p in 0..i {
            s -= l[i][p] * x[p];
        }
        x[i] = s / l[i][i];
    }
    for i in (0..k).rev() {
        let mut s = x[i];
        for p in i + 1..k {
            s -= l[p][i] * x[p];
        }
        x[i] = s / l[i][i];
    }
    x
}

/// LU factorisation with partial pivoting of the leading `n × n` block, in place; `None` if a
/// pivot vanishes (below `ε²` of the largest entry: legitimate pivots of the constraint block
/// are of order `|a|²/|H|`, far below `ε |H|`, so only a truly dependent working set fails).
fn lu_factor<T: Real>(a: &mut [[T; 8]; 8], perm: &mut [usize; 8], n: usize) -> Option<()> {
    let scale = (0..n).fold(T::zero(), |m, i| {
        (0..n).fold(m, |m, j| m.max(a[i][j].abs()))
    });
    let tiny = scale * T::default_epsilon() * T::default_epsilon();
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r][col].abs() > a[piv][col].abs() {
                piv = r;
            }
        }
        if !(a[piv][col].abs() > tiny) {
            return None;
        }
        a.swap(col, piv);
        perm.swap(col, piv);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            a[r][col] = f;
            if f != T::zero() {
                for k in col + 1..n {
                    let v = a[col][k];
                    a[r][k] -= f * v;
                }
            }
        }
    }
    Some(())
}

/// Solves with the factors of [`lu_factor`].
fn lu_solve<T: Real>(lu: &[[T; 8]; 8], perm: &[usize; 8], b: &[T; 8], n: usize) -> [T; 8] {
    let mut x = [T::zero(); 8];
    for i in 0..n {
        let mut s = b[perm[i]];
        for k in 0..i {
            s -= lu[i][k] * x[k];
        }
        x[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= lu[i][k] * x[k];
        }
        x[i] = s / lu[i][i];
    }
    x
}

/// Solves `a x = b` (leading `n × n` block) with one step of iterative refinement, which
/// restores the accuracy that the KKT system's mixed scales (`|H| ≫ |a|`) cost in `f32`.
/// The solution replaces `b`; `None` if the system is singular or the result not finite.
fn solve_refined<T: Real>(a: &[[T; 8]; 8], b: &mut [T; 8], n: usize) -> Option<()> {
    let mut lu = *a;
    let mut perm = [0usize; 8];
    lu_factor(&mut lu, &mut perm, n)?;
    let mut x = lu_solve(&lu, &perm, b, n);
    let mut r = [T::zero(); 8];
    for i in 0..n {
        let mut s = b[i];
        for j in 0..n {
            s -= a[i][j] * x[j];
        }
        r[i] = s;
    }
    let dx = lu_solve(&lu, &perm, &r, n);
    for i in 0..n {
        x[i] += dx[i];
    }
    b[..n].copy_from_slice(&x[..n]);
    b[..n].iter().all(|v| v.is_finite()).then_some(())
}

impl<T: Real> Allocator<T> for ActiveSetAllocator<T> {
    fn problem(&self) -> &AllocationProblem<T> {
        &self.problem
    }

    fn allocate(&mut self, request: &Vector4<T>) -> Allocation<T> {
        if !is_finite_request(request) {
            self.multipliers = [T::zero(); 12];
            return self.problem.non_finite();
        }
        let q = self
            .objective
            .linear_term(request)
            .component_mul(&self.scaling);
        let (w, iterations, limit) = self.iterate(&q);
        let u = self
            .problem
            .bounds
            .clamp(&(self.problem.basis * w.component_mul(&self.scaling)));
        let mut out = self.problem.finish(request, u, iterations);
        out.iteration_limit = limit;
        out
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
        ActiveSetAllocator::new(p, QpSettings::default()).unwrap()
    }

    #[test]
    fn hover_is_met_exactly_with_no_active_constraint() {
        let mut s = solver(Configuration::Unfolded);
        let v = Vector4::new(0.624 * 9.81, 0.01, -0.02, 0.005);
        let out = s.allocate(&v);
        assert_eq!(out.status, Status::Exact, "{out:?}");
        assert!((out.achieved - v).amax() < 1e-7);
        assert!(out.active.is_empty());
    }

    #[test]
    fn zero_request_lands_on_the_degenerate_vertex_u_equals_zero() {
        // At u = 0 all four lower bounds and all four folding bounds are active.
        let mut s = solver(Configuration::Unfolded);
        let out = s.allocate(&Vector4::zeros());
        assert!(out.thrusts.amax() < 1e-9, "{}", out.thrusts);
        assert!(!out.iteration_limit);
    }

    #[test]
    fn refined_solve_solves_a_permuted_system_and_rejects_a_singular_one() {
        let mut a = [[0.0f64; 8]; 8];
        a[0][1] = 2.0;
        a[1][0] = 3.0;
        let mut b = [4.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        solve_refined(&a, &mut b, 2).unwrap();
        assert_eq!((b[0], b[1]), (2.0, 2.0));
        a[1][0] = 0.0;
        assert!(solve_refined(&a, &mut b, 2).is_none());
    }
}
