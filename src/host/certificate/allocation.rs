//! Certificates of single allocations: how far returned thrusts can be from the allocation
//! QP's true optimum, and from feasibility, proven in exact arithmetic.
//!
//! The QP (`allocation::qp`, in thrust space) with its data taken exactly as the `f64`
//! numbers the solver holds:
//!
//! ```text
//! min p(u) = ½ uᵀ H u + qᵀ u,   H = Mᵀ S² M + λ I,   q = −Mᵀ S² v − λ u_ref
//! s.t. a_k u ≥ b_k   (the enabled box and folding rows of the call)
//! ```
//!
//! with `v` the request limited to reach (as the solvers do). For any multipliers `μ ⪰ 0`
//! the Lagrangian dual value `d(μ) = −½ rᵀ H⁻¹ r + bᵀ μ`, `r = q − Aᵀ μ`, is a lower bound
//! on the optimum `p*`; for any feasible `u_f`, `p(u_f) ≥ p*`. Since `p` is strongly convex
//! with modulus `m` (`H − m I ⪰ 0`, proven by an exact `LDLᵀ`) and `u*` minimises it over a
//! convex set, `½ m ‖u_f − u*‖² ≤ p(u_f) − p* ≤ p(u_f) − d(μ)` (first-order optimality of
//! `u*`). Returned thrusts `u` that break a row by rounding are moved to the exactly
//! feasible `u_f = u + t (u_s − u)` toward a strictly feasible point `u_s` (smallest such
//! `t`), so
//!
//! ```text
//! ‖u − u*‖ ≤ ‖u − u_f‖ + √(2 (p(u_f) − d(μ)) / m).
//! ```
//!
//! The multipliers come from the solver's answer: the rows the thrusts hold with equality
//! (to `1e-9`, the active set) define an equality-constrained QP whose KKT system is solved
//! exactly. When its multipliers are `⪰ 0` and its point keeps every row, that point *is*
//! `u*` (the KKT conditions are sufficient for a convex QP) and the certificate states the
//! exact distance `‖u − u*‖`; otherwise the multipliers, clipped at zero, feed the dual
//! bound above — the bound is exact for whatever `μ ⪰ 0` is used.

use nalgebra::{Matrix4, SymmetricEigen, Vector4};
use num_traits::{Signed, Zero};

use super::lp::{solve_lp, Lp, LpCertificate};
use super::rational::{
    dot, from_f64_exact, int, is_positive_definite, mat_vec, solve, sqrt_enclosure, to_f64, Matrix,
    Vector, Q,
};
use super::CertifyError;
use crate::allocation::{AllocationProblem, FoldingOffsets, QpSettings};

/// What one allocation was proven to be.
#[derive(Clone, Debug, PartialEq)]
pub struct AllocationCertificate {
    /// The largest amount by which the thrusts break an enabled row (0 when feasible), in
    /// the row's units (N for the box, N m for the folding rows).
    pub infeasibility: Q,
    /// `p(u_f) − d(μ) ≥ 0`, N² (the objective's units).
    pub duality_gap: Q,
    /// A proven upper bound on `‖u − u*‖₂`, N (rounded up to `f64`).
    pub distance_bound: f64,
    /// The optimum `u*` itself was found exactly (the active set's exact KKT point), so the
    /// bound is the exact distance rounded up; otherwise it comes from the duality gap.
    pub optimum_exact: bool,
}

/// The exact QP of one problem, settings and offsets, ready to certify many answers.
pub struct CertifiedQp {
    hessian: Matrix,
    request_map: Matrix,
    reference_term: Vector,
    rows: Vec<(Vector, Q)>,
    rows_f64: Vec<(Vector4<f64>, f64)>,
    strictly_feasible: Vector,
    curvature: Q,
    problem: AllocationProblem<f64>,
}

fn exact(x: f64) -> Result<Q, CertifyError> {
    from_f64_exact(x).ok_or(CertifyError::NotFinite {
        field: "allocation data",
    })
}

fn exact4(v: &Vector4<f64>) -> Result<Vector, CertifyError> {
    v.iter().map(|x| exact(*x)).collect()
}

fn exact44(m: &Matrix4<f64>) -> Result<Matrix, CertifyError> {
    (0..4)
        .map(|i| (0..4).map(|j| exact(m[(i, j)])).collect())
        .collect()
}

impl CertifiedQp {
    /// The exact QP of `problem` with `settings` under `offsets`.
    pub fn new(
        problem: &AllocationProblem<f64>,
        settings: &QpSettings<f64>,
        offsets: &FoldingOffsets<f64>,
    ) -> Result<Self, CertifyError> {
        let m = exact44(&problem.mixer)?;
        let s2: Vector = settings
            .weights
            .iter()
            .map(|w| exact(*w).map(|w| &w * &w))
            .collect::<Result<_, _>>()?;
        let lam = exact(settings.regularization)?;
        // H = Mᵀ S² M + λ I, Mᵀ S².
        let mut hessian = vec![vec![Q::zero(); 4]; 4];
        let mut request_map = vec![vec![Q::zero(); 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                request_map[i][j] = &m[j][i] * &s2[j];
                let mut h = (0..4).fold(Q::zero(), |s, k| s + &m[k][i] * &s2[k] * &m[k][j]);
                if i == j {
                    h += &lam;
                }
                hessian[i][j] = h;
            }
        }
        let reference_term: Vector = exact4(&settings.reference)?
            .into_iter()
            .map(|r| r * &lam)
            .collect();
        let call = problem.call_bounds(offsets);
        let mut rows = Vec::new();
        let mut rows_f64 = Vec::new();
        for k in call.enabled.iter() {
            let a = problem.rows[k].transpose();
            rows.push((exact4(&a)?, exact(call.rhs[k])?));
            rows_f64.push((a, call.rhs[k]));
        }
        // m: 0.9 × the f64 smallest eigenvalue if H − m I is proven positive definite, else λ
        // (H − λ I = Mᵀ S² M ⪰ 0 exactly).
        let h64 = Matrix4::from_fn(|i, j| to_f64(&hessian[i][j]));
        let eig = SymmetricEigen::new(h64).eigenvalues.min();
        let curvature = match from_f64_exact(0.9 * eig).filter(|m| m.is_positive()) {
            Some(m) => {
                let shifted: Matrix = (0..4)
                    .map(|i| {
                        (0..4)
                            .map(|j| {
                                if i == j {
                                    &hessian[i][j] - &m
                                } else {
                                    hessian[i][j].clone()
                                }
                            })
                            .collect()
                    })
                    .collect();
                if is_positive_definite(&shifted) {
                    m
                } else {
                    lam.clone()
                }
            }
            None => lam.clone(),
        };
        if !curvature.is_positive() {
            return Err(CertifyError::Internal("the QP is not strongly convex"));
        }
        let strictly_feasible = interior_point(&rows)?;
        Ok(CertifiedQp {
            hessian,
            request_map,
            reference_term,
            rows,
            rows_f64,
            strictly_feasible,
            curvature,
            problem: *problem,
        })
    }

    /// The proven modulus of strong convexity `m`.
    pub fn curvature(&self) -> &Q {
        &self.curvature
    }

    fn objective(&self, q: &[Q], u: &[Q]) -> Q {
        dot(u, &mat_vec(&self.hessian, u)) / int(2) + dot(q, u)
    }

    /// Certifies `thrusts` as the answer to `request`.
    pub fn certify(
        &self,
        request: &Vector4<f64>,
        thrusts: &Vector4<f64>,
    ) -> Result<AllocationCertificate, CertifyError> {
        let v = exact4(&self.problem.within_reach(request))?;
        let q: Vector = mat_vec(&self.request_map, &v)
            .iter()
            .zip(&self.reference_term)
            .map(|(a, b)| -(a + b))
            .collect();
        let u = exact4(thrusts)?;
        let slacks: Vec<Q> = self.rows.iter().map(|(a, b)| dot(a, &u) - b).collect();
        let infeasibility = slacks
            .iter()
            .filter(|s| s.is_negative())
            .map(|s| -s.clone())
            .max()
            .unwrap_or_else(Q::zero);
        // The rows the answer holds with equality (to 1e-9): the solver's active set.
        let u64v = *thrusts;
        let tight: Vec<usize> = self
            .rows_f64
            .iter()
            .enumerate()
            .filter(|(_, (a, b))| (a.dot(&u64v) - b).abs() <= 1e-9 * (1.0 + b.abs()))
            .map(|(k, _)| k)
            .collect();
        // Refinement: the exact KKT point of that active set, corrected by at most eight
        // exact active-set steps (drop the most negative multiplier, add the most violated
        // row). A point with multipliers ⪰ 0 that keeps every row *is* the optimum u*.
        let mut working = tight.clone();
        let (mut kkt_u, mut mu) = self.kkt_point(&q, &working);
        for _ in 0..8 {
            let Some(star) = &kkt_u else {
                working.pop();
                (kkt_u, mu) = self.kkt_point(&q, &working);
                continue;
            };
            let most_negative = working
                .iter()
                .copied()
                .filter(|&k| mu[k].is_negative())
                .min_by(|&a, &b| mu[a].cmp(&mu[b]));
            if let Some(k) = most_negative {
                working.retain(|&j| j != k);
            } else {
                let violated = (0..self.rows.len())
                    .map(|k| (k, dot(&self.rows[k].0, star) - &self.rows[k].1))
                    .filter(|(_, s)| s.is_negative())
                    .min_by(|a, b| a.1.cmp(&b.1));
                match violated {
                    Some((k, _)) if !working.contains(&k) => working.push(k),
                    Some(_) => break,
                    None => return at_exact_optimum(&u, star, infeasibility),
                }
            }
            (kkt_u, mu) = self.kkt_point(&q, &working);
        }
        // Degenerate vertices (more tight rows than variables, e.g. u = 0 where the box and
        // the folding rows meet): every subset of at most four tight rows, largest first.
        if tight.len() > 4 {
            for size in (0..=4).rev() {
                for subset in subsets(&tight, size) {
                    let (star, m) = self.kkt_point(&q, &subset);
                    let Some(star) = star else { continue };
                    if m.iter().all(|x| !x.is_negative())
                        && self.rows.iter().all(|(a, b)| dot(a, &star) >= *b)
                    {
                        return at_exact_optimum(&u, &star, infeasibility);
                    }
                }
            }
        }
        // No exact optimum: the dual bound, from an exactly feasible point.
        let mut t = Q::zero();
        let us = &self.strictly_feasible;
        for ((a, b), s) in self.rows.iter().zip(&slacks) {
            if s.is_negative() {
                let s_ref = dot(a, us) - b;
                // (1 − t) s + t s_ref ≥ 0  ⇔  t ≥ −s / (s_ref − s).
                let need = -s / (&s_ref - s);
                if need > t {
                    t = need;
                }
            }
        }
        let u_f: Vector = u.iter().zip(us).map(|(x, y)| x + &t * (y - x)).collect();
        for m in mu.iter_mut() {
            if m.is_negative() {
                *m = Q::zero();
            }
        }
        // d(μ) = −½ rᵀ H⁻¹ r + bᵀ μ, r = q − Aᵀ μ.
        let mut r = q.clone();
        for ((a, _), m) in self.rows.iter().zip(&mu) {
            for (ri, ai) in r.iter_mut().zip(a) {
                *ri -= ai * m;
            }
        }
        let z = solve(&self.hessian, &r).ok_or(CertifyError::Internal("H singular"))?;
        let bmu = self
            .rows
            .iter()
            .zip(&mu)
            .fold(Q::zero(), |s, ((_, b), m)| s + b * m);
        let dual = -dot(&r, &z) / int(2) + bmu;
        let gap = self.objective(&q, &u_f) - dual;
        if gap.is_negative() {
            return Err(CertifyError::Internal("negative duality gap (a bug)"));
        }
        let step: Vector = u.iter().zip(&u_f).map(|(a, b)| a - b).collect();
        let d1 = sqrt_enclosure(&dot(&step, &step), 60).ok_or(CertifyError::Internal("√"))?;
        let d2 = sqrt_enclosure(&(int(2) * &gap / &self.curvature), 60)
            .ok_or(CertifyError::Internal("√"))?;
        Ok(AllocationCertificate {
            infeasibility,
            duality_gap: gap,
            distance_bound: round_up_f64(&(d1.hi + d2.hi)),
            optimum_exact: false,
        })
    }

    /// The exact minimiser of `p` on `a_k u = b_k` (`k ∈ tight`) and its multipliers (one per
    /// row, zero off `tight`): `[H −A_Tᵀ; A_T 0] [u; μ_T] = [−q; b_T]`. `None` for `u` when the
    /// system is singular (dependent rows), with zero multipliers.
    fn kkt_point(&self, q: &[Q], tight: &[usize]) -> (Option<Vector>, Vector) {
        let n = 4 + tight.len();
        let mut a = vec![vec![Q::zero(); n]; n];
        let mut rhs = vec![Q::zero(); n];
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] = self.hessian[i][j].clone();
            }
            rhs[i] = -q[i].clone();
        }
        for (t, &k) in tight.iter().enumerate() {
            let (row, b) = &self.rows[k];
            for j in 0..4 {
                a[4 + t][j] = row[j].clone();
                a[j][4 + t] = -row[j].clone();
            }
            rhs[4 + t] = b.clone();
        }
        let mut mu = vec![Q::zero(); self.rows.len()];
        match solve(&a, &rhs) {
            Some(x) => {
                for (t, &k) in tight.iter().enumerate() {
                    mu[k] = x[4 + t].clone();
                }
                (Some(x[..4].to_vec()), mu)
            }
            None => (None, mu),
        }
    }
}

/// The certificate of `u` when the exact optimum `star` is known: the exact distance.
fn at_exact_optimum(
    u: &[Q],
    star: &[Q],
    infeasibility: Q,
) -> Result<AllocationCertificate, CertifyError> {
    let step: Vector = u.iter().zip(star).map(|(a, b)| a - b).collect();
    let d = sqrt_enclosure(&dot(&step, &step), 60).ok_or(CertifyError::Internal("√"))?;
    Ok(AllocationCertificate {
        infeasibility,
        duality_gap: Q::zero(),
        distance_bound: round_up_f64(&d.hi),
        optimum_exact: true,
    })
}

/// Every `size`-subset of `items`.
fn subsets(items: &[usize], size: usize) -> Vec<Vec<usize>> {
    if size == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for (i, &first) in items.iter().enumerate() {
        for mut rest in subsets(&items[i + 1..], size - 1) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

/// The smallest `f64` not below `x`.
fn round_up_f64(x: &Q) -> f64 {
    let mut f = to_f64(x);
    while from_f64_exact(f).is_some_and(|y| y < *x) {
        f = f.next_up();
    }
    f
}

/// A point strictly inside every row, by the exact LP `max s` s.t. `a_k u − s ≥ b_k`,
/// `s ≤ 1`.
fn interior_point(rows: &[(Vector, Q)]) -> Result<Vector, CertifyError> {
    let mut inequalities: Vec<(Vector, Q)> = rows
        .iter()
        .map(|(a, b)| {
            let mut r: Vector = a.iter().map(|x| -x.clone()).collect();
            r.push(int(1));
            (r, -b.clone())
        })
        .collect();
    inequalities.push((
        vec![Q::zero(), Q::zero(), Q::zero(), Q::zero(), int(1)],
        int(1),
    ));
    let lp = Lp {
        objective: vec![Q::zero(), Q::zero(), Q::zero(), Q::zero(), int(1)],
        equalities: vec![],
        inequalities,
    };
    match solve_lp(&lp) {
        Some(LpCertificate::Optimal { value, x, .. }) if value.is_positive() => Ok(x[..4].to_vec()),
        _ => Err(CertifyError::Internal("the rows have no interior")),
    }
}
