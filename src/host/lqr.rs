//! LQR attitude synthesis per configuration (`sec:attCtrl`, `eq:inputCost`,
//! `tab:vehicleControl`), on a continuous algebraic Riccati solver built on faer (host).
//!
//! Linearised attitude dynamics, state `x = (φ_e, θ_e, ψ_e, ω_x, ω_y, ω_z)` (the rotation
//! vector from the desired to the current attitude and the body rates, frame `B`):
//!
//! ```text
//! ẋ = A x + B τ,   A = [[0, I], [0, 0]],   B = [0; J_Σ⁻¹]
//! Q = diag(q_φθ, q_φθ, q_ψ, q_ω,φθ, q_ω,φθ, q_ω,ψ),   R_τ = (M_τ⁺)ᵀ R_u M_τ⁺
//! ```
//!
//! with `R_u = diag(r^±)` by each propeller's direction in the configuration. The gain is
//! `K = R_τ⁻¹ Bᵀ P` (3×6) in the convention `τ = −K x`, with `P` the stabilising solution of
//! `Aᵀ P + P A − P B R_τ⁻¹ Bᵀ P + Q = 0`.
//!
//! **Four arms folded.** The paper leaves yaw uncontrolled there ("only `z_B`'s direction
//! matters"). With a zero yaw cost the yaw double integrator would be undetectable and no
//! stabilising solution would exist; the synthesis instead scales the yaw costs by
//! [`FOUR_ARMS_YAW_COST_FACTOR`] (10⁻⁶): yaw is held only very loosely (closed-loop yaw poles
//! about 30 times slower than roll and pitch), so the allocator spends its authority on
//! `z_B`'s direction, as the paper intends.
//!
//! **Solver.** The stable invariant subspace of the Hamiltonian
//! `H = [[A, −G], [−Q, −Aᵀ]]`, `G = B R⁻¹ Bᵀ`, through the matrix sign function (Newton
//! iteration with determinant scaling, Byers 1987): with `W = sign(H)`,
//! `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]`, solved by least squares; then Newton–Kleinman steps
//! (a Lyapunov solve each) until the relative residual is below 10⁻¹². A Hamiltonian with
//! eigenvalues on the imaginary axis (no stabilising solution, e.g. an undetectable mode) is
//! reported as an error, as is a closed loop that is not strictly stable.

use faer::linalg::solvers::DenseSolveCore;
use faer::prelude::*;
use faer::Mat;

use crate::configuration::Configuration;
use crate::model::{ConfigurationModel, VehicleModel};
use crate::vehicle::AttitudeCosts;

/// Yaw costs are multiplied by this with four arms folded (see the module docs); shared
/// with the on-board synthesis.
pub use crate::riccati::FOUR_ARMS_YAW_COST_FACTOR;

/// Why no LQR gain could be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum LqrError {
    /// An input matrix has NaN or infinite entries.
    NonFinite(&'static str),
    /// A matrix has the wrong shape.
    Shape(&'static str),
    /// `Q` is not symmetric positive semidefinite or `R` not symmetric positive definite.
    NotDefinite(&'static str),
    /// The Riccati equation has no stabilising solution (the Hamiltonian has eigenvalues on
    /// or near the imaginary axis: an uncontrollable or undetectable mode).
    NoStabilizingSolution,
    /// The solution found does not satisfy the equation to the required accuracy.
    Residual(f64),
    /// The closed loop `A − B K` is not strictly stable (largest real part given).
    Unstable(f64),
}

impl std::fmt::Display for LqrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LqrError::NonFinite(m) => write!(f, "{m} has non-finite entries"),
            LqrError::Shape(m) => write!(f, "{m} has the wrong shape"),
            LqrError::NotDefinite(m) => write!(f, "{m} is not symmetric and (semi)definite as required"),
            LqrError::NoStabilizingSolution => write!(
                f,
                "the Riccati equation has no stabilising solution (an uncontrollable or undetectable mode)"
            ),
            LqrError::Residual(r) => write!(f, "Riccati residual {r:e} too large"),
            LqrError::Unstable(re) => write!(f, "closed loop not stable (max real part {re:e})"),
        }
    }
}

impl std::error::Error for LqrError {}

/// The stabilising solution of a continuous algebraic Riccati equation and its checks.
#[derive(Clone, Debug)]
pub struct CareSolution {
    /// `P` (n×n, symmetric positive semidefinite).
    pub p: Mat<f64>,
    /// `K = R⁻¹ Bᵀ P` (m×n).
    pub k: Mat<f64>,
    /// `‖Aᵀ P + P A − P G P + Q‖_F / (‖Q‖_F + 2‖Aᵀ P‖_F + ‖P G P‖_F)`.
    pub relative_residual: f64,
    /// Eigenvalues `(re, im)` of `A − B K`.
    pub closed_loop_eigenvalues: Vec<(f64, f64)>,
}

fn finite(m: &Mat<f64>, what: &'static str) -> Result<(), LqrError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(LqrError::NonFinite(what));
            }
        }
    }
    Ok(())
}

fn symmetric(m: &Mat<f64>, what: &'static str) -> Result<(), LqrError> {
    let scale = m.norm_max().max(f64::MIN_POSITIVE);
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                return Err(LqrError::NotDefinite(what));
            }
        }
    }
    Ok(())
}

fn residual(a: &Mat<f64>, g: &Mat<f64>, q: &Mat<f64>, p: &Mat<f64>) -> f64 {
    let atp = a.transpose() * p;
    let pgp = p * g * p;
    let r = &atp + atp.transpose() - &pgp + q;
    r.norm_l2() / (q.norm_l2() + 2.0 * atp.norm_l2() + pgp.norm_l2()).max(f64::MIN_POSITIVE)
}

/// Solves `Acᵀ X + X Ac = −C` (Lyapunov) through the Kronecker form (n² unknowns).
fn lyapunov(ac: &Mat<f64>, c: &Mat<f64>) -> Option<Mat<f64>> {
    let n = ac.nrows();
    let mut big = Mat::<f64>::zeros(n * n, n * n);
    // vec(Acᵀ X + X Ac) = (I ⊗ Acᵀ + Acᵀ ⊗ I) vec(X), column-major vec.
    for i in 0..n {
        for j in 0..n {
            let row = i + j * n;
            for k in 0..n {
                big[(row, k + j * n)] += ac[(k, i)];
                big[(row, i + k * n)] += ac[(k, j)];
            }
        }
    }
    let mut rhs = Mat::<f64>::zeros(n * n, 1);
    for j in 0..n {
        for i in 0..n {
            rhs[(i + j * n, 0)] = -c[(i, j)];
        }
    }
    let x = big.partial_piv_lu().solve(&rhs);
    let out = Mat::from_fn(n, n, |i, j| 0.5 * (x[(i + j * n, 0)] + x[(j + i * n, 0)]));
    (0..n)
        .all(|j| (0..n).all(|i| out[(i, j)].is_finite()))
        .then_some(out)
}

/// The stabilising solution of `Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q = 0`.
pub fn care(
    a: &Mat<f64>,
    b: &Mat<f64>,
    q: &Mat<f64>,
    r: &Mat<f64>,
) -> Result<CareSolution, LqrError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n
        || b.nrows() != n
        || q.nrows() != n
        || q.ncols() != n
        || r.nrows() != m
        || r.ncols() != m
    {
        return Err(LqrError::Shape("A, B, Q or R"));
    }
    finite(a, "A")?;
    finite(b, "B")?;
    finite(q, "Q")?;
    finite(r, "R")?;
    symmetric(q, "Q")?;
    symmetric(r, "R")?;
    let q_eigs = q
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .map_err(|_| LqrError::NotDefinite("Q"))?;
    if q_eigs.iter().any(|e| *e < -1e-12 * q.norm_max()) {
        return Err(LqrError::NotDefinite("Q"));
    }
    let r_llt = r
        .llt(faer::Side::Lower)
        .map_err(|_| LqrError::NotDefinite("R"))?;
    let rinv_bt = r_llt.solve(b.transpose());
    let g = b * &rinv_bt;
    // Hamiltonian.
    let mut h = Mat::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            h[(i, j)] = a[(i, j)];
            h[(i, j + n)] = -g[(i, j)];
            h[(i + n, j)] = -q[(i, j)];
            h[(i + n, j + n)] = -a[(j, i)];
        }
    }
    // Sign iteration with determinant scaling.
    let mut z = h.clone();
    let mut converged = false;
    for _ in 0..100 {
        let lu = z.partial_piv_lu();
        let zinv = lu.inverse();
        if (0..2 * n).any(|j| (0..2 * n).any(|i| !zinv[(i, j)].is_finite())) {
            return Err(LqrError::NoStabilizingSolution);
        }
        let det = z.determinant().abs();
        let scale = if det > 0.0 && det.is_finite() {
            det.powf(-1.0 / (2 * n) as f64)
        } else {
            1.0
        };
        let next = (&z * scale + &zinv * (1.0 / scale)) * 0.5;
        let change = (&next - &z).norm_l2();
        let size = next.norm_l2();
        z = next;
        if !size.is_finite() || size > 1e12 {
            return Err(LqrError::NoStabilizingSolution);
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LqrError::NoStabilizingSolution);
    }
    // [W12; W22 + I] P = −[W11 + I; W21].
    let mut lhs = Mat::<f64>::zeros(2 * n, n);
    let mut rhs = Mat::<f64>::zeros(2 * n, n);
    for i in 0..n {
        for j in 0..n {
            lhs[(i, j)] = z[(i, j + n)];
            lhs[(i + n, j)] = z[(i + n, j + n)] + if i == j { 1.0 } else { 0.0 };
            rhs[(i, j)] = -(z[(i, j)] + if i == j { 1.0 } else { 0.0 });
            rhs[(i + n, j)] = -z[(i + n, j)];
        }
    }
    let p = lhs.qr().solve_lstsq(&rhs);
    let mut p = Mat::from_fn(n, n, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]));
    finite(&p, "P").map_err(|_| LqrError::NoStabilizingSolution)?;
    // Newton–Kleinman refinement.
    for _ in 0..8 {
        if residual(a, &g, q, &p) <= 1e-12 {
            break;
        }
        let k = r_llt.solve(b.transpose() * &p);
        let ac = a - b * &k;
        let c = q + k.transpose() * r * &k;
        match lyapunov(&ac, &c) {
            Some(next) => p = next,
            None => break,
        }
    }
    let relative_residual = residual(a, &g, q, &p);
    if !(relative_residual <= 1e-9) {
        return Err(LqrError::Residual(relative_residual));
    }
    let k = r_llt.solve(b.transpose() * &p);
    let ac = a - b * &k;
    let eigs = ac
        .eigenvalues()
        .map_err(|_| LqrError::NoStabilizingSolution)?;
    let closed_loop_eigenvalues: Vec<(f64, f64)> = eigs.iter().map(|e| (e.re, e.im)).collect();
    let max_re = closed_loop_eigenvalues
        .iter()
        .fold(f64::NEG_INFINITY, |m, e| m.max(e.0));
    if !(max_re < 0.0) {
        return Err(LqrError::Unstable(max_re));
    }
    Ok(CareSolution {
        p,
        k,
        relative_residual,
        closed_loop_eigenvalues,
    })
}

/// Attitude gains of one configuration, `τ = −K x`.
#[derive(Clone, Debug)]
pub struct AttitudeLqr {
    /// The configuration.
    pub configuration: Configuration,
    /// `K` (3×6), rows `τ_x, τ_y, τ_z` (N m), columns `φ_e, θ_e, ψ_e` (rad) and `ω` (rad/s).
    pub k: [[f64; 6]; 3],
    /// `Q` diagonal used.
    pub q_diagonal: [f64; 6],
    /// `R_τ` used.
    pub r_tau: [[f64; 3]; 3],
    /// The Riccati solution and its checks.
    pub solution: CareSolution,
}

/// `R_τ = (M_τ⁺)ᵀ R_u M_τ⁺` (`eq:inputCost`), as the on-board synthesis forms it
/// ([`crate::riccati::torque_cost`]).
pub fn torque_cost(model: &ConfigurationModel<f64>, costs: &AttitudeCosts<f64>) -> [[f64; 3]; 3] {
    let r = crate::riccati::torque_cost(model, costs);
    std::array::from_fn(|a| std::array::from_fn(|b| r[(a, b)]))
}

/// LQR attitude synthesis of one configuration.
pub fn attitude_lqr(
    model: &ConfigurationModel<f64>,
    costs: &AttitudeCosts<f64>,
) -> Result<AttitudeLqr, LqrError> {
    let q_diagonal = crate::riccati::state_cost(model.configuration, costs);
    let j_inv = model
        .vehicle_inertia
        .try_inverse()
        .ok_or(LqrError::NotDefinite("J_Σ"))?;
    let a = Mat::from_fn(6, 6, |i, j| if i < 3 && j == i + 3 { 1.0 } else { 0.0 });
    let b = Mat::from_fn(6, 3, |i, j| if i >= 3 { j_inv[(i - 3, j)] } else { 0.0 });
    let q = Mat::from_fn(6, 6, |i, j| if i == j { q_diagonal[i] } else { 0.0 });
    let r_tau = torque_cost(model, costs);
    let r = Mat::from_fn(3, 3, |i, j| r_tau[i][j]);
    let solution = care(&a, &b, &q, &r)?;
    let k = std::array::from_fn(|i| std::array::from_fn(|j| solution.k[(i, j)]));
    Ok(AttitudeLqr {
        configuration: model.configuration,
        k,
        q_diagonal,
        r_tau,
        solution,
    })
}

/// Gains of every configuration of a vehicle.
pub fn all_attitude_gains(
    model: &VehicleModel<f64>,
) -> Result<Vec<AttitudeLqr>, (Configuration, LqrError)> {
    model
        .configurations()
        .map(|c| attitude_lqr(c, &model.params.attitude_costs).map_err(|e| (c.configuration, e)))
        .collect()
}

/// The Rust module that carries gains into the `no_std` core (`hinged-quad gains --rust`).
pub fn gains_module(vehicle_name: &str, gains: &[AttitudeLqr]) -> String {
    let mut s = String::new();
    s.push_str("//! Attitude LQR gains of the embedded experimental vehicle, generated by\n");
    s.push_str(
        "//! `hinged-quad gains --rust` (do not edit: `tests/lqr.rs` regenerates this text and\n",
    );
    s.push_str("//! compares). Vehicle: ");
    s.push_str(vehicle_name);
    s.push_str(".\n\n");
    s.push_str("/// `K` (3×6) per configuration, in `Configuration::ALL` order; `τ = −K x` with\n");
    s.push_str("/// `x = (φ_e, θ_e, ψ_e, ω_x, ω_y, ω_z)`.\n");
    s.push_str("#[rustfmt::skip]\n");
    s.push_str("pub const EXPERIMENTAL_ATTITUDE_GAINS: [[[f64; 6]; 3]; 5] = [\n");
    for cfg in Configuration::ALL {
        let k = gains
            .iter()
            .find(|g| g.configuration == cfg)
            .map_or([[0.0; 6]; 3], |g| g.k);
        s.push_str(&format!("    // {}\n    [\n", cfg.name()));
        for row in k {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
            s.push_str(&format!("        [{}],\n", cells.join(", ")));
        }
        s.push_str("    ],\n");
    }
    s.push_str("];\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_double_integrator_matches_its_closed_form() {
        // ẍ = u / j, cost q x² + r u² (no rate cost): the closed form is
        // K = [k_p, k_d] with k_p = √(q/r), k_d = √(2 j k_p).
        let (q, r, j) = (4.0, 0.25, 0.5);
        let a = Mat::from_fn(2, 2, |i, k| if i == 0 && k == 1 { 1.0 } else { 0.0 });
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 / j } else { 0.0 });
        let qm = Mat::from_fn(2, 2, |i, k| if i == 0 && k == 0 { q } else { 0.0 });
        let rm = Mat::from_fn(1, 1, |_, _| r);
        let s = care(&a, &b, &qm, &rm).unwrap();
        let kp = (q / r).sqrt();
        let kd = (2.0 * j * kp).sqrt();
        assert!((s.k[(0, 0)] - kp).abs() < 1e-10, "{:?}", s.k);
        assert!((s.k[(0, 1)] - kd).abs() < 1e-10, "{:?}", s.k);
        assert!(s.relative_residual < 1e-12);
    }

    #[test]
    fn an_undetectable_mode_has_no_stabilizing_solution() {
        let a = Mat::from_fn(2, 2, |i, k| if i == 0 && k == 1 { 1.0 } else { 0.0 });
        let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
        let q = Mat::<f64>::zeros(2, 2);
        let r = Mat::from_fn(1, 1, |_, _| 1.0);
        assert_eq!(
            care(&a, &b, &q, &r).unwrap_err(),
            LqrError::NoStabilizingSolution
        );
    }

    #[test]
    fn indefinite_r_is_rejected() {
        let a = Mat::<f64>::zeros(1, 1);
        let b = Mat::from_fn(1, 1, |_, _| 1.0);
        let q = Mat::from_fn(1, 1, |_, _| 1.0);
        let r = Mat::from_fn(1, 1, |_, _| -1.0);
        assert_eq!(
            care(&a, &b, &q, &r).unwrap_err(),
            LqrError::NotDefinite("R")
        );
    }
}
