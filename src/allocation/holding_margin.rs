//! The largest common holding margin the thrust box allows: the fallback of every enforcing
//! allocator when the folding bounds `G u ⪰ c + δ` of a call cannot all be met.
//!
//! ```text
//! maximise t   subject to   u_lo ⪯ u ⪯ u_hi,   G_i u − c_i − δ ≥ t  (held arms i),   t ≤ 0
//! ```
//!
//! a linear programme in `(u, t)`. `t* < 0` exactly when the call's folding bounds are
//! contradictory inside the box; its solution keeps every held arm as firmly as possible (the
//! arm closest to leaving its stop gets the most torque the propellers can give it), and
//! `−t*` is the holding shortfall. The cap `t ≤ 0` makes a feasible call return a feasible
//! point.
//!
//! It is solved as the *regularised* LP `min −t + (ε/2)(‖u − ū‖² + t²)` in scaled units
//! (`u / f_s`, `t / t_s`, with `ū` the problem's zero-torque safe thrusts) by the
//! [`dual_active_set`](super::dual_active_set) method in five variables. For every `ε` below a
//! threshold that depends on the LP alone, the regularised solution *is* an LP solution (the
//! one closest to `ū`; Mangasarian & Meyer, *SIAM J. Control Optim.* 17, 1979);
//! `ε = ε_machine^{1/4}` keeps it below that threshold on the experimental vehicle and the
//! rounding of the scaled problem small (see [`HoldingMargin::new`]).

use nalgebra::Vector4;

use super::dual_active_set::{DualOutcome, DualQp, WorkingSet};
use super::problem::{AllocationProblem, CallBounds};
use crate::scalar::{c, Real};

/// Iteration limit of the margin LP (it has 13 rows and 5 variables).
const MAX_ITERATIONS: u16 = 60;

/// The scaled margin LP of one problem, built once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldingMargin<T> {
    qp: DualQp<T, 5, 13>,
    /// `1 / ‖a_k‖` of the unscaled rows (maps right-hand sides into the scaled ones).
    inverse_norm: [T; 13],
    /// Thrust scale `f_s`, N.
    thrust_scale: T,
    /// Torque scale `t_s`, N m.
    margin_scale: T,
    /// `√ε`.
    root_eps: T,
    /// `f` of the regularised objective in scaled coordinates (constant).
    linear: [T; 5],
}

impl<T: Real> HoldingMargin<T> {
    /// The margin LP of `problem`.
    pub fn new(problem: &AllocationProblem<T>) -> Self {
        let b = &problem.bounds;
        let thrust_scale = (0..4)
            .fold(T::zero(), |m, i| {
                m.larger(b.lower[i].abs()).larger(b.upper[i].abs())
            })
            .larger(c(1e-6));
        let g = &problem.folding;
        let margin_scale = (0..4)
            .fold(T::zero(), |m, i| {
                m.larger((0..4).fold(T::zero(), |s, j| s + g[(i, j)].abs()) * thrust_scale)
            })
            .larger(c(1e-9));
        let mut raw = [[T::zero(); 5]; 13];
        for i in 0..4 {
            raw[i][i] = T::one();
            raw[4 + i][i] = -T::one();
            for j in 0..4 {
                raw[8 + i][j] = g[(i, j)] * thrust_scale / margin_scale;
            }
            raw[8 + i][4] = -T::one();
        }
        raw[12][4] = -T::one();
        let mut inverse_norm = [T::one(); 13];
        let mut rows = raw;
        for k in 0..13 {
            let n = raw[k]
                .iter()
                .fold(T::zero(), |s, x| s + *x * *x)
                .square_root();
            if n > T::zero() {
                inverse_norm[k] = T::one() / n;
                for j in 0..5 {
                    rows[k][j] = raw[k][j] / n;
                }
            }
        }
        // ε = ε_machine^{1/4} (1.2e-4 in f64, 1.9e-2 in f32): the solver starts from
        // z = −f, of size 1/√ε, and ends near √ε, so rounding costs ε_machine/ε of the scaled
        // variables; this keeps that below 1e-5 in f32 while ε stays small enough for the
        // regularised solution to be an LP solution on the experimental vehicle.
        let eps = T::default_epsilon().square_root().square_root();
        let root_eps = eps.square_root();
        // q = −e_t − ε ū (scaled), f = q / √ε.
        let mut linear = [T::zero(); 5];
        for j in 0..4 {
            linear[j] = -(eps * problem.safe_thrusts[j] / thrust_scale) / root_eps;
        }
        linear[4] = -T::one() / root_eps;
        HoldingMargin {
            qp: DualQp { rows },
            inverse_norm,
            thrust_scale,
            margin_scale,
            root_eps,
            linear,
        }
    }

    /// The thrusts that maximise the smallest holding margin of `call`'s held arms (capped at
    /// meeting `c + δ`), and whether the LP was solved (`false`: its iteration limit; the
    /// problem's safe thrusts are returned).
    pub fn maximise(
        &self,
        problem: &AllocationProblem<T>,
        call: &CallBounds<T>,
    ) -> (Vector4<T>, bool) {
        let fs = self.thrust_scale;
        let mut b = [T::zero(); 13];
        for i in 0..4 {
            b[i] = problem.bounds.lower[i] / fs;
            b[4 + i] = -problem.bounds.upper[i] / fs;
            b[8 + i] = call.rhs[8 + i] / self.margin_scale;
        }
        let mut enabled: u32 = 0xff | 1 << 12;
        for i in 0..4 {
            if call.enabled.contains(8 + i) {
                enabled |= 1 << (8 + i);
            }
        }
        for k in 0..13 {
            b[k] = b[k] * self.root_eps * self.inverse_norm[k];
        }
        let mut ws = WorkingSet::empty();
        let (z, outcome, _) = self
            .qp
            .solve_qp(&self.linear, &b, enabled, &mut ws, MAX_ITERATIONS);
        if outcome != DualOutcome::Optimal {
            return (problem.safe_thrusts, false);
        }
        let u = Vector4::from_fn(|j, _| z[j] / self.root_eps * fs);
        // The LP's own box rows hold to its tolerance; project the rounding away.
        (problem.bounds.clamp(&u), true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{AllocationSettings, FoldingOffsets};
    use crate::{Configuration, VehicleModel};

    #[test]
    fn with_offsets_beyond_reach_every_arm_gets_the_largest_common_margin() {
        let model = VehicleModel::<f64>::experimental();
        let p = AllocationProblem::new(
            &model,
            Configuration::Unfolded,
            &AllocationSettings::default(),
        )
        .unwrap();
        let lp = HoldingMargin::new(&p);
        // Unfolded, G u is largest at full thrust on every propeller (eq:cf: c_f f_Σ per arm
        // with the four rows equal); ask for more than that.
        let full = p.folding * Vector4::repeat(7.8);
        let call = p.call_bounds(&FoldingOffsets::new(full + Vector4::repeat(0.05)));
        let (u, solved) = lp.maximise(&p, &call);
        assert!(solved);
        assert!((u - Vector4::repeat(7.8)).amax() < 1e-6, "{u}");
        // A reachable call returns a feasible point.
        let call = p.call_bounds(&FoldingOffsets::new(Vector4::repeat(0.01)));
        let (u, _) = lp.maximise(&p, &call);
        assert!(p.is_feasible_for(&u, &call, 1e-9), "{u}");
    }
}
