//! The equations of motion: the exact composite-rigid-body reduction while every arm is held,
//! and the general ten-speed equations by Kane's method (per-body kinematics, the
//! block-structured mass matrix and generalised forces, the held hinges' stop torques with the
//! free hinges eliminated from the arrowhead).

use nalgebra::{Matrix3, SVector, Vector3};

use super::model::{skew, Composite};
use super::{Jac, Mass, Nu, SimState, Simulator};

/// Per-body kinematics for one state: index 0 the central body, 1..=4 the arms, 5 the
/// payload (zero mass when none is held).
pub(super) struct Kinematics {
    /// Jacobians (6×10) of the bodies.
    pub(super) jac: [Jac; 6],
    /// Velocity-product accelerations (a⁰, α⁰), frame E.
    pub(super) bias: [(Vector3<f64>, Vector3<f64>); 6],
    /// Angular velocities, frame E.
    pub(super) omega: [Vector3<f64>; 6],
    /// Inertias, frame E.
    pub(super) inertia: [Matrix3<f64>; 6],
    /// Masses.
    pub(super) mass: [f64; 6],
    /// Arm frames in E.
    pub(super) arm_rot: [Matrix3<f64>; 4],
    /// Centres of mass relative to B, frame E (0 for the body itself).
    pub(super) rel_pos: [Vector3<f64>; 6],
    /// Bodies in use: 5, or 6 with a payload.
    pub(super) bodies: usize,
}

impl Simulator {
    /// Reaction torque of propeller `i` per unit of its thrust, along the propeller axis
    /// (`eq:thrustToTorque`: κ⁺ or κ⁻ by the sign of the thrust, signed by the spin direction),
    /// m.
    pub(super) fn reaction_per_thrust(&self, i: usize, thrust: f64) -> f64 {
        let p = &self.model.params.propeller;
        let kappa = if thrust >= 0.0 {
            p.kappa_forward
        } else {
            p.kappa_reverse
        };
        let sign = if i.is_multiple_of(2) { -1.0 } else { 1.0 };
        sign * kappa
    }

    /// The composite-rigid-body evaluation (see the module docs); `None` if an arm would
    /// leave its stop (the general path then releases it).
    pub(super) fn rigid_accelerations(
        &self,
        s: &SimState,
        c: &Composite,
    ) -> Option<(Nu, [f64; 4])> {
        let p = &self.model.params;
        let r = s.attitude.to_rotation_matrix().into_inner();
        let w = s.angular_velocity;
        let g_b = if self.settings.gravity {
            r.transpose() * Vector3::new(0.0, 0.0, -p.gravity)
        } else {
            Vector3::zeros()
        };
        let mut force = g_b * c.mass + r.transpose() * self.external_force_e;
        let mut torque = c.first.cross(&g_b) + self.external_torque_b;
        let mut prop_torque = [Vector3::zeros(); 4];
        for (i, arm) in c.arms.iter().enumerate() {
            let f = arm.thrust_axis * s.thrust[i];
            let t = arm.propeller.cross(&f)
                + arm.thrust_axis * (self.reaction_per_thrust(i, s.thrust[i]) * s.thrust[i]);
            force += f;
            torque += t;
            prop_torque[i] = t;
        }
        let rhs_f = force - w.cross(&w.cross(&c.first));
        let rhs_t = torque - w.cross(&(c.inertia * w));
        let x = c.spatial_inverse
            * SVector::<f64, 6>::new(rhs_f.x, rhs_f.y, rhs_f.z, rhs_t.x, rhs_t.y, rhs_t.z);
        let a = Vector3::new(x[0], x[1], x[2]);
        let wd = Vector3::new(x[3], x[4], x[5]);
        let mut lambda = [0.0; 4];
        let ma = p.arm_mass;
        for (i, arm) in c.arms.iter().enumerate() {
            let acc = a + wd.cross(&arm.com) + w.cross(&w.cross(&arm.com));
            let lever = arm.com - arm.hinge;
            // External moment about the hinge: gravity at the arm's centre of mass, thrust and
            // reaction torque (prop_torque is about B: shift it to the hinge).
            let f_prop = arm.thrust_axis * s.thrust[i];
            let ext = lever.cross(&(g_b * ma)) + prop_torque[i] - arm.hinge.cross(&f_prop);
            let needed = arm.inertia * wd + w.cross(&(arm.inertia * w)) + lever.cross(&(acc * ma));
            lambda[i] = arm.axis.dot(&(needed - ext));
            if !self.settings.hinges_locked && !Self::pushes_in(s, i, lambda[i]) {
                return None;
            }
        }
        let mut nu_dot = Nu::zeros();
        nu_dot.fixed_rows_mut::<3>(0).copy_from(&(r * a));
        nu_dot.fixed_rows_mut::<3>(3).copy_from(&wd);
        Some((nu_dot, lambda))
    }

    /// `ν̇` and the stop torques: the composite rigid body when it applies, else the general
    /// equations.
    pub(super) fn evaluate(&self, s: &SimState) -> (Nu, [f64; 4]) {
        if let (true, Some(c)) = (self.settings.composite_rigid_body, &self.composite) {
            if c.beta == s.hinge_angle && self.all_held(s) {
                if let Some(out) = self.rigid_accelerations(s, c) {
                    return out;
                }
            }
        }
        self.accelerations(s)
    }

    pub(super) fn kinematics(&self, s: &SimState) -> Kinematics {
        let p = &self.model.params;
        let r = s.attitude.to_rotation_matrix().into_inner();
        let w_e = r * s.angular_velocity;
        let mut jac = [Jac::zeros(); 6];
        let mut bias = [(Vector3::zeros(), Vector3::zeros()); 6];
        let mut omega = [w_e; 6];
        let mut inertia = [r * self.model.body_inertia * r.transpose(); 6];
        let mut mass = [p.arm_mass; 6];
        mass[0] = p.body_mass;
        let mut arm_rot = [Matrix3::identity(); 4];
        let mut rel_pos = [Vector3::zeros(); 6];
        for k in 0..3 {
            jac[0][(k, k)] = 1.0;
        }
        jac[0].fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        match &self.model.payload {
            Some(pl) => {
                let rho = r * pl.com_from_body_com;
                for k in 0..3 {
                    jac[5][(k, k)] = 1.0;
                }
                jac[5]
                    .view_mut((0, 3), (3, 3))
                    .copy_from(&(-skew(&rho) * r));
                jac[5].view_mut((3, 3), (3, 3)).copy_from(&r);
                bias[5] = (w_e.cross(&w_e.cross(&rho)), Vector3::zeros());
                inertia[5] = r * pl.inertia * r.transpose();
                mass[5] = pl.mass;
                rel_pos[5] = rho;
            }
            None => {
                mass[5] = 0.0;
                inertia[5] = Matrix3::zeros();
            }
        }
        for i in 0..4 {
            let b = i + 1;
            let beta = s.hinge_angle[i];
            let rba = self.model.body_from_arm(i, beta);
            let ra = r * rba;
            let rho_h = r * self.model.hinge_b[i];
            let rho_a = rho_h - ra * self.model.params.hinge_from_arm_com;
            let y = r * self.model.body_from_hinge[i].column(1);
            let arm_from_hinge = rho_a - rho_h;
            let big_omega = w_e + y * s.hinge_rate[i];
            for k in 0..3 {
                jac[b][(k, k)] = 1.0;
            }
            jac[b]
                .view_mut((0, 3), (3, 3))
                .copy_from(&(-skew(&rho_a) * r));
            jac[b]
                .view_mut((0, 6 + i), (3, 1))
                .copy_from(&y.cross(&arm_from_hinge));
            jac[b].view_mut((3, 3), (3, 3)).copy_from(&r);
            jac[b].view_mut((3, 6 + i), (3, 1)).copy_from(&y);
            let wy = w_e.cross(&y) * s.hinge_rate[i];
            let a0 = w_e.cross(&w_e.cross(&rho_h))
                + wy.cross(&arm_from_hinge)
                + big_omega.cross(&big_omega.cross(&arm_from_hinge));
            bias[b] = (a0, wy);
            omega[b] = big_omega;
            inertia[b] = ra * p.arm_inertia * ra.transpose();
            arm_rot[i] = ra;
            rel_pos[b] = rho_a;
        }
        Kinematics {
            jac,
            bias,
            omega,
            inertia,
            mass,
            arm_rot,
            rel_pos,
            bodies: if self.model.payload.is_some() { 6 } else { 5 },
        }
    }

    /// `M = Σ_b J_bᵀ diag(m_b, I_b) J_b`, from the Jacobians' block structure: every body's
    /// `J_b = [I, A_b, h_b e_iᵀ; 0, R, y_b e_iᵀ]` (`A_b = −[ρ_b]× R`; the hinge column only for
    /// arm `i`), so arms couple to the body but not to each other.
    pub(super) fn mass_matrix(k: &Kinematics) -> Mass {
        let mut m = Mass::zeros();
        let r = k.jac[0].fixed_view::<3, 3>(3, 3).into_owned();
        let mut total = 0.0;
        let mut lin_rot = Matrix3::zeros();
        let mut rot_rot = Matrix3::zeros();
        let mut inertia_e = Matrix3::zeros();
        for b in 0..k.bodies {
            let a = k.jac[b].fixed_view::<3, 3>(0, 3);
            total += k.mass[b];
            lin_rot += a * k.mass[b];
            rot_rot += a.transpose() * a * k.mass[b];
            inertia_e += k.inertia[b];
        }
        rot_rot += r.transpose() * inertia_e * r;
        for j in 0..3 {
            m[(j, j)] = total;
        }
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&lin_rot);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&lin_rot.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rot_rot);
        for i in 0..4 {
            let b = i + 1;
            let c = 6 + i;
            let a = k.jac[b].fixed_view::<3, 3>(0, 3);
            let h = k.jac[b].fixed_view::<3, 1>(0, c).into_owned();
            let y = k.jac[b].fixed_view::<3, 1>(3, c).into_owned();
            let lin = h * k.mass[b];
            let rot = a.transpose() * lin + r.transpose() * (k.inertia[b] * y);
            for j in 0..3 {
                m[(j, c)] = lin[j];
                m[(c, j)] = lin[j];
                m[(3 + j, c)] = rot[j];
                m[(c, 3 + j)] = rot[j];
            }
            m[(c, c)] = k.mass[b] * h.norm_squared() + y.dot(&(k.inertia[b] * y));
        }
        m
    }

    /// Each body's applied force and torque minus its velocity-product terms, frame `E`:
    /// `F_b = m_b (g − a_b⁰) + thrust`, `T_b = −I_b α_b⁰ − Ω_b × I_b Ω_b + propeller moments`.
    pub(super) fn body_wrenches(
        &self,
        s: &SimState,
        k: &Kinematics,
    ) -> [(Vector3<f64>, Vector3<f64>); 6] {
        let p = &self.model.params;
        let g = if self.settings.gravity {
            Vector3::new(0.0, 0.0, -p.gravity)
        } else {
            Vector3::zeros()
        };
        core::array::from_fn(|b| {
            let mut force = g * k.mass[b] - k.bias[b].0 * k.mass[b];
            let mut torque =
                -(k.inertia[b] * k.bias[b].1) - k.omega[b].cross(&(k.inertia[b] * k.omega[b]));
            if b == 0 {
                force += self.external_force_e;
                torque += s.attitude * self.external_torque_b;
            }
            if (1..=4).contains(&b) {
                let i = b - 1;
                let z = k.arm_rot[i].column(2).into_owned();
                let thrust = s.thrust[i];
                force += z * thrust;
                // Thrust acts on the propeller axis: its moment about the arm's centre of mass.
                let lever = k.arm_rot[i] * p.propeller_from_arm_com;
                torque +=
                    lever.cross(&(z * thrust)) + z * (self.reaction_per_thrust(i, thrust) * thrust);
            }
            (force, torque)
        })
    }

    /// Generalised forces `Σ J_bᵀ [F_b; T_b]`, by the Jacobians' blocks (see `mass_matrix`).
    pub(super) fn forces(&self, s: &SimState, k: &Kinematics) -> Nu {
        let mut f = Nu::zeros();
        for (b, (force, torque)) in self.body_wrenches(s, k).iter().enumerate().take(k.bodies) {
            let a = k.jac[b].fixed_view::<3, 3>(0, 3);
            let r = k.jac[b].fixed_view::<3, 3>(3, 3);
            let fw = a.transpose() * force + r.transpose() * torque;
            for j in 0..3 {
                f[j] += force[j];
                f[3 + j] += fw[j];
            }
            if (1..=4).contains(&b) {
                let c = 5 + b;
                let h = k.jac[b].fixed_view::<3, 1>(0, c);
                let y = k.jac[b].fixed_view::<3, 1>(3, c);
                f[c] += h.dot(force) + y.dot(torque);
            }
        }
        f
    }

    /// `ν̇` and the stop torques, with the unilateral stop logic.
    pub(super) fn accelerations(&self, s: &SimState) -> (Nu, [f64; 4]) {
        let k = self.kinematics(s);
        let m = Self::mass_matrix(&k);
        let f = self.forces(s, &k);
        // Candidate contacts: arms resting at a stop (or all, when welded).
        let mut held: [bool; 4] =
            core::array::from_fn(|i| self.settings.hinges_locked || Self::on_stop(s, i));
        // `M` is an arrowhead: the body block `A` (6×6), one coupling column `c_i` and one
        // diagonal entry `d_i` per hinge (arms do not couple to each other). Held hinges have
        // β̈_i = 0; the free ones are eliminated, `(A − Σ c_i c_iᵀ/d_i) a = f_b − Σ c_i f_i/d_i`,
        // `β̈_i = (f_i − c_iᵀ a)/d_i`; a held hinge's stop torque is `λ_i = c_iᵀ a − f_i`.
        let a_body = m.fixed_view::<6, 6>(0, 0).into_owned();
        let f_body = f.fixed_rows::<6>(0).into_owned();
        let coupling: [SVector<f64, 6>; 4] =
            core::array::from_fn(|i| m.fixed_view::<6, 1>(0, 6 + i).into_owned());
        for _ in 0..5 {
            let mut reduced = a_body;
            let mut rhs = f_body;
            for i in 0..4 {
                if !held[i] {
                    let d = m[(6 + i, 6 + i)];
                    reduced -= coupling[i] * coupling[i].transpose() / d;
                    rhs -= coupling[i] * (f[6 + i] / d);
                }
            }
            let Some(chol) = reduced.cholesky() else {
                break;
            };
            let a = chol.solve(&rhs);
            let mut x = Nu::zeros();
            x.fixed_rows_mut::<6>(0).copy_from(&a);
            let mut lambda = [0.0; 4];
            let mut release = None;
            for i in 0..4 {
                let ca = coupling[i].dot(&a);
                if !held[i] {
                    x[6 + i] = (f[6 + i] - ca) / m[(6 + i, 6 + i)];
                    continue;
                }
                lambda[i] = ca - f[6 + i];
                if !self.settings.hinges_locked
                    && !Self::pushes_in(s, i, lambda[i])
                    && release.is_none()
                {
                    release = Some(i);
                }
            }
            match release {
                Some(i) => held[i] = false,
                None => return (x, lambda),
            }
        }
        (m.lu().solve(&f).unwrap_or_else(Nu::zeros), [0.0; 4])
    }
}
