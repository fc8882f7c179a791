//! The design claims of a vehicle as exact linear programmes and exact inequalities.
//!
//! Per configuration (the locked-arm model at `ω = 0`, thrusts in the direction-restricted box
//! `lower ⪯ u ⪯ upper` of `sec:design`):
//! - **hover margin** (`eq:thrustLimitPerArm` at hover): `δ* = max δ` s.t. `M u = (m_Σ g, 0, 0, 0)`,
//!   `G u ⪰ δ 1`, the box. Hover with the folding bounds is feasible iff `δ* ≥ 0`.
//! - **hover authority** (`sec:vehicleAgility`): `max ±τ_k` s.t. `f_Σ = m_Σ g`, the other two
//!   torques zero, the box (`"thrust_only"`) and also `G u ⪰ 0` (`"with_folding"`); and
//!   `max ±f_Σ` s.t. `τ = 0`. The yaw reduction is `1 − τ_z^{with}/τ_z^{thrust only}`.
//!
//! These definitions are shared by the producer and the checker: a claim *is* its LP.

use super::exact_model::ExactConfiguration;
use super::exact_model::ExactParams;
use super::lp::Lp;
use super::rational::{int, Vector, Q};
use num_traits::Zero;

/// An axis of the hover authority: `f_Σ`, `τ_x`, `τ_y`, `τ_z` (the rows of `M`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Collective thrust `f_Σ`, N (at zero torque).
    FSigma,
    /// Roll torque, N m (at hover).
    TauX,
    /// Pitch torque, N m.
    TauY,
    /// Yaw torque, N m.
    TauZ,
}

impl Axis {
    /// Every axis, in the summary's order.
    pub const ALL: [Axis; 4] = [Axis::TauX, Axis::TauY, Axis::TauZ, Axis::FSigma];

    /// The row of `M`.
    pub fn row(self) -> usize {
        match self {
            Axis::FSigma => 0,
            Axis::TauX => 1,
            Axis::TauY => 2,
            Axis::TauZ => 3,
        }
    }

    /// `"f_sigma"`, `"tau_x"`, ...
    pub fn name(self) -> &'static str {
        match self {
            Axis::FSigma => "f_sigma",
            Axis::TauX => "tau_x",
            Axis::TauY => "tau_y",
            Axis::TauZ => "tau_z",
        }
    }

    /// From [`Axis::name`].
    pub fn from_name(s: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == s)
    }
}

/// One LP claim about a configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Claim {
    /// `δ*`.
    HoverMargin,
    /// The largest (`positive`) or most negative value of an axis at hover.
    Authority {
        /// Which axis.
        axis: Axis,
        /// Maximise (`true`) or minimise.
        positive: bool,
        /// With `G u ⪰ 0` as well as the box.
        with_folding: bool,
    },
}

impl Claim {
    /// Every claim of a configuration, in a fixed order.
    pub fn all() -> Vec<Claim> {
        let mut out = vec![Claim::HoverMargin];
        for positive in [true, false] {
            for axis in Axis::ALL {
                for with_folding in [false, true] {
                    out.push(Claim::Authority {
                        axis,
                        positive,
                        with_folding,
                    });
                }
            }
        }
        out
    }

    /// A stable key, e.g. `"hover_margin"` or `"authority/tau_z/positive/with_folding"`.
    pub fn key(&self) -> String {
        match self {
            Claim::HoverMargin => "hover_margin".into(),
            Claim::Authority {
                axis,
                positive,
                with_folding,
            } => format!(
                "authority/{}/{}/{}",
                axis.name(),
                if *positive { "positive" } else { "negative" },
                if *with_folding {
                    "with_folding"
                } else {
                    "thrust_only"
                }
            ),
        }
    }

    /// From [`Claim::key`].
    pub fn from_key(s: &str) -> Option<Claim> {
        Claim::all().into_iter().find(|c| c.key() == s)
    }

    /// The claim's LP's dimensions `(variables, equalities, inequalities)`: those of
    /// [`Claim::lp`] for every configuration.
    pub fn dimensions(&self) -> (usize, usize, usize) {
        match self {
            Claim::HoverMargin => (5, 4, 12),
            Claim::Authority { with_folding, .. } => (4, 3, if *with_folding { 12 } else { 8 }),
        }
    }

    /// The claim's LP for `configuration`.
    pub fn lp(&self, params: &ExactParams, c: &ExactConfiguration) -> Lp {
        let weight = c.weight(params);
        let zero = || Q::zero();
        let box_rows = |n: usize| {
            let mut rows = Vec::new();
            for i in 0..4 {
                let mut up: Vector = vec![zero(); n];
                up[i] = int(1);
                rows.push((up, c.upper[i].clone()));
                let mut down: Vector = vec![zero(); n];
                down[i] = int(-1);
                rows.push((down, -c.lower[i].clone()));
            }
            rows
        };
        match self {
            Claim::HoverMargin => {
                // Variables (u_1..u_4, δ).
                let mut objective = vec![zero(); 5];
                objective[4] = int(1);
                let equalities = (0..4)
                    .map(|r| {
                        let mut a = c.mixer[r].clone();
                        a.push(zero());
                        (a, if r == 0 { weight.clone() } else { zero() })
                    })
                    .collect();
                let mut inequalities = box_rows(5);
                for g in &c.folding {
                    // −G_i u + δ ≤ 0.
                    let mut a: Vector = g.iter().map(|x| -x.clone()).collect();
                    a.push(int(1));
                    inequalities.push((a, zero()));
                }
                Lp {
                    objective,
                    equalities,
                    inequalities,
                }
            }
            Claim::Authority {
                axis,
                positive,
                with_folding,
            } => {
                let row = axis.row();
                let sign = if *positive { int(1) } else { int(-1) };
                let objective = c.mixer[row].iter().map(|x| x * &sign).collect();
                let equalities = (0..4)
                    .filter(|&r| r != row)
                    .map(|r| {
                        let b = if r == 0 { weight.clone() } else { zero() };
                        (c.mixer[r].clone(), b)
                    })
                    .collect();
                let mut inequalities = box_rows(4);
                if *with_folding {
                    for g in &c.folding {
                        inequalities.push((g.iter().map(|x| -x.clone()).collect(), zero()));
                    }
                }
                Lp {
                    objective,
                    equalities,
                    inequalities,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn claim_keys_are_unique_and_round_trip() {
        let all = Claim::all();
        assert_eq!(all.len(), 17);
        for c in &all {
            assert_eq!(Claim::from_key(&c.key()), Some(*c));
        }
        let mut keys: Vec<String> = all.iter().map(|c| c.key()).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), 17);
    }

    #[test]
    fn the_stated_dimensions_are_the_lps() {
        use super::super::exact_model::ExactModel;
        use crate::folding_bounds::ForceModel;
        let p = ExactParams::from_params(&crate::VehicleParams::experimental()).unwrap();
        let m = ExactModel::new(p, ForceModel::ThrustAlongBodyZ).unwrap();
        for c in &m.configurations {
            for claim in Claim::all() {
                let lp = claim.lp(&m.params, c);
                let dims = (
                    lp.objective.len(),
                    lp.equalities.len(),
                    lp.inequalities.len(),
                );
                assert_eq!(claim.dimensions(), dims, "{claim:?}");
            }
        }
    }
}
