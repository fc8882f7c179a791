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
//! **Integration.** Fixed step ([`SimulatorSettings::step`], default 1 ms), classical
//! Runge–Kutta 4 on the smooth dynamics between events; stop contacts and impacts are
//! resolved at the end of each step.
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

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

type Jac = SMatrix<f64, 6, 10>;
type Spatial = SMatrix<f64, 6, 6>;
type Mass = SMatrix<f64, 10, 10>;
type Nu = SVector<f64, 10>;

use crate::configuration::FoldPattern;
use crate::control::VehicleState;
use crate::geometry::Geometry;
use crate::vehicle::VehicleParams;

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
            gravity: true,
            hinges_locked: false,
            composite_rigid_body: true,
        }
    }
}

/// The mass properties and geometry the simulator integrates.
#[derive(Clone, Debug)]
pub struct MultibodyModel {
    /// The vehicle's parameters.
    pub params: VehicleParams<f64>,
    /// `J_B`: the central body's inertia at its centre of mass, frame `B`, kg m².
    pub body_inertia: Matrix3<f64>,
    /// A payload welded to the central body, if held.
    pub payload: Option<PayloadBody>,
    hinge_b: [Vector3<f64>; 4],
    body_from_hinge: [Matrix3<f64>; 4],
}

/// A payload rigidly attached to the central body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadBody {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass relative to the body's, frame `B`, m.
    pub com_from_body_com: Vector3<f64>,
    /// Own inertia at its centre of mass, frame `B`, kg m².
    pub inertia: Matrix3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

fn rot_y(b: f64) -> Matrix3<f64> {
    let (s, c) = b.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

fn parallel_axis(m: f64, d: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
}

impl MultibodyModel {
    /// The model of a vehicle; `None` if the derived body inertia is not positive definite.
    pub fn new(params: &VehicleParams<f64>) -> Option<Self> {
        let g = Geometry::new(params, FoldPattern::UNFOLDED);
        let cm = g.vehicle_com_from_body_com;
        let mut arms = Matrix3::zeros();
        for i in 0..4 {
            let r = g.body_from_arm[i];
            arms += r * params.arm_inertia * r.transpose()
                + parallel_axis(params.arm_mass, &(g.arm_com_from_body_com[i] - cm));
        }
        let body_inertia = params.inertia.unfolded - arms - parallel_axis(params.body_mass, &(-cm));
        body_inertia.cholesky()?;
        let body_from_hinge = core::array::from_fn(|i| {
            let (s, c) = params.hinge_yaw(i).sin_cos();
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
        });
        Some(MultibodyModel {
            params: *params,
            body_inertia,
            payload: None,
            hinge_b: core::array::from_fn(|i| -params.body_com_from_hinge(i)),
            body_from_hinge,
        })
    }

    /// The model holding the vehicle file's payload (arms 2 and 4 folded around it) as a
    /// point mass at its centre of mass. The file's `J_{Σ,2f+D}` is not used here: for the
    /// experimental vehicle it is the authors' approximation `J_{Σ,2f} + diag(1e-3, 1e-3, 0)`,
    /// smaller than the box's own parallel-axis term, and the box's own inertia is unknown.
    /// (The controller keeps using the file's value: a realistic model mismatch.) `None` if
    /// the vehicle has no payload or the body inertia is not positive definite.
    pub fn with_payload(params: &VehicleParams<f64>) -> Option<Self> {
        let mut m = Self::new(params)?;
        let pl = params.payload.as_ref()?;
        m.payload = Some(PayloadBody {
            mass: pl.mass,
            com_from_body_com: pl.com_from_body_com,
            inertia: Matrix3::zeros(),
        });
        Some(m)
    }

    /// Total mass, with the payload if held, kg.
    pub fn total_mass(&self) -> f64 {
        self.params.total_mass(false) + self.payload.map_or(0.0, |p| p.mass)
    }

    /// `R^{BA_i}` at hinge angle `beta`.
    pub fn body_from_arm(&self, i: usize, beta: f64) -> Matrix3<f64> {
        self.body_from_hinge[i] * rot_y(beta)
    }

    /// `d_{A_iB}^B` at hinge angle `beta`.
    pub fn arm_com(&self, i: usize, beta: f64) -> Vector3<f64> {
        self.hinge_b[i] - self.body_from_arm(i, beta) * self.params.hinge_from_arm_com
    }

    /// `d_{CB}^B`: the whole vehicle's centre of mass at hinge angles `beta`.
    pub fn vehicle_com(&self, beta: &[f64; 4]) -> Vector3<f64> {
        let first = (0..4).fold(Vector3::zeros(), |s, i| {
            s + self.arm_com(i, beta[i]) * self.params.arm_mass
        });
        let first = first
            + self
                .payload
                .map_or(Vector3::zeros(), |p| p.com_from_body_com * p.mass);
        first / self.total_mass()
    }

    /// The whole vehicle's inertia at its centre of mass, frame `B`, at hinge angles `beta`.
    pub fn vehicle_inertia(&self, beta: &[f64; 4]) -> Matrix3<f64> {
        let cm = self.vehicle_com(beta);
        let mut j = self.body_inertia + parallel_axis(self.params.body_mass, &(-cm));
        for i in 0..4 {
            let r = self.body_from_arm(i, beta[i]);
            j += r * self.params.arm_inertia * r.transpose()
                + parallel_axis(self.params.arm_mass, &(self.arm_com(i, beta[i]) - cm));
        }
        if let Some(p) = &self.payload {
            j += p.inertia + parallel_axis(p.mass, &(p.com_from_body_com - cm));
        }
        j
    }

    /// The composite rigid body with the hinges fixed at `beta`.
    fn composite(&self, beta: &[f64; 4]) -> Option<Composite> {
        let p = &self.params;
        let mut mass = p.body_mass;
        let mut first = Vector3::zeros();
        let mut inertia = self.body_inertia;
        if let Some(pl) = &self.payload {
            mass += pl.mass;
            first += pl.com_from_body_com * pl.mass;
            inertia += pl.inertia + parallel_axis(pl.mass, &pl.com_from_body_com);
        }
        let mut arms = [CompositeArm::default(); 4];
        for i in 0..4 {
            let r = self.body_from_arm(i, beta[i]);
            let com = self.arm_com(i, beta[i]);
            let own = r * p.arm_inertia * r.transpose();
            mass += p.arm_mass;
            first += com * p.arm_mass;
            inertia += own + parallel_axis(p.arm_mass, &com);
            arms[i] = CompositeArm {
                com,
                hinge: self.hinge_b[i],
                axis: self.body_from_hinge[i].column(1).into_owned(),
                thrust_axis: r.column(2).into_owned(),
                propeller: com + r * p.propeller_from_arm_com,
                inertia: own,
            };
        }
        let mut spatial = Spatial::zeros();
        spatial
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * mass));
        spatial
            .fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&first)));
        spatial
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&skew(&first));
        spatial.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia);
        Some(Composite {
            beta: *beta,
            mass,
            first,
            inertia,
            spatial_inverse: spatial.try_inverse()?,
            arms,
        })
    }
}

/// One arm of the composite rigid body, frame `B`, relative to `B`.
#[derive(Clone, Copy, Debug, Default)]
struct CompositeArm {
    com: Vector3<f64>,
    hinge: Vector3<f64>,
    axis: Vector3<f64>,
    thrust_axis: Vector3<f64>,
    propeller: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// The vehicle as one rigid body at fixed hinge angles (frame `B`, about `B`).
#[derive(Clone, Copy, Debug)]
struct Composite {
    beta: [f64; 4],
    mass: f64,
    first: Vector3<f64>,
    inertia: Matrix3<f64>,
    spatial_inverse: Spatial,
    arms: [CompositeArm; 4],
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

/// Per-body kinematics for one state: index 0 the central body, 1..=4 the arms, 5 the
/// payload (zero mass when none is held).
struct Kinematics {
    /// Jacobians (6×10) of the bodies.
    jac: [Jac; 6],
    /// Velocity-product accelerations (a⁰, α⁰), frame E.
    bias: [(Vector3<f64>, Vector3<f64>); 6],
    /// Angular velocities, frame E.
    omega: [Vector3<f64>; 6],
    /// Inertias, frame E.
    inertia: [Matrix3<f64>; 6],
    /// Masses.
    mass: [f64; 6],
    /// Arm frames in E.
    arm_rot: [Matrix3<f64>; 4],
    /// Centres of mass relative to B, frame E (0 for the body itself).
    rel_pos: [Vector3<f64>; 6],
    /// Bodies in use: 5, or 6 with a payload.
    bodies: usize,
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
            composite: None,
        }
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

    fn on_stop(s: &SimState, i: usize) -> bool {
        let eps = 1e-9;
        (s.hinge_angle[i] <= eps || s.hinge_angle[i] >= FOLDED - eps)
            && s.hinge_rate[i].abs() <= 1e-9
    }

    /// Whether a held arm's stop torque `lambda` pushes it into its stop.
    fn pushes_in(s: &SimState, i: usize, lambda: f64) -> bool {
        if s.hinge_angle[i] <= FOLDED / 2.0 {
            lambda >= 0.0
        } else {
            lambda <= 0.0
        }
    }

    /// Reaction torque of propeller `i` per unit of its thrust, along the propeller axis
    /// (`eq:thrustToTorque`: κ⁺ or κ⁻ by the sign of the thrust, signed by the spin direction),
    /// m.
    fn reaction_per_thrust(&self, i: usize, thrust: f64) -> f64 {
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
    fn rigid_accelerations(&self, s: &SimState, c: &Composite) -> Option<(Nu, [f64; 4])> {
        let p = &self.model.params;
        let r = s.attitude.to_rotation_matrix().into_inner();
        let w = s.angular_velocity;
        let g_b = if self.settings.gravity {
            r.transpose() * Vector3::new(0.0, 0.0, -p.gravity)
        } else {
            Vector3::zeros()
        };
        let mut force = g_b * c.mass;
        let mut torque = c.first.cross(&g_b);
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
    fn evaluate(&self, s: &SimState) -> (Nu, [f64; 4]) {
        if let (true, Some(c)) = (self.settings.composite_rigid_body, &self.composite) {
            if c.beta == s.hinge_angle && self.all_held(s) {
                if let Some(out) = self.rigid_accelerations(s, c) {
                    return out;
                }
            }
        }
        self.accelerations(s)
    }

    fn kinematics(&self, s: &SimState) -> Kinematics {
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
    fn mass_matrix(k: &Kinematics) -> Mass {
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
    fn body_wrenches(&self, s: &SimState, k: &Kinematics) -> [(Vector3<f64>, Vector3<f64>); 6] {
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
    fn forces(&self, s: &SimState, k: &Kinematics) -> Nu {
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
    fn accelerations(&self, s: &SimState) -> (Nu, [f64; 4]) {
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
        // RK4 on (p, v, R, ω, β, β̇) with the stop logic inside each evaluation.
        let (a1, l1) = self.evaluate(&s0);
        let v1 = Self::speeds(&s0);
        let s1 = Self::advance(&s0, &a1, &v1, h / 2.0);
        let (a2, _) = self.evaluate(&s1);
        let v2 = Self::speeds(&s1);
        let s2 = Self::advance(&s0, &a2, &v2, h / 2.0);
        let (a3, _) = self.evaluate(&s2);
        let v3 = Self::speeds(&s2);
        let s3 = Self::advance(&s0, &a3, &v3, h);
        let (a4, _) = self.evaluate(&s3);
        let v4 = Self::speeds(&s3);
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
        self.state = next;
    }

    /// `A(q)` (6×10) with `[P; H_O] = A ν`: linear momentum and angular momentum about `E`'s
    /// origin, frame `E`.
    fn momentum_map(&self, s: &SimState) -> Jac {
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

    fn momenta(&self, s: &SimState) -> SVector<f64, 6> {
        self.momentum_map(s) * Self::speeds(s)
    }

    /// Adjusts `(v, ω)` so that the momenta equal `target` (6 equations, 6 unknowns).
    fn restore_momenta(&self, s: &mut SimState, target: &SVector<f64, 6>) {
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
    fn moving_into_stop(s: &SimState, i: usize) -> bool {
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
    fn resolve_stops(&self, s: &mut SimState, held_torque: &[f64; 4]) {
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
                s.thrust[i] = f + (target - f) * (h / self.settings.motor_time_constant).min(1.0);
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
