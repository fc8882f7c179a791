//! The data every allocator works on: one configuration's mixer, folding bounds and
//! per-propeller bounds, and the coordinates the allocators share.
//!
//! Constraints (twelve rows `a_k · u ≥ b_k`): lower thrust bounds `u_i ≥ u_lo,i` (rows 0..4),
//! upper thrust bounds `−u_i ≥ −u_hi,i` (rows 4..8), folding bounds `G_i u ≥ c_i + δ`
//! (rows 8..12).
//! Per-propeller bounds come from [`ThrustBounds::for_configuration`]: forward propellers
//! `[idle, f_max]`, reversed ones `[f_min, −idle]`, so no propeller crosses zero in flight.
//!
//! **Per-call offsets.** The folding rows can be shifted per call, `G_i u ≥ c_i + δ`
//! ([`FoldingOffsets`]): `c` is the holding torque an arm needs beyond the paper's `G u`
//! (the exact locked-arm bound's `c(ω)`, [`crate::folding_bounds`]), and a row can be
//! released for an arm that is meant to move (a two-arms transition). The default, `c = 0`
//! with every arm held, is the paper's bound.
//!
//! **Reach.** Every allocator first limits the request to what any thrusts in the box can
//! produce ([`AllocationProblem::within_reach`]): `f_Σ` and `τ_z` clamped, `(τ_x, τ_y)`
//! scaled together, keeping their direction. Requests within reach are unchanged; absurd ones
//! (up to `±MAX`) become well scaled, so no arithmetic overflows, and every allocator answers
//! them as the hierarchical clamp does (the QP's regularisation `λ` keeps its answer to a
//! request exactly at the reach a relative `λ`-sized step inside the bounds it presses on:
//! 2e-9 N below `f_max` at `λ = 1e-9`). Limiting to `2R` instead would put that answer on the
//! bounds but doubles the scale the solver works at: measured, it cost the `f32` solver five
//! times in objective accuracy far outside.
//!
//! **Coordinates.** Every allocator writes the thrusts as `u = B w`. Where `M` is invertible
//! `B = M⁻¹` and `w` is the wrench `(f_Σ, τ)` itself, so the constraints become the paper's
//! command-space bounds (`eq:thrustLimsAsCtrlInputs`, `eq:foldingLimitIneqs`). With four arms
//! folded `M`'s first row is zero; then `B = [n, M_τ⁺]` with `n` the null vector of `M_τ`
//! scaled to `Σ n = 1`, so `w_0` is the collective thrust `Σ u` (which produces no wrench) and
//! `w_{1..3}` the torque. In that configuration the request's first component is read as the
//! desired collective `Σ u` by every allocator (0: minimum norm; the QP pulls toward
//! `u_ref + n v₀`, [`super::qp`]).

use nalgebra::{Matrix4, RowVector4, Vector4};

use crate::configuration::{Configuration, PropellerDirection};
use crate::model::VehicleModel;
use crate::scalar::{c, to_f64, Real};
use crate::thrust_bounds::{feasible_interval, LineInterval, ThrustBounds};
use crate::validation::{finite, non_negative, ParameterError};

use super::outcome::{Allocation, ArmSet, AxisSet, ConstraintSet, Status, Termination};

/// Settings shared by every allocator of a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationSettings<T> {
    /// Idle margin: forward propellers stay at or above it, reversed ones at or below its
    /// negative, N (≥ 0; default 0).
    pub idle_margin: T,
    /// `δ`: every hinge must hold at least this torque, `G u ⪰ c + δ 1`, N m (≥ 0; default 0).
    pub folding_margin: T,
    /// What to do with margins no zero-torque thrusts can meet (an idle margin beyond a
    /// propeller's range, a `δ` above what the configuration's folding bounds give at any
    /// collective): `false` (default) refuses them ([`AllocationError::UnreachableMargin`]);
    /// `true` flies both margins relaxed to 0, and every answer says so
    /// ([`Allocation::margin_relaxed`]).
    pub relax_unreachable_margins: bool,
}

impl<T: Real> Default for AllocationSettings<T> {
    fn default() -> Self {
        AllocationSettings {
            idle_margin: T::zero(),
            folding_margin: T::zero(),
            relax_unreachable_margins: false,
        }
    }
}

/// Misuse of the allocation API (never raised by a request, only by set-up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AllocationError {
    /// A setting is out of range (which setting, which value, what is wrong).
    Setting(ParameterError),
    /// The vehicle model has no such configuration (the payload configuration of a vehicle
    /// without payload).
    MissingConfiguration(Configuration),
    /// The torque rows of the mixer have no one-dimensional null space although `M` is
    /// singular (the configuration cannot be allocated).
    DegenerateMixer(Configuration),
    /// The bounds admit no thrust for this propeller (0-based): lower above upper.
    EmptyBounds {
        /// The propeller.
        propeller: usize,
    },
    /// The QP's Hessian `Mᵀ S² M + λ I` is not numerically positive definite in this scalar
    /// type (`λ` too small for the weights), or a constraint row vanishes in its metric.
    SingularObjective,
    /// An allocator was given for another configuration than the one it was meant for.
    WrongConfiguration {
        /// The configuration expected.
        expected: Configuration,
        /// The allocator's configuration.
        found: Configuration,
    },
    /// An external solver refused to set the problem up (Clarabel's set-up error), or the
    /// method is not available in this build or scalar type.
    SolverSetup,
    /// The vehicle model (for example its `f32` version) could not be derived.
    Model(crate::model::ModelError),
    /// A margin that no zero-torque thrusts of the configuration meet: an idle margin beyond
    /// a propeller's range, or a folding margin `δ` above every zero-torque collective's
    /// holding torque (the unfolded hover gives 0.088 N m, full thrust 0.45 N m). Refused
    /// unless [`AllocationSettings::relax_unreachable_margins`] is set.
    UnreachableMargin {
        /// The configuration.
        configuration: Configuration,
        /// `"allocation.idle_margin"` or `"allocation.folding_margin"` (with explicit bounds,
        /// [`AllocationProblem::with_bounds`], `"thrust_bounds"` when the box alone admits no
        /// zero-torque thrusts).
        field: &'static str,
        /// The margin asked for (N or N m).
        value: f64,
    },
}

impl core::fmt::Display for AllocationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            AllocationError::Setting(e) => write!(f, "{e}"),
            AllocationError::MissingConfiguration(c) => {
                write!(f, "the vehicle has no configuration {c}")
            }
            AllocationError::DegenerateMixer(c) => {
                write!(f, "configuration {c}: mixer has no usable null space")
            }
            AllocationError::EmptyBounds { propeller } => write!(
                f,
                "thrust bounds of propeller {} are empty (lower above upper)",
                propeller + 1
            ),
            AllocationError::SingularObjective => write!(
                f,
                "the QP Hessian M^T S^2 M + lambda I is not positive definite in this precision \
                 (raise qp.regularization)"
            ),
            AllocationError::WrongConfiguration { expected, found } => {
                write!(f, "an allocator of {found} was given for {expected}")
            }
            AllocationError::SolverSetup => {
                write!(f, "the solver could not be set up for this problem")
            }
            AllocationError::Model(e) => write!(f, "{e}"),
            AllocationError::UnreachableMargin {
                configuration,
                field,
                value,
            } => write!(
                f,
                "{field} = {value} cannot be met by any zero-torque thrusts in {configuration}; \
                 lower it, or set allocation.relax_unreachable_margins to fly the margins \
                 relaxed to 0"
            ),
        }
    }
}

impl core::error::Error for AllocationError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            AllocationError::Setting(e) => Some(e),
            AllocationError::Model(e) => Some(e),
            _ => None,
        }
    }
}

impl From<crate::model::ModelError> for AllocationError {
    fn from(e: crate::model::ModelError) -> Self {
        AllocationError::Model(e)
    }
}

impl From<ParameterError> for AllocationError {
    fn from(e: ParameterError) -> Self {
        AllocationError::Setting(e)
    }
}

/// Per-call offsets of the folding bounds: every held arm `i` must satisfy
/// `G_i u ≥ c_i + δ`; arms outside [`FoldingOffsets::held`] have no folding bound this call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldingOffsets<T> {
    /// `c`: holding torque each arm needs beyond `G u`, N m (0: the paper's bound).
    pub offsets: Vector4<T>,
    /// The arms whose folding bound applies (all of them outside a transition).
    pub held: ArmSet,
}

impl<T: Real> FoldingOffsets<T> {
    /// The paper's bound: `c = 0`, every arm held.
    pub fn none() -> Self {
        FoldingOffsets {
            offsets: Vector4::zeros(),
            held: ArmSet::ALL,
        }
    }

    /// Offsets `c` on every arm.
    pub fn new(offsets: Vector4<T>) -> Self {
        FoldingOffsets {
            offsets,
            held: ArmSet::ALL,
        }
    }

    /// Whether every offset is finite.
    pub fn is_finite(&self) -> bool {
        is_finite_request(&self.offsets)
    }
}

impl<T: Real> Default for FoldingOffsets<T> {
    fn default() -> Self {
        Self::none()
    }
}

/// The right-hand sides of one call: `b_k` with the offsets applied, and which rows apply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CallBounds<T> {
    /// `b_k`: box rows as built, folding rows `c_i + δ`.
    pub rhs: [T; 12],
    /// The rows that apply (every box row; the held arms' folding rows).
    pub enabled: ConstraintSet,
}

/// One configuration's allocation data: `M`, `G`, the thrust box, the shared coordinates and a
/// safe, feasible output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationProblem<T> {
    /// The configuration this problem belongs to.
    pub configuration: Configuration,
    /// `M` (4×4).
    pub mixer: Matrix4<T>,
    /// `B`: thrusts from coordinates, `u = B w`.
    pub basis: Matrix4<T>,
    /// `B⁻¹`: coordinates from thrusts.
    pub basis_inverse: Matrix4<T>,
    /// `M B`: the wrench produced by coordinates (the identity where `M` is invertible).
    pub mixer_basis: Matrix4<T>,
    /// `G` (4×4), thrust-space folding bounds.
    pub folding: Matrix4<T>,
    /// The arms that have a folding bound at all (all four; none for the conventional
    /// quadcopter of [`AllocationProblem::without_folding_bounds`]).
    pub folding_arms: ArmSet,
    /// Per-propeller bounds in effect.
    pub bounds: ThrustBounds<T>,
    /// `δ` in effect, N m.
    pub folding_margin: T,
    /// The requested `δ` or idle margin could not be met at zero torque and both were relaxed
    /// to 0 (only with [`AllocationSettings::relax_unreachable_margins`]).
    pub margin_relaxed: bool,
    /// Whether `f_Σ` is commanded (false with four arms folded).
    pub thrust_commanded: bool,
    /// A feasible zero-torque output (for `c = 0`), returned for a non-finite request.
    pub safe_thrusts: Vector4<T>,
    /// `R_k`: the largest `|w_k|` any thrusts in the box produce, per coordinate.
    pub reach: Vector4<T>,
    /// `a_k` in thrust space.
    pub rows: [RowVector4<T>; 12],
    /// `a_k B`, the same rows in coordinates.
    pub rows_in_coordinates: [RowVector4<T>; 12],
    /// `b_k` without offsets (folding rows: `δ`).
    pub rhs: [T; 12],
}

impl<T: Real> AllocationProblem<T> {
    /// The problem of `configuration` with the configuration's own thrust bounds and the
    /// settings' margins. Margins no zero-torque thrusts can meet are an error
    /// ([`AllocationError::UnreachableMargin`], naming the margin) unless
    /// [`AllocationSettings::relax_unreachable_margins`] asks for both to be relaxed to 0
    /// ([`AllocationProblem::margin_relaxed`]).
    pub fn new(
        model: &VehicleModel<T>,
        configuration: Configuration,
        settings: &AllocationSettings<T>,
    ) -> Result<Self, AllocationError> {
        let idle = settings.idle_margin;
        non_negative("allocation.idle_margin", idle)?;
        non_negative("allocation.folding_margin", settings.folding_margin)?;
        let prop = &model.params.propeller;
        // An idle margin beyond a propeller's range cannot be met at all (the box would be
        // clamped to its far end).
        let idle_in_range = (0..4).all(|i| match configuration.propeller_direction(i) {
            PropellerDirection::Forward => idle <= prop.thrust_max,
            PropellerDirection::Reverse => idle <= -prop.thrust_min,
        });
        let relax = settings.relax_unreachable_margins;
        let zero_idle = || ThrustBounds::for_configuration(configuration, prop, T::zero());
        let idle_unreachable = AllocationError::UnreachableMargin {
            configuration,
            field: "allocation.idle_margin",
            value: to_f64(idle),
        };
        // One problem is built (it is most of an allocator: no second copy on the stack).
        let (bounds, delta, fallback) = match (idle_in_range, relax) {
            (true, _) => (
                ThrustBounds::for_configuration(configuration, prop, idle),
                settings.folding_margin,
                relax.then(zero_idle),
            ),
            (false, true) => (zero_idle(), T::zero(), None),
            (false, false) => return Err(idle_unreachable),
        };
        let mut problem =
            Self::build(model, configuration, bounds, delta, fallback).map_err(|e| match e {
                // The configuration's own box with δ = 0 always admits u = 0: the idle
                // margin is what cannot be met.
                AllocationError::UnreachableMargin {
                    field: "thrust_bounds",
                    ..
                } => idle_unreachable,
                e => e,
            })?;
        problem.margin_relaxed |= !idle_in_range;
        Ok(problem)
    }

    /// The problem with explicit thrust bounds and folding margin `δ`; an
    /// [`AllocationError::UnreachableMargin`] if no zero-torque thrusts in the box meet
    /// `G u ⪰ δ` (`field` `"thrust_bounds"` when not even `δ = 0` is met).
    pub fn with_bounds(
        model: &VehicleModel<T>,
        configuration: Configuration,
        bounds: ThrustBounds<T>,
        folding_margin: T,
    ) -> Result<Self, AllocationError> {
        Self::build(model, configuration, bounds, folding_margin, None)
    }

    /// [`AllocationProblem::with_bounds`], with `fallback` bounds (and `δ = 0`) taking over,
    /// reported in [`AllocationProblem::margin_relaxed`], where the margins are unreachable.
    fn build(
        model: &VehicleModel<T>,
        configuration: Configuration,
        bounds: ThrustBounds<T>,
        folding_margin: T,
        fallback: Option<ThrustBounds<T>>,
    ) -> Result<Self, AllocationError> {
        non_negative("allocation.folding_margin", folding_margin)?;
        for i in 0..4 {
            finite("thrust_bounds.lower", bounds.lower[i])?;
            finite("thrust_bounds.upper", bounds.upper[i])?;
            if !(bounds.upper[i] >= bounds.lower[i]) {
                return Err(AllocationError::EmptyBounds { propeller: i });
            }
        }
        let cfg = model
            .configuration(configuration)
            .ok_or(AllocationError::MissingConfiguration(configuration))?;
        let mixer = cfg.mixer.matrix;
        let (basis, mixer_basis, thrust_commanded) = match cfg.mixer_inverse {
            Some(inv) => (inv, Matrix4::identity(), true),
            None => {
                let n = null_vector(&cfg.mixer.torque_rows())
                    .ok_or(AllocationError::DegenerateMixer(configuration))?;
                let mut b = Matrix4::zeros();
                b.set_column(0, &n);
                for k in 0..3 {
                    b.set_column(k + 1, &cfg.torque_pseudoinverse.column(k));
                }
                (b, snap_structural_zeros(mixer * b), false)
            }
        };
        let basis_inverse = basis
            .try_inverse()
            .ok_or(AllocationError::DegenerateMixer(configuration))?;
        let weight = model.params.gravity * cfg.geometry.total_mass;
        let safe_target = if thrust_commanded {
            weight
        } else {
            model.params.propeller.thrust_design_reverse * c(4.0)
        };
        let folding = cfg.folding_bounds.thrust_space;
        let direction = Vector4::from_fn(|i, _| basis[(i, 0)]);
        let mut problem = AllocationProblem {
            configuration,
            mixer,
            basis,
            basis_inverse,
            mixer_basis,
            folding,
            folding_arms: ArmSet::ALL,
            bounds,
            folding_margin,
            margin_relaxed: false,
            thrust_commanded,
            safe_thrusts: Vector4::zeros(),
            reach: Vector4::zeros(),
            rows: [RowVector4::zeros(); 12],
            rows_in_coordinates: [RowVector4::zeros(); 12],
            rhs: [T::zero(); 12],
        };
        let zero_torque = |b: &ThrustBounds<T>, delta: T| {
            feasible_interval(b, Some(&folding), delta, &Vector4::zeros(), &direction)
        };
        let interval = match (zero_torque(&bounds, folding_margin), fallback) {
            (Some(iv), _) => iv,
            (None, Some(relaxed)) => {
                problem.margin_relaxed = true;
                problem.folding_margin = T::zero();
                problem.bounds = relaxed;
                zero_torque(&relaxed, T::zero()).unwrap_or((T::zero(), T::zero()))
            }
            (None, None) => {
                let field = if zero_torque(&bounds, T::zero()).is_some() {
                    "allocation.folding_margin"
                } else {
                    "thrust_bounds"
                };
                return Err(AllocationError::UnreachableMargin {
                    configuration,
                    field,
                    value: to_f64(folding_margin),
                });
            }
        };
        let t = safe_target.larger(interval.0).smaller(interval.1);
        problem.safe_thrusts = problem.bounds.clamp(&(direction * t));
        problem.build_rows();
        Ok(problem)
    }

    /// The conventional quadcopter's problem (the paper's baseline in `sec:figEight`): the same
    /// mixer and thrust box, no folding bounds. `G` becomes zero and no arm has a folding row,
    /// so no allocator enforces them or reports them active.
    pub fn without_folding_bounds(mut self) -> Self {
        self.folding = Matrix4::zeros();
        self.folding_margin = T::zero();
        self.folding_arms = ArmSet::NONE;
        self.build_rows();
        self
    }

    fn build_rows(&mut self) {
        for i in 0..4 {
            let e = RowVector4::from_fn(|_, j| if i == j { T::one() } else { T::zero() });
            self.rows[i] = e;
            self.rhs[i] = self.bounds.lower[i];
            self.rows[i + 4] = -e;
            self.rhs[i + 4] = -self.bounds.upper[i];
            self.rows[i + 8] = self.folding.row(i).into_owned();
            self.rhs[i + 8] = self.folding_margin;
        }
        for k in 0..12 {
            self.rows_in_coordinates[k] = self.rows[k] * self.basis;
        }
        // |w_k| ≤ Σ_j |(B⁻¹)_{kj}| max(|lo_j|, |hi_j|) over the box.
        let thrust_reach = self.bounds.lower.abs().sup(&self.bounds.upper.abs());
        let inv = &self.basis_inverse;
        self.reach = Vector4::from_fn(|k, _| {
            (0..4).fold(T::zero(), |s, j| s + inv[(k, j)].abs() * thrust_reach[j])
        });
    }

    /// The right-hand sides and enabled rows of one call with `offsets`.
    pub fn call_bounds(&self, offsets: &FoldingOffsets<T>) -> CallBounds<T> {
        let held = offsets.held.bits() & self.folding_arms.bits();
        let mut rhs = self.rhs;
        for i in 0..4 {
            if held & (1 << i) != 0 {
                rhs[8 + i] = self.folding_margin + offsets.offsets[i];
            }
        }
        // Every box row, and the held arms' folding rows (the mask, a no-op on arm bits, lets
        // the optimiser see that no higher row is enabled: 3 instructions less per solve).
        let enabled = ConstraintSet::from_bits(0x00ff | (u16::from(held & 0x0f) << 8));
        CallBounds { rhs, enabled }
    }

    /// The request limited to what any thrusts in the box can produce, per coordinate:
    /// `w_0` (`f_Σ`, or the collective with four arms folded) and `w_3` (`τ_z`) clamped to
    /// `±R_k`, `(τ_x, τ_y)` scaled together so that both are within reach (keeping their
    /// direction). A request within reach is returned unchanged; the bounds would cut any
    /// larger request further anyway, but this keeps every later computation well scaled.
    /// Not finite in, not finite out.
    pub fn within_reach(&self, request: &Vector4<T>) -> Vector4<T> {
        let mut r = *request;
        let limit = self.reach;
        let lim = |x: T, reach: T| x.larger(-reach).smaller(reach);
        r[0] = lim(r[0], limit[0]);
        r[3] = lim(r[3], limit[3]);
        let mut k = T::one();
        for i in 1..3 {
            if r[i].abs() > limit[i] {
                k = k.smaller(limit[i] / r[i].abs());
            }
        }
        r[1] *= k;
        r[2] *= k;
        r
    }

    /// Slack `a_k · u − b_k` of every constraint without offsets (negative: violated).
    pub fn slacks(&self, u: &Vector4<T>) -> [T; 12] {
        let mut out = [T::zero(); 12];
        for ((o, row), rhs) in out.iter_mut().zip(self.rows.iter()).zip(self.rhs.iter()) {
            *o = (row * u)[0] - *rhs;
        }
        out
    }

    /// Slacks of one call's rows (disabled rows: `+∞`, never violated).
    pub fn call_slacks(&self, u: &Vector4<T>, call: &CallBounds<T>) -> [T; 12] {
        // The rows are `e_i`, `−e_i` and `G_i` (as built by `build_rows`): the box slacks
        // need no products, the folding ones are `G u`; the box rows always apply.
        let gu = self.folding * u;
        let mut out = [T::zero(); 12];
        let enabled = call.enabled.bits();
        for i in 0..4 {
            out[i] = u[i] - call.rhs[i];
            out[i + 4] = -u[i] - call.rhs[i + 4];
            out[i + 8] = if enabled & (1 << (8 + i)) != 0 {
                gu[i] - call.rhs[i + 8]
            } else {
                c(f64::INFINITY)
            };
        }
        out
    }

    /// The interval `[t_lo, t_hi]` of `t` for which `u₀ + t w` meets every row of `call`
    /// (`None`: empty): each row `a·u ≥ b` is `(a·w) t + (a·u₀ − b) ≥ 0` ([`LineInterval`]).
    ///
    /// The rows' structure is used as in [`AllocationProblem::call_slacks`]: the box rows
    /// `±e_i` need no products, the folding rows are `G w` and `G u₀` (tested against the
    /// rows themselves).
    pub fn segment_interval(
        &self,
        call: &CallBounds<T>,
        u0: &Vector4<T>,
        w: &Vector4<T>,
    ) -> Option<(T, T)> {
        let (gw, gu) = (self.folding * w, self.folding * u0);
        let enabled = call.enabled.bits();
        let mut line = LineInterval::new();
        for i in 0..4 {
            let held = enabled & (1 << (8 + i)) != 0;
            if !line.constrain(w[i], u0[i] - call.rhs[i])
                || !line.constrain(-w[i], -u0[i] - call.rhs[i + 4])
                || (held && !line.constrain(gw[i], gu[i] - call.rhs[i + 8]))
            {
                return None;
            }
        }
        line.interval()
    }

    /// [`AllocationProblem::segment_interval`] through the general rows `a_k` (the reference
    /// its structured form is tested against).
    #[cfg(test)]
    fn segment_interval_by_rows(
        &self,
        call: &CallBounds<T>,
        u0: &Vector4<T>,
        w: &Vector4<T>,
    ) -> Option<(T, T)> {
        let mut line = LineInterval::new();
        for (k, (row, rhs)) in self.rows.iter().zip(call.rhs.iter()).enumerate() {
            if call.enabled.contains(k) && !line.constrain((row * w)[0], (row * u0)[0] - *rhs) {
                return None;
            }
        }
        line.interval()
    }

    /// Tolerance for "active" and for feasibility checks: `10³ ε (1 + ‖u‖∞)`.
    pub fn tolerance(&self, u: &Vector4<T>) -> T {
        T::default_epsilon() * c(1e3) * (T::one() + crate::scalar::amax(u))
    }

    /// Whether `u` satisfies every constraint (without offsets) within `tol`.
    pub fn is_feasible(&self, u: &Vector4<T>, tol: T) -> bool {
        self.slacks(u).iter().all(|s| *s >= -tol)
    }

    /// Whether `u` satisfies every row of one call within `tol`.
    pub fn is_feasible_for(&self, u: &Vector4<T>, call: &CallBounds<T>, tol: T) -> bool {
        self.call_slacks(u, call).iter().all(|s| *s >= -tol)
    }

    /// Builds the [`Allocation`] for the method's output `raw` answering `request` under
    /// `call`: the thrusts are `raw` projected onto the box (a no-op unless rounding put it
    /// outside), and everything else is measured on them.
    pub fn finish(
        &self,
        request: &Vector4<T>,
        raw: Vector4<T>,
        call: &CallBounds<T>,
        iterations: u16,
        termination: Termination,
    ) -> Allocation<T> {
        self.finish_reusing(request, raw, call, iterations, termination, None)
    }

    /// [`AllocationProblem::finish`] with the call's slacks at `raw` already known (they are
    /// reused when the projection onto the box leaves `raw` unchanged).
    pub fn finish_reusing(
        &self,
        request: &Vector4<T>,
        raw: Vector4<T>,
        call: &CallBounds<T>,
        iterations: u16,
        termination: Termination,
        raw_slacks: Option<&[T; 12]>,
    ) -> Allocation<T> {
        let u = self.bounds.clamp(&raw);
        let computed;
        let slacks = match raw_slacks {
            Some(s) if u == raw => s,
            _ => {
                computed = self.call_slacks(&u, call);
                &computed
            }
        };
        self.finish_at(request, raw, u, slacks, iterations, termination)
    }

    /// [`AllocationProblem::finish`] for thrusts `u` already in the box (`raw` projected, or
    /// `raw` itself when its box slacks are non-negative) with their call slacks.
    pub(crate) fn finish_at(
        &self,
        request: &Vector4<T>,
        raw: Vector4<T>,
        u: Vector4<T>,
        slacks: &[T; 12],
        iterations: u16,
        termination: Termination,
    ) -> Allocation<T> {
        let achieved = self.mixer * u;
        let mut shortfall = request - achieved;
        if !self.thrust_commanded {
            shortfall[0] = T::zero();
        }
        // √ε · 10 (a constant: the root is not taken per call).
        let exact_tol = T::SQRT_EPSILON * c(10.0);
        let mut axes = AxisSet::EMPTY;
        for k in 0..4 {
            if !(shortfall[k].abs() <= exact_tol * (T::one() + request[k].abs())) {
                axes = axes.with(k);
            }
        }
        let tol = self.tolerance(&u);
        // The box rows always apply; a disabled folding row has slack +∞ (never active).
        let mut active_bits = 0u16;
        let mut violated_bits = 0u8;
        let mut worst = c::<T>(f64::INFINITY);
        for i in 0..4 {
            if slacks[i].abs() <= tol {
                active_bits |= 1 << i;
            }
            if slacks[i + 4].abs() <= tol {
                active_bits |= 1 << (i + 4);
            }
            let s = slacks[i + 8];
            if s.abs() <= tol {
                active_bits |= 1 << (i + 8);
            }
            worst = s.smaller(worst);
            if s < -tol {
                violated_bits |= 1 << i;
            }
        }
        let active = ConstraintSet::from_bits(active_bits);
        let folding_violated = ArmSet::from_bits(violated_bits);
        Allocation {
            thrusts: u,
            raw_thrusts: raw,
            achieved,
            shortfall,
            status: if axes.is_empty() {
                Status::Exact
            } else {
                Status::Reduced { axes }
            },
            termination,
            iterations,
            active,
            folding_violated,
            holding_shortfall: (-worst).larger(T::zero()),
            margin_relaxed: self.margin_relaxed,
        }
    }

    /// The answer to a non-finite request (or non-finite offsets): the safe thrusts.
    pub fn non_finite(&self) -> Allocation<T> {
        let call = self.call_bounds(&FoldingOffsets::none());
        let request = self.mixer * self.safe_thrusts;
        let mut a = self.finish(&request, self.safe_thrusts, &call, 0, Termination::NotRun);
        a.status = Status::NonFiniteRequest;
        a.shortfall = Vector4::zeros();
        a
    }
}

/// Whether every component is finite ([`crate::scalar::all_finite`]).
#[inline(always)]
pub fn is_finite_request<T: Real>(v: &Vector4<T>) -> bool {
    crate::scalar::all_finite(v.iter().copied())
}

/// The null vector of a 3×4 matrix of rank 3 by cofactors (a generalised cross product),
/// scaled to `Σ n = 1` (or unit length when its entries sum to zero).
fn null_vector<T: Real>(m: &nalgebra::Matrix3x4<T>) -> Option<Vector4<T>> {
    let n = crate::mixer::cofactors(m);
    let norm = crate::scalar::norm(&n);
    if !(norm > T::zero()) {
        return None;
    }
    let sum = n.sum();
    if sum.abs() > norm * c(1e-6) {
        Some(n / sum)
    } else {
        Some(n / norm)
    }
}

/// Sets entries below `10³ ε max|x|` to exactly zero (rounding noise of structural zeros).
fn snap_structural_zeros<T: Real>(m: Matrix4<T>) -> Matrix4<T> {
    let scale = crate::scalar::amax(&m);
    let tiny = scale * T::default_epsilon() * c(1e3);
    m.map(|x| if x.abs() <= tiny { T::zero() } else { x })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(cfg: Configuration) -> AllocationProblem<f64> {
        AllocationProblem::new(
            &VehicleModel::experimental(),
            cfg,
            &AllocationSettings::default(),
        )
        .unwrap()
    }

    #[test]
    fn four_arms_coordinates_separate_collective_thrust_from_torque() {
        let p = problem(Configuration::FourArmsFolded);
        assert!(!p.thrust_commanded);
        // M B = [0 | torque identity]: the collective produces no wrench.
        let expected = Matrix4::new(
            0.0, 0.0, 0.0, 0.0, //
            0.0, 1.0, 0.0, 0.0, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        assert!(
            (p.mixer_basis - expected).amax() < 1e-12,
            "{}",
            p.mixer_basis
        );
        assert!((p.basis.column(0).sum() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn safe_thrusts_hover_unfolded_and_are_feasible_everywhere() {
        for cfg in Configuration::ALL {
            let p = problem(cfg);
            assert!(
                p.is_feasible(&p.safe_thrusts, 1e-12),
                "{cfg}: {}",
                p.safe_thrusts
            );
        }
        let p = problem(Configuration::Unfolded);
        assert!((p.safe_thrusts - Vector4::repeat(0.624 * 9.81 / 4.0)).amax() < 1e-12);
    }

    #[test]
    fn unreachable_margins_are_refused_naming_the_margin_unless_relaxation_is_asked_for() {
        // 1 N m is above every configuration's zero-torque holding torque (unfolded: 0.088 at
        // hover, 0.45 at full thrust); 100 N and f64::MAX are beyond every propeller's range.
        let model = VehicleModel::<f64>::experimental();
        let cases = [
            (0.0, 1.0, "allocation.folding_margin", 1.0),
            (0.0, f64::MAX, "allocation.folding_margin", f64::MAX),
            (100.0, 0.0, "allocation.idle_margin", 100.0),
            (f64::MAX, 0.0, "allocation.idle_margin", f64::MAX),
            // Both unreachable: the idle margin is named (it fails even with δ = 0).
            (f64::MAX, f64::MAX, "allocation.idle_margin", f64::MAX),
            // Within f_max but not within −f_min: only configurations with reversed
            // propellers refuse it (below).
            (5.0, 0.0, "allocation.idle_margin", 5.0),
        ];
        for cfg in Configuration::ALL {
            for (idle, delta, field, value) in cases {
                let mut settings = AllocationSettings {
                    idle_margin: idle,
                    folding_margin: delta,
                    relax_unreachable_margins: false,
                };
                let refused = AllocationProblem::new(&model, cfg, &settings);
                if idle == 5.0 && cfg == Configuration::Unfolded {
                    // Every unfolded propeller is forward: [5, 7.8] N meets zero torque.
                    assert!(!refused.unwrap().margin_relaxed);
                    continue;
                }
                let e = refused.unwrap_err();
                assert_eq!(
                    e,
                    AllocationError::UnreachableMargin {
                        configuration: cfg,
                        field,
                        value
                    },
                    "{cfg} idle {idle} δ {delta}"
                );
                let text = e.to_string();
                assert!(text.contains(field) && text.contains(cfg.name()), "{text}");
                settings.relax_unreachable_margins = true;
                let p = AllocationProblem::new(&model, cfg, &settings).unwrap();
                assert!(p.margin_relaxed, "{cfg}");
                assert_eq!(p.folding_margin, 0.0);
                let plain = problem(cfg);
                assert_eq!(p.bounds, plain.bounds, "{cfg}: the idle margin relaxed too");
                assert_eq!(p.safe_thrusts, plain.safe_thrusts);
            }
            // A reachable margin is flown as asked, relaxation allowed or not.
            for relax in [false, true] {
                let p = AllocationProblem::new(
                    &model,
                    cfg,
                    &AllocationSettings {
                        idle_margin: 0.2,
                        folding_margin: 0.02,
                        relax_unreachable_margins: relax,
                    },
                )
                .unwrap();
                assert!(!p.margin_relaxed && p.folding_margin == 0.02, "{cfg}");
            }
        }
        // Explicit bounds that admit no zero-torque thrusts name the bounds.
        let mut b = problem(Configuration::Unfolded).bounds;
        b.lower[0] = 7.0;
        b.upper[1] = 1.0;
        assert!(matches!(
            AllocationProblem::with_bounds(&model, Configuration::Unfolded, b, 0.0),
            Err(AllocationError::UnreachableMargin {
                field: "thrust_bounds",
                ..
            })
        ));
    }

    #[test]
    fn negative_margins_are_misuse_naming_the_setting() {
        let settings = AllocationSettings {
            idle_margin: -1.0,
            ..AllocationSettings::default()
        };
        let e = AllocationProblem::new(
            &VehicleModel::<f64>::experimental(),
            Configuration::Unfolded,
            &settings,
        )
        .unwrap_err();
        let AllocationError::Setting(p) = e else {
            panic!("{e:?}")
        };
        assert_eq!(p.field, "allocation.idle_margin");
        assert_eq!(p.value, -1.0);
        assert!(core::error::Error::source(&e).is_some());
    }

    #[test]
    fn the_reach_of_the_unfolded_yaw_is_four_propellers_at_full_thrust_times_kappa() {
        // Unfolded, B⁻¹ = M: R_3 = Σ_j |M_3j| f_max = 4 κ⁺ f_max (eq:unfoldedMmixer).
        let p = problem(Configuration::Unfolded);
        assert!(
            (p.reach[3] - 4.0 * 0.0172 * 7.8).abs() < 1e-12,
            "{}",
            p.reach
        );
        assert!((p.reach[0] - 4.0 * 7.8).abs() < 1e-12);
        // Beyond reach: clamped, roll and pitch scaled together.
        let r = p.within_reach(&Vector4::new(
            1e300,
            3.0 * p.reach[1],
            -1.5 * p.reach[1],
            -1e9,
        ));
        assert_eq!(r[0], p.reach[0]);
        assert_eq!(r[3], -p.reach[3]);
        assert!((r[1] / r[2] + 2.0).abs() < 1e-12 && r[1].abs() <= p.reach[1] * (1.0 + 1e-15));
        let inside = Vector4::new(6.0, 0.1, -0.1, 0.01);
        assert_eq!(p.within_reach(&inside), inside);
    }

    #[test]
    fn a_request_is_finite_exactly_when_every_component_is() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..4 {
                let mut v = Vector4::new(1.0, -f64::MAX, f64::MAX, -0.0);
                v[k] = bad;
                assert!(!is_finite_request(&v), "{v}");
                let v32: Vector4<f32> = v.map(|x| x as f32);
                assert!(!is_finite_request(&v32));
            }
        }
        assert!(is_finite_request(&Vector4::new(
            f64::MAX,
            -f64::MAX,
            5e-324,
            -0.0
        )));
        assert!(is_finite_request(&Vector4::new(
            f32::MAX,
            -f32::MAX,
            1e-45,
            0.0
        )));
    }

    #[test]
    fn call_slacks_are_the_rows_times_u_minus_the_right_hand_sides() {
        // `call_slacks` uses the rows' structure; `slacks` the rows themselves.
        for cfg in Configuration::ALL {
            let p = problem(cfg);
            let call = p.call_bounds(&FoldingOffsets::none());
            for u in [
                Vector4::new(1.0, -2.0, 3.5, 0.25),
                Vector4::new(-7.0, 7.8, 0.0, -0.3),
            ] {
                let general = p.slacks(&u);
                let fast = p.call_slacks(&u, &call);
                for k in 0..12 {
                    if call.enabled.contains(k) {
                        assert!((general[k] - fast[k]).abs() < 1e-12, "{cfg} row {k}");
                    } else {
                        assert_eq!(fast[k], f64::INFINITY);
                    }
                }
            }
        }
    }

    #[test]
    fn the_structured_segment_interval_is_the_rows_interval() {
        let mut unit = crate::scalar::test_numbers(0x1234_5678_9abc_def1u64);
        let mut some = 0;
        for cfg in Configuration::ALL {
            let p = problem(cfg);
            for held in [ArmSet::ALL, ArmSet::from_flags([true, false, true, false])] {
                let call = p.call_bounds(&FoldingOffsets {
                    offsets: Vector4::new(0.001, 0.0, 0.002, 0.0),
                    held,
                });
                for _ in 0..500 {
                    let u0 = p.safe_thrusts + Vector4::from_fn(|_, _| unit() * 0.5);
                    let w = Vector4::from_fn(|_, _| unit() * 8.0);
                    let fast = p.segment_interval(&call, &u0, &w);
                    assert_eq!(fast, p.segment_interval_by_rows(&call, &u0, &w), "{cfg}");
                    some += usize::from(fast.is_some());
                }
            }
        }
        assert!(some > 1000, "{some}");
    }

    #[test]
    fn offsets_shift_the_held_arms_rows_and_release_the_others() {
        let p = problem(Configuration::Unfolded);
        let call = p.call_bounds(&FoldingOffsets {
            offsets: Vector4::new(0.001, 0.002, 0.003, 0.004),
            held: ArmSet::from_flags([true, false, true, false]),
        });
        assert_eq!(call.rhs[8], 0.001);
        assert_eq!(call.rhs[10], 0.003);
        assert!(!call.enabled.contains(9) && !call.enabled.contains(11));
        assert_eq!(call.enabled.len(), 10);
        let conventional = p.without_folding_bounds();
        assert!(conventional
            .call_bounds(&FoldingOffsets::none())
            .enabled
            .folding()
            .is_empty());
    }
}
