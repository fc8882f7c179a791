//! Exact linear programmes and their certificates: the producer side.
//!
//! An LP here is `max cᵀx` subject to `A_eq x = b_eq`, `A_le x ≤ b_le`, `x ∈ Qⁿ` (tiny: at
//! most 5 variables and 12 inequality rows). The solver enumerates vertices exactly: every
//! choice of `n − rank` inequality rows made tight together with the equalities, solved by
//! exact elimination, kept if feasible; the best objective is the optimum, and among the
//! optimal vertices' bases one with non-negative multipliers gives the dual certificate (one
//! exists for a bounded, feasible LP whose constraint matrix has full column rank — the
//! basis at which the simplex method stops).
//!
//! **Optimality certificate** `(x, y_eq, y_le)`: `x` feasible, `y_le ⪰ 0`,
//! `A_eqᵀ y_eq + A_leᵀ y_le = c`, and `cᵀx = b_eqᵀ y_eq + b_leᵀ y_le` — weak duality then makes
//! `x` optimal. **Infeasibility certificate** (Farkas): `A_eqᵀ y_eq + A_leᵀ y_le = 0`,
//! `y_le ⪰ 0`, `b_eqᵀ y_eq + b_leᵀ y_le < 0`. The checker (`checker`) verifies either without
//! this module.

use num_traits::{One, Signed, Zero};
use serde_json::{json, Value};

use super::rational::{dot, mat_vec, null_space, solve, to_text, transpose, Vector, Q};

/// `max cᵀx` s.t. `A_eq x = b_eq`, `A_le x ≤ b_le`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lp {
    /// `c`.
    pub objective: Vector,
    /// Rows `(a, b)` of `a·x = b`.
    pub equalities: Vec<(Vector, Q)>,
    /// Rows `(a, b)` of `a·x ≤ b`.
    pub inequalities: Vec<(Vector, Q)>,
}

/// What an LP was proven to be.
#[derive(Clone, Debug, PartialEq)]
pub enum LpCertificate {
    /// Optimal with value `value` at `x`, with the dual multipliers.
    Optimal {
        /// The optimum `cᵀx`.
        value: Q,
        /// The primal solution.
        x: Vector,
        /// Multipliers of the equalities.
        y_eq: Vector,
        /// Multipliers of the inequalities (`⪰ 0`).
        y_le: Vector,
    },
    /// Infeasible, with a Farkas certificate.
    Infeasible {
        /// Multipliers of the equalities.
        y_eq: Vector,
        /// Multipliers of the inequalities (`⪰ 0`).
        y_le: Vector,
    },
}

impl LpCertificate {
    /// The optimum, if optimal.
    pub fn value(&self) -> Option<&Q> {
        match self {
            LpCertificate::Optimal { value, .. } => Some(value),
            LpCertificate::Infeasible { .. } => None,
        }
    }

    /// The certificate as JSON (exact strings).
    pub fn to_json(&self) -> Value {
        let v = |x: &Vector| Value::Array(x.iter().map(|q| Value::String(to_text(q))).collect());
        match self {
            LpCertificate::Optimal {
                value,
                x,
                y_eq,
                y_le,
            } => json!({
                "status": "optimal", "value": to_text(value), "x": v(x), "y_eq": v(y_eq), "y_le": v(y_le)
            }),
            LpCertificate::Infeasible { y_eq, y_le } => json!({
                "status": "infeasible", "y_eq": v(y_eq), "y_le": v(y_le)
            }),
        }
    }
}

/// All `k`-subsets of `0..n`, in lexicographic order.
fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    rec(0, n, k, &mut Vec::new(), &mut out);
    out
}

fn feasible(lp: &Lp, x: &[Q]) -> bool {
    lp.equalities.iter().all(|(a, b)| dot(a, x) == *b)
        && lp.inequalities.iter().all(|(a, b)| dot(a, x) <= *b)
}

/// Solves `lp` exactly: an optimality certificate, or a Farkas certificate when it is
/// infeasible (from the equalities alone when they are inconsistent, else from the phase-one
/// LP). `None` when it is unbounded or has no vertex (its constraint matrix is
/// rank-deficient); neither happens for a claim's LP, whose box bounds every variable.
pub fn solve_lp(lp: &Lp) -> Option<LpCertificate> {
    if lp.equalities.len() > lp.objective.len() {
        return farkas_from_equalities(lp);
    }
    match best_vertex(lp) {
        Vertex::Optimal(certificate) => Some(certificate),
        Vertex::NoneFeasible => farkas_from_equalities(lp).or_else(|| farkas_from_phase_one(lp)),
        Vertex::NoDual => None,
    }
}

/// What the vertex enumeration found.
enum Vertex {
    /// An optimal vertex with non-negative multipliers.
    Optimal(LpCertificate),
    /// No basis gives a feasible point.
    NoneFeasible,
    /// Feasible vertices, but no optimal basis with `y_le ⪰ 0` (unbounded or degenerate).
    NoDual,
}

/// The best feasible vertex and a dual certificate at one of its bases (`m_eq ≤ n`).
fn best_vertex(lp: &Lp) -> Vertex {
    let n = lp.objective.len();
    let m_eq = lp.equalities.len();
    let k = n - m_eq;
    let mut best: Option<(Q, Vector)> = None;
    let mut optimal_bases: Vec<(Vec<usize>, Vector)> = Vec::new();
    for s in subsets(lp.inequalities.len(), k) {
        let mut a: Vec<Vector> = lp.equalities.iter().map(|(r, _)| r.clone()).collect();
        let mut b: Vector = lp.equalities.iter().map(|(_, v)| v.clone()).collect();
        for &i in &s {
            a.push(lp.inequalities[i].0.clone());
            b.push(lp.inequalities[i].1.clone());
        }
        let Some(x) = solve(&a, &b) else { continue };
        if !feasible(lp, &x) {
            continue;
        }
        let value = dot(&lp.objective, &x);
        match &best {
            Some((v, _)) if value < *v => {}
            Some((v, _)) if value == *v => optimal_bases.push((s, x)),
            _ => {
                best = Some((value.clone(), x.clone()));
                optimal_bases = vec![(s, x)];
            }
        }
    }
    let Some((value, _)) = best else {
        return Vertex::NoneFeasible;
    };
    for (s, x) in optimal_bases {
        let mut a: Vec<Vector> = lp.equalities.iter().map(|(r, _)| r.clone()).collect();
        for &i in &s {
            a.push(lp.inequalities[i].0.clone());
        }
        let Some(y) = solve(&transpose(&a), &lp.objective) else {
            continue;
        };
        if y[m_eq..].iter().any(|v| v.is_negative()) {
            continue;
        }
        let mut y_le = vec![Q::zero(); lp.inequalities.len()];
        for (j, &i) in s.iter().enumerate() {
            y_le[i] = y[m_eq + j].clone();
        }
        return Vertex::Optimal(LpCertificate::Optimal {
            value,
            x,
            y_eq: y[..m_eq].to_vec(),
            y_le,
        });
    }
    Vertex::NoDual
}

/// A Farkas certificate from the phase-one LP `max −s` s.t. `A_eq x = b_eq`,
/// `A_le x − s 1 ≤ b_le` (feasible when the equalities are consistent; bounded when the
/// inequalities bound `x` on them, as a claim's box does). Its dual at the optimum has
/// `A_eqᵀ y_eq + A_leᵀ y_le = 0` (the `x` columns), `1ᵀ y_le = 1` (the `s` column),
/// `y_le ⪰ 0` and `bᵀy = −s*`: a Farkas certificate of `lp` exactly when `s* > 0`, i.e. when
/// `lp` is infeasible.
fn farkas_from_phase_one(lp: &Lp) -> Option<LpCertificate> {
    let extend = |rows: &[(Vector, Q)], s: Q| -> Vec<(Vector, Q)> {
        rows.iter()
            .map(|(a, b)| {
                let mut a = a.clone();
                a.push(s.clone());
                (a, b.clone())
            })
            .collect()
    };
    let mut objective = vec![Q::zero(); lp.objective.len()];
    objective.push(-Q::one());
    let phase_one = Lp {
        objective,
        equalities: extend(&lp.equalities, Q::zero()),
        inequalities: extend(&lp.inequalities, -Q::one()),
    };
    match best_vertex(&phase_one) {
        Vertex::Optimal(LpCertificate::Optimal {
            value, y_eq, y_le, ..
        }) if value.is_negative() => Some(LpCertificate::Infeasible { y_eq, y_le }),
        _ => None,
    }
}

/// A Farkas certificate using the equalities alone: `y` with `A_eqᵀ y = 0` and `b_eqᵀ y < 0`.
fn farkas_from_equalities(lp: &Lp) -> Option<LpCertificate> {
    let n = lp.objective.len();
    let a: Vec<Vector> = lp.equalities.iter().map(|(r, _)| r.clone()).collect();
    let at = transpose(&a);
    let b: Vector = lp.equalities.iter().map(|(_, v)| v.clone()).collect();
    let at = if at.is_empty() { vec![vec![]; n] } else { at };
    for y in null_space(&at, a.len()) {
        debug_assert!(mat_vec(&at, &y).iter().all(|v| v.is_zero()));
        let by = dot(&b, &y);
        if by.is_zero() {
            continue;
        }
        let y = if by.is_positive() {
            y.into_iter().map(|v| -v).collect()
        } else {
            y
        };
        return Some(LpCertificate::Infeasible {
            y_eq: y,
            y_le: vec![Q::zero(); lp.inequalities.len()],
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::super::rational::int;
    use super::*;

    #[test]
    fn a_box_lp_is_solved_with_its_dual() {
        // max x + y s.t. x + y = 1... no: max x + 2y, x + y ≤ 4, x ≤ 3, y ≤ 2, −x ≤ 0, −y ≤ 0.
        let lp = Lp {
            objective: vec![int(1), int(2)],
            equalities: vec![],
            inequalities: vec![
                (vec![int(1), int(1)], int(4)),
                (vec![int(1), int(0)], int(3)),
                (vec![int(0), int(1)], int(2)),
                (vec![int(-1), int(0)], int(0)),
                (vec![int(0), int(-1)], int(0)),
            ],
        };
        let LpCertificate::Optimal { value, x, y_le, .. } = solve_lp(&lp).unwrap() else {
            panic!("optimal expected")
        };
        assert_eq!(value, int(6));
        assert_eq!(x, vec![int(2), int(2)]);
        assert_eq!(y_le, vec![int(1), int(0), int(1), int(0), int(0)]);
    }

    #[test]
    fn inconsistent_equalities_get_a_farkas_certificate() {
        // 0·x = 1 (the four-arms "hover" row): infeasible.
        let lp = Lp {
            objective: vec![int(1)],
            equalities: vec![(vec![int(0)], int(1))],
            inequalities: vec![(vec![int(1)], int(1)), (vec![int(-1)], int(1))],
        };
        let LpCertificate::Infeasible { y_eq, .. } = solve_lp(&lp).unwrap() else {
            panic!("infeasible expected")
        };
        assert!(y_eq[0].is_negative());
    }

    #[test]
    fn an_lp_infeasible_only_through_its_inequalities_gets_a_farkas_certificate() {
        // x + y = 3 with x ≤ 1, y ≤ 1 (the two-arms hover of θ < 0: the yaw row cannot be
        // balanced inside the box): no vertex is feasible and the equalities are consistent.
        let lp = Lp {
            objective: vec![int(1), int(0)],
            equalities: vec![(vec![int(1), int(1)], int(3))],
            inequalities: vec![
                (vec![int(1), int(0)], int(1)),
                (vec![int(0), int(1)], int(1)),
                (vec![int(-1), int(0)], int(0)),
                (vec![int(0), int(-1)], int(0)),
            ],
        };
        let LpCertificate::Infeasible { y_eq, y_le } = solve_lp(&lp).unwrap() else {
            panic!("infeasible expected")
        };
        assert!(y_le.iter().all(|y| !y.is_negative()));
        assert!(y_le.iter().any(|y| y.is_positive()), "{y_le:?}");
        // Aᵀy = 0 and bᵀy < 0.
        for j in 0..2 {
            let s = lp.equalities[0].0[j].clone() * &y_eq[0]
                + lp.inequalities
                    .iter()
                    .zip(&y_le)
                    .fold(Q::zero(), |s, ((a, _), y)| s + &a[j] * y);
            assert!(s.is_zero(), "column {j}");
        }
        let by = &lp.equalities[0].1 * &y_eq[0]
            + lp.inequalities
                .iter()
                .zip(&y_le)
                .fold(Q::zero(), |s, ((_, b), y)| s + b * y);
        assert!(by.is_negative());
    }
}
