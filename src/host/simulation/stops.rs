//! The hinge stops: which arms rest on a stop and are pushed into it, and the inelastic
//! impacts of arms arriving at a stop, resolved together as a time-stepping contact set that
//! conserves the system's momentum and angular momentum.

use nalgebra::{SVector, Vector3};

use super::model::skew;
use super::{Jac, Nu, SimState, Simulator, FOLDED};

impl Simulator {
    pub(super) fn on_stop(s: &SimState, i: usize) -> bool {
        let eps = 1e-9;
        (s.hinge_angle[i] <= eps || s.hinge_angle[i] >= FOLDED - eps)
            && s.hinge_rate[i].abs() <= 1e-9
    }

    /// Whether a held arm's stop torque `lambda` pushes it into its stop.
    pub(super) fn pushes_in(s: &SimState, i: usize, lambda: f64) -> bool {
        if s.hinge_angle[i] <= FOLDED / 2.0 {
            lambda >= 0.0
        } else {
            lambda <= 0.0
        }
    }

    /// `A(q)` (6×10) with `[P; H_O] = A ν`: linear momentum and angular momentum about `E`'s
    /// origin, frame `E`.
    pub(super) fn momentum_map(&self, s: &SimState) -> Jac {
        let k = self.kinematics(s);
        let mut a = Jac::zeros();
        for b in 0..6 {
            let jv = k.jac[b].fixed_rows::<3>(0).into_owned();
            let jw = k.jac[b].fixed_rows::<3>(3).into_owned();
            let r = s.position + k.rel_pos[b];
            let lin = jv * k.mass[b];
            let mut top = a.fixed_rows_mut::<3>(0);
            top += lin;
            let mut bottom = a.fixed_rows_mut::<3>(3);
            bottom += skew(&r) * lin + k.inertia[b] * jw;
        }
        a
    }

    pub(super) fn momenta(&self, s: &SimState) -> SVector<f64, 6> {
        self.momentum_map(s) * Self::speeds(s)
    }

    /// Adjusts `(v, ω)` so that the momenta equal `target` (6 equations, 6 unknowns).
    pub(super) fn restore_momenta(&self, s: &mut SimState, target: &SVector<f64, 6>) {
        let a = self.momentum_map(s);
        let nu = Self::speeds(s);
        let residual = target - a * nu;
        let a6 = a.fixed_columns::<6>(0).into_owned();
        if let Some(d) = a6.lu().solve(&residual) {
            s.velocity += Vector3::new(d[0], d[1], d[2]);
            s.angular_velocity += Vector3::new(d[3], d[4], d[5]);
        }
    }

    /// Whether arm `i` is on a stop and moving into it.
    pub(super) fn moving_into_stop(s: &SimState, i: usize) -> bool {
        (s.hinge_angle[i] <= 0.0 && s.hinge_rate[i] < 0.0)
            || (s.hinge_angle[i] >= FOLDED && s.hinge_rate[i] > 0.0)
    }

    /// Arms past a stop are put on it; arms arriving with speed stop inelastically, all at
    /// once: the impulses `p_S` on the contact set `S` solve `E_Sᵀ (ν + M⁻¹ E_S p_S) = 0`
    /// (every arm in `S` ends at rest on its stop; other speeds change through `M⁻¹`). `S`
    /// starts with the arms moving into a stop and the arms held on one during the step
    /// (`held_torque ≠ 0`). As in a time-stepping (Moreau) scheme the stop may pull on an arm
    /// no more than it pushed during the step: an arm whose impulse would pull harder than
    /// `|λ_i| h` leaves `S`; an arm that another's impulse drives into its stop joins it. At
    /// most four rounds.
    pub(super) fn resolve_stops(&self, s: &mut SimState, held_torque: &[f64; 4]) {
        if self.settings.hinges_locked {
            return;
        }
        for i in 0..4 {
            s.hinge_angle[i] = s.hinge_angle[i].clamp(0.0, FOLDED);
        }
        let k = self.kinematics(s);
        let Some(minv) = Self::mass_matrix(&k).try_inverse() else {
            return;
        };
        let nu0 = Self::speeds(s);
        let h = self.settings.step;
        let on_a_stop =
            |s: &SimState, i: usize| s.hinge_angle[i] <= 0.0 || s.hinge_angle[i] >= FOLDED;
        let mut set: [bool; 4] = core::array::from_fn(|i| {
            Self::moving_into_stop(s, i) || (on_a_stop(s, i) && held_torque[i] != 0.0)
        });
        let mut nu = nu0;
        for _ in 0..4 {
            if !set.iter().any(|x| *x) {
                nu = nu0;
                break;
            }
            // Solve the |S|×|S| system on the full 4×4 with identity rows outside S.
            let mut a = nalgebra::Matrix4::<f64>::identity();
            let mut rhs = nalgebra::Vector4::<f64>::zeros();
            for i in 0..4 {
                if !set[i] {
                    continue;
                }
                rhs[i] = -nu0[6 + i];
                for j in 0..4 {
                    a[(i, j)] = if set[j] { minv[(6 + i, 6 + j)] } else { 0.0 };
                }
            }
            let Some(p) = a.lu().solve(&rhs) else { break };
            let mut dnu = Nu::zeros();
            for j in 0..4 {
                if set[j] {
                    dnu += minv.column(6 + j) * p[j];
                }
            }
            nu = nu0 + dnu;
            let mut changed = false;
            for i in 0..4 {
                let at_unfolded = s.hinge_angle[i] <= 0.0;
                if set[i] {
                    nu[6 + i] = 0.0;
                    // Impulse toward the free side (> 0 at the unfolded stop) is a push.
                    let push = if at_unfolded { p[i] } else { -p[i] };
                    if push < -held_torque[i].abs() * h {
                        set[i] = false;
                        changed = true;
                    }
                } else {
                    let on_stop = at_unfolded || s.hinge_angle[i] >= FOLDED;
                    let into = if at_unfolded {
                        nu[6 + i] < 0.0
                    } else {
                        nu[6 + i] > 0.0
                    };
                    if on_stop && into {
                        set[i] = true;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        s.velocity = Vector3::new(nu[0], nu[1], nu[2]);
        s.angular_velocity = Vector3::new(nu[3], nu[4], nu[5]);
        for j in 0..4 {
            s.hinge_rate[j] = nu[6 + j];
        }
    }
}
