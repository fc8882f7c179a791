//! The allocation QP that replaces both baselines:
//!
//! ```text
//! minimise   ½ ‖S (M u − v)‖² + ½ λ ‖u − u_ref‖²
//! subject to u_lo ⪯ u ⪯ u_hi,   G u ⪰ δ 1
//! ```
//!
//! `S = diag(s_f, s_x, s_y, s_z)` are priority weights. The defaults follow the paper's order
//! (roll/pitch before thrust before yaw, `sec:thrustLimits`) through the exchange rates the
//! folding bound itself imposes: keeping an extra `Δτ_z` of yaw costs `c_z/c_f ≈ 90 Δτ_z` of
//! thrust, an extra `Δτ_x` of roll only `c_x/c_f ≈ 3 Δτ_x` (`W_u`). With `s_f = 1 N⁻¹`,
//! `s_x = s_y = 40 (N m)⁻¹` and `s_z = 10 (N m)⁻¹` the QP trades thrust for roll/pitch (a
//! 0.01 N m roll error outweighs a 0.03 N thrust error by 180:1) and yaw for thrust (a 0.01 N m
//! yaw error costs 0.01, the 0.9 N of thrust that would avoid it 0.81).
//!
//! `λ > 0` makes the problem strictly convex: where `M` is invertible it only breaks ties
//! (default `10⁻⁹`, a bias below `10⁻⁷` relative); with four arms folded, where `M`'s first
//! row is zero, it selects the minimum-norm thrusts (the pseudoinverse) whenever no bound is
//! active. `δ ≥ 0` (the problem's folding margin) keeps every hinge holding at least that
//! torque.
//!
//! **Always feasible.** With `δ = 0` and no idle margin, `u = 0` satisfies every constraint
//! (`0 ∈ [u_lo, u_hi]` and `G 0 = 0`), so the QP always has a solution. A margin that no
//! zero-torque thrusts can meet is relaxed to 0 when the [`AllocationProblem`] is built, and
//! every allocation then reports [`Allocation::margin_relaxed`](super::Allocation).
//!
//! The solvers work in the problem's coordinates `u = B w`, where the objective is
//! `½ wᵀ H_w w + q_wᵀ w` with `H_w = (MB)ᵀ S² (MB) + λ BᵀB` and
//! `q_w = −(MB)ᵀ S² v − λ Bᵀ u_ref`; the constraints are `a_k B w ≥ b_k`. Where `M` is
//! invertible `MB = I` and `H_w = S² + λ BᵀB` is well conditioned in `f32` as in `f64`.

use nalgebra::{Matrix4, Vector4};

use super::problem::{non_negative_setting, AllocationError, AllocationProblem};
use crate::scalar::{c, Real};

/// Settings of the allocation QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings<T> {
    /// `S = diag(s_f, s_x, s_y, s_z)`: priority weights, N⁻¹ and (N m)⁻¹ (default
    /// `(1, 40, 40, 10)`, see the module docs).
    pub weights: Vector4<T>,
    /// `λ > 0`: regularisation toward `u_ref`, N⁻² (default `10⁻⁹`).
    pub regularization: T,
    /// `u_ref`: thrusts the regularisation pulls toward, N (default 0: minimum norm).
    pub reference: Vector4<T>,
    /// Hard limit on active-set iterations (each one equality-constrained solve; default 40,
    /// 2.5 times the worst case of 16 observed in the 10⁵-requests-per-configuration
    /// differential run).
    pub max_iterations: u16,
}

impl<T: Real> Default for QpSettings<T> {
    fn default() -> Self {
        QpSettings {
            weights: Vector4::new(c(1.0), c(40.0), c(40.0), c(10.0)),
            regularization: c(1e-9),
            reference: Vector4::zeros(),
            max_iterations: 40,
        }
    }
}

impl<T: Real> QpSettings<T> {
    /// The defaults, with `λ = 10⁻⁴` where `M` is singular (four arms folded). There `λ` is
    /// the only curvature along the collective direction `Σ u` (which produces no wrench): at
    /// `10⁻⁹` the collective is numerically undetermined in `f32` and only loosely determined
    /// by tolerance-based solvers in `f64`; at `10⁻⁴` it is pinned while the torque bias stays
    /// below `2·10⁻⁴` relative.
    pub fn recommended(configuration: crate::Configuration) -> Self {
        let mut s = Self::default();
        if !configuration.requires_invertible_mixer() {
            s.regularization = c(1e-4);
        }
        s
    }

    /// Checks the settings: finite non-negative weights (the torque weights positive),
    /// `λ > 0`, finite reference, at least one iteration.
    pub fn validate(&self) -> Result<(), AllocationError> {
        const NAMES: [&str; 4] = ["weights.s_f", "weights.s_x", "weights.s_y", "weights.s_z"];
        for k in 0..4 {
            non_negative_setting(NAMES[k], self.weights[k])?;
            if k > 0 && self.weights[k] <= T::zero() {
                return Err(AllocationError::SettingOutOfRange {
                    field: NAMES[k],
                    value: crate::scalar::to_f64(self.weights[k]),
                });
            }
        }
        non_negative_setting("regularization", self.regularization)?;
        if self.regularization <= T::zero() {
            return Err(AllocationError::SettingOutOfRange {
                field: "regularization",
                value: 0.0,
            });
        }
        for k in 0..4 {
            non_negative_setting("reference", self.reference[k].abs())?;
        }
        if self.max_iterations == 0 {
            return Err(AllocationError::SettingOutOfRange {
                field: "max_iterations",
                value: 0.0,
            });
        }
        Ok(())
    }
}

/// The QP's objective for one problem, in thrust space and in the problem's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpObjective<T> {
    /// `H_u = Mᵀ S² M + λ I`.
    pub hessian: Matrix4<T>,
    /// `H_w = (MB)ᵀ S² (MB) + λ BᵀB`.
    pub hessian_in_coordinates: Matrix4<T>,
    /// `(MB)ᵀ S²` (maps the request into `q_w`).
    pub request_map: Matrix4<T>,
    /// `−λ Bᵀ u_ref` (constant part of `q_w`).
    pub reference_term: Vector4<T>,
    /// `Mᵀ S²`.
    request_map_u: Matrix4<T>,
    /// `λ u_ref`.
    reference_term_u: Vector4<T>,
}

impl<T: Real> QpObjective<T> {
    /// The objective of `settings` on `problem`.
    pub fn new(problem: &AllocationProblem<T>, settings: &QpSettings<T>) -> Self {
        let s2 = Matrix4::from_diagonal(&settings.weights.component_mul(&settings.weights));
        let lam = settings.regularization;
        let mb = problem.mixer_basis;
        let b = problem.basis;
        let m = problem.mixer;
        QpObjective {
            hessian: m.transpose() * s2 * m + Matrix4::identity() * lam,
            hessian_in_coordinates: mb.transpose() * s2 * mb + b.transpose() * b * lam,
            request_map: mb.transpose() * s2,
            reference_term: -(b.transpose() * settings.reference) * lam,
            request_map_u: m.transpose() * s2,
            reference_term_u: settings.reference * lam,
        }
    }

    /// `q_w` for a request.
    pub fn linear_term(&self, request: &Vector4<T>) -> Vector4<T> {
        self.reference_term - self.request_map * request
    }

    /// `q_u = −Mᵀ S² v − λ u_ref`, thrust space.
    pub fn linear_term_in_thrusts(&self, request: &Vector4<T>) -> Vector4<T> {
        -(self.request_map_u * request) - self.reference_term_u
    }

    /// The objective's value at `u`, without its constant term.
    pub fn value(&self, request: &Vector4<T>, u: &Vector4<T>) -> T {
        (u.transpose() * self.hessian * u)[0] * c(0.5) + self.linear_term_in_thrusts(request).dot(u)
    }

    /// KKT residuals of `(u, μ)` for `request` (multipliers in constraint order).
    pub fn kkt_residuals(
        &self,
        problem: &AllocationProblem<T>,
        request: &Vector4<T>,
        u: &Vector4<T>,
        multipliers: &[T; 12],
    ) -> KktResiduals<T> {
        let mut grad = self.hessian * u + self.linear_term_in_thrusts(request);
        for (k, mu) in multipliers.iter().enumerate() {
            grad -= problem.rows[k].transpose() * *mu;
        }
        let slacks = problem.slacks(u);
        let scale =
            T::one() + self.linear_term_in_thrusts(request).amax() + (self.hessian * u).amax();
        let mut r = KktResiduals {
            stationarity: grad.amax() / scale,
            primal: T::zero(),
            dual: T::zero(),
            complementarity: T::zero(),
        };
        for k in 0..12 {
            r.primal = r.primal.max(-slacks[k]);
            r.dual = r.dual.max(-multipliers[k]);
            r.complementarity = r.complementarity.max((multipliers[k] * slacks[k]).abs());
        }
        r
    }
}

/// Residuals of the KKT conditions (all zero at the optimum).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KktResiduals<T> {
    /// `‖H u + q − Σ μ_k a_k‖∞ / (1 + ‖q‖∞ + ‖H u‖∞)`: relative, as interior-point solvers
    /// measure it (a request 10 times larger scales the absolute residual by 10).
    pub stationarity: T,
    /// Largest constraint violation `max(0, b_k − a_k u)`.
    pub primal: T,
    /// Largest negative multiplier `max(0, −μ_k)`.
    pub dual: T,
    /// Largest `|μ_k (a_k u − b_k)|`.
    pub complementarity: T,
}

impl<T: Real> KktResiduals<T> {
    /// The largest of the four.
    pub fn max(&self) -> T {
        self.stationarity
            .max(self.primal)
            .max(self.dual)
            .max(self.complementarity)
    }
}
