//! What an allocator returns: the thrusts, the wrench they produce, and what happened —
//! [`Status`] (what became of the request) and [`Termination`] (how the method ended).

use nalgebra::Vector4;

/// A set of command axes `(f_Σ, τ_x, τ_y, τ_z)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct AxisSet(u8);

impl AxisSet {
    /// No axis.
    pub const EMPTY: AxisSet = AxisSet(0);
    /// Total thrust `f_Σ`.
    pub const F_SIGMA: AxisSet = AxisSet(1);
    /// Roll torque `τ_x`.
    pub const TAU_X: AxisSet = AxisSet(2);
    /// Pitch torque `τ_y`.
    pub const TAU_Y: AxisSet = AxisSet(4);
    /// Yaw torque `τ_z`.
    pub const TAU_Z: AxisSet = AxisSet(8);
    /// Short names of the axes, in order.
    pub const NAMES: [&'static str; 4] = ["f_sigma", "tau_x", "tau_y", "tau_z"];

    /// Whether axis `k` (0..4) is in the set.
    pub const fn contains(self, k: usize) -> bool {
        k < 4 && self.0 & (1 << k) != 0
    }
    /// The set with axis `k` (0..4) added.
    pub const fn with(self, k: usize) -> Self {
        if k < 4 {
            AxisSet(self.0 | (1 << k))
        } else {
            self
        }
    }
    /// The union.
    pub const fn union(self, other: AxisSet) -> Self {
        AxisSet(self.0 | other.0)
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The axes in the set, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..4).filter(move |k| self.contains(*k))
    }
}

/// A set of arms (0-based indices 0..4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ArmSet(u8);

impl ArmSet {
    /// No arm.
    pub const NONE: ArmSet = ArmSet(0);
    /// The set as bits (bit `i`: arm `i`).
    pub(crate) const fn bits(self) -> u8 {
        self.0
    }

    /// The arms whose bits (`1 << i`) are set in `bits` (higher bits ignored).
    pub(crate) const fn from_bits(bits: u8) -> Self {
        ArmSet(bits & 0x0f)
    }
    /// All four arms.
    pub const ALL: ArmSet = ArmSet(0x0f);

    /// The arms whose flags are set.
    pub const fn from_flags(flags: [bool; 4]) -> Self {
        ArmSet(
            flags[0] as u8 | (flags[1] as u8) << 1 | (flags[2] as u8) << 2 | (flags[3] as u8) << 3,
        )
    }
    /// Whether arm `i` (0-based) is in the set.
    pub const fn contains(self, i: usize) -> bool {
        i < 4 && self.0 & (1 << i) != 0
    }
    /// The set with arm `i` added.
    pub const fn with(self, i: usize) -> Self {
        if i < 4 {
            ArmSet(self.0 | (1 << i))
        } else {
            self
        }
    }
    /// The set without arm `i`.
    pub const fn without(self, i: usize) -> Self {
        if i < 4 {
            ArmSet(self.0 & !(1 << i))
        } else {
            self
        }
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Number of arms in the set.
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    /// The arms in the set, ascending (0-based).
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..4).filter(move |i| self.contains(*i))
    }
}

/// A set of the twelve allocation constraints: `0..4` lower thrust bounds `u_i ≥ u_lo,i`,
/// `4..8` upper thrust bounds `u_i ≤ u_hi,i`, `8..12` folding bounds `G_i u ≥ c_i + δ`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ConstraintSet(u16);

impl ConstraintSet {
    /// Number of constraints.
    pub const COUNT: usize = 12;
    /// The set of the rows whose bits (`1 << k`) are set in `bits` (higher bits ignored).
    pub(crate) const fn from_bits(bits: u16) -> Self {
        ConstraintSet(bits & 0x0fff)
    }
    /// The rows as bits `1 << k`.
    pub(crate) const fn bits(self) -> u16 {
        self.0
    }
    /// No constraint.
    pub const EMPTY: ConstraintSet = ConstraintSet(0);

    /// Whether constraint `k` is in the set.
    pub const fn contains(self, k: usize) -> bool {
        k < Self::COUNT && self.0 & (1 << k) != 0
    }
    /// The set with constraint `k` added.
    pub const fn with(self, k: usize) -> Self {
        if k < Self::COUNT {
            ConstraintSet(self.0 | (1 << k))
        } else {
            self
        }
    }
    /// The set with constraint `k` removed.
    pub const fn without(self, k: usize) -> Self {
        if k < Self::COUNT {
            ConstraintSet(self.0 & !(1 << k))
        } else {
            self
        }
    }
    /// Number of constraints in the set.
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The propellers whose lower thrust bound is in the set.
    pub const fn lower_thrust(self) -> ArmSet {
        ArmSet((self.0 & 0x0f) as u8)
    }
    /// The propellers whose upper thrust bound is in the set.
    pub const fn upper_thrust(self) -> ArmSet {
        ArmSet(((self.0 >> 4) & 0x0f) as u8)
    }
    /// The propellers with either thrust bound in the set.
    pub const fn thrust(self) -> ArmSet {
        ArmSet(self.lower_thrust().0 | self.upper_thrust().0)
    }
    /// The arms whose folding bound is in the set.
    pub const fn folding(self) -> ArmSet {
        ArmSet(((self.0 >> 8) & 0x0f) as u8)
    }
    /// The indices in the set, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..Self::COUNT).filter(move |k| self.contains(*k))
    }
    /// Human-readable name of constraint `k` (e.g. `"u3>=lo"`, `"fold2"`).
    pub fn name(k: usize) -> &'static str {
        const NAMES: [&str; 12] = [
            "u1>=lo", "u2>=lo", "u3>=lo", "u4>=lo", "u1<=hi", "u2<=hi", "u3<=hi", "u4<=hi",
            "fold1", "fold2", "fold3", "fold4",
        ];
        NAMES.get(k).copied().unwrap_or("?")
    }
}

/// What became of the request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// The request was met: `M u = v` on every commanded axis (to the allocator's tolerance).
    Exact,
    /// Some axes gave way to keep the bounds; [`Allocation::shortfall`] says by how much.
    Reduced {
        /// The axes that gave way.
        axes: AxisSet,
    },
    /// The request held NaN or infinity; the allocator's safe thrusts were returned.
    NonFiniteRequest,
}

impl core::fmt::Display for Status {
    /// `exact`, `reduced(f_sigma,tau_z)`, `non_finite_request`.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Status::Exact => f.write_str("exact"),
            Status::NonFiniteRequest => f.write_str("non_finite_request"),
            Status::Reduced { axes } => {
                f.write_str("reduced(")?;
                for (n, k) in axes.iter().enumerate() {
                    if n > 0 {
                        f.write_str(",")?;
                    }
                    f.write_str(AxisSet::NAMES[k])?;
                }
                f.write_str(")")
            }
        }
    }
}

/// How the allocation method ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Termination {
    /// A closed-form method (pseudoinverse, hierarchical clamp): nothing to iterate.
    ClosedForm,
    /// An iterative solver converged: the thrusts are optimal to its tolerances.
    Optimal,
    /// The iteration limit was reached. The thrusts are feasible (the solver's last point
    /// pulled back into the feasible set) but not optimal.
    IterationLimit,
    /// The folding bounds `G u ⪰ c + δ` cannot be met anywhere in the thrust box (large
    /// per-call offsets `c`, or a margin too large for the request's state): the thrusts
    /// maximise the smallest holding margin `min_i (G_i u − c_i)` instead, and
    /// [`Allocation::holding_shortfall`] says by how much it stays below `δ`.
    MarginsUnreachable,
    /// The solver ended optimal in its own arithmetic but its thrusts broke a bound beyond the
    /// stated tolerance (a problem too ill-conditioned for the scalar type, such as a tiny
    /// `λ` in `f32` with four arms folded): they were pulled back into the feasible set, as at
    /// the iteration limit.
    Inaccurate,
    /// An external solver failed (Clarabel reported neither a solution nor infeasibility);
    /// the hierarchical clamp's thrusts were returned.
    SolverFailed,
    /// The request was not finite; the safe thrusts were returned.
    NotRun,
}

impl Termination {
    /// Short label for reports: `closed_form`, `optimal`, `iteration_limit`,
    /// `margins_unreachable`, `inaccurate`, `solver_failed`, `not_run`.
    pub const fn label(self) -> &'static str {
        match self {
            Termination::ClosedForm => "closed_form",
            Termination::Optimal => "optimal",
            Termination::IterationLimit => "iteration_limit",
            Termination::MarginsUnreachable => "margins_unreachable",
            Termination::Inaccurate => "inaccurate",
            Termination::SolverFailed => "solver_failed",
            Termination::NotRun => "not_run",
        }
    }
}

impl core::fmt::Display for Termination {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.label())
    }
}

/// Four propeller thrusts and what they achieve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<T> {
    /// `u`: propeller thrusts, N (negative for reversed propellers); always inside the thrust
    /// box.
    pub thrusts: Vector4<T>,
    /// The method's own output before the final projection onto the thrust box: equal to
    /// [`Allocation::thrusts`] unless rounding put it (slightly) outside. Tests check the
    /// bounds on this, so that a wrong method cannot hide behind the projection.
    pub raw_thrusts: Vector4<T>,
    /// `M u`: the total thrust (N) and torque (N m, frame `B`) the thrusts produce.
    pub achieved: Vector4<T>,
    /// `v − M u` on the commanded axes (zero on `f_Σ` with four arms folded, where it is not
    /// commanded); zero for a non-finite request.
    pub shortfall: Vector4<T>,
    /// What became of the request.
    pub status: Status,
    /// How the method ended.
    pub termination: Termination,
    /// Iterations of an iterative solver (0 for closed-form allocators).
    pub iterations: u16,
    /// Constraints active at `u` (within the allocator's tolerance).
    pub active: ConstraintSet,
    /// Arms whose folding bound `G_i u ≥ c_i + δ` is violated by the output beyond the
    /// tolerance (only the pseudoinverse, which does not enforce them, and an unreachable
    /// margin can report any).
    pub folding_violated: ArmSet,
    /// How far the smallest holding margin `min_i (G_i u − c_i)` over the held arms stays
    /// below `δ`, N m (0 when every folding bound holds).
    pub holding_shortfall: T,
    /// The requested folding margin δ or idle margin could not be met at zero torque when
    /// the problem was built and both were relaxed to 0: the answer keeps neither (set only
    /// when [`AllocationSettings::relax_unreachable_margins`](super::AllocationSettings)
    /// asked for it; otherwise such margins are refused at construction).
    pub margin_relaxed: bool,
}

impl<T: PartialEq> Allocation<T> {
    /// Propellers whose thrust differs from its raw thrust: the pseudoinverse's unconstrained
    /// thrusts clipped to their bounds; for the allocators that enforce the bounds only
    /// rounding (the final projection, the clamp's repair) can put one here. Derived from the
    /// two thrust vectors, so the call does not pay for it.
    pub fn clipped(&self) -> ArmSet {
        ArmSet::from_flags(core::array::from_fn(|i| {
            self.thrusts[i] != self.raw_thrusts[i]
        }))
    }
}
