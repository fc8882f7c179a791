//! The data every allocator works on: one configuration's mixer, folding bounds and
//! per-propeller bounds, and the coordinates the allocators share.
//!
//! Constraints (twelve rows `a_k · u ≥ b_k`): lower thrust bounds `u_i ≥ u_lo,i` (rows 0..4),
//! upper thrust bounds `−u_i ≥ −u_hi,i` (rows 4..8), folding bounds `G_i u ≥ δ` (rows 8..12).
//! Per-propeller bounds come from [`ThrustBounds::for_configuration`]: forward propellers
//! `[idle, f_max]`, reversed ones `[f_min, −idle]`, so no propeller crosses zero in flight.
//!
//! **Coordinates.** Every allocator writes the thrusts as `u = B w`. Where `M` is invertible
//! `B = M⁻¹` and `w` is the wrench `(f_Σ, τ)` itself, so the constraints become the paper's
//! command-space bounds (`eq:thrustLimsAsCtrlInputs`, `eq:foldingLimitIneqs`). With four arms
//! folded `M`'s first row is zero; then `B = [n, M_τ⁺]` with `n` the null vector of `M_τ`
//! scaled to `Σ n = 1`, so `w_0` is the collective thrust `Σ u` (which produces no wrench) and
//! `w_{1..3}` the torque. In that configuration the request's first component is read as the
//! desired collective `Σ u` by the pseudoinverse and the hierarchical clamp (0: minimum norm);
//! the QP ignores it and uses its `u_ref`.

use nalgebra::{Matrix4, RowVector4, Vector4};

use crate::configuration::Configuration;
use crate::model::VehicleModel;
use crate::scalar::{c, to_f64, Real};
use crate::thrust_bounds::{feasible_interval, ThrustBounds};

use super::outcome::{Allocation, AxisSet, ConstraintSet, Status};

/// Settings shared by every allocator of a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationSettings<T> {
    /// Idle margin: forward propellers stay at or above it, reversed ones at or below its
    /// negative, N (≥ 0; default 0).
    pub idle_margin: T,
    /// `δ`: every hinge must hold at least this torque, `G u ⪰ δ 1`, N m (≥ 0; default 0).
    pub folding_margin: T,
}

impl<T: Real> Default for AllocationSettings<T> {
    fn default() -> Self {
        AllocationSettings {
            idle_margin: T::zero(),
            folding_margin: T::zero(),
        }
    }
}

/// Misuse of the allocation API (never raised by a request, only by set-up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AllocationError {
    /// A setting is NaN or infinite.
    NonFiniteSetting {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A setting that must be non-negative (or positive) is not.
    SettingOutOfRange {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The vehicle model has no such configuration (the payload configuration of a vehicle
    /// without payload).
    MissingConfiguration(Configuration),
    /// The torque rows of the mixer have no one-dimensional null space although `M` is
    /// singular (the configuration cannot be allocated).
    DegenerateMixer(Configuration),
    /// The bounds admit no thrusts at all (lower above upper).
    EmptyBounds,
}

impl core::fmt::Display for AllocationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            AllocationError::NonFiniteSetting { field, value } => {
                write!(f, "{field} = {value}: must be finite")
            }
            AllocationError::SettingOutOfRange { field, value } => {
                write!(f, "{field} = {value}: out of range")
            }
            AllocationError::MissingConfiguration(c) => {
                write!(f, "the vehicle has no configuration {c}")
            }
            AllocationError::DegenerateMixer(c) => {
                write!(f, "configuration {c}: mixer has no usable null space")
            }
            AllocationError::EmptyBounds => write!(f, "thrust bounds are empty"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for AllocationError {}

/// Checks a finite, non-negative setting.
pub(crate) fn non_negative_setting<T: Real>(
    field: &'static str,
    value: T,
) -> Result<(), AllocationError> {
    let v = to_f64(value);
    if !v.is_finite() {
        return Err(AllocationError::NonFiniteSetting { field, value: v });
    }
    if v < 0.0 {
        return Err(AllocationError::SettingOutOfRange { field, value: v });
    }
    Ok(())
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
    /// `M B`: the wrench produced by coordinates (the identity where `M` is invertible).
    pub mixer_basis: Matrix4<T>,
    /// `G` (4×4), thrust-space folding bounds.
    pub folding: Matrix4<T>,
    /// Per-propeller bounds in effect.
    pub bounds: ThrustBounds<T>,
    /// `δ` in effect, N m.
    pub folding_margin: T,
    /// The requested `δ` or idle margin could not be met at zero torque and was relaxed to 0.
    pub margin_relaxed: bool,
    /// Whether `f_Σ` is commanded (false with four arms folded).
    pub thrust_commanded: bool,
    /// A feasible zero-torque output, returned for a non-finite request.
    pub safe_thrusts: Vector4<T>,
    /// `a_k` in thrust space.
    pub rows: [RowVector4<T>; 12],
    /// `a_k B`, the same rows in coordinates.
    pub rows_in_coordinates: [RowVector4<T>; 12],
    /// `b_k`.
    pub rhs: [T; 12],
}

impl<T: Real> AllocationProblem<T> {
    /// The problem of `configuration` with the configuration's own thrust bounds.
    pub fn new(
        model: &VehicleModel<T>,
        configuration: Configuration,
        settings: &AllocationSettings<T>,
    ) -> Result<Self, AllocationError> {
        non_negative_setting("idle_margin", settings.idle_margin)?;
        non_negative_setting("folding_margin", settings.folding_margin)?;
        let prop = &model.params.propeller;
        let bounds = ThrustBounds::for_configuration(configuration, prop, settings.idle_margin);
        let relaxed = ThrustBounds::for_configuration(configuration, prop, T::zero());
        Self::with_bounds(
            model,
            configuration,
            bounds,
            relaxed,
            settings.folding_margin,
        )
    }

    /// The problem with explicit thrust bounds; `fallback_bounds` replace them (and `δ` is
    /// set to 0) if no zero-torque thrusts satisfy them.
    pub fn with_bounds(
        model: &VehicleModel<T>,
        configuration: Configuration,
        bounds: ThrustBounds<T>,
        fallback_bounds: ThrustBounds<T>,
        folding_margin: T,
    ) -> Result<Self, AllocationError> {
        non_negative_setting("folding_margin", folding_margin)?;
        for b in [&bounds, &fallback_bounds] {
            for i in 0..4 {
                non_negative_setting("thrust_bounds", b.upper[i] - b.lower[i])
                    .map_err(|_| AllocationError::EmptyBounds)?;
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
        let weight = model.params.gravity * cfg.geometry.total_mass;
        let safe_target = if thrust_commanded {
            weight
        } else {
            model.params.propeller.thrust_design_reverse * c(4.0)
        };
        let folding = cfg.folding_bounds.thrust_space;
        let direction = basis.column(0).into_owned();
        let mut problem = AllocationProblem {
            configuration,
            mixer,
            basis,
            mixer_basis,
            folding,
            bounds,
            folding_margin,
            margin_relaxed: false,
            thrust_commanded,
            safe_thrusts: Vector4::zeros(),
            rows: [RowVector4::zeros(); 12],
            rows_in_coordinates: [RowVector4::zeros(); 12],
            rhs: [T::zero(); 12],
        };
        let zero_torque = |b: &ThrustBounds<T>, delta: T| {
            feasible_interval(b, Some(&folding), delta, &Vector4::zeros(), &direction)
        };
        let interval = match zero_torque(&bounds, folding_margin) {
            Some(iv) => iv,
            None => {
                problem.margin_relaxed = true;
                problem.folding_margin = T::zero();
                problem.bounds = fallback_bounds;
                zero_torque(&fallback_bounds, T::zero()).unwrap_or((T::zero(), T::zero()))
            }
        };
        let t = safe_target.max(interval.0).min(interval.1);
        problem.safe_thrusts = problem.bounds.clamp(&(direction * t));
        problem.build_rows();
        Ok(problem)
    }

    /// The conventional quadcopter's problem (the paper's baseline in `sec:figEight`): the same
    /// mixer and thrust box, no folding bounds. `G` becomes zero and the folding rows the
    /// vacuous `0 · u ≥ −1`, so no allocator enforces them or reports them active.
    pub fn without_folding_bounds(mut self) -> Self {
        self.folding = Matrix4::zeros();
        self.folding_margin = T::zero();
        self.build_rows();
        for k in 8..12 {
            self.rhs[k] = -T::one();
        }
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
    }

    /// Slack `a_k · u − b_k` of every constraint (negative: violated).
    pub fn slacks(&self, u: &Vector4<T>) -> [T; 12] {
        core::array::from_fn(|k| (self.rows[k] * u)[0] - self.rhs[k])
    }

    /// Tolerance for "active" and for feasibility checks: `10³ ε (1 + ‖u‖∞)`.
    pub fn tolerance(&self, u: &Vector4<T>) -> T {
        T::default_epsilon() * c(1e3) * (T::one() + u.amax())
    }

    /// Whether `u` satisfies every constraint within `tol`.
    pub fn is_feasible(&self, u: &Vector4<T>, tol: T) -> bool {
        self.slacks(u).iter().all(|s| *s >= -tol)
    }

    /// Builds the [`Allocation`] for thrusts `u` answering `request`.
    pub fn finish(&self, request: &Vector4<T>, u: Vector4<T>, iterations: u16) -> Allocation<T> {
        let achieved = self.mixer * u;
        let mut shortfall = request - achieved;
        if !self.thrust_commanded {
            shortfall[0] = T::zero();
        }
        let exact_tol = T::default_epsilon().sqrt() * c(10.0);
        let mut axes = AxisSet::default();
        for k in 0..4 {
            if shortfall[k].abs() > exact_tol * (T::one() + request[k].abs()) {
                axes = axes.with(k);
            }
        }
        let tol = self.tolerance(&u);
        let slacks = self.slacks(&u);
        let mut active = ConstraintSet::default();
        let mut folding_violated = 0u8;
        for (k, s) in slacks.iter().enumerate() {
            if s.abs() <= tol {
                active = active.with(k);
            }
            if k >= 8 && *s < -tol {
                folding_violated |= 1 << (k - 8);
            }
        }
        Allocation {
            thrusts: u,
            achieved,
            shortfall,
            status: if axes.is_empty() {
                Status::Exact
            } else {
                Status::Reduced { axes }
            },
            iterations,
            active,
            clipped: 0,
            folding_violated,
            iteration_limit: false,
            margin_relaxed: self.margin_relaxed,
        }
    }

    /// The answer to a non-finite request: the safe thrusts.
    pub fn non_finite(&self) -> Allocation<T> {
        let mut a = self.finish(&(self.mixer * self.safe_thrusts), self.safe_thrusts, 0);
        a.status = Status::NonFiniteRequest;
        a.shortfall = Vector4::zeros();
        a
    }
}

/// Whether every component is finite.
pub fn is_finite_request<T: Real>(v: &Vector4<T>) -> bool {
    v.iter().all(|x| to_f64(*x).is_finite())
}

/// The null vector of a 3×4 matrix of rank 3 by cofactors (a generalised cross product),
/// scaled to `Σ n = 1` (or unit length when its entries sum to zero).
fn null_vector<T: Real>(m: &nalgebra::Matrix3x4<T>) -> Option<Vector4<T>> {
    let minor = |skip: usize| {
        let cols: [usize; 3] = match skip {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        };
        nalgebra::Matrix3::from_columns(&[
            m.column(cols[0]).into_owned(),
            m.column(cols[1]).into_owned(),
            m.column(cols[2]).into_owned(),
        ])
        .determinant()
    };
    let n = Vector4::new(minor(0), -minor(1), minor(2), -minor(3));
    let norm = n.norm();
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
    let scale = m.amax();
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
    fn an_unreachable_folding_margin_is_relaxed_and_reported() {
        let settings = AllocationSettings {
            idle_margin: 0.0,
            folding_margin: 10.0,
        };
        let p = AllocationProblem::new(
            &VehicleModel::experimental(),
            Configuration::Unfolded,
            &settings,
        )
        .unwrap();
        assert!(p.margin_relaxed);
        assert_eq!(p.folding_margin, 0.0);
    }

    #[test]
    fn negative_margins_are_misuse() {
        let settings = AllocationSettings {
            idle_margin: -1.0,
            folding_margin: 0.0,
        };
        let e = AllocationProblem::new(
            &VehicleModel::<f64>::experimental(),
            Configuration::Unfolded,
            &settings,
        );
        assert!(matches!(
            e,
            Err(AllocationError::SettingOutOfRange {
                field: "idle_margin",
                ..
            })
        ));
    }
}
