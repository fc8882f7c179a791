//! A dual active-set method (Goldfarb & Idnani, *Math. Programming* 27, 1983) for a strictly
//! convex QP already written in coordinates where its Hessian is the identity:
//!
//! ```text
//! minimise ½ ‖z‖² + fᵀ z   subject to   â_k · z ≥ b̂_k   (k enabled),   ‖â_k‖ = 1.
//! ```
//!
//! `N` variables, `M` rows; `no_std`, no heap, fixed-size arrays, generic over `f32`/`f64`.
//! The allocators bring their QPs into this form once, when they are built: with
//! `H = L Lᵀ` and `z = Lᵀ u` the objective `½ uᵀ H u + qᵀ u` becomes `½ ‖z‖² + (L⁻¹q)ᵀ z`
//! and each row `a_k u ≥ b_k` becomes `(L⁻¹ a_k / ‖L⁻¹ a_k‖) · z ≥ b_k / ‖L⁻¹ a_k‖`, so
//! slacks are distances.
//!
//! **Iteration.** The iterate is always *dual* feasible: `z` minimises the objective on the
//! working set `W` (its rows held as equalities) with multipliers `λ_W ≥ 0`. Start from the
//! unconstrained minimiser `z = −f`, `W = ∅` (or a warm working set, below). Repeatedly take
//! the most violated enabled row `k` (`s_k = â_k·z − b̂_k < −tol`; none: optimal, stop). With
//! `M_W = Â_W Â_Wᵀ` (the rows' Gram matrix), `r = M_W⁻¹ Â_W â_k` and the primal direction
//! `d = â_k − Â_Wᵀ r` (the part of `â_k` orthogonal to `W`'s rows), move `z ← z + t d`,
//! `λ_W ← λ_W − t r`, `λ_k ← λ_k + t` with the largest `t` that keeps `λ ≥ 0` and does not
//! overshoot `s_k = 0`: the *full step* `t₁ = −s_k / (â_k·d)`, `â_k·d = 1 − (Â_W â_k)·r`,
//! adds `k` to `W`; a shorter *partial step* `t₂ = min_{r_j > 0} λ_j / r_j` drops that `j`
//! and the step toward `k` continues. No full and no partial step (`d = 0` and `r ⪯ 0`): the
//! rows are infeasible.
//!
//! **Factors.** The working set's rows are kept as `Â_Wᵀ = Q R` (orthonormal `Q`,
//! upper-triangular `R`, at most `N × N`), as Goldfarb and Idnani do: `d` is the residual of
//! projecting `â_k` on `Q` (Gram–Schmidt with one reorthogonalisation), `r = R⁻¹ Qᵀ â_k`,
//! and adding a row appends `d / ‖d‖` to `Q` and one column to `R` (`O(N |W|)`, one square
//! root); dropping one refactorises the at most `N − 1` others. Working with the Gram matrix
//! `M_W = R ᵀR` instead (an `L D Lᵀ` without square roots) squares the condition number of
//! nearly parallel rows — measured here, it cost the `f32` solver an order of magnitude of
//! accuracy with four arms folded, where the box rows are nearly parallel in the QP's metric.
//! Nothing is refined or polished.
//!
//! **Termination (no cycling).** A full step has `t₁ > 0` (`s_k < −tol`) and raises the dual
//! objective by `½ t₁ (−s_k) > 0`; a partial step never lowers it and removes a row from
//! `W`, so at most `|W| ≤ N` partial steps separate two full steps. After a full step `z`
//! is the minimiser on the new `W`, and the dual objective is then the minimum over that
//! working set alone: a working set seen after one full step has a strictly smaller value
//! than any later one, so none repeats, and the number of iterations is finite (at most the
//! number of independent subsets of the rows times `N + 1`). The tests run the solver with
//! a limit of 65 535 iterations on every request class and find it far below.
//!
//! **Warm start.** A previous working set is a valid start when the equality-constrained
//! minimiser on it is dual feasible for the new `f`: one solve of `M_W λ = b̂_W + Â_W f`. If
//! some `λ_j < 0` the solver starts cold, so a warm call never costs more than one solve more
//! than a cold one. A strictly convex QP has one minimiser: warm and cold starts return the
//! same point (to rounding), whatever the previous request was.

use crate::scalar::{c, Real};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DualOutcome {
    /// Every enabled row holds to the tolerance.
    Optimal,
    /// The enabled rows admit no point at all.
    Infeasible,
    /// The iteration limit was reached (`z` is dual but not primal feasible).
    IterationLimit,
}

/// The working set: row indices, their multipliers, and the QR factors of their rows,
/// `Â_Wᵀ = Q R` (orthonormal columns `q_i`, upper-triangular `R`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WorkingSet<T, const N: usize> {
    idx: [u8; N],
    len: usize,
    lambda: [T; N],
    /// `q_i`, `i < len`.
    q: [[T; N]; N],
    /// `R[i][j]`, `i ≤ j < len`: row `W_j = Σ_i R[i][j] q_i`.
    r: [[T; N]; N],
}

impl<T: Real, const N: usize> WorkingSet<T, N> {
    /// The empty working set.
    pub fn empty() -> Self {
        WorkingSet {
            idx: [0; N],
            len: 0,
            lambda: [T::zero(); N],
            q: [[T::zero(); N]; N],
            r: [[T::zero(); N]; N],
        }
    }

    /// Number of rows in the set.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Empties the set. Only the length is reset: nothing reads the entries at or beyond it
    /// (the factors, indices and multipliers are written before they are read), so the
    /// cold start does not clear 150 bytes.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The rows in insertion order.
    pub fn indices(&self) -> &[u8] {
        &self.idx[..self.len.min(N)]
    }

    /// `h = Qᵀ a` and `d = a − Q h`, the part of `a` orthogonal to the set's rows, by
    /// Gram–Schmidt with one reorthogonalisation ("twice is enough").
    fn project(&self, a: &[T; N]) -> ([T; N], [T; N]) {
        let n = self.len.min(N);
        let mut h = [T::zero(); N];
        let mut d = *a;
        for _ in 0..2 {
            for i in 0..n {
                let c = dot(&self.q[i], &d);
                h[i] += c;
                for j in 0..N {
                    d[j] -= c * self.q[i][j];
                }
            }
        }
        (h, d)
    }

    /// Appends row `k` with its projection `(h, d)` and `ρ = ‖d‖ > 0`.
    fn append(&mut self, k: usize, h: &[T; N], d: &[T; N], rho: T, lambda: T) {
        let n = self.len;
        let (Some(q), Some(idx), Some(l)) = (
            self.q.get_mut(n),
            self.idx.get_mut(n),
            self.lambda.get_mut(n),
        ) else {
            return;
        };
        for (qj, dj) in q.iter_mut().zip(d.iter()) {
            *qj = *dj / rho;
        }
        *idx = k as u8;
        *l = lambda;
        for (i, row) in self.r.iter_mut().enumerate().take(n + 1) {
            if let Some(x) = row.get_mut(n) {
                *x = if i == n { rho } else { h[i] };
            }
        }
        self.len = n + 1;
    }

    /// The minimiser on the working set, `z = −(I − QQᵀ) f + Q R⁻ᵀ b̂_W`, and its multipliers
    /// `λ = R⁻¹ (R⁻ᵀ b̂_W + Qᵀ f)` (from `Â_W z = b̂_W`, `z = −f + Â_Wᵀ λ`, `Â_Wᵀ = QR`), with
    /// `b̂_W` in working-set order.
    fn minimiser(&self, f: &[T; N], bw: &[T; N]) -> ([T; N], [T; N]) {
        let n = self.len.min(N);
        let y = self.solve_rt(bw);
        let (qf, rest) = self.project(f);
        let mut z = [T::zero(); N];
        for j in 0..N {
            z[j] = -rest[j];
        }
        let mut c = [T::zero(); N];
        for i in 0..n {
            c[i] = y[i] + qf[i];
            for j in 0..N {
                z[j] += y[i] * self.q[i][j];
            }
        }
        (z, self.solve_r(&c))
    }

    /// `x` with `R x = h` (back substitution on the leading block).
    fn solve_r(&self, h: &[T; N]) -> [T; N] {
        let n = self.len.min(N);
        let mut x = *h;
        for i in (0..n).rev() {
            for j in i + 1..n {
                let rij = self.r[i][j];
                x[i] -= rij * x[j];
            }
            x[i] /= self.r[i][i];
        }
        x
    }

    /// `y` with `Rᵀ y = b` (forward substitution on the leading block).
    fn solve_rt(&self, b: &[T; N]) -> [T; N] {
        let n = self.len.min(N);
        let mut y = *b;
        for i in 0..n {
            for j in 0..i {
                let rji = self.r[j][i];
                y[i] -= rji * y[j];
            }
            y[i] /= self.r[i][i];
        }
        y
    }
}

/// The rows of one call: right-hand sides `b̂`, their scale `max(1, ‖b̂‖∞)`, and the
/// enabled rows (bit `k`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rows<'a, T, const M: usize> {
    /// `b̂`.
    pub b: &'a [T; M],
    /// `max(1, ‖b̂‖∞)`.
    pub scale: T,
    /// Bit `k` set: row `k` applies.
    pub enabled: u32,
}

/// The scaled rows of one QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DualQp<T, const N: usize, const M: usize> {
    /// `â_k`: unit rows (a zero row is never violated and never enters `W`).
    pub rows: [[T; N]; M],
}

fn dot<T: Real, const N: usize>(a: &[T; N], b: &[T; N]) -> T {
    let mut s = T::zero();
    for j in 0..N {
        s += a[j] * b[j];
    }
    s
}

impl<T: Real, const N: usize, const M: usize> DualQp<T, N, M> {
    fn row(&self, k: usize) -> [T; N] {
        self.rows.get(k).copied().unwrap_or([T::zero(); N])
    }

    /// The QR factors of `ws`'s rows from scratch (multipliers kept); `false` (and the set cut
    /// at the first dependent row) when a row lies in the span of the previous ones.
    fn factorise(&self, ws: &mut WorkingSet<T, N>, dependent: T) -> bool {
        let n = ws.len.min(N);
        let (idx, lambda) = (ws.idx, ws.lambda);
        ws.len = 0;
        for pos in 0..n {
            let (h, d) = ws.project(&self.row(idx[pos] as usize));
            let rho = dot(&d, &d).square_root();
            if !(rho > dependent) {
                return false;
            }
            ws.append(idx[pos] as usize, &h, &d, rho, lambda[pos]);
        }
        true
    }

    /// Removes the row at position `pos` and refactorises the others.
    fn drop_at(&self, ws: &mut WorkingSet<T, N>, pos: usize, dependent: T) {
        let n = ws.len.min(N);
        if pos >= n {
            return;
        }
        for j in pos..N.saturating_sub(1) {
            if j + 1 < n {
                ws.idx[j] = ws.idx[j + 1];
                ws.lambda[j] = ws.lambda[j + 1];
            }
        }
        ws.len = n - 1;
        if let Some(l) = ws.lambda.get_mut(n - 1) {
            *l = T::zero();
        }
        self.factorise(ws, dependent);
    }

    /// The minimiser on the working set and its multipliers ([`WorkingSet::minimiser`]) with
    /// `b̂_W` gathered from `b`.
    fn equality_minimiser(
        &self,
        f: &[T; N],
        b: &[T; M],
        ws: &WorkingSet<T, N>,
    ) -> ([T; N], [T; N]) {
        let mut bw = [T::zero(); N];
        for (pos, k) in ws.indices().iter().enumerate() {
            bw[pos] = b.get(*k as usize).copied().unwrap_or_else(T::zero);
        }
        ws.minimiser(f, &bw)
    }

    /// Tries the warm working set `ws` for the new `f`: keeps it (and returns its point) when
    /// its rows are enabled and its multipliers non-negative. Its factors are used as they
    /// are: every exit of [`DualQp::solve_qp`] leaves `Q`, `R` the factors of `W`'s rows in
    /// order (appending and dropping keep them so; the rows never change), and refactorising
    /// would repeat the same arithmetic bit for bit (tested).
    fn warm(
        &self,
        f: &[T; N],
        b: &[T; M],
        enabled: u32,
        ws: &mut WorkingSet<T, N>,
        tol: T,
    ) -> Option<[T; N]> {
        let n = ws.len.min(N);
        if n == 0 {
            return None;
        }
        if ws.indices().iter().any(|k| enabled & (1 << *k) == 0) {
            return None;
        }
        let (z, lambda) = self.equality_minimiser(f, b, ws);
        if lambda.iter().take(n).any(|l| !(*l >= -tol)) {
            return None;
        }
        for pos in 0..n {
            ws.lambda[pos] = lambda[pos].larger(T::zero());
        }
        Some(z)
    }

    /// The solver's violation tolerance, `64 ε max(1, ‖f‖∞, ‖b̂‖∞)` (a distance: the rows
    /// are unit vectors), with `b_scale = max(1, ‖b̂‖∞)`.
    fn violation_tolerance(f: &[T; N], b_scale: T) -> T {
        let scale = f.iter().fold(b_scale, |m, x| m.larger(x.abs()));
        T::default_epsilon() * c(64.0) * scale
    }

    /// Solves the QP; `ws` holds the warm start on entry (empty: cold) and the final working
    /// set on exit. `enabled` has bit `k` set for every row that applies. Returns the point,
    /// the outcome and the number of iterations (each one step with the factors).
    pub fn solve_qp(
        &self,
        f: &[T; N],
        b: &[T; M],
        enabled: u32,
        ws: &mut WorkingSet<T, N>,
        max_iterations: u16,
    ) -> ([T; N], DualOutcome, u16) {
        let b_scale = b.iter().fold(T::one(), |m, x| m.larger(x.abs()));
        let rows = Rows {
            b,
            scale: b_scale,
            enabled,
        };
        self.solve_qp_with(f, rows, ws, max_iterations, |z| {
            core::array::from_fn(|k| dot(&self.rows[k], z) - b[k])
        })
    }

    /// [`DualQp::solve_qp`] with the rows' slacks at a point computed by `slacks` and the
    /// right-hand sides' scale `b_scale = max(1, ‖b̂‖∞)` given (a caller can keep the parts
    /// that never change):
    /// `slacks(z)_k = â_k · z − b̂_k` for every row (a caller can evaluate them in cheaper
    /// coordinates; the allocator's come from the thrusts, where the box rows are single
    /// entries). The rows' scan for the most violated one calls it once per full step; the
    /// last call of an optimal exit is at the returned point.
    pub fn solve_qp_with(
        &self,
        f: &[T; N],
        rows: Rows<'_, T, M>,
        ws: &mut WorkingSet<T, N>,
        max_iterations: u16,
        mut slacks: impl FnMut(&[T; N]) -> [T; M],
    ) -> ([T; N], DualOutcome, u16) {
        let Rows {
            b,
            scale: b_scale,
            enabled,
        } = rows;
        let eps = T::default_epsilon();
        // Violation tolerance (a distance: the rows are unit vectors); dependence threshold on
        // ‖d‖ (the sine between â_k and the span of W: below it, â_k is in that span to
        // rounding).
        let tol = Self::violation_tolerance(f, b_scale);
        let dependent = eps * c(32.0);
        let mut iterations: u16 = 1;
        let mut z = match self.warm(f, b, enabled, ws, tol) {
            Some(z) => z,
            None => {
                ws.clear();
                let mut z = [T::zero(); N];
                for j in 0..N {
                    z[j] = -f[j];
                }
                iterations = 0;
                z
            }
        };
        loop {
            // The most violated enabled row outside W (ties: lowest index).
            let candidates = ws
                .indices()
                .iter()
                .fold(enabled, |m, k| m & !(1u32 << (*k as u32 & 31)));
            let all = slacks(&z);
            let mut add: Option<(usize, T)> = None;
            for (k, s) in all.iter().enumerate() {
                if candidates & (1 << k) != 0
                    && *s < -tol
                    && add.is_none_or(|(_, worst)| *s < worst)
                {
                    add = Some((k, *s));
                }
            }
            let Some((k, mut slack)) = add else {
                return (z, DualOutcome::Optimal, iterations);
            };
            let a_k = self.rows[k];
            let mut lambda_k = T::zero();
            // Step toward row k until it is added (full step) or proven infeasible.
            loop {
                if iterations >= max_iterations {
                    return (z, DualOutcome::IterationLimit, iterations);
                }
                iterations += 1;
                let n = ws.len.min(N);
                // h = Qᵀ â_k, d = â_k − Q h; the dual direction r = R⁻¹ h (M_W r = Â_W â_k).
                let (h, d) = ws.project(&a_k);
                let along = dot(&d, &d);
                let rho = along.square_root();
                let r = ws.solve_r(&h);
                let full = if rho > dependent {
                    Some(-slack / along)
                } else {
                    None
                };
                let r_scale = (0..n).fold(T::one(), |m, pos| m.larger(r[pos].abs()));
                let mut partial: Option<(usize, T)> = None;
                for pos in 0..n {
                    if r[pos] > eps * c(16.0) * r_scale {
                        let t = ws.lambda[pos] / r[pos];
                        if partial.is_none_or(|(_, best)| t < best) {
                            partial = Some((pos, t));
                        }
                    }
                }
                let (t, drop) = match (full, partial) {
                    (None, None) => return (z, DualOutcome::Infeasible, iterations),
                    (Some(t1), Some((pos, t2))) if t2 < t1 => (t2, Some(pos)),
                    (Some(t1), _) => (t1, None),
                    (None, Some((pos, t2))) => (t2, Some(pos)),
                };
                if full.is_some() {
                    for j in 0..N {
                        z[j] += t * d[j];
                    }
                    slack += t * along;
                }
                for pos in 0..n {
                    ws.lambda[pos] = (ws.lambda[pos] - t * r[pos]).larger(T::zero());
                }
                lambda_k += t;
                match drop {
                    Some(pos) => {
                        if let Some(l) = ws.lambda.get_mut(pos) {
                            *l = T::zero();
                        }
                        self.drop_at(ws, pos, dependent);
                    }
                    None => {
                        ws.append(k, &h, &d, rho, lambda_k);
                        break;
                    }
                }
            }
        }
    }

    /// The multipliers of `ws`, by row (zero outside the working set).
    pub fn multipliers(ws: &WorkingSet<T, N>) -> [T; M] {
        let mut out = [T::zero(); M];
        for (pos, k) in ws.indices().iter().enumerate() {
            if let Some(slot) = out.get_mut(*k as usize) {
                *slot = ws.lambda[pos];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit2(x: f64, y: f64) -> [f64; 2] {
        let n = (x * x + y * y).sqrt();
        [x / n, y / n]
    }

    #[test]
    fn the_projection_onto_a_half_plane_is_one_full_step() {
        // min ½‖z − (2, 0)‖² s.t. −z_x ≥ −1: z* = (1, 0), λ = 1.
        let qp = DualQp::<f64, 2, 1> {
            rows: [[-1.0, 0.0]],
        };
        let mut ws = WorkingSet::empty();
        let (z, out, it) = qp.solve_qp(&[-2.0, 0.0], &[-1.0], 0b1, &mut ws, 10);
        assert_eq!(out, DualOutcome::Optimal);
        assert_eq!((z[0], z[1]), (1.0, 0.0));
        assert_eq!(it, 1);
        assert_eq!(DualQp::<f64, 2, 1>::multipliers(&ws), [1.0]);
    }

    #[test]
    fn a_corner_is_reached_and_a_redundant_row_dropped_by_a_partial_step() {
        // min ½‖z − (3, 3)‖² s.t. z_x ≤ 1, z_y ≤ 1, z_x + z_y ≤ 1.5 (scaled).
        let r3 = unit2(-1.0, -1.0);
        let qp = DualQp::<f64, 2, 3> {
            rows: [[-1.0, 0.0], [0.0, -1.0], r3],
        };
        let b = [-1.0, -1.0, -1.5 / 2f64.sqrt()];
        let mut ws = WorkingSet::empty();
        let (z, out, _) = qp.solve_qp(&[-3.0, -3.0], &b, 0b111, &mut ws, 20);
        assert_eq!(out, DualOutcome::Optimal);
        assert!(
            (z[0] - 0.75).abs() < 1e-12 && (z[1] - 0.75).abs() < 1e-12,
            "{z:?}"
        );
        assert_eq!(ws.indices(), &[2]);
    }

    #[test]
    fn contradictory_rows_are_infeasible() {
        // z_x ≥ 1 and z_x ≤ 0.
        let qp = DualQp::<f64, 2, 2> {
            rows: [[1.0, 0.0], [-1.0, 0.0]],
        };
        let mut ws = WorkingSet::empty();
        let (_, out, _) = qp.solve_qp(&[0.0, 0.0], &[1.0, 0.0], 0b11, &mut ws, 20);
        assert_eq!(out, DualOutcome::Infeasible);
    }

    #[test]
    fn a_warm_start_that_stays_optimal_costs_one_solve_and_a_stale_one_is_dropped() {
        let qp = DualQp::<f64, 2, 2> {
            rows: [[-1.0, 0.0], [0.0, -1.0]],
        };
        let b = [-1.0, -1.0];
        let mut ws = WorkingSet::empty();
        qp.solve_qp(&[-3.0, -3.0], &b, 0b11, &mut ws, 20);
        assert_eq!(ws.len(), 2);
        let (z, out, it) = qp.solve_qp(&[-2.0, -4.0], &b, 0b11, &mut ws, 20);
        assert_eq!((out, it), (DualOutcome::Optimal, 1));
        assert_eq!((z[0], z[1]), (1.0, 1.0));
        // Now the unconstrained minimiser is feasible: the stale set is refused.
        let (z, _, it) = qp.solve_qp(&[0.5, 0.5], &b, 0b11, &mut ws, 20);
        assert_eq!((z[0], z[1], it), (-0.5, -0.5, 0));
        assert_eq!(ws.len(), 0);
    }

    #[test]
    fn every_exit_leaves_the_factors_of_the_working_set_bit_for_bit() {
        // The warm start uses the factors as left: refactorising must change nothing. Random
        // 4-variable, 12-row QPs (unit rows), with requests that wander in and out of the
        // feasible set, and an iteration limit small enough to exit mid-solve sometimes.
        let mut unit = crate::scalar::test_numbers(0x2545_f491_4f6c_dd1du64);
        let mut kept = 0;
        for _ in 0..40 {
            let mut rows = [[0.0; 4]; 12];
            for row in rows.iter_mut() {
                let v = [unit(), unit(), unit(), unit()];
                let n = dot(&v, &v).sqrt();
                *row = v.map(|x| x / n);
            }
            let qp = DualQp::<f64, 4, 12> { rows };
            let b = core::array::from_fn(|_| unit() - 0.3);
            let mut ws = WorkingSet::empty();
            for call in 0..30 {
                let f = [unit() * 4.0, unit() * 4.0, unit() * 4.0, unit() * 4.0];
                let limit = if call % 7 == 3 { 2 } else { 100 };
                qp.solve_qp(&f, &b, 0x0fff, &mut ws, limit);
                let mut again = ws;
                assert!(qp.factorise(&mut again, f64::EPSILON * 32.0));
                assert_eq!(again.indices(), ws.indices());
                for i in 0..ws.len {
                    assert_eq!(again.q[i], ws.q[i]);
                    assert_eq!(again.r[i], ws.r[i]);
                }
                kept += ws.len;
            }
        }
        assert!(kept > 100, "the working sets were mostly empty: {kept}");
    }

    #[test]
    fn disabled_rows_are_ignored() {
        let qp = DualQp::<f64, 2, 1> {
            rows: [[-1.0, 0.0]],
        };
        let mut ws = WorkingSet::empty();
        let (z, out, _) = qp.solve_qp(&[-2.0, 0.0], &[-1.0], 0, &mut ws, 10);
        assert_eq!((z[0], out), (2.0, DualOutcome::Optimal));
    }
}
