//! A multibody simulator of the vehicle (`sec:sysModel`): the central body and four arms on
//! free hinges, in full 3-D, with gravity, propeller thrust and reaction torque
//! (`eq:thrustToTorque`), hinge stops as unilateral constraints with inelastic impacts, and
//! first-order motors with a reversal delay. Nothing is linearised or dropped: this is the
//! ground truth the folding bounds' assumptions are tested against. Host only (`std`).
//!
//! **Coordinates.** Position `p` of the body's centre of mass `B` and velocity `v` (frame `E`,
//! `z_E` up), attitude `R^{EB}` and body rate `ω` (frame `B`), and the hinge angles `β_i`
//! (0 unfolded, π/2 folded; arm frame `R^{BA_i} = R^{BH_i} R_y(β_i)`) with rates `β̇_i`: ten
//! generalised speeds `ν = (v, ω, β̇)`.
//!
//! **Dynamics** (Kane's method). Each body's centre-of-mass velocity and angular velocity are
//! linear in `ν`: `(v_b, Ω_b) = J_b ν`; with the velocity-product accelerations `(a_b⁰, α_b⁰)`
//! (exact, computed from `ν`),
//!
//! ```text
//! M ν̇ = Σ_b J_bᵀ ([F_b; T_b] − [m_b a_b⁰; I_b α_b⁰ + Ω_b × I_b Ω_b]) + Σ_i e_i λ_i
//! M   = Σ_b J_bᵀ diag(m_b, I_b) J_b
//! ```
//!
//! The stop torques `λ_i` act only on arms
//! resting at a stop, and only while they push into it: the arm is held (`β̈_i = 0`) if the
//! required `λ_i` has the stop's sign (≥ 0 at the unfolded stop, ≤ 0 at the folded one), and
//! released otherwise. An arm reaching a stop with speed stops inelastically: the impulse
//! `Δν = −M⁻¹ e_i β̇_i / (M⁻¹)_{ii}` sets `β̇_i = 0` and, being internal, conserves the system's
//! momentum and angular momentum.
//!
//! **Integration.** Fixed step ([`SimulatorSettings::step`], default 1 ms), fourth order on
//! the smooth dynamics between events: Runge–Kutta–Munthe-Kaas 4 (RKMK4), classical RK4 on
//! `(p, v, ω, β, β̇)` and on the attitude's chart coordinate `θ`, `R^{EB} = R_0 exp([θ]×)`,
//! whose rate is `dexp⁻¹_{−θ}(ω) ≈ ω + ½ θ × ω + θ × (θ × ω)/12` (see the `attitude` submodule: the
//! scheme, its order, its cost and the alternatives). Stop contacts and impacts are resolved
//! at the end of each step (first order across an event).
//!
//! **Composite rigid body.** While every arm rests on a stop and is pushed into it (most of
//! a flight), the ten-speed system reduces exactly to one rigid body: with the composite mass
//! `m`, first moment `s = Σ m_k r_k` and inertia `I_B` about `B` (frame `B`, constant while the
//! arms are held, cached per hinge pattern),
//!
//! ```text
//! m a − s × ω̇ = F − ω × (ω × s),      I_B ω̇ + s × a = τ_B − ω × I_B ω
//! ```
//!
//! with `a = R^{BE} v̇` the body-frame acceleration of `B`. The stop torques follow from each
//! arm's Euler equation about its hinge point `h_i`:
//! `λ_i = y_i · (I_i ω̇ + ω × I_i ω + (r_i − h_i) × m_A a_i − τ_{ext,h_i})`, with
//! `a_i = a + ω̇ × r_i + ω × (ω × r_i)`. If any `λ_i` pulls an arm off its stop the evaluation
//! falls back on the general ten-speed equations (which release it). The two paths are the
//! same mechanics written twice; `tests/simulation.rs` checks them against each other
//! ([`SimulatorSettings::composite_rigid_body`] switches the reduction off).
//!
//! **Payload.** [`MultibodyModel::with_payload`] welds the payload of the vehicle file to the
//! central body (a sixth body, no joint).
//!
//! **Inertia of the central body.** The vehicle file gives whole-vehicle inertias (measured);
//! the simulator needs the body's own, `J_B = J_{Σ,u} − Σ_i (arm i at C) − m_B S(d_{BC})ᵀ S(d_{BC})`,
//! derived from the unfolded measurement. The folded configurations' inertias then follow from
//! the geometry ([`MultibodyModel::vehicle_inertia`]); they differ from the measured ones by the
//! measurement's own inconsistencies.

mod attitude;
mod dynamics;
mod model;
mod stops;

pub use model::{MultibodyModel, PayloadBody};

use model::Composite;
use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};

type Jac = SMatrix<f64, 6, 10>;
type Spatial = SMatrix<f64, 6, 6>;
type Mass = SMatrix<f64, 10, 10>;
type Nu = SVector<f64, 10>;

use crate::configuration::FoldPattern;
use crate::control::VehicleState;

/// Hinge angle of a folded arm, rad.
pub const FOLDED: f64 = core::f64::consts::FRAC_PI_2;

/// The hinge angles of the stops a fold pattern puts the arms on (0 or [`FOLDED`]), rad.
pub fn stop_angles(fold: FoldPattern) -> [f64; 4] {
    core::array::from_fn(|i| if fold.is_folded(i) { FOLDED } else { 0.0 })
}

/// Settings of the simulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulatorSettings {
    /// Integration step, s (default 1e-3).
    pub step: f64,
    /// First-order time constant of a motor's thrust response, s (default 0.02).
    pub motor_time_constant: f64,
    /// Time a propeller needs to change its direction of rotation: its thrust stays at zero
    /// this long before following a command of the other sign, s (default 0.1).
    pub reversal_delay: f64,
    /// Largest rate of change of a motor's thrust, N/s (default `f64::INFINITY`: the
    /// first-order lag alone). A finite value models the ESC's and rotor's slew limit.
    pub thrust_rate_limit: f64,
    /// Gravity on (default true).
    pub gravity: bool,
    /// All hinges welded (a rigid vehicle, the paper's conventional-quadcopter baseline).
    pub hinges_locked: bool,
    /// Use the exact composite-rigid-body reduction while every arm is held on a stop
    /// (default true; false integrates the general ten-speed equations at every evaluation,
    /// for cross-checks).
    pub composite_rigid_body: bool,
}

impl Default for SimulatorSettings {
    fn default() -> Self {
        SimulatorSettings {
            step: 1e-3,
            motor_time_constant: 0.02,
            reversal_delay: 0.1,
            thrust_rate_limit: f64::INFINITY,
            gravity: true,
            hinges_locked: false,
            composite_rigid_body: true,
        }
    }
}

/// The simulated state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimState {
    /// Time, s.
    pub time: f64,
    /// Position of the body's centre of mass, frame `E`, m.
    pub position: Vector3<f64>,
    /// Its velocity, frame `E`, m/s.
    pub velocity: Vector3<f64>,
    /// `R^{EB}`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rate `ω_{BE}^B`, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Hinge angles `β_i`, rad (0 unfolded, π/2 folded).
    pub hinge_angle: [f64; 4],
    /// Hinge rates, rad/s.
    pub hinge_rate: [f64; 4],
    /// Actual propeller thrusts, N.
    pub thrust: [f64; 4],
    /// Remaining reversal wait of each motor, s.
    pub reversal_wait: [f64; 4],
}

impl SimState {
    /// At rest at `position`, level, arms per `fold`, propellers at `thrust`.
    pub fn at_rest(position: Vector3<f64>, fold: FoldPattern, thrust: [f64; 4]) -> Self {
        SimState {
            time: 0.0,
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            angular_velocity: Vector3::zeros(),
            hinge_angle: stop_angles(fold),
            hinge_rate: [0.0; 4],
            thrust,
            reversal_wait: [0.0; 4],
        }
    }
}

/// The simulator.
#[derive(Clone, Debug)]
pub struct Simulator {
    /// Mass properties and geometry.
    pub model: MultibodyModel,
    /// Settings.
    pub settings: SimulatorSettings,
    /// The state.
    pub state: SimState,
    /// Stop torque `λ_i` on each arm in the last evaluation (N m, along `y_{A_i}`; > 0 pushes
    /// toward folded), 0 when the arm is free.
    pub stop_torque: [f64; 4],
    /// The body's angular acceleration over the last step, `(ω_k − ω_{k−1}) / h` (frame `B`,
    /// rad/s²): what a rate-gyro estimator gives; zero before the first step.
    pub angular_acceleration: Vector3<f64>,
    /// External force on the central body at its centre of mass `B` (frame `E`, N): wind
    /// and rotor drag, set by the caller before each step (default zero).
    pub external_force_e: Vector3<f64>,
    /// External torque on the central body (frame `B`, N m), default zero.
    pub external_torque_b: Vector3<f64>,
    /// The composite rigid body of the current hinge pattern, when every arm is held.
    composite: Option<Composite>,
}

impl Simulator {
    /// A simulator of `model` starting at `state`.
    pub fn new(model: MultibodyModel, settings: SimulatorSettings, state: SimState) -> Self {
        Simulator {
            model,
            settings,
            state,
            stop_torque: [0.0; 4],
            angular_acceleration: Vector3::zeros(),
            external_force_e: Vector3::zeros(),
            external_torque_b: Vector3::zeros(),
            composite: None,
        }
    }

    /// Replaces the simulated vehicle mid-flight at the same state of the central body and
    /// arms (e.g. a payload that falls away: its momentum leaves with it).
    pub fn replace_model(&mut self, model: MultibodyModel) {
        self.model = model;
        self.composite = None;
    }

    /// Whether every arm is a stop-contact candidate (resting on a stop, or welded).
    fn all_held(&self, s: &SimState) -> bool {
        self.settings.hinges_locked || (0..4).all(|i| Self::on_stop(s, i))
    }

    /// Whether arm `i` rests on a stop (within 1e-9 rad and 1e-9 rad/s: what the simulator
    /// treats as a contact).
    pub fn resting_on_stop(&self, i: usize) -> bool {
        i < 4 && Self::on_stop(&self.state, i)
    }

    fn advance(s: &SimState, nu_dot: &Nu, nu: &Nu, h: f64) -> SimState {
        let mut n = *s;
        n.position += Vector3::new(nu[0], nu[1], nu[2]) * h;
        n.velocity += Vector3::new(nu_dot[0], nu_dot[1], nu_dot[2]) * h;
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        n.attitude = s.attitude * UnitQuaternion::from_scaled_axis(w * h);
        n.angular_velocity += Vector3::new(nu_dot[3], nu_dot[4], nu_dot[5]) * h;
        for i in 0..4 {
            n.hinge_angle[i] += nu[6 + i] * h;
            n.hinge_rate[i] += nu_dot[6 + i] * h;
        }
        n
    }

    fn speeds(s: &SimState) -> Nu {
        let mut nu = Nu::zeros();
        nu.fixed_rows_mut::<3>(0).copy_from(&s.velocity);
        nu.fixed_rows_mut::<3>(3).copy_from(&s.angular_velocity);
        for i in 0..4 {
            nu[6 + i] = s.hinge_rate[i];
        }
        nu
    }

    /// The slopes of `(p, θ, β)` at the RKMK stage state `s`, which the previous stage's
    /// slopes `previous` reached over `dt` from the step's start: the speeds, with the body
    /// rate `ω` replaced by the chart rate `dexp⁻¹(θ, ω)` at `θ = dt · previous_θ`.
    fn stage_speeds(s: &SimState, previous: &Nu, dt: f64) -> Nu {
        let mut nu = Self::speeds(s);
        let theta = Vector3::new(previous[3], previous[4], previous[5]) * dt;
        let rate = attitude::chart_rate(&theta, &s.angular_velocity);
        nu.fixed_rows_mut::<3>(3).copy_from(&rate);
        nu
    }

    /// One integration step with the motors commanded to `command` (N).
    pub fn step(&mut self, command: &[f64; 4]) {
        let h = self.settings.step;
        self.update_motors(command, h);
        let s0 = self.state;
        if self.settings.composite_rigid_body && self.all_held(&s0) {
            let stale = self.composite.is_none_or(|c| c.beta != s0.hinge_angle);
            if stale {
                self.composite = self.model.composite(&s0.hinge_angle);
            }
        }
        // RKMK4 on (p, v, R, ω, β, β̇) with the stop logic inside each evaluation: stage j
        // sits at R_0 exp([θ_j]×), and its slope of θ is dexp⁻¹(θ_j, ω_j) (see `attitude`).
        let (a1, l1) = self.evaluate(&s0);
        let v1 = Self::speeds(&s0);
        let s1 = Self::advance(&s0, &a1, &v1, h / 2.0);
        let (a2, _) = self.evaluate(&s1);
        let v2 = Self::stage_speeds(&s1, &v1, h / 2.0);
        let s2 = Self::advance(&s0, &a2, &v2, h / 2.0);
        let (a3, _) = self.evaluate(&s2);
        let v3 = Self::stage_speeds(&s2, &v2, h / 2.0);
        let s3 = Self::advance(&s0, &a3, &v3, h);
        let (a4, _) = self.evaluate(&s3);
        let v4 = Self::stage_speeds(&s3, &v3, h);
        let acc = (a1 + a2 * 2.0 + a3 * 2.0 + a4) / 6.0;
        let vel = (v1 + v2 * 2.0 + v3 * 2.0 + v4) / 6.0;
        let mut next = Self::advance(&s0, &acc, &vel, h);
        next.time = s0.time + h;
        self.stop_torque = l1;
        if !self.settings.hinges_locked
            && (0..4).any(|i| {
                next.hinge_angle[i] < 0.0
                    || next.hinge_angle[i] > FOLDED
                    || Self::moving_into_stop(&next, i)
            })
        {
            // Putting an arm back on its stop changes the geometry at fixed speeds; restore the
            // system's linear and angular momentum exactly (the stop's impulse is internal).
            let before = self.momenta(&next);
            self.resolve_stops(&mut next, &l1);
            self.restore_momenta(&mut next, &before);
        }
        self.angular_acceleration = (next.angular_velocity - s0.angular_velocity) / h;
        self.state = next;
    }

    fn update_motors(&mut self, command: &[f64; 4], h: f64) {
        let s = &mut self.state;
        let p = &self.model.params.propeller;
        for i in 0..4 {
            let target = command[i].clamp(p.thrust_min, p.thrust_max);
            let f = s.thrust[i];
            let reversing = target * f < 0.0 || (f == 0.0 && s.reversal_wait[i] > 0.0);
            if reversing && f != 0.0 {
                // Spin down toward zero first; then wait for the reversal.
                let next = f + (0.0 - f) * (h / self.settings.motor_time_constant).min(1.0);
                s.thrust[i] = if next.abs() < 0.05 { 0.0 } else { next };
                if s.thrust[i] == 0.0 {
                    s.reversal_wait[i] = self.settings.reversal_delay;
                }
            } else if s.reversal_wait[i] > 0.0 {
                s.reversal_wait[i] = (s.reversal_wait[i] - h).max(0.0);
            } else {
                // The exact step response of the first-order lag over the step, slew-limited.
                let follow = 1.0 - (-h / self.settings.motor_time_constant).exp();
                let limit = self.settings.thrust_rate_limit * h;
                s.thrust[i] = f + ((target - f) * follow).clamp(-limit, limit);
            }
        }
    }

    /// The state as the controller sees it: the whole vehicle's centre of mass and the body's
    /// attitude and rate.
    pub fn vehicle_state(&self) -> VehicleState<f64> {
        let s = &self.state;
        let p = &self.model.params;
        let r = s.attitude.to_rotation_matrix().into_inner();
        let w = s.angular_velocity;
        // Centre-of-mass offset and velocity relative to B, frame B, summed over the bodies.
        let mut first = Vector3::zeros();
        let mut rate = Vector3::zeros();
        for i in 0..4 {
            let com = self.model.arm_com(i, s.hinge_angle[i]);
            let y = self.model.body_from_hinge[i].column(1).into_owned();
            let arm_vel = w.cross(&com) + y.cross(&(com - self.model.hinge_b[i])) * s.hinge_rate[i];
            first += com * p.arm_mass;
            rate += arm_vel * p.arm_mass;
        }
        if let Some(pl) = &self.model.payload {
            first += pl.com_from_body_com * pl.mass;
            rate += w.cross(&pl.com_from_body_com) * pl.mass;
        }
        let m = self.model.total_mass();
        VehicleState {
            position_e: s.position + r * first / m,
            velocity_e: s.velocity + r * rate / m,
            attitude: s.attitude,
            angular_velocity_b: w,
            angular_acceleration_b: self.angular_acceleration,
        }
    }

    /// Total mechanical energy (kinetic + gravitational if gravity is on), J.
    pub fn energy(&self) -> f64 {
        let s = &self.state;
        let k = self.kinematics(s);
        let nu = Self::speeds(s);
        let kinetic = 0.5 * (nu.transpose() * Self::mass_matrix(&k) * nu)[0];
        let p = &self.model.params;
        let potential = if self.settings.gravity {
            p.gravity
                * (0..6)
                    .map(|b| k.mass[b] * (s.position.z + k.rel_pos[b].z))
                    .sum::<f64>()
        } else {
            0.0
        };
        kinetic + potential
    }

    /// Total angular momentum about the system's centre of mass, frame `E`, N m s.
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let s = &self.state;
        let k = self.kinematics(s);
        let nu = Self::speeds(s);
        let c = self.vehicle_state();
        let mut h = Vector3::zeros();
        for b in 0..6 {
            let vb: Vector3<f64> = k.jac[b].fixed_rows::<3>(0) * nu;
            let r = s.position + k.rel_pos[b];
            h += (r - c.position_e).cross(&(vb * k.mass[b])) + k.inertia[b] * k.omega[b];
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::VehicleParams;

    #[test]
    fn the_block_mass_matrix_equals_the_dense_sum_over_the_bodies() {
        let params = VehicleParams::experimental();
        let model = MultibodyModel::with_payload(&params).unwrap();
        let mut s = SimState::at_rest(Vector3::zeros(), FoldPattern::UNFOLDED, [1.0; 4]);
        s.hinge_angle = [0.3, 1.2, 0.0, FOLDED];
        s.hinge_rate = [0.5, -1.0, 2.0, 0.0];
        s.attitude = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
        s.angular_velocity = Vector3::new(1.0, -2.0, 0.5);
        let sim = Simulator::new(model, SimulatorSettings::default(), s);
        let k = sim.kinematics(&s);
        let mut dense = Mass::zeros();
        let mut f_dense = Nu::zeros();
        let wrenches = sim.body_wrenches(&s, &k);
        for b in 0..6 {
            let jv = k.jac[b].fixed_rows::<3>(0);
            let jw = k.jac[b].fixed_rows::<3>(3);
            dense += jv.transpose() * jv * k.mass[b] + jw.transpose() * (k.inertia[b] * jw);
            f_dense += jv.transpose() * wrenches[b].0 + jw.transpose() * wrenches[b].1;
        }
        assert!((Simulator::mass_matrix(&k) - dense).amax() < 1e-15);
        let f = sim.forces(&s, &k);
        assert!((f_dense - f).amax() < 1e-13, "{f_dense} vs {f}");
    }

    #[test]
    fn the_composite_rigid_body_matches_the_general_equations_on_the_stops() {
        let params = VehicleParams::experimental();
        let models = [
            MultibodyModel::new(&params).unwrap(),
            MultibodyModel::with_payload(&params).unwrap(),
        ];
        for (n, model) in models.into_iter().enumerate() {
            for pattern in 0..16u8 {
                let beta: [f64; 4] =
                    core::array::from_fn(|i| if pattern & (1 << i) != 0 { FOLDED } else { 0.0 });
                let mut s = SimState::at_rest(
                    Vector3::new(0.3, -0.2, 1.0),
                    FoldPattern::UNFOLDED,
                    [0.0; 4],
                );
                s.hinge_angle = beta;
                s.attitude = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1 + pattern as f64);
                s.angular_velocity = Vector3::new(0.7, -0.4, 1.3) * (n as f64 + 0.5);
                s.velocity = Vector3::new(1.0, 2.0, -0.5);
                s.thrust = core::array::from_fn(|i| {
                    if beta[i] > 0.0 {
                        -1.2 - 0.1 * i as f64
                    } else {
                        1.4 + 0.2 * i as f64
                    }
                });
                let settings = SimulatorSettings {
                    hinges_locked: true,
                    ..SimulatorSettings::default()
                };
                let sim = Simulator::new(model.clone(), settings, s);
                let c = model.composite(&beta).unwrap();
                let (fast, lf) = sim.rigid_accelerations(&s, &c).unwrap();
                let (slow, ls) = sim.accelerations(&s);
                assert!(
                    (fast - slow).amax() < 1e-9,
                    "pattern {pattern}: {fast} vs {slow}"
                );
                for i in 0..4 {
                    assert!(
                        (lf[i] - ls[i]).abs() < 1e-9,
                        "pattern {pattern} arm {i}: {lf:?} vs {ls:?}"
                    );
                }
            }
        }
    }
}
