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
//! row is zero, it alone decides the collective thrust `Σ u`.
//!
//! **The collective with four arms folded.** There the request's first component `v₀` is the
//! desired collective `Σ u` (as the pseudoinverse and the hierarchical clamp read it, and as
//! the flight state commands it: `4 f` of the fold command), and the regularisation pulls
//! toward `u_ref + n v₀`, `n` the null vector of `M`'s torque rows scaled to `Σ n = 1`: with
//! no bound active the QP's thrusts are the pseudoinverse's, `u = n v₀ + M_τ⁺ τ` (plus `u_ref`'s
//! part along `n`), and `v₀ = 0` is the minimum-norm allocation about `u_ref`. (Without the
//! `n v₀` term the QP would ignore the commanded collective: every four-arms hover would put
//! the largest reversed thrust on its bound, at zero speed, while the other allocators fly
//! the commanded `−4 N`.) `δ ≥ 0` (the problem's folding margin) keeps every hinge holding at
//! least that torque.
//!
//! **Always feasible.** With `δ = 0` and no idle margin, `u = 0` satisfies every constraint
//! (`0 ∈ [u_lo, u_hi]` and `G 0 = 0`), so the QP always has a solution. A margin that no
//! zero-torque thrusts can meet is an error when the [`AllocationProblem`] is built
//! ([`AllocationError::UnreachableMargin`]), or, when the settings ask for it, relaxed to 0,
//! and every allocation then reports [`Allocation::margin_relaxed`](super::Allocation).
//!
//! `v` is the request limited to the reach of the thrust box
//! ([`AllocationProblem::within_reach`]), and the folding rows take the per-call offsets,
//! `G u ⪰ c + δ` ([`super::FoldingOffsets`]). With offsets `c ≻ 0` the point `u = 0` is no
//! longer feasible and the rows can be contradictory; the allocators then return the thrusts
//! that maximise the smallest holding margin ([`super::Termination::MarginsUnreachable`]).

use nalgebra::{Matrix4, Vector4};

use super::problem::{AllocationError, AllocationProblem, CallBounds};
use crate::scalar::{c, Real};
use crate::validation::{at_most, non_negative, positive, ParameterError, Problem};

/// Settings of the allocation QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings<T> {
    /// `S = diag(s_f, s_x, s_y, s_z)`: priority weights, N⁻¹ and (N m)⁻¹ (default
    /// `(1, 40, 40, 10)`, see the module docs).
    pub weights: Vector4<T>,
    /// `λ > 0`: regularisation toward `u_ref`, N⁻² (default `10⁻⁹`).
    pub regularization: T,
    /// `u_ref`: thrusts the regularisation pulls toward, N (default 0: minimum norm); with
    /// four arms folded the request's collective is added along the null vector (module
    /// docs).
    pub reference: Vector4<T>,
    /// Hard limit on active-set iterations (each one solve with the working set's factors;
    /// default 40, see [`super::active_set`] for the counts observed).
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
        const NAMES: [&str; 4] = [
            "qp.weights.s_f",
            "qp.weights.s_x",
            "qp.weights.s_y",
            "qp.weights.s_z",
        ];
        for k in 0..4 {
            if k == 0 {
                non_negative(NAMES[k], self.weights[k])?;
            } else {
                positive(NAMES[k], self.weights[k])?;
            }
            at_most(NAMES[k], self.weights[k], 1e6)?;
        }
        positive("qp.regularization", self.regularization)?;
        at_most("qp.regularization", self.regularization, 1e6)?;
        for k in 0..4 {
            at_most("qp.reference", self.reference[k], 1e6)?;
        }
        if self.max_iterations == 0 {
            return Err(AllocationError::Setting(ParameterError::new(
                "qp.max_iterations",
                0.0f64,
                Problem::NotPositive,
            )));
        }
        Ok(())
    }
}

/// The QP's objective for one problem, in thrust space:
/// `½ uᵀ H u + q(v)ᵀ u` (the constant `½ ‖S v‖² + ½ λ ‖u_ref‖²` dropped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpObjective<T> {
    /// `H = Mᵀ S² M + λ I`.
    pub hessian: Matrix4<T>,
    /// `Mᵀ S²`, with four arms folded plus `λ n` in the first column (maps the request
    /// into `q`; the collective `v₀` enters only there).
    pub request_map: Matrix4<T>,
    /// `λ u_ref`.
    pub reference_term: Vector4<T>,
}

impl<T: Real> QpObjective<T> {
    /// The objective of `settings` on `problem`.
    pub fn new(problem: &AllocationProblem<T>, settings: &QpSettings<T>) -> Self {
        let s2 = Matrix4::from_diagonal(&settings.weights.component_mul(&settings.weights));
        let lam = settings.regularization;
        let m = problem.mixer;
        let mut request_map = m.transpose() * s2;
        if !problem.thrust_commanded {
            // `M`'s first row is zero, so is this column: the collective pulls along `n`.
            let n = problem.basis.column(0) * lam;
            let first = request_map.column(0) + n;
            request_map.set_column(0, &first);
        }
        QpObjective {
            hessian: m.transpose() * s2 * m + Matrix4::identity() * lam,
            request_map,
            reference_term: settings.reference * lam,
        }
    }

    /// `q = −Mᵀ S² v − λ u_ref` for a request `v` (already within reach; with four arms
    /// folded `− λ n v₀` too).
    pub fn linear_term(&self, request: &Vector4<T>) -> Vector4<T> {
        -(self.request_map * request) - self.reference_term
    }

    /// The objective's value at `u`, without its constant term.
    pub fn value(&self, request: &Vector4<T>, u: &Vector4<T>) -> T {
        (u.transpose() * self.hessian * u)[0] * c(0.5) + self.linear_term(request).dot(u)
    }

    /// KKT residuals of `(u, μ)` for `request` (within reach) under the rows of one call
    /// (multipliers in constraint order; disabled rows must have `μ = 0`).
    pub fn kkt_residuals(
        &self,
        problem: &AllocationProblem<T>,
        call: &CallBounds<T>,
        request: &Vector4<T>,
        u: &Vector4<T>,
        multipliers: &[T; 12],
    ) -> KktResiduals<T> {
        let q = self.linear_term(request);
        let mut grad = self.hessian * u + q;
        for (k, mu) in multipliers.iter().enumerate() {
            grad -= problem.rows[k].transpose() * *mu;
        }
        let slacks = problem.call_slacks(u, call);
        let scale = T::one() + q.amax() + (self.hessian * u).amax();
        let mut r = KktResiduals {
            stationarity: grad.amax() / scale,
            primal: T::zero(),
            dual: T::zero(),
            complementarity: T::zero(),
        };
        for k in 0..12 {
            if !call.enabled.contains(k) {
                r.dual = r.dual.max(multipliers[k].abs());
                continue;
            }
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
