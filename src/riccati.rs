//! The continuous algebraic Riccati equation of the attitude LQR (`sec:attCtrl`,
//! `eq:inputCost`), solved on board: `no_std`, no heap, no panic, fixed iteration limits,
//! `f32` or `f64`.
//!
//! For a configuration with vehicle inertia `J_Σ` (frame `B`), the linearised attitude
//! dynamics with state `x = (φ_e, θ_e, ψ_e, ω_x, ω_y, ω_z)` and input the torque `τ` (N m,
//! frame `B`) are
//!
//! ```text
//! ẋ = A x + B τ,   A = [[0, I], [0, 0]],   B = [0; J_Σ⁻¹]
//! Q = diag(q_φθ, q_φθ, q_ψ, q_ω,φθ, q_ω,φθ, q_ω,ψ),   R_τ = (M_τ⁺)ᵀ R_u M_τ⁺   (eq:inputCost)
//! Aᵀ P + P A − P B R_τ⁻¹ Bᵀ P + Q = 0,   K = R_τ⁻¹ Bᵀ P,   τ = −K x
//! ```
//!
//! with `R_u = diag(r^±)` by each propeller's direction, and with four arms folded the yaw
//! costs scaled by [`FOUR_ARMS_YAW_COST_FACTOR`] (as the host synthesis does, see its module).
//!
//! **Method.** The per-axis problem does not decouple (with two arms folded `J_Σ` and `R_τ`
//! couple roll and pitch), and with zero rate costs no closed form exists for non-commuting
//! `J_Σ R_τ J_Σ` and `Q`. The solver is the matrix sign function of the 12×12 Hamiltonian
//! `H = [[A, −G], [−Q, −Aᵀ]]`, `G = B R_τ⁻¹ Bᵀ` (Newton iteration `Z ← (c Z + Z⁻¹/c)/2`
//! with determinant scaling `c = |det Z|^(−1/12)`, Byers 1987): an independent
//! implementation of the host's algorithm (faer), on fixed-size arrays. Each iteration is one
//! Gauss–Jordan inversion with partial pivoting (≈ 12³ multiply-adds); at most
//! [`RiccatiSettings::max_iterations`] of them. With `W = sign(H)`, `P` solves the
//! overdetermined `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]` (normal equations, 6×6 Cholesky).
//!
//! **Checks.** Inputs must be finite, `Q` diagonal with `q_φθ, q_ψ > 0` and rate costs ≥ 0,
//! `R_τ` symmetric positive definite, `J_Σ` invertible. The answer must have a relative
//! residual `‖Aᵀ P + P A − P G P + Q‖_F / (‖Q‖_F + 2 ‖Aᵀ P‖_F + ‖P G P‖_F)` below
//! [`RiccatiSettings::residual_tolerance`] and `P ≻ 0` (a Cholesky factor exists). Then the
//! closed loop `A − B K` is strictly stable: `(A − BK)ᵀ P + P (A − BK) = −(Q + Kᵀ R_τ K)`, and
//! `Q + Kᵀ R_τ K ≻ 0` because the angle costs are positive and `K`'s rate block `R_τ⁻¹ J_Σ⁻¹ P₂₂`
//! is invertible (Lyapunov). Every failure is a [`RiccatiError`]; nothing panics.

use nalgebra::{Matrix3, Matrix6, SMatrix};

use crate::attitude_gains::AttitudeGains;
use crate::configuration::{Configuration, PropellerDirection};
use crate::model::ConfigurationModel;
use crate::scalar::{c, Real};
use crate::vehicle::AttitudeCosts;

/// Yaw costs are multiplied by this with four arms folded: the paper leaves yaw free there,
/// and a zero cost would make the yaw double integrator undetectable (no stabilising
/// solution). Yaw is held only very loosely.
pub const FOUR_ARMS_YAW_COST_FACTOR: f64 = 1e-6;

/// States (attitude error and body rates).
const N: usize = 6;
/// The Hamiltonian's size.
const H2: usize = 2 * N;

/// Limits and tolerances of the on-board Riccati solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiccatiSettings<T> {
    /// Most sign-function iterations (each one 12×12 inversion); the experimental vehicle
    /// needs 8–11 (see the tests).
    pub max_iterations: u8,
    /// The iteration has converged once `‖Z_{k+1} − Z_k‖₁ ≤ tol ‖Z_{k+1}‖₁` with
    /// `tol = √ε` and one more (quadratically convergent) step is taken.
    pub convergence: T,
    /// Largest accepted relative residual of the Riccati equation (see the module docs).
    pub residual_tolerance: T,
}

impl<T: Real> Default for RiccatiSettings<T> {
    fn default() -> Self {
        // f32: ε = 1.2e-7 → √ε = 3.5e-4; residual 2e-4 (measured ≈ 1e-6 on every
        // configuration). f64: √ε = 1.5e-8, residual 1e-9 (as the host's check).
        let eps = T::default_epsilon();
        let f32_like = eps > c(1e-10);
        RiccatiSettings {
            max_iterations: 40,
            convergence: T::SQRT_EPSILON,
            residual_tolerance: if f32_like { c(2e-4) } else { c(1e-9) },
        }
    }
}

/// Why no gain was computed (nothing is written on an error).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RiccatiError {
    /// An input has NaN or infinite entries (which one).
    NonFinite(&'static str),
    /// An input is not as required: `Q` diagonal with positive angle costs and
    /// non-negative rate costs, `R_τ` symmetric positive definite, `J_Σ` invertible (which).
    NotDefinite(&'static str),
    /// The Hamiltonian is singular or its sign iteration blew up: eigenvalues on or near the
    /// imaginary axis, no stabilising solution.
    NoStabilizingSolution,
    /// The sign iteration did not converge within [`RiccatiSettings::max_iterations`].
    IterationLimit,
    /// The solution misses the equation by more than the tolerance, or `P` is not positive
    /// definite (the closed loop could not be certified stable).
    Inaccurate,
}

impl core::fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RiccatiError::NonFinite(m) => write!(f, "{m} has non-finite entries"),
            RiccatiError::NotDefinite(m) => write!(f, "{m} is not (semi)definite as required"),
            RiccatiError::NoStabilizingSolution => {
                write!(f, "the Riccati equation has no stabilising solution")
            }
            RiccatiError::IterationLimit => {
                write!(f, "the sign iteration did not converge within its limit")
            }
            RiccatiError::Inaccurate => write!(
                f,
                "the Riccati solution is inaccurate or not positive definite"
            ),
        }
    }
}

impl core::error::Error for RiccatiError {}

/// The stabilising solution of the attitude Riccati equation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeRiccatiSolution<T> {
    /// `P` (6×6, symmetric positive definite).
    pub p: Matrix6<T>,
    /// `K = R_τ⁻¹ Bᵀ P` (3×6), `τ = −K x`.
    pub k: SMatrix<T, 3, 6>,
    /// Sign-function iterations used.
    pub iterations: u8,
    /// The relative residual (module docs).
    pub relative_residual: T,
}

type Square<T> = [[T; H2]; H2];

/// `z ← z⁻¹` by Gauss–Jordan elimination with partial pivoting; returns `ln |det z|`, or
/// `None` if a pivot is zero, tiny against the matrix's size, or not finite (`z` is then
/// garbage).
fn invert_in_place<T: Real>(z: &mut Square<T>) -> Option<T> {
    let mut scale = T::zero();
    for row in z.iter() {
        for x in row {
            scale = scale.larger(x.abs());
        }
    }
    if !(scale > T::zero()) || !scale.is_finite() {
        return None;
    }
    let tiny = scale * T::default_epsilon() * c(1e-3);
    let mut perm = [0usize; H2];
    let mut log_det = T::zero();
    for k in 0..H2 {
        let mut p = k;
        let mut best = z[k][k].abs();
        for i in k + 1..H2 {
            let v = z[i][k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > tiny) || !best.is_finite() {
            return None;
        }
        let p = p.min(H2 - 1);
        perm[k] = p;
        z.swap(k, p);
        let pivot = z[k][k];
        log_det += pivot.abs().ln();
        let inv = T::one() / pivot;
        z[k][k] = T::one();
        for j in 0..H2 {
            z[k][j] *= inv;
        }
        let pivot_row = z[k];
        for i in 0..H2 {
            if i != k {
                let f = z[i][k];
                z[i][k] = T::zero();
                for j in 0..H2 {
                    z[i][j] -= f * pivot_row[j];
                }
            }
        }
    }
    // Undo the row interchanges as column interchanges, last first.
    for k in (0..H2).rev() {
        let p = perm[k].min(H2 - 1);
        if p != k {
            for row in z.iter_mut() {
                row.swap(k, p);
            }
        }
    }
    Some(log_det)
}

/// `‖·‖₁`-like size: the sum of absolute entries.
fn abs_sum<T: Real>(z: &Square<T>) -> T {
    let mut s = T::zero();
    for row in z {
        for x in row {
            s += x.abs();
        }
    }
    s
}

/// The lower Cholesky factor of a symmetric matrix, or `None` unless it is positive
/// definite: each pivot must exceed `ε` times its own diagonal entry (a test that does not
/// depend on the scaling of the states: `P`'s loosely held yaw block with four arms folded
/// is 10⁻⁷ of its roll block).
fn cholesky<T: Real, const D: usize>(a: &SMatrix<T, D, D>) -> Option<SMatrix<T, D, D>> {
    let mut l = SMatrix::<T, D, D>::zeros();
    for j in 0..D {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > a[(j, j)] * T::default_epsilon()) || !d.is_finite() {
            return None;
        }
        let d = d.square_root();
        l[(j, j)] = d;
        for i in j + 1..D {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Solves `L Lᵀ X = B` for `X` given the lower factor `L`.
fn cholesky_solve<T: Real, const D: usize, const C: usize>(
    l: &SMatrix<T, D, D>,
    b: &SMatrix<T, D, C>,
) -> SMatrix<T, D, C> {
    let mut x = *b;
    for col in 0..C {
        for i in 0..D {
            let mut s = x[(i, col)];
            for k in 0..i {
                s -= l[(i, k)] * x[(k, col)];
            }
            x[(i, col)] = s / l[(i, i)];
        }
        for i in (0..D).rev() {
            let mut s = x[(i, col)];
            for k in i + 1..D {
                s -= l[(k, i)] * x[(k, col)];
            }
            x[(i, col)] = s / l[(i, i)];
        }
    }
    x
}

fn all_finite<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

/// The stabilising solution of the attitude Riccati equation for the inertia `J_Σ`
/// (kg m², frame `B`), the state-cost diagonal `q` (rad⁻², s² rad⁻²) and the torque cost
/// `R_τ` (N⁻² m⁻²). See the module docs for the method and the checks.
pub fn solve_attitude_riccati<T: Real>(
    inertia: &Matrix3<T>,
    q: &[T; 6],
    r_tau: &Matrix3<T>,
    settings: &RiccatiSettings<T>,
) -> Result<AttitudeRiccatiSolution<T>, RiccatiError> {
    if !all_finite(inertia) {
        return Err(RiccatiError::NonFinite("J_Σ"));
    }
    if !q.iter().all(|x| x.is_finite()) {
        return Err(RiccatiError::NonFinite("Q"));
    }
    if !all_finite(r_tau) {
        return Err(RiccatiError::NonFinite("R_τ"));
    }
    let angle_costs_positive = q[0] > T::zero() && q[1] > T::zero() && q[2] > T::zero();
    let rate_costs_non_negative = q[3] >= T::zero() && q[4] >= T::zero() && q[5] >= T::zero();
    if !(angle_costs_positive && rate_costs_non_negative) {
        return Err(RiccatiError::NotDefinite("Q"));
    }
    let r_scale = r_tau.iter().fold(T::zero(), |m, x| m.larger(x.abs()));
    if (r_tau - r_tau.transpose())
        .iter()
        .any(|x| !(x.abs() <= r_scale * c(1e-5)))
    {
        return Err(RiccatiError::NotDefinite("R_τ"));
    }
    let r_chol = cholesky(r_tau).ok_or(RiccatiError::NotDefinite("R_τ"))?;
    let j_inv = inertia
        .try_inverse()
        .filter(|m| all_finite(m))
        .ok_or(RiccatiError::NotDefinite("J_Σ"))?;
    // G = B R⁻¹ Bᵀ: only its rate block J⁻¹ R⁻¹ J⁻¹ is non-zero.
    let r_inv_j_inv = cholesky_solve(&r_chol, &j_inv.transpose());
    let g22 = j_inv * r_inv_j_inv;
    let g22 = (g22 + g22.transpose()) * c::<T>(0.5);
    if !all_finite(&g22) {
        return Err(RiccatiError::NonFinite("J_Σ⁻¹ R_τ⁻¹ J_Σ⁻¹"));
    }
    // H = [[A, −G], [−Q, −Aᵀ]], A = [[0, I], [0, 0]].
    let mut h: Square<T> = [[T::zero(); H2]; H2];
    for i in 0..3 {
        h[i][i + 3] = T::one();
        h[N + i + 3][N + i] = -T::one();
        for j in 0..3 {
            h[i + 3][N + 3 + j] = -g22[(i, j)];
        }
    }
    for i in 0..N {
        h[N + i][i] = -q[i];
    }
    let mut z = h;
    let mut iterations = 0u8;
    let mut converged = false;
    let mut last_step = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let mut inv = z;
        let log_det = invert_in_place(&mut inv).ok_or(RiccatiError::NoStabilizingSolution)?;
        let scale = if last_step {
            T::one()
        } else {
            (-log_det / c(H2 as f64)).exp()
        };
        if !(scale > T::zero()) || !scale.is_finite() {
            return Err(RiccatiError::NoStabilizingSolution);
        }
        let half = c::<T>(0.5);
        let (a, b) = (scale * half, half / scale);
        let mut change = T::zero();
        for i in 0..H2 {
            for j in 0..H2 {
                let next = a * z[i][j] + b * inv[i][j];
                change += (next - z[i][j]).abs();
                z[i][j] = next;
            }
        }
        let size = abs_sum(&z);
        if !size.is_finite() || !change.is_finite() {
            return Err(RiccatiError::NoStabilizingSolution);
        }
        if last_step {
            converged = true;
            break;
        }
        if change <= settings.convergence * size {
            last_step = true;
        }
    }
    if !converged {
        return Err(RiccatiError::IterationLimit);
    }
    // Normal equations of [W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]: (LᵀL) P = −Lᵀ R.
    let mut ltl = Matrix6::<T>::zeros();
    let mut ltr = Matrix6::<T>::zeros();
    for i in 0..N {
        for j in 0..N {
            let mut s = T::zero();
            let mut t = T::zero();
            for k in 0..H2 {
                let (lki, lkj, rkj) = if k < N {
                    (
                        z[k][N + i],
                        z[k][N + j],
                        z[k][j] + if k == j { T::one() } else { T::zero() },
                    )
                } else {
                    let e = |m: usize| if k - N == m { T::one() } else { T::zero() };
                    (z[k][N + i] + e(i), z[k][N + j] + e(j), z[k][j])
                };
                s += lki * lkj;
                t += lki * rkj;
            }
            ltl[(i, j)] = s;
            ltr[(i, j)] = -t;
        }
    }
    let l = cholesky(&ltl).ok_or(RiccatiError::NoStabilizingSolution)?;
    let p = cholesky_solve(&l, &ltr);
    let p = (p + p.transpose()) * c::<T>(0.5);
    if !all_finite(&p) {
        return Err(RiccatiError::NoStabilizingSolution);
    }
    let relative_residual = residual(&p, q, &g22);
    if !(relative_residual <= settings.residual_tolerance) || cholesky(&p).is_none() {
        return Err(RiccatiError::Inaccurate);
    }
    // K = R⁻¹ Bᵀ P = R⁻¹ J⁻ᵀ [P₂₁, P₂₂] (the rows 3..6 of P).
    let p_lower = SMatrix::<T, 3, 6>::from_fn(|i, j| p[(i + 3, j)]);
    let k = r_inv_j_inv * p_lower;
    if !all_finite(&k) {
        return Err(RiccatiError::NonFinite("K"));
    }
    Ok(AttitudeRiccatiSolution {
        p,
        k,
        iterations,
        relative_residual,
    })
}

/// The relative residual of `Aᵀ P + P A − P G P + Q` (module docs), with `G`'s rate block.
fn residual<T: Real>(p: &Matrix6<T>, q: &[T; 6], g22: &Matrix3<T>) -> T {
    // Aᵀ P: rows 3..6 are P's rows 0..3, rows 0..3 zero.
    let mut atp = Matrix6::<T>::zeros();
    for i in 0..3 {
        for j in 0..N {
            atp[(i + 3, j)] = p[(i, j)];
        }
    }
    // P G P = P[:, 3..6] G₂₂ P[3..6, :].
    let p_right = SMatrix::<T, 6, 3>::from_fn(|i, j| p[(i, j + 3)]);
    let pgp = p_right * g22 * p_right.transpose();
    let mut r = atp + atp.transpose() - pgp;
    for i in 0..N {
        r[(i, i)] += q[i];
    }
    let qn = q.iter().fold(T::zero(), |s, x| s + *x * *x).square_root();
    let denom = qn + c::<T>(2.0) * atp.norm() + pgp.norm();
    r.norm() / denom.larger(T::min_value().unwrap_or(T::default_epsilon()).abs())
}

/// `R_τ = (M_τ⁺)ᵀ R_u M_τ⁺` (`eq:inputCost`), with `R_u = diag(r^±)` by each propeller's
/// direction in the configuration (N⁻² → N⁻² m⁻²).
pub fn torque_cost<T: Real>(model: &ConfigurationModel<T>, costs: &AttitudeCosts<T>) -> Matrix3<T> {
    let pinv = &model.torque_pseudoinverse;
    let mut r = Matrix3::<T>::zeros();
    for i in 0..4 {
        let r_u = match model.configuration.propeller_direction(i) {
            PropellerDirection::Forward => costs.thrust_forward,
            PropellerDirection::Reverse => costs.thrust_reverse,
        };
        for a in 0..3 {
            for b in 0..3 {
                r[(a, b)] += pinv[(i, a)] * r_u * pinv[(i, b)];
            }
        }
    }
    r
}

/// The state-cost diagonal of a configuration: `(q_φθ, q_φθ, q_ψ, q_ω,φθ, q_ω,φθ, q_ω,ψ)`,
/// the yaw costs scaled by [`FOUR_ARMS_YAW_COST_FACTOR`] with four arms folded.
pub fn state_cost<T: Real>(configuration: Configuration, costs: &AttitudeCosts<T>) -> [T; 6] {
    let yaw: T = if configuration == Configuration::FourArmsFolded {
        c(FOUR_ARMS_YAW_COST_FACTOR)
    } else {
        T::one()
    };
    [
        costs.roll_pitch,
        costs.roll_pitch,
        costs.yaw * yaw,
        costs.roll_pitch_rate,
        costs.roll_pitch_rate,
        costs.yaw_rate * yaw,
    ]
}

/// The attitude LQR of one configuration, on board (`sec:attCtrl`): `Q` by [`state_cost`],
/// `R_τ` by [`torque_cost`], `J_Σ` the configuration's inertia.
pub fn attitude_lqr<T: Real>(
    model: &ConfigurationModel<T>,
    costs: &AttitudeCosts<T>,
    settings: &RiccatiSettings<T>,
) -> Result<(AttitudeGains<T>, AttitudeRiccatiSolution<T>), RiccatiError> {
    let q = state_cost(model.configuration, costs);
    let r_tau = torque_cost(model, costs);
    let s = solve_attitude_riccati(&model.vehicle_inertia, &q, &r_tau, settings)?;
    Ok((AttitudeGains { k: s.k }, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decoupled axes with diagonal `J`, `R` and no rate cost: per axis the closed form of
    /// the double integrator `ẍ = τ / j`, cost `q x² + r τ²`:
    /// `k_p = √(q/r)`, `k_d = √(2 j k_p)`.
    fn closed_form_case<T: Real>(tol: f64) {
        let j = [0.004, 0.007, 0.011];
        let q = [14.6, 9.0, 3.65, 0.0, 0.0, 0.0];
        let r = [25.0, 40.0, 0.25];
        let inertia = Matrix3::from_diagonal(&nalgebra::Vector3::new(c(j[0]), c(j[1]), c(j[2])));
        let r_tau = Matrix3::from_diagonal(&nalgebra::Vector3::new(c(r[0]), c(r[1]), c(r[2])));
        let qt: [T; 6] = q.map(c);
        let s = solve_attitude_riccati(&inertia, &qt, &r_tau, &RiccatiSettings::default()).unwrap();
        for a in 0..3 {
            let kp = (q[a] / r[a]).sqrt();
            let kd = (2.0 * j[a] * kp).sqrt();
            let got_p = crate::scalar::to_f64(s.k[(a, a)]);
            let got_d = crate::scalar::to_f64(s.k[(a, a + 3)]);
            assert!((got_p - kp).abs() <= tol * kp, "axis {a}: {got_p} vs {kp}");
            assert!((got_d - kd).abs() <= tol * kd, "axis {a}: {got_d} vs {kd}");
            for b in 0..6 {
                if b != a && b != a + 3 {
                    let x = crate::scalar::to_f64(s.k[(a, b)]).abs();
                    assert!(x <= tol * kp, "axis {a}, column {b}: {x}");
                }
            }
        }
    }

    #[test]
    fn decoupled_double_integrators_match_their_closed_form_f64() {
        closed_form_case::<f64>(1e-10);
    }

    #[test]
    fn decoupled_double_integrators_match_their_closed_form_f32() {
        closed_form_case::<f32>(1e-4);
    }

    /// With a rate cost `q_ω`: `k_p = √(q/r)`, `k_d = √(2 j k_p + q_ω/r)`.
    #[test]
    fn a_rate_cost_matches_the_closed_form() {
        let (j, q, qw, r) = (0.005, 10.0, 0.3, 2.0);
        let inertia = Matrix3::<f64>::identity() * j;
        let r_tau = Matrix3::<f64>::identity() * r;
        let s = solve_attitude_riccati(
            &inertia,
            &[q, q, q, qw, qw, qw],
            &r_tau,
            &RiccatiSettings::default(),
        )
        .unwrap();
        let kp = (q / r).sqrt();
        let kd = (2.0 * j * kp + qw / r).sqrt();
        for a in 0..3 {
            assert!((s.k[(a, a)] - kp).abs() < 1e-10 * kp);
            assert!((s.k[(a, a + 3)] - kd).abs() < 1e-10 * kd, "{}", s.k);
        }
    }

    #[test]
    fn bad_inputs_are_errors_naming_the_input() {
        let inertia = Matrix3::<f64>::identity() * 0.005;
        let r = Matrix3::<f64>::identity();
        let q = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let s = RiccatiSettings::default();
        let solve = |j: &Matrix3<f64>, q: &[f64; 6], r: &Matrix3<f64>| {
            solve_attitude_riccati(j, q, r, &s).map(|_| ())
        };
        let mut nan_j = inertia;
        nan_j[(1, 2)] = f64::NAN;
        assert_eq!(solve(&nan_j, &q, &r), Err(RiccatiError::NonFinite("J_Σ")));
        assert_eq!(
            solve(&inertia, &[1.0, f64::INFINITY, 1.0, 0.0, 0.0, 0.0], &r),
            Err(RiccatiError::NonFinite("Q"))
        );
        let mut inf_r = r;
        inf_r[(0, 0)] = f64::NEG_INFINITY;
        assert_eq!(
            solve(&inertia, &q, &inf_r),
            Err(RiccatiError::NonFinite("R_τ"))
        );
        // A zero angle cost: the yaw double integrator is undetectable.
        assert_eq!(
            solve(&inertia, &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0], &r),
            Err(RiccatiError::NotDefinite("Q"))
        );
        assert_eq!(
            solve(&inertia, &[1.0, 1.0, 1.0, -1.0, 0.0, 0.0], &r),
            Err(RiccatiError::NotDefinite("Q"))
        );
        assert_eq!(
            solve(&inertia, &q, &(-r)),
            Err(RiccatiError::NotDefinite("R_τ"))
        );
        let mut asym = r;
        asym[(0, 1)] = 0.5;
        assert_eq!(
            solve(&inertia, &q, &asym),
            Err(RiccatiError::NotDefinite("R_τ"))
        );
        assert_eq!(
            solve(&Matrix3::zeros(), &q, &r),
            Err(RiccatiError::NotDefinite("J_Σ"))
        );
        // A rank-deficient inertia (singular J).
        let mut sing = inertia;
        sing[(2, 2)] = 0.0;
        assert_eq!(solve(&sing, &q, &r), Err(RiccatiError::NotDefinite("J_Σ")));
    }

    #[test]
    fn a_zero_iteration_limit_is_an_iteration_limit() {
        let s = RiccatiSettings {
            max_iterations: 2,
            ..RiccatiSettings::default()
        };
        assert_eq!(
            solve_attitude_riccati(
                &(Matrix3::<f64>::identity() * 0.005),
                &[1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
                &Matrix3::identity(),
                &s,
            )
            .map(|_| ()),
            Err(RiccatiError::IterationLimit)
        );
    }

    #[test]
    fn the_inversion_inverts_and_gives_the_log_determinant() {
        let mut z = [[0.0f64; H2]; H2];
        let mut rng = crate::scalar::test_numbers(7);
        for i in 0..H2 {
            for j in 0..H2 {
                z[i][j] = rng();
            }
        }
        let m = SMatrix::<f64, H2, H2>::from_fn(|i, j| z[i][j]);
        let mut inv = z;
        let log_det = invert_in_place(&mut inv).unwrap();
        let mi = SMatrix::<f64, H2, H2>::from_fn(|i, j| inv[i][j]);
        assert!((m * mi - SMatrix::<f64, H2, H2>::identity()).norm() < 1e-10);
        assert!((log_det - m.determinant().abs().ln()).abs() < 1e-10);
        let mut singular = z;
        singular[3] = [0.0; H2];
        assert!(invert_in_place(&mut singular).is_none());
    }
}
