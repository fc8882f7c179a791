//! The shared test helper (feature `testing`): the reference-vehicle fixture, proptest
//! strategies, and invariant checkers for allocators, reusable on any vehicle.
//!
//! - [`reference_model`]: the paper's experimental vehicle, built once per process;
//! - [`configuration`], [`thrusts`], [`command`], [`perturbed_vehicle`]: strategies over the
//!   model's inputs;
//! - [`RequestKind`] and [`request_for`]: requests inside the feasible set, on its faces and
//!   vertices, and far outside it, built from a problem's own constraints;
//! - [`requests`]: the proptest strategy over all kinds;
//! - [`RequestGenerator`]: the same distribution from a seeded, dependency-free generator,
//!   for runs of 10⁵ requests and for benchmarks;
//! - `check_*`: the invariants every allocator must keep, returning a description of the
//!   first violation;
//! - [`FlightOp`], [`flight_ops`] and [`check_flight_step`]: hostile flights through
//!   [`FlightState`] — random transitions, clock steps and control steps whose numbers are
//!   now and then NaN, ±∞, ±MAX or huge — and the invariants every step must keep.

use nalgebra::{UnitQuaternion, Vector3, Vector4};
use proptest::prelude::*;

use crate::allocation::{Allocation, AllocationProblem, Allocator, FoldingOffsets, Status};
use crate::arm_swing::HingeState;
use crate::control::{PositionSetpoint, VehicleState};
use crate::scalar::{c, to_f64, Real};
use crate::states::{ControlOutput, FlightState, IllegalTransition, StateKind};
use crate::{Configuration, VehicleModel, VehicleParams};

/// The paper's experimental vehicle, built once per process.
pub fn reference_model() -> &'static VehicleModel<f64> {
    static MODEL: std::sync::OnceLock<VehicleModel<f64>> = std::sync::OnceLock::new();
    MODEL.get_or_init(VehicleModel::experimental)
}

/// Any configuration.
pub fn configuration() -> impl Strategy<Value = Configuration> {
    prop::sample::select(Configuration::ALL.to_vec())
}

/// Four thrusts anywhere in `[−5, 9]` N (beyond both propeller limits of the reference).
pub fn thrusts() -> impl Strategy<Value = Vector4<f64>> {
    prop::array::uniform4(-5.0f64..9.0).prop_map(Vector4::from)
}

/// A command `(f_Σ, τ_x, τ_y, τ_z)` spanning the reference's feasible set and beyond.
pub fn command() -> impl Strategy<Value = Vector4<f64>> {
    (-2.0f64..32.0, -1.0f64..1.0, -1.0f64..1.0, -0.3f64..0.3)
        .prop_map(|(f, x, y, z)| Vector4::new(f, x, y, z))
}

/// The reference vehicle with its geometric and inertial parameters scaled by random factors
/// in [0.8, 1.25] and a random arm angle in (−0.3, 0.3) rad, so properties are not tied to its
/// symmetries.
pub fn perturbed_vehicle() -> impl Strategy<Value = VehicleParams<f64>> {
    (prop::array::uniform16(0.8f64..1.25), -0.3f64..0.3).prop_map(|(k, theta)| {
        let mut p = VehicleParams::<f64>::experimental();
        p.arm_mass *= k[0];
        p.body_mass *= k[1];
        p.arm_inertia *= k[2];
        p.propeller_from_arm_com.x *= k[3];
        p.hinge_from_arm_com.x *= k[4];
        p.hinge_from_arm_com.z *= k[5];
        p.body_com_from_hinge_1.x *= k[6];
        p.body_com_from_hinge_1.y *= k[7];
        p.body_com_from_hinge_1.z *= k[8];
        p.propeller.kappa_forward *= k[9];
        p.propeller.kappa_reverse *= k[10];
        p.inertia.unfolded *= k[11];
        p.inertia.two_arms_folded_24 *= k[12];
        p.inertia.two_arms_folded_13 *= k[13];
        p.inertia.four_arms_folded *= k[14];
        if let Some(pl) = p.payload.as_mut() {
            pl.mass *= k[15];
        }
        p.arm_angle = theta;
        p
    })
}

/// Where a test request lies relative to the feasible set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestKind {
    /// `M u` for `u` inside the thrust box (may still break a folding bound).
    Inside,
    /// `M u` for `u` with one to four thrusts on their bounds: faces, edges and vertices.
    Boundary,
    /// Thrusts far beyond both bounds.
    FarOutside,
    /// A tiny request near the degenerate vertex `u = 0`.
    NearZero,
}

/// Builds a request of `kind` from numbers in `[0, 1)` (`unit` has 9 entries).
pub fn request_for(
    problem: &AllocationProblem<f64>,
    kind: RequestKind,
    unit: &[f64; 9],
) -> Vector4<f64> {
    let lo = problem.bounds.lower;
    let hi = problem.bounds.upper;
    let mut u = Vector4::from_fn(|i, _| lo[i] + (hi[i] - lo[i]) * unit[i]);
    match kind {
        RequestKind::Inside => {}
        RequestKind::Boundary => {
            // Pin 1..4 thrusts to a bound, chosen by the remaining numbers.
            let count = 1 + (unit[4] * 4.0) as usize;
            for j in 0..count.min(4) {
                let i = ((unit[5 + j % 4] * 4.0) as usize).min(3);
                u[i] = if unit[(i + j) % 4] < 0.5 {
                    lo[i]
                } else {
                    hi[i]
                };
            }
        }
        RequestKind::FarOutside => {
            for i in 0..4 {
                let span = hi[i] - lo[i];
                u[i] = lo[i] + span * (3.0 * unit[i] - 1.0) * 3.0;
            }
        }
        RequestKind::NearZero => {
            u *= 1e-6 * unit[8];
        }
    }
    let mut v = problem.mixer * u;
    if !problem.thrust_commanded {
        v[0] = 0.0;
    }
    v
}

/// The proptest strategy: every [`RequestKind`] with equal weight.
pub fn requests(problem: AllocationProblem<f64>) -> impl Strategy<Value = Vector4<f64>> {
    let kind = prop_oneof![
        Just(RequestKind::Inside),
        Just(RequestKind::Boundary),
        Just(RequestKind::FarOutside),
        Just(RequestKind::NearZero),
    ];
    (kind, prop::array::uniform9(0.0f64..1.0))
        .prop_map(move |(k, unit)| request_for(&problem, k, &unit))
}

/// A non-finite request: some components NaN or ±∞.
pub fn non_finite_requests() -> impl Strategy<Value = Vector4<f64>> {
    let bad = prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)];
    (prop::array::uniform4(-10.0f64..10.0), 0usize..4, bad).prop_map(|(mut x, i, b)| {
        x[i] = b;
        Vector4::from(x)
    })
}

/// SplitMix64: a seeded generator with no dependencies, for long runs and benchmarks.
#[derive(Clone, Debug)]
pub struct RequestGenerator {
    state: u64,
    count: u64,
}

impl RequestGenerator {
    /// A generator with a seed.
    pub fn new(seed: u64) -> Self {
        RequestGenerator {
            state: seed,
            count: 0,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The next request, cycling through the kinds.
    pub fn next_request(
        &mut self,
        problem: &AllocationProblem<f64>,
    ) -> (RequestKind, Vector4<f64>) {
        const KINDS: [RequestKind; 4] = [
            RequestKind::Inside,
            RequestKind::Boundary,
            RequestKind::FarOutside,
            RequestKind::NearZero,
        ];
        let kind = KINDS[(self.count % 4) as usize];
        self.count += 1;
        let unit: [f64; 9] = core::array::from_fn(|_| self.unit());
        (kind, request_for(problem, kind, &unit))
    }
}

/// The benchmark's request sequences of one problem (seed `0xbe5eed`), `per_kind` each:
/// **hover**, a slow random walk around `(m g, 0, 0, 0)` (consecutive requests close, as in a
/// control loop, so a warm start works as in flight); **aggressive**, a faster walk reaching
/// well into the thrust box; **saturated**, thrusts pinned to 1–4 bounds (faces, edges,
/// vertices) in random order; **infeasible**, thrusts far beyond both bounds in random order.
/// `weight` is `m g` of the configuration (unused with four arms folded, where the walk is
/// around zero).
pub fn benchmark_requests(
    p: &AllocationProblem<f64>,
    weight: f64,
    per_kind: usize,
) -> Vec<(&'static str, Vec<Vector4<f64>>)> {
    let mut g = RequestGenerator::new(0xbe_5eed);
    let hover0 = if p.thrust_commanded {
        Vector4::new(weight, 0.0, 0.0, 0.0)
    } else {
        Vector4::zeros()
    };
    let walk = |g: &mut RequestGenerator, scale: Vector4<f64>| {
        let mut v = hover0;
        (0..per_kind)
            .map(|_| {
                for k in 0..4 {
                    v[k] = 0.9 * v[k] + 0.1 * hover0[k] + scale[k] * (g.unit() - 0.5);
                }
                v
            })
            .collect::<Vec<_>>()
    };
    let hover = walk(&mut g, Vector4::new(0.2, 0.01, 0.01, 0.005));
    let aggressive = walk(&mut g, Vector4::new(2.0, 0.15, 0.15, 0.04));
    let kind = |g: &mut RequestGenerator, k: RequestKind| {
        (0..per_kind)
            .map(|_| {
                let unit: [f64; 9] = core::array::from_fn(|_| g.unit());
                request_for(p, k, &unit)
            })
            .collect::<Vec<_>>()
    };
    let saturated = kind(&mut g, RequestKind::Boundary);
    let infeasible = kind(&mut g, RequestKind::FarOutside);
    vec![
        ("hover", hover),
        ("aggressive", aggressive),
        ("saturated", saturated),
        ("infeasible", infeasible),
    ]
}

/// The returned thrusts hold their per-propeller bounds exactly, and the method's own output
/// before the final projection ([`Allocation::raw_thrusts`]) holds them to `raw_tol` (N), so
/// that a wrong method cannot hide behind the projection. (The pseudoinverse clips by
/// design: check it with an infinite `raw_tol`.)
pub fn check_thrust_bounds<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    raw_tol: f64,
) -> Result<(), String> {
    for i in 0..4 {
        let (lo, hi) = (problem.bounds.lower[i], problem.bounds.upper[i]);
        let u = a.thrusts[i];
        if !(u >= lo && u <= hi) {
            return Err(format!(
                "thrust {} = {} outside [{}, {}]",
                i + 1,
                to_f64(u),
                to_f64(lo),
                to_f64(hi)
            ));
        }
        let raw = to_f64(a.raw_thrusts[i]);
        if !(raw >= to_f64(lo) - raw_tol && raw <= to_f64(hi) + raw_tol) {
            return Err(format!(
                "the method's thrust {} = {raw} is outside [{}, {}] by more than {raw_tol:e} before the final projection",
                i + 1,
                to_f64(lo),
                to_f64(hi)
            ));
        }
    }
    Ok(())
}

/// The folding bounds of the call, `G_i u ≥ c_i + δ` for the held arms, hold to `tol` (N m)
/// on the method's raw output (before the final projection onto the box, which can only
/// move it by the raw tolerance of [`check_thrust_bounds`]).
pub fn check_folding_bounds_with<T: Real>(
    problem: &AllocationProblem<T>,
    offsets: &FoldingOffsets<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    let call = problem.call_bounds(offsets);
    let g = problem.folding * a.raw_thrusts;
    for i in call.enabled.folding().iter() {
        let s = to_f64(g[i] - call.rhs[8 + i]);
        if !(s >= -tol) {
            return Err(format!(
                "folding bound of arm {} violated by {:e} N m (G u = {}, needed {})",
                i + 1,
                -s,
                to_f64(g[i]),
                to_f64(call.rhs[8 + i])
            ));
        }
    }
    Ok(())
}

/// The paper's folding bounds `G u ⪰ δ` hold to `tol` (N m) on the raw output.
pub fn check_folding_bounds<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    check_folding_bounds_with(problem, &FoldingOffsets::none(), a, tol)
}

/// Every output number is finite.
pub fn check_finite<T: Real>(a: &Allocation<T>) -> Result<(), String> {
    let all = a
        .thrusts
        .iter()
        .chain(a.raw_thrusts.iter())
        .chain(a.achieved.iter())
        .chain(a.shortfall.iter())
        .chain(core::iter::once(&a.holding_shortfall));
    if all.map(|x| to_f64(*x)).all(f64::is_finite) {
        Ok(())
    } else {
        Err(format!("non-finite output {:?}", a.thrusts))
    }
}

/// `achieved = M u` is consistent with the thrusts.
pub fn check_achieved<T: Real>(
    problem: &AllocationProblem<T>,
    a: &Allocation<T>,
    tol: f64,
) -> Result<(), String> {
    let d = to_f64((problem.mixer * a.thrusts - a.achieved).amax());
    if d <= tol {
        Ok(())
    } else {
        Err(format!("achieved differs from M u by {d:e}"))
    }
}

/// The numbers a hostile caller passes besides ordinary ones: NaN, ±∞, ±MAX of `f64` and
/// `f32`, huge and tiny finite values, −0, and values just past the default
/// [`InputLimits`](crate::control::InputLimits) of the yaw and the body rate.
pub const HOSTILE_NUMBERS: [f64; 18] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    -f64::MAX,
    f32::MAX as f64,
    -(f32::MAX as f64),
    1e308,
    -1e20,
    1e20,
    1e6,
    -1e6,
    5e-324,
    -0.0,
    1e-30,
    10_000.000_1,
    -100.001,
    3e38,
];

/// A number from `g`: with probability `p` one of [`HOSTILE_NUMBERS`], else `typical`
/// times a uniform number in `[−1, 1)`.
fn hostile_number(g: &mut RequestGenerator, p: f64, typical: f64) -> f64 {
    if g.unit() < p {
        HOSTILE_NUMBERS[((g.unit() * HOSTILE_NUMBERS.len() as f64) as usize).min(17)]
    } else {
        typical * (2.0 * g.unit() - 1.0)
    }
}

/// One step of a flight through [`FlightState`]: a transition with its arguments, a clock
/// step, or a control step with its inputs (any of which may be hostile).
// The control step's inputs are most of an operation: boxing them would only cost the
// long run an allocation per step.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightOp {
    /// [`FlightState::control`], or [`FlightState::control_with_hinges`] with hinges.
    Control {
        /// The state estimate.
        state: VehicleState<f64>,
        /// The setpoint.
        setpoint: PositionSetpoint<f64>,
        /// The measured hinges (`None`: `control`).
        hinges: Option<HingeState<f64>>,
    },
    /// [`FlightState::advance`] by this many seconds.
    Advance(f64),
    /// [`FlightState::fold_two_arms`].
    FoldTwoArms {
        /// The pair (sometimes one that cannot be folded into).
        pair: Configuration,
        /// Its current yaw, rad.
        current_yaw: f64,
        /// Its setpoint yaw, rad.
        setpoint_yaw: f64,
    },
    /// [`FlightState::unfold_two_arms`].
    UnfoldTwoArms {
        /// Its current yaw, rad.
        current_yaw: f64,
        /// Its setpoint yaw, rad.
        setpoint_yaw: f64,
    },
    /// [`FlightState::complete_rebased`].
    CompleteRebased {
        /// Its current yaw, rad.
        current_yaw: f64,
        /// Its setpoint yaw, rad.
        setpoint_yaw: f64,
    },
    /// [`FlightState::complete`].
    Complete,
    /// [`FlightState::begin_fold_four`].
    BeginFoldFour,
    /// [`FlightState::begin_unfold_four`].
    BeginUnfoldFour,
    /// [`FlightState::land`].
    Land,
    /// [`FlightState::take_off`].
    TakeOff,
    /// [`FlightState::grasp`].
    Grasp,
}

impl FlightOp {
    /// An operation drawn from `g`: control steps three times in five (half of them with
    /// every number ordinary, the others with each number hostile one time in five; a
    /// quarter with hinges), clock steps one in ten, transitions the rest (their yaws hostile
    /// one time in four).
    pub fn draw(g: &mut RequestGenerator) -> Self {
        let kind = g.unit();
        let yaw = |g: &mut RequestGenerator| hostile_number(g, 0.25, 4.0);
        if kind < 0.6 {
            let p = if g.unit() < 0.5 { 0.0 } else { 0.2 };
            let v = |g: &mut RequestGenerator, typical: f64| {
                Vector3::new(
                    hostile_number(g, p, typical),
                    hostile_number(g, p, typical),
                    hostile_number(g, p, typical),
                )
            };
            let position = v(g, 2.0);
            let velocity = v(g, 2.0);
            let euler = v(g, 0.6);
            let rate = v(g, 6.0);
            let acceleration = v(g, 100.0);
            let mut attitude = UnitQuaternion::from_euler_angles(euler.x, euler.y, euler.z);
            if g.unit() < p * 0.25 {
                // Not a unit quaternion.
                attitude = UnitQuaternion::new_unchecked(attitude.into_inner() * 1.1);
            }
            let state = VehicleState {
                position_e: position,
                velocity_e: velocity,
                attitude,
                angular_velocity_b: rate,
                angular_acceleration_b: acceleration,
            };
            let setpoint = PositionSetpoint {
                position_e: v(g, 2.0),
                velocity_e: v(g, 1.0),
                acceleration_e: v(g, 3.0),
                yaw: hostile_number(g, p, 4.0),
                yaw_rate: hostile_number(g, p, 3.0),
                yaw_acceleration: hostile_number(g, p, 10.0),
            };
            let hinges = (g.unit() < 0.25).then(|| HingeState {
                angle: core::array::from_fn(|_| 0.8 + hostile_number(g, p, 0.8)),
                rate: core::array::from_fn(|_| hostile_number(g, p, 30.0)),
            });
            FlightOp::Control {
                state,
                setpoint,
                hinges,
            }
        } else if kind < 0.7 {
            FlightOp::Advance(hostile_number(g, 0.2, 0.3))
        } else {
            let which = ((g.unit() * 9.0) as usize).min(8);
            let (current_yaw, setpoint_yaw) = (yaw(g), yaw(g));
            match which {
                0 | 1 => FlightOp::FoldTwoArms {
                    pair: Configuration::ALL[((g.unit() * 5.0) as usize).min(4)],
                    current_yaw,
                    setpoint_yaw,
                },
                2 => FlightOp::UnfoldTwoArms {
                    current_yaw,
                    setpoint_yaw,
                },
                3 => FlightOp::CompleteRebased {
                    current_yaw,
                    setpoint_yaw,
                },
                4 => FlightOp::Complete,
                5 => FlightOp::BeginFoldFour,
                6 => FlightOp::BeginUnfoldFour,
                7 => {
                    if g.unit() < 0.5 {
                        FlightOp::Land
                    } else {
                        FlightOp::TakeOff
                    }
                }
                _ => FlightOp::Grasp,
            }
        }
    }

    /// The yaw arguments of a transition that takes them.
    pub fn yaws(&self) -> Option<(f64, f64)> {
        match *self {
            FlightOp::FoldTwoArms {
                current_yaw,
                setpoint_yaw,
                ..
            }
            | FlightOp::UnfoldTwoArms {
                current_yaw,
                setpoint_yaw,
            }
            | FlightOp::CompleteRebased {
                current_yaw,
                setpoint_yaw,
            } => Some((current_yaw, setpoint_yaw)),
            _ => None,
        }
    }

    /// Applies the operation to `flight` (numbers converted to `T`): the next state, the
    /// control step's output (for [`FlightOp::Control`]) and the refusal's argument (for a
    /// refused transition: `Some(None)` no such transition, `Some(Some(field))` an invalid
    /// argument).
    pub fn apply<'c, T: Real, A: Allocator<T>>(
        &self,
        flight: FlightState<'c, T, A>,
    ) -> StepResult<'c, T, A> {
        let t = |x: f64| c::<T>(x);
        let mut out = None;
        let transition = |r: Result<FlightState<'c, T, A>, IllegalTransition<'c, T, A>>| match r {
            Ok(s) => (s, None),
            Err(e) => (e.state, Some(e.invalid_argument.map(|p| p.field))),
        };
        let (flight, refused) = match *self {
            FlightOp::Control {
                state,
                setpoint,
                hinges,
            } => {
                let mut flight = flight;
                let (state, setpoint) = cast_inputs::<T>(&state, &setpoint);
                out = Some(match hinges {
                    None => flight.control(&state, &setpoint),
                    Some(h) => flight.control_with_hinges(
                        &state,
                        &setpoint,
                        &HingeState {
                            angle: h.angle.map(t),
                            rate: h.rate.map(t),
                        },
                    ),
                });
                (flight, None)
            }
            FlightOp::Advance(dt) => (flight.advance(t(dt)), None),
            FlightOp::FoldTwoArms {
                pair,
                current_yaw,
                setpoint_yaw,
            } => transition(flight.fold_two_arms(pair, t(current_yaw), t(setpoint_yaw))),
            FlightOp::UnfoldTwoArms {
                current_yaw,
                setpoint_yaw,
            } => transition(flight.unfold_two_arms(t(current_yaw), t(setpoint_yaw))),
            FlightOp::CompleteRebased {
                current_yaw,
                setpoint_yaw,
            } => transition(flight.complete_rebased(t(current_yaw), t(setpoint_yaw))),
            FlightOp::Complete => transition(flight.complete()),
            FlightOp::BeginFoldFour => transition(flight.begin_fold_four()),
            FlightOp::BeginUnfoldFour => transition(flight.begin_unfold_four()),
            FlightOp::Land => transition(flight.land()),
            FlightOp::TakeOff => transition(flight.take_off()),
            FlightOp::Grasp => transition(flight.grasp()),
        };
        StepResult {
            flight,
            output: out,
            refused,
        }
    }
}

/// A state and setpoint in `T` (each number rounded: `f64::MAX` becomes `∞` in `f32`).
fn cast_inputs<T: Real>(
    state: &VehicleState<f64>,
    setpoint: &PositionSetpoint<f64>,
) -> (VehicleState<T>, PositionSetpoint<T>) {
    let t = |x: f64| c::<T>(x);
    (
        VehicleState {
            position_e: state.position_e.map(t),
            velocity_e: state.velocity_e.map(t),
            attitude: UnitQuaternion::new_unchecked(nalgebra::Quaternion::from(
                state.attitude.coords.map(t),
            )),
            angular_velocity_b: state.angular_velocity_b.map(t),
            angular_acceleration_b: state.angular_acceleration_b.map(t),
        },
        PositionSetpoint {
            position_e: setpoint.position_e.map(t),
            velocity_e: setpoint.velocity_e.map(t),
            acceleration_e: setpoint.acceleration_e.map(t),
            yaw: t(setpoint.yaw),
            yaw_rate: t(setpoint.yaw_rate),
            yaw_acceleration: t(setpoint.yaw_acceleration),
        },
    )
}

/// What [`FlightOp::apply`] did.
pub struct StepResult<'c, T: Real, A> {
    /// The state after the operation.
    pub flight: FlightState<'c, T, A>,
    /// The control step's output.
    pub output: Option<ControlOutput<T>>,
    /// A refused transition: `None` inside when the state has no such transition, else the
    /// invalid argument's name.
    pub refused: Option<Option<&'static str>>,
}

/// Random flights: 1 to `max_len` operations, each drawn by [`FlightOp::draw`] from its own
/// seed (so shrinking drops operations).
pub fn flight_ops(max_len: usize) -> impl Strategy<Value = Vec<FlightOp>> {
    prop::collection::vec(any::<u64>(), 1..max_len).prop_map(|seeds| {
        seeds
            .into_iter()
            .map(|s| FlightOp::draw(&mut RequestGenerator::new(s)))
            .collect()
    })
}

/// The configuration whose cascade a state flies (`None`: a constant command).
fn flying(kind: StateKind) -> Option<Configuration> {
    match kind {
        StateKind::FoldingFourArms
        | StateKind::UnfoldingFourArms
        | StateKind::Landed
        | StateKind::Grasping => None,
        k => k.configuration().or(k.change().map(|(_, to)| to)),
    }
}

/// Whether `kind` has the transition `op` at all (the vehicle has every configuration).
fn has_transition(kind: StateKind, op: &FlightOp) -> bool {
    use StateKind as K;
    let two_arms_change = matches!(
        kind,
        K::FoldingTwoArms24
            | K::FoldingTwoArms13
            | K::UnfoldingTwoArms24
            | K::UnfoldingTwoArms13
            | K::UnfoldingTwoArms24Payload
    );
    let change = two_arms_change || matches!(kind, K::FoldingFourArms | K::UnfoldingFourArms);
    match op {
        FlightOp::FoldTwoArms { pair, .. } => {
            kind == K::Unfolded
                && matches!(
                    pair,
                    Configuration::TwoArmsFolded24 | Configuration::TwoArmsFolded13
                )
        }
        FlightOp::UnfoldTwoArms { .. } => {
            matches!(kind, K::TwoArms24 | K::TwoArms13 | K::TwoArms24Payload)
        }
        FlightOp::CompleteRebased { .. } | FlightOp::Complete => change,
        FlightOp::BeginFoldFour | FlightOp::Land => kind == K::Unfolded,
        FlightOp::BeginUnfoldFour => kind == K::FourArms,
        FlightOp::TakeOff | FlightOp::Grasp => kind == K::Landed,
        FlightOp::Control { .. } | FlightOp::Advance(_) => true,
    }
}

/// The invariants of one step `op` taken from a state of `before` (its kind, yaw offset and
/// clock), with `step` its result:
/// - no internal number is ever non-finite: the yaw offset lies in `[−π, π]`, the clock is
///   finite and not negative;
/// - a transition is refused exactly when the state lacks it or one of its yaws is not
///   within the limits ([`InputLimits::admits_yaw`](crate::control::InputLimits::admits_yaw)),
///   naming which, and a refused one changes nothing;
/// - a control step's thrusts and speeds are finite; in a state that flies a cascade
///   either the step controls attitude (an allocation of a usable request, thrusts in the
///   box) or it reports a fault (with exactly the flying configuration's safe thrusts), and
///   it reports one exactly when an input is not finite or beyond its limits; a state with
///   a constant command gives it, with neither allocation nor fault.
pub fn check_flight_step<T: Real, A: Allocator<T>>(
    before: (StateKind, T, T),
    op: &FlightOp,
    step: &StepResult<'_, T, A>,
) -> Result<(), String> {
    let (kind, yaw_offset, elapsed) = before;
    let st = &step.flight;
    let offset = to_f64(st.yaw_offset());
    if !(offset.abs() <= core::f64::consts::PI * (1.0 + 1e-6)) {
        return Err(format!("yaw offset {offset} after {op:?}"));
    }
    let clock = to_f64(st.elapsed());
    if !(clock.is_finite() && clock >= 0.0) {
        return Err(format!("clock {clock} after {op:?}"));
    }
    let ctx = st.context();
    let limits = ctx.settings().limits;
    let admits = |y: f64| limits.admits_yaw(c::<T>(y));
    if let Some(refused) = step.refused {
        if st.kind() != kind || st.yaw_offset() != yaw_offset || st.elapsed() != elapsed {
            return Err(format!(
                "refused {op:?} changed {kind:?} to {:?}",
                st.kind()
            ));
        }
        let valid_yaws = op.yaws().is_none_or(|(a, b)| admits(a) && admits(b));
        match refused {
            None if has_transition(kind, op) && valid_yaws => {
                return Err(format!("{op:?} refused in {kind:?} as no transition"))
            }
            Some(field) if valid_yaws || !has_transition(kind, op) => {
                return Err(format!("{op:?} refused in {kind:?} for {field}"))
            }
            _ => {}
        }
    } else if !matches!(op, FlightOp::Control { .. } | FlightOp::Advance(_)) {
        if !has_transition(kind, op) {
            return Err(format!("{op:?} accepted in {kind:?}"));
        }
        if let Some((a, b)) = op.yaws() {
            if !(admits(a) && admits(b)) {
                return Err(format!("{op:?} accepted with an invalid yaw"));
            }
        }
    }
    let Some(out) = &step.output else {
        return Ok(());
    };
    let finite = |v: &Vector4<T>| v.iter().all(|x| x.is_finite());
    if !(finite(&out.thrusts) && finite(&out.speeds)) {
        return Err(format!("{kind:?}: thrusts {} after {op:?}", out.thrusts));
    }
    let FlightOp::Control {
        state, setpoint, ..
    } = op
    else {
        return Err("an output without a control step".into());
    };
    let Some(cfg) = flying(kind) else {
        return if out.fault.is_some() || out.allocation.is_some() {
            Err(format!("{kind:?}: a constant command with {:?}", out.fault))
        } else {
            Ok(())
        };
    };
    let problem = ctx
        .allocator(cfg)
        .ok_or("no allocator for the configuration that flies")?
        .problem();
    // The inputs as the controller saw them (in T), judged independently of it.
    let (s, p) = cast_inputs::<T>(state, setpoint);
    let usable = s.is_finite()
        && p.is_finite()
        && limits.implausible_state(&s).is_none()
        && limits.implausible_setpoint(&p).is_none();
    match (out.fault, &out.allocation) {
        (Some(fault), None) => {
            if usable {
                return Err(format!("{kind:?}: fault {fault} on usable inputs"));
            }
            if out.thrusts != problem.safe_thrusts {
                return Err(format!(
                    "{kind:?}: fault {fault} with thrusts {} instead of {cfg}'s safe {}",
                    out.thrusts, problem.safe_thrusts
                ));
            }
        }
        (None, Some(a)) => {
            if !usable {
                return Err(format!("{kind:?}: no fault on unusable inputs {op:?}"));
            }
            if a.status == Status::NonFiniteRequest || !finite(&out.request) {
                return Err(format!(
                    "{kind:?}: attitude control off ({:?}, request {}) with no fault",
                    a.status, out.request
                ));
            }
            let b = &problem.bounds;
            let inside =
                (0..4).all(|i| out.thrusts[i] >= b.lower[i] && out.thrusts[i] <= b.upper[i]);
            if !inside {
                return Err(format!("{kind:?}: thrusts {} outside the box", out.thrusts));
            }
        }
        (fault, a) => {
            return Err(format!(
                "{kind:?}: fault {fault:?} with allocation {}",
                a.is_some()
            ))
        }
    }
    Ok(())
}
