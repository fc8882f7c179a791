//! What an allocator returns: the thrusts, the wrench they produce, and what happened.

use nalgebra::Vector4;

/// A set of command axes `(f_Σ, τ_x, τ_y, τ_z)`, as bits 0..3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct AxisSet(pub u8);

impl AxisSet {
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
    pub fn contains(self, k: usize) -> bool {
        self.0 & (1 << k) != 0
    }
    /// The set with axis `k` added.
    pub fn with(self, k: usize) -> Self {
        AxisSet(self.0 | (1 << k))
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// A set of the twelve allocation constraints, as bits: `0..4` lower thrust bounds
/// `u_i ≥ u_lo,i`, `4..8` upper thrust bounds `u_i ≤ u_hi,i`, `8..12` folding bounds
/// `G_i u ≥ δ`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ConstraintSet(pub u16);

impl ConstraintSet {
    /// Number of constraints.
    pub const COUNT: usize = 12;

    /// Whether constraint `k` is in the set.
    pub fn contains(self, k: usize) -> bool {
        self.0 & (1 << k) != 0
    }
    /// The set with constraint `k` added.
    pub fn with(self, k: usize) -> Self {
        ConstraintSet(self.0 | (1 << k))
    }
    /// The set with constraint `k` removed.
    pub fn without(self, k: usize) -> Self {
        ConstraintSet(self.0 & !(1 << k))
    }
    /// Number of constraints in the set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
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

/// The outcome of one allocation.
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

impl Status {
    /// Short label: `exact`, `reduced(tau_z,f_sigma)`, `non_finite_request`.
    #[cfg(feature = "std")]
    pub fn label(&self) -> String {
        match self {
            Status::Exact => "exact".to_string(),
            Status::NonFiniteRequest => "non_finite_request".to_string(),
            Status::Reduced { axes } => {
                let names: Vec<&str> = (0..4)
                    .filter(|k| axes.contains(*k))
                    .map(|k| AxisSet::NAMES[k])
                    .collect();
                format!("reduced({})", names.join(","))
            }
        }
    }
}

/// Four propeller thrusts and what they achieve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<T> {
    /// `u`: propeller thrusts, N (negative for reversed propellers).
    pub thrusts: Vector4<T>,
    /// `M u`: the total thrust (N) and torque (N m, frame `B`) the thrusts produce.
    pub achieved: Vector4<T>,
    /// `v − M u` on the commanded axes (zero on `f_Σ` with four arms folded, where it is not
    /// commanded); zero for a non-finite request.
    pub shortfall: Vector4<T>,
    /// What happened.
    pub status: Status,
    /// Iterations of an iterative solver (0 for closed-form allocators).
    pub iterations: u16,
    /// Constraints active at `u` (within the allocator's tolerance).
    pub active: ConstraintSet,
    /// Propellers whose unconstrained thrust was clipped to its bounds (pseudoinverse only).
    pub clipped: u8,
    /// Arms whose folding bound `G_i u ≥ δ` is violated by the output (only the
    /// pseudoinverse, which does not enforce them, can report any).
    pub folding_violated: u8,
    /// The iteration limit was reached; the thrusts are feasible but may not be optimal.
    pub iteration_limit: bool,
    /// The requested folding margin δ (or idle margin) could not be met and was relaxed to 0.
    pub margin_relaxed: bool,
}
