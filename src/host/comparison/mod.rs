//! The closed-loop comparison of allocators (`sec:experiments` in simulation): every
//! [`Scenario`] flown by the library's own controller — a
//! [`FlightState`](crate::states::FlightState) over a
//! [`FlightContext`] whose allocators are the method under test — in the multibody
//! [`crate::simulation`], with the metrics the paper reports plus the ones it could not
//! measure (unintended hinge motion, bound activity, allocation time). Host only (features
//! `std`, `clarabel`, `lqr`). The `hinged-quad compare` command runs it and writes the report
//! ([`report`]).
//!
//! **Controller.** [`FlightState::control`](crate::states::FlightState::control) at every simulator step (1 kHz), on the
//! simulator's exact state (no estimator, no latency); the scenario's configuration changes
//! are the state's own transitions, completed when the simulator's arms settle
//! ([`pilot`]). The allocators come from the gateway ([`crate::allocation::method`]); each
//! call is timed.
//!
//! **Conventional quadcopter.** The paper's baseline (`sec:figEight`): hinges welded in the
//! simulator, the hierarchical clamp without folding bounds
//! ([`AllocationProblem::without_folding_bounds`]). It flies the figure eights only.
//!
//! **Metrics** ([`metrics`]). Position error `‖p_ref − p‖` of the centre of mass and yaw
//! error `|ψ_ref − ψ|` (wrapped), mean and max over the tracked part of the run (hovering
//! configurations outside changes; the gap only before the fold). Share of control steps with
//! a thrust bound and with a folding bound active (pseudoinverse: clipped, resp. violated).
//! Unintended hinge motion: an arm further than [`RunSettings::hinge_tolerance_deg`] from
//! the stop its configuration puts it on, outside a change — events, total time, largest
//! angle. Allocation time per call.

pub mod campaign;
pub mod conditions;
pub mod metrics;
pub mod pilot;
pub mod plots;
pub mod report;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

use nalgebra::{Vector3, Vector4};
use serde::Serialize;

use crate::allocation::{
    method, Allocation, AllocationError, AllocationProblem, AllocationSettings, Allocator,
    FoldingOffsets, Method, QpSettings, Status,
};
use crate::attitude_gains::AttitudeGains;
use crate::configuration::Configuration;
use crate::control::{wrap_angle, yaw_of, VehicleState};
use crate::folding_bounds::FoldingBoundSettings;
use crate::model::VehicleModel;
use crate::scenario::Scenario;
use crate::simulation::{MultibodyModel, SimState, Simulator};
use crate::states::{ContextError, ControllerSettings, FlightContext, FlightState, StateKind};
use crate::validation::{ParameterError, Problem};
use crate::vehicle_file::Vehicle;

pub use conditions::FlightConditions;
pub use metrics::TransitionRecord;
use metrics::{BoundActivity, Step, Tracking, Transitions, UnintendedHingeMotion};
use pilot::{IllegalAction, Pilot};

/// What flies a run: the hinged vehicle with an allocation method, or the conventional
/// quadcopter (hinges welded, no folding bounds: the paper's baseline).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Flyer {
    /// The hinged vehicle, allocating with this method.
    Hinged(Method),
    /// A conventional quadcopter: hinges welded, hierarchical clamp without folding bounds.
    Conventional,
}

impl Flyer {
    /// Every flyer, in report order.
    pub const ALL: [Flyer; 6] = [
        Flyer::Hinged(Method::QpActiveSet),
        Flyer::Hinged(Method::QpActiveSetF32),
        Flyer::Hinged(Method::QpClarabel),
        Flyer::Hinged(Method::Hierarchical),
        Flyer::Hinged(Method::Pseudoinverse),
        Flyer::Conventional,
    ];

    /// Short name used in file names and tables: the method's, or `conventional`.
    pub fn name(self) -> &'static str {
        match self {
            Flyer::Hinged(m) => m.name(),
            Flyer::Conventional => "conventional",
        }
    }

    /// Parses a name as [`Flyer::name`] gives it (dashes accepted for underscores).
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.trim() == "conventional" {
            return Ok(Flyer::Conventional);
        }
        Method::parse(text).map(Flyer::Hinged).map_err(|_| {
            format!(
                "unknown allocator `{text}` (expected pinv, hierarchical, qp-clarabel, qp-active-set, qp-active-set-f32 or conventional)"
            )
        })
    }

    /// Whether this flyer can fly `scenario` (the conventional quadcopter cannot fold).
    pub fn applies_to(self, scenario: &Scenario) -> bool {
        !(self == Flyer::Conventional && scenario.changes_shape())
    }

    /// Whether it enforces the folding bounds (and so flies again at each positive margin).
    pub fn enforces_folding_bounds(self) -> bool {
        matches!(self, Flyer::Hinged(m) if m.enforces_folding_bounds())
    }
}

/// One run of a comparison: a scenario, a flyer and its folding margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpec {
    /// The scenario.
    pub scenario: Scenario,
    /// What flies it.
    pub flyer: Flyer,
    /// Folding margin `δ` of the allocator, N m (only the allocators that enforce the folding
    /// bounds use it).
    pub folding_margin: f64,
    /// The folding bounds of the controller's model: [`FoldingBoundSettings::EXACT`] (the
    /// default: `G u ⪰ c(ω) + δ` with the measured body rate) or
    /// [`FoldingBoundSettings::PAPER`] (`G u ⪰ δ`).
    pub folding_bounds: FoldingBoundSettings,
}

impl RunSpec {
    /// `qp_active_set` (exact bound), `qp_active_set paper`, `qp_active_set paper δ=0.005`.
    pub fn label(&self) -> String {
        allocator_label(self.flyer.name(), self.bounds_name(), self.folding_margin)
    }

    /// `"exact"`, `"paper"` ([`FoldingBoundSettings::name`]), or `"none"` for the
    /// conventional quadcopter.
    pub fn bounds_name(&self) -> &'static str {
        if self.flyer == Flyer::Conventional {
            "none"
        } else {
            self.folding_bounds.name()
        }
    }
}

fn allocator_label(name: &str, bounds: &str, margin: f64) -> String {
    let name = if bounds == "exact" || bounds == "none" {
        name.to_string()
    } else {
        format!("{name} {bounds}")
    };
    if margin > 0.0 {
        format!("{name} δ={}", margin_text(margin))
    } else {
        name.to_string()
    }
}

/// A folding margin as labels and file names write it: its shortest round-trip decimal when
/// that has at most 12 characters (`0.005`), else its exponent form (`1e-300`, not three
/// hundred zeros): exact either way, so two margins never share a text.
pub fn margin_text(margin: f64) -> String {
    let plain = format!("{margin}");
    if plain.len() <= 12 {
        plain
    } else {
        format!("{margin:e}")
    }
}

/// What a comparison needs about the vehicle, built and checked once.
#[derive(Clone, Debug)]
pub struct ComparisonVehicle {
    /// Name of the vehicle.
    pub name: String,
    /// The controller's model (mixers, folding bounds).
    pub model: VehicleModel<f64>,
    /// Attitude gains in [`Configuration::ALL`] order.
    pub gains: [AttitudeGains<f64>; 5],
    /// The controller's settings (position gains, transition thrusts and timeouts).
    pub controller: ControllerSettings<f64>,
    /// The simulated vehicle.
    pub plant: MultibodyModel,
    /// The simulated vehicle holding its payload, if it has one.
    pub plant_with_payload: Option<MultibodyModel>,
}

/// Why a comparison run could not be set up or flown.
#[derive(Debug)]
pub enum ComparisonError {
    /// The vehicle's model could not be derived.
    Model(crate::ModelError),
    /// LQR synthesis failed for a configuration.
    Gains(Configuration, crate::lqr::LqrError),
    /// An allocator could not be built.
    Allocation(AllocationError),
    /// The flight context could not be built.
    Context(ContextError),
    /// The central body's inertia derived from the measured unfolded inertia is not
    /// positive definite (the arms' inertia exceeds the vehicle's).
    NonPhysicalBodyInertia,
    /// The scenario needs the payload and the vehicle has none.
    NoPayload,
    /// The scenario scripts a transition the controller's state does not have.
    IllegalAction(IllegalAction),
    /// A worker thread stopped before it finished the run.
    Interrupted,
    /// A run setting or scenario parameter is out of range (NaN, infinite, non-positive, or
    /// a run longer than an hour).
    Setting(ParameterError),
    /// A campaign definition is invalid (the message names the field).
    Campaign(String),
}

impl core::fmt::Display for ComparisonError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ComparisonError::Model(e) => write!(f, "vehicle model: {e}"),
            ComparisonError::Gains(c, e) => write!(f, "LQR gains of {}: {e}", c.name()),
            ComparisonError::Allocation(e) => write!(f, "allocation: {e}"),
            ComparisonError::Context(e) => write!(f, "controller: {e}"),
            ComparisonError::NonPhysicalBodyInertia => write!(
                f,
                "inertia.unfolded_kg_m2 minus the arms' contribution is not positive definite: no central body has it"
            ),
            ComparisonError::NoPayload => {
                write!(f, "the payload scenario needs a [payload] section in the vehicle file")
            }
            ComparisonError::IllegalAction(a) => write!(
                f,
                "the scenario asks for {} in state {} at t = {:.3} s, which the controller does not allow",
                a.action, a.state, a.time
            ),
            ComparisonError::Interrupted => write!(f, "the run's worker thread stopped early"),
            ComparisonError::Setting(e) => write!(f, "{e}"),
            ComparisonError::Campaign(e) => write!(f, "campaign: {e}"),
        }
    }
}

impl std::error::Error for ComparisonError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ComparisonError::Model(e) => Some(e),
            ComparisonError::Allocation(e) => Some(e),
            ComparisonError::Context(e) => Some(e),
            ComparisonError::Setting(e) => Some(e),
            _ => None,
        }
    }
}

impl From<AllocationError> for ComparisonError {
    fn from(e: AllocationError) -> Self {
        ComparisonError::Allocation(e)
    }
}

impl From<ContextError> for ComparisonError {
    fn from(e: ContextError) -> Self {
        ComparisonError::Context(e)
    }
}

impl From<ParameterError> for ComparisonError {
    fn from(e: ParameterError) -> Self {
        ComparisonError::Setting(e)
    }
}

impl ComparisonVehicle {
    /// The embedded experimental vehicle with its generated gains.
    pub fn experimental() -> Self {
        let params = crate::VehicleParams::experimental();
        let model = VehicleModel::experimental();
        ComparisonVehicle {
            name: crate::vehicle_file::EXPERIMENTAL_NAME.to_string(),
            controller: ControllerSettings::for_vehicle(&model),
            model,
            gains: Configuration::ALL.map(AttitudeGains::experimental),
            plant: match MultibodyModel::new(&params) {
                Some(m) => m,
                None => unreachable!("the experimental body inertia is positive definite"),
            },
            plant_with_payload: MultibodyModel::with_payload(&params),
        }
    }

    /// A vehicle from a file: model, LQR gains synthesised for every configuration.
    pub fn new(vehicle: &Vehicle) -> Result<Self, ComparisonError> {
        let model = vehicle.model().map_err(ComparisonError::Model)?;
        let lqr = crate::lqr::all_attitude_gains(&model)
            .map_err(|(c, e)| ComparisonError::Gains(c, e))?;
        let mut gains = Configuration::ALL.map(AttitudeGains::experimental);
        for g in &lqr {
            gains[g.configuration.index()] = AttitudeGains::from_rows(&g.k);
        }
        let plant =
            MultibodyModel::new(&vehicle.params).ok_or(ComparisonError::NonPhysicalBodyInertia)?;
        Ok(ComparisonVehicle {
            name: vehicle.name.clone(),
            controller: ControllerSettings::for_vehicle(&model),
            model,
            gains,
            plant_with_payload: MultibodyModel::with_payload(&vehicle.params),
            plant,
        })
    }
}

/// Settings of a comparison run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// The simulator's settings (step, motors); `hinges_locked` is set per flyer.
    pub simulator: crate::simulation::SimulatorSettings,
    /// Interval of the recorded time series, s (default 0.01).
    pub record_interval: f64,
    /// An arm further than this from its stop has left it, deg (default 0.01).
    pub hinge_tolerance_deg: f64,
    /// An arm that left its stop is back once it has rested there this long, s (default 0.05;
    /// chatter at the stop is one event).
    pub hinge_settle_s: f64,
    /// Tracking has failed when the position error exceeds this, m (default 0.5).
    pub tracking_failure_m: f64,
    /// The run is stopped when the position error exceeds this, m (default 2).
    pub divergence_m: f64,
    /// Feed the reference's yaw rate and acceleration forward to the controller (the
    /// setpoint's [`yaw_rate`](crate::control::PositionSetpoint::yaw_rate) and
    /// [`yaw_acceleration`](crate::control::PositionSetpoint::yaw_acceleration)); default
    /// true. Without it the LQR regulates yaw to a moving target and lags it by tens of
    /// degrees on the figure eight.
    pub yaw_feedforward: bool,
    /// The controller measures the hinge angles and rates (hinge encoders; the simulator's
    /// exact values) and unfolds two arms with the approach law
    /// ([`FlightState::control_with_hinges`](crate::states::FlightState::control_with_hinges));
    /// default true. False: the paper's immediate switch, the arms unfolding at full thrust.
    pub measured_hinges: bool,
    /// The approach law's settings (default
    /// [`ApproachSettings::default`](crate::arm_swing::ApproachSettings)).
    pub approach: crate::arm_swing::ApproachSettings<f64>,
    /// Allocation settings of every allocator (idle margin; the folding margin comes from
    /// the [`RunSpec`]); default: none, as in the paper.
    pub allocation: AllocationSettings<f64>,
}

/// The largest folding margin `δ` a run or campaign accepts, N m: a hinge holding 1 kN m is
/// beyond any multirotor arm (the experimental vehicle's propellers hold at most 0.7 N m).
pub const MAX_FOLDING_MARGIN_NM: f64 = 1e3;

/// The plausible range of every run setting ([`RunSettings::validate`] refuses a value
/// outside it, naming the setting).
pub mod plausible {
    use crate::validation::Plausible;

    /// `simulator.step`, s: 10 µs to 10 ms (the controller runs at the step; slower than
    /// 100 Hz it cannot hold the attitude).
    pub const STEP: Plausible = Plausible::new(1e-5, 1e-2);
    /// `simulator.motor_time_constant`, s: 1 ns (instant motors, an idealisation the
    /// README's assumptions flies with 1 µs) to 1 s (a large, slow rotor).
    pub const MOTOR_TIME_CONSTANT: Plausible = Plausible::new(1e-9, 1.0);
    /// `simulator.reversal_delay`, s: 0 to 2 (a rotor stopping and spinning up the other
    /// way).
    pub const REVERSAL_DELAY: Plausible = Plausible::new(0.0, 2.0);
    /// `simulator.thrust_rate_limit`, N/s: 1e-3 to 1e9, or infinite (no slew limit).
    pub const THRUST_RATE_LIMIT: Plausible = Plausible::new(1e-3, 1e9);
    /// `record_interval`, s: the step to 1 s.
    pub const RECORD_INTERVAL: Plausible = Plausible::new(1e-5, 1.0);
    /// `hinge_tolerance_deg`: 0 to 90 (a folded arm is 90° from its unfolded stop).
    pub const HINGE_TOLERANCE_DEG: Plausible = Plausible::new(0.0, 90.0);
    /// `hinge_settle_s`, s: 0 to 10.
    pub const HINGE_SETTLE_S: Plausible = Plausible::new(0.0, 10.0);
    /// `tracking_failure_m` and `divergence_m`, m: 1 mm to 1 km.
    pub const DISTANCE_M: Plausible = Plausible::new(1e-3, 1e3);
    /// `allocation.idle_margin`, N: 0 to 100 kN (the vehicle's plausible thrusts,
    /// [`crate::vehicle::plausible::THRUST`]).
    pub const IDLE_MARGIN: Plausible = Plausible::new(0.0, 1e5);
    /// A folding margin `δ`, N m: 0 to [`super::MAX_FOLDING_MARGIN_NM`].
    pub const FOLDING_MARGIN: Plausible = Plausible::new(0.0, super::MAX_FOLDING_MARGIN_NM);
}

impl RunSettings {
    /// Checks every setting against its plausible range ([`plausible`]: finite, a step of
    /// 10 µs to 10 ms, a record interval no shorter than the step, …) and the approach
    /// law's ([`crate::arm_swing::ApproachSettings::validate`]).
    pub fn validate(&self) -> Result<(), ComparisonError> {
        use plausible as r;
        let sim = &self.simulator;
        let checks = [
            ("simulator.step", sim.step, r::STEP),
            (
                "simulator.motor_time_constant",
                sim.motor_time_constant,
                r::MOTOR_TIME_CONSTANT,
            ),
            (
                "simulator.reversal_delay",
                sim.reversal_delay,
                r::REVERSAL_DELAY,
            ),
            (
                "record_interval",
                self.record_interval,
                crate::validation::Plausible::new(sim.step, r::RECORD_INTERVAL.high),
            ),
            (
                "hinge_tolerance_deg",
                self.hinge_tolerance_deg,
                r::HINGE_TOLERANCE_DEG,
            ),
            ("hinge_settle_s", self.hinge_settle_s, r::HINGE_SETTLE_S),
            ("tracking_failure_m", self.tracking_failure_m, r::DISTANCE_M),
            ("divergence_m", self.divergence_m, r::DISTANCE_M),
            (
                "allocation.idle_margin",
                self.allocation.idle_margin,
                r::IDLE_MARGIN,
            ),
            (
                "allocation.folding_margin",
                self.allocation.folding_margin,
                r::FOLDING_MARGIN,
            ),
        ];
        for (field, value, range) in checks {
            range.check(field, value)?;
        }
        if sim.thrust_rate_limit != f64::INFINITY {
            r::THRUST_RATE_LIMIT.check("simulator.thrust_rate_limit", sim.thrust_rate_limit)?;
        }
        self.approach.validate().map_err(ComparisonError::Setting)
    }
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            simulator: crate::simulation::SimulatorSettings::default(),
            record_interval: 0.01,
            hinge_tolerance_deg: 0.01,
            hinge_settle_s: 0.05,
            tracking_failure_m: 0.5,
            divergence_m: 2.0,
            yaw_feedforward: true,
            measured_hinges: true,
            approach: crate::arm_swing::ApproachSettings::default(),
            allocation: AllocationSettings::default(),
        }
    }
}

/// One recorded instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub time: f64,
    /// Centre of mass, frame `E`, m.
    pub position: Vector3<f64>,
    /// Reference (or hold point), frame `E`, m; NaN while the four-arms changes and the
    /// four-arms configuration fly without a position reference.
    pub reference: Vector3<f64>,
    /// Yaw, rad.
    pub yaw: f64,
    /// Yaw target (with the two-arms offset), rad.
    pub yaw_reference: f64,
    /// Requested `(f_Σ, τ_x, τ_y, τ_z)` (N, N m); zero during four-arms changes.
    pub request: Vector4<f64>,
    /// Achieved `M u`.
    pub achieved: Vector4<f64>,
    /// Commanded thrusts, N.
    pub command: Vector4<f64>,
    /// The motors' actual thrusts, N.
    pub thrust: Vector4<f64>,
    /// Hinge angles, deg (0 unfolded, 90 folded).
    pub hinge_deg: [f64; 4],
    /// The controller's state (a configuration or a change under way).
    pub mode: &'static str,
    /// Allocation status; `None` during a four-arms change (no allocation).
    pub status: Option<Status>,
    /// Whether this instant counts toward the tracking errors.
    pub tracked: bool,
}

/// The summary of one run (one row of the report).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Allocator name (a method, or `conventional`).
    pub allocator: &'static str,
    /// Folding margin `δ` the allocator enforced, N m.
    pub folding_margin_nm: f64,
    /// The folding bounds of the controller's model: `"exact"` (`G u ⪰ c(ω) + δ`),
    /// `"paper"` (`G u ⪰ δ`), `"none"` (the conventional quadcopter).
    pub folding_bounds: &'static str,
    /// `ω` of a figure eight, rad/s.
    pub omega_rad_s: Option<f64>,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Whether tracking failed (position error above [`RunSettings::tracking_failure_m`], or
    /// the run diverged and was stopped).
    pub failed: bool,
    /// Why, if it failed.
    pub failure: Option<String>,
    /// Mean position error, m.
    pub position_error_mean_m: f64,
    /// Largest position error, m.
    pub position_error_max_m: f64,
    /// Mean yaw error, deg.
    pub yaw_error_mean_deg: f64,
    /// Largest yaw error, deg.
    pub yaw_error_max_deg: f64,
    /// Fraction of control steps with a thrust bound active (pinv: clipped).
    pub thrust_bound_active_fraction: f64,
    /// Fraction with a folding bound active (pinv: violated).
    pub folding_bound_active_fraction: f64,
    /// Fraction where the allocator reduced the request.
    pub reduced_fraction: f64,
    /// Fraction of control steps each of the twelve constraints was active (`u1>=lo` …
    /// `u4<=hi`, `fold1` … `fold4`; a folding bound the pseudoinverse violates counts).
    pub constraint_active_fraction: std::collections::BTreeMap<&'static str, f64>,
    /// Arms leaving their stop outside a change.
    pub unintended_hinge_events: u32,
    /// Total time any arm was off its stop outside a change, s.
    pub unintended_hinge_duration_s: f64,
    /// Largest angle from the stop outside a change, deg.
    pub unintended_hinge_max_deg: f64,
    /// Median allocation time per call, µs.
    pub allocation_time_median_us: f64,
    /// 99th percentile, µs.
    pub allocation_time_p99_us: f64,
    /// Number of allocation calls.
    pub allocation_calls: usize,
    /// The configuration changes.
    pub transitions: Vec<TransitionRecord>,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

impl RunSummary {
    /// The allocator with its margin, as [`RunSpec::label`].
    pub fn label(&self) -> String {
        allocator_label(self.allocator, self.folding_bounds, self.folding_margin_nm)
    }
}

/// A run: its summary and its time series.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The summary.
    pub summary: RunSummary,
    /// The run: scenario, flyer, margin.
    pub spec: RunSpec,
    /// Samples every [`RunSettings::record_interval`].
    pub samples: Vec<Sample>,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// An allocator whose every call is timed into a shared log (µs).
struct Timed {
    inner: Box<dyn Allocator<f64>>,
    log: Rc<RefCell<Vec<f64>>>,
}

impl Allocator<f64> for Timed {
    fn problem(&self) -> &AllocationProblem<f64> {
        self.inner.problem()
    }

    fn allocate_with(
        &mut self,
        request: &Vector4<f64>,
        offsets: &FoldingOffsets<f64>,
    ) -> Allocation<f64> {
        let t0 = Instant::now();
        let out = self.inner.allocate_with(request, offsets);
        self.log.borrow_mut().push(t0.elapsed().as_secs_f64() * 1e6);
        out
    }

    fn reset(&mut self) {
        self.inner.reset()
    }
}

/// The flight context of a run: the flyer's allocator in every configuration, timed.
fn context(
    vehicle: &ComparisonVehicle,
    spec: &RunSpec,
    settings: &RunSettings,
    allocation: &AllocationSettings<f64>,
    log: &Rc<RefCell<Vec<f64>>>,
) -> Result<FlightContext<f64, Timed>, ComparisonError> {
    let (method, conventional) = match spec.flyer {
        Flyer::Hinged(m) => (m, false),
        Flyer::Conventional => (Method::Hierarchical, true),
    };
    let model = VehicleModel::with_settings(vehicle.model.params, spec.folding_bounds)
        .map_err(ComparisonError::Model)?;
    // The flight stack knows its loop rate and its motors: the controller's match the plant's.
    let mut controller = vehicle.controller;
    controller.control_period = settings.simulator.step;
    controller.motor_time_constant = settings.simulator.motor_time_constant;
    controller.transitions.approach = settings.approach;
    Ok(FlightContext::new(
        model,
        vehicle.gains,
        controller,
        |cfg, model| {
            let mut problem = AllocationProblem::new(model, cfg, allocation)?;
            if conventional {
                problem = problem.without_folding_bounds();
            }
            Ok(Timed {
                inner: method::boxed_for(
                    method,
                    problem,
                    model,
                    allocation,
                    QpSettings::recommended(cfg),
                )?,
                log: Rc::clone(log),
            })
        },
    )?)
}

/// The observers of one run ([`metrics`]).
struct Observers {
    tracking: Tracking,
    bounds: BoundActivity,
    hinges: UnintendedHingeMotion,
    transitions: Transitions,
}

impl Observers {
    fn new(settings: &RunSettings) -> Self {
        Observers {
            tracking: Tracking::default(),
            bounds: BoundActivity::default(),
            hinges: UnintendedHingeMotion::new(
                settings.hinge_tolerance_deg,
                settings.hinge_settle_s,
            ),
            transitions: Transitions::default(),
        }
    }

    fn observe(&mut self, step: &Step) {
        self.tracking.observe(step);
        self.bounds.observe(step);
        self.hinges.observe(step);
        self.transitions.observe(step);
    }
}

/// Checks the run's inputs: settings, scenario, margin.
fn validate(spec: &RunSpec, settings: &RunSettings) -> Result<(), ComparisonError> {
    settings.validate()?;
    spec.scenario
        .validate()
        .map_err(|(field, value)| ParameterError {
            field,
            value,
            problem: Problem::OutOfRange {
                low: 0.0,
                high: f64::INFINITY,
            },
        })?;
    plausible::FOLDING_MARGIN.check("folding_margin", spec.folding_margin)?;
    Ok(())
}

/// The simulated vehicles of a run: the vehicle's, or built from the parameters the
/// conditions' model error perturbs.
struct Plants {
    plain: MultibodyModel,
    with_payload: Option<MultibodyModel>,
}

impl Plants {
    fn new(
        vehicle: &ComparisonVehicle,
        conditions: &FlightConditions,
    ) -> Result<Self, ComparisonError> {
        if conditions.model_error == conditions::ModelError::default() {
            return Ok(Plants {
                plain: vehicle.plant.clone(),
                with_payload: vehicle.plant_with_payload.clone(),
            });
        }
        Ok(Plants {
            plain: conditions
                .plant(&vehicle.plant, false)
                .ok_or(ComparisonError::NonPhysicalBodyInertia)?,
            with_payload: conditions.plant(&vehicle.plant, true),
        })
    }
}

/// The simulator at the start of a run: at rest (or on the figure eight's initial velocity)
/// on the reference, in the scenario's initial attitude, at the start configuration's hover
/// thrust.
fn start_simulator(
    plants: &Plants,
    spec: &RunSpec,
    settings: &RunSettings,
    hover: Vector4<f64>,
) -> Result<Simulator, ComparisonError> {
    let start = spec.scenario.start_configuration();
    let plant = if start.holds_payload() {
        plants
            .with_payload
            .clone()
            .ok_or(ComparisonError::NoPayload)?
    } else {
        plants.plain.clone()
    };
    let mut sim_settings = settings.simulator;
    sim_settings.hinges_locked = spec.flyer == Flyer::Conventional;
    let r0 = spec.scenario.reference(0.0);
    let mut s0 = SimState::at_rest(Vector3::zeros(), start.fold_pattern(), hover.into());
    s0.attitude = spec.scenario.initial_attitude();
    s0.position = r0.position_e - s0.attitude * plant.vehicle_com(&s0.hinge_angle);
    s0.velocity = r0.velocity_e;
    Ok(Simulator::new(plant, sim_settings, s0))
}

/// Whether a state flies without a position reference (four arms folded or changing).
fn four_arms(kind: StateKind) -> bool {
    matches!(
        kind,
        StateKind::FourArms | StateKind::FoldingFourArms | StateKind::UnfoldingFourArms
    )
}

/// Flies `spec` and measures it on the exact state (the paper runs): the pilot applies the
/// script, the controller steps, the observers watch, the simulator integrates.
pub fn run(
    vehicle: &ComparisonVehicle,
    spec: &RunSpec,
    settings: &RunSettings,
) -> Result<RunResult, ComparisonError> {
    run_in(vehicle, spec, settings, &FlightConditions::default(), 0)
}

/// [`run`] under `conditions` ([`conditions`]: estimate, timing, model error, air), its
/// random processes drawn from `seed`. With [`FlightConditions::default`] it is [`run`]
/// exactly. The tracking errors and hinge motion are the true ones, not the estimate's.
pub fn run_in(
    vehicle: &ComparisonVehicle,
    spec: &RunSpec,
    settings: &RunSettings,
    conditions: &FlightConditions,
    seed: u64,
) -> Result<RunResult, ComparisonError> {
    let wall = Instant::now();
    validate(spec, settings)?;
    conditions.validate()?;
    let plants = Plants::new(vehicle, conditions)?;
    let mut allocation = settings.allocation;
    allocation.folding_margin = spec.folding_margin;
    let start = spec.scenario.start_configuration();
    let times_us = Rc::new(RefCell::new(Vec::new()));
    let mut ctx = context(vehicle, spec, settings, &allocation, &times_us)?;
    let hover = ctx
        .allocator(start)
        .map_or(Vector4::zeros(), |a| a.problem().safe_thrusts);
    let mut sim = start_simulator(&plants, spec, settings, hover)?;
    sim.settings.thrust_rate_limit = conditions.thrust_rate_limit.unwrap_or(f64::INFINITY);
    let h = sim.settings.step;
    let mut realism = (!conditions.is_exact())
        .then(|| conditions::ConditionsState::new(conditions, h, seed, hover));
    let mut held: Option<crate::states::ControlOutput<f64>> = None;
    let drop_at = spec.scenario.payload_drop_time();
    let mut dropped = false;
    // Every scenario starts airborne: unfolded, or (the payload run) already holding the
    // payload, as a controller restarting in flight resumes.
    let mut flight = if start == Configuration::Unfolded {
        ctx.start().into()
    } else {
        ctx.resume(sim.state.hinge_angle, start.holds_payload())
            .map_err(|_| ComparisonError::NoPayload)?
    };
    let mut pilot = Pilot::new(spec.scenario, settings.yaw_feedforward);
    let mut observers = Observers::new(settings);
    let record_every = ((settings.record_interval / h).round() as usize).max(1);
    let mut samples =
        Vec::with_capacity((pilot.end_time() / settings.record_interval) as usize + 2);
    let mut failure: Option<String> = None;
    let mut k = 0usize;
    while (k as f64) * h <= pilot.end_time() + 0.5 * h {
        let t = k as f64 * h;
        flight = pilot
            .fly(flight, t, h, &sim)
            .map_err(|(_, action)| ComparisonError::IllegalAction(action))?;
        if drop_at.is_some_and(|at| t + 0.5 * h >= at) && !dropped {
            sim.replace_model(plants.plain.clone());
            dropped = true;
        }
        let vs = sim.vehicle_state();
        let kind = flight.kind();
        let sp = pilot.setpoint(t, kind);
        let hinges = crate::arm_swing::HingeState {
            angle: sim.state.hinge_angle,
            rate: sim.state.hinge_rate,
        };
        let control = |flight: &mut FlightState<'_, f64, _>, state: &VehicleState<f64>| {
            if settings.measured_hinges {
                flight.control_with_hinges(state, &sp, &hinges)
            } else {
                flight.control(state, &sp)
            }
        };
        let out = match realism.as_mut() {
            None => control(&mut flight, &vs),
            Some(r) => {
                let estimate = r.estimate(&vs);
                match held {
                    Some(o) if !r.computes_command() => o,
                    _ => control(&mut flight, &estimate),
                }
            }
        };
        held = Some(out);
        let yaw_reference = sp.yaw + flight.yaw_offset();
        let tracked = kind
            .configuration()
            .is_some_and(|c| c.requires_invertible_mixer())
            && pilot.follows_reference();
        let pos_err = (sp.position_e - vs.position_e).norm();
        let yaw = yaw_of(&vs.attitude);
        observers.observe(&Step {
            time: t,
            dt: h,
            state: kind,
            tracked,
            position_error: pos_err,
            yaw_error_deg: wrap_angle(yaw - yaw_reference).abs().to_degrees(),
            hinge_angles: sim.state.hinge_angle,
            resting: core::array::from_fn(|i| sim.resting_on_stop(i)),
            allocation: out.allocation.as_ref(),
        });
        if k.is_multiple_of(record_every) {
            samples.push(Sample {
                time: t,
                position: vs.position_e,
                reference: if four_arms(kind) {
                    Vector3::repeat(f64::NAN)
                } else {
                    sp.position_e
                },
                yaw,
                yaw_reference: wrap_angle(yaw_reference),
                request: out.request,
                achieved: out.allocation.map_or(Vector4::zeros(), |a| a.achieved),
                command: out.thrusts,
                thrust: Vector4::from(sim.state.thrust),
                hinge_deg: sim.state.hinge_angle.map(f64::to_degrees),
                mode: kind.name(),
                status: out.allocation.map(|a| a.status),
                tracked,
            });
        }
        let diverged = !vs.position_e.iter().all(|x| x.is_finite())
            || (tracked && pos_err > settings.divergence_m)
            || vs.position_e.z < -20.0;
        if diverged {
            failure = Some(format!(
                "diverged at t = {t:.2} s (position error {pos_err:.2} m); run stopped"
            ));
            break;
        }
        match realism.as_mut() {
            None => sim.step(&out.thrusts.into()),
            Some(r) => {
                // Rotor drag at the vehicle's centre of mass (the model has no drag moment):
                // the force on the central body with the moment of its offset from `B`.
                let wind = r.wind(t);
                let force = r.drag(&sim.state.attitude, &vs.velocity_e, &wind);
                let to_body = sim.state.attitude.inverse();
                let com_b = to_body * (vs.position_e - sim.state.position);
                sim.external_force_e = force;
                sim.external_torque_b = com_b.cross(&(to_body * force));
                let command = r.actuate(&out.thrusts);
                sim.step(&command);
            }
        }
        flight = flight.advance(h);
        k += 1;
    }
    // The context's allocators hold the other handles to the log.
    drop(ctx);
    let times_us = Rc::try_unwrap(times_us)
        .map(RefCell::into_inner)
        .unwrap_or_default();
    let summary = summarise(
        spec,
        settings,
        observers,
        times_us,
        k as f64 * h,
        failure,
        wall,
    );
    Ok(RunResult {
        summary,
        spec: *spec,
        samples,
    })
}

/// The run's summary from its observers and allocation times.
fn summarise(
    spec: &RunSpec,
    settings: &RunSettings,
    observers: Observers,
    mut times_us: Vec<f64>,
    duration_s: f64,
    mut failure: Option<String>,
    wall: Instant,
) -> RunSummary {
    let (pos_mean, pos_max, yaw_mean, yaw_max) = observers.tracking.result();
    if failure.is_none() && pos_max > settings.tracking_failure_m {
        failure = Some(format!(
            "position error {pos_max:.2} m exceeds {:.2} m",
            settings.tracking_failure_m
        ));
    }
    times_us.sort_by(f64::total_cmp);
    let (bounds, hinges) = (&observers.bounds, &observers.hinges);
    RunSummary {
        scenario: spec.scenario.name(),
        allocator: spec.flyer.name(),
        folding_margin_nm: spec.folding_margin,
        folding_bounds: spec.bounds_name(),
        omega_rad_s: spec.scenario.omega(),
        duration_s,
        failed: failure.is_some(),
        failure,
        position_error_mean_m: pos_mean,
        position_error_max_m: pos_max,
        yaw_error_mean_deg: yaw_mean,
        yaw_error_max_deg: yaw_max,
        thrust_bound_active_fraction: bounds.thrust_fraction(),
        folding_bound_active_fraction: bounds.folding_fraction(),
        reduced_fraction: bounds.reduced_fraction(),
        constraint_active_fraction: bounds.per_constraint(),
        unintended_hinge_events: hinges.events,
        unintended_hinge_duration_s: hinges.duration_s,
        unintended_hinge_max_deg: hinges.max_deg,
        allocation_time_median_us: percentile(&times_us, 0.5),
        allocation_time_p99_us: percentile(&times_us, 0.99),
        allocation_calls: times_us.len(),
        transitions: observers.transitions.records,
        wall_time_s: wall.elapsed().as_secs_f64(),
    }
}

/// The runs of a comparison: every scenario with every flyer that applies to it at `δ = 0`
/// with each of `bounds` (the first is the flyers' own; the others only for the flyers that
/// enforce the folding bounds), and the QP on the active set and the hierarchical clamp once
/// more with the paper's bound at each positive margin in `margins` (or with the first of
/// `bounds` when the paper's is not among them).
pub fn plan(
    scenarios: &[Scenario],
    flyers: &[Flyer],
    margins: &[f64],
    bounds: &[FoldingBoundSettings],
) -> Vec<RunSpec> {
    let first = bounds
        .first()
        .copied()
        .unwrap_or(FoldingBoundSettings::EXACT);
    let margin_bounds = if bounds.contains(&FoldingBoundSettings::PAPER) {
        FoldingBoundSettings::PAPER
    } else {
        first
    };
    let mut v = Vec::new();
    for s in scenarios {
        for &a in flyers {
            if !a.applies_to(s) {
                continue;
            }
            let spec = |folding_bounds, folding_margin| RunSpec {
                scenario: *s,
                flyer: a,
                folding_margin,
                folding_bounds,
            };
            v.push(spec(first, 0.0));
            if !a.enforces_folding_bounds() {
                continue;
            }
            for b in bounds.iter().skip(1) {
                v.push(spec(*b, 0.0));
            }
            if matches!(
                a,
                Flyer::Hinged(Method::QpActiveSet) | Flyer::Hinged(Method::Hierarchical)
            ) {
                for &m in margins.iter().filter(|m| **m > 0.0) {
                    v.push(spec(margin_bounds, m));
                }
            }
        }
    }
    v
}

/// Called as runs finish: `(finished, total, the run)`.
pub type ProgressFn<'a> = dyn Fn(usize, usize, &Result<RunResult, ComparisonError>) + Sync + 'a;

/// Runs `plan` on `jobs` threads (at least one), calling `progress(done, total, summary)`
/// as runs finish; results come back in `plan` order.
pub fn run_all(
    vehicle: &ComparisonVehicle,
    plan: &[RunSpec],
    settings: &RunSettings,
    jobs: usize,
    progress: &ProgressFn<'_>,
) -> Vec<Result<RunResult, ComparisonError>> {
    run_all_in(
        vehicle,
        plan,
        settings,
        &FlightConditions::default(),
        0,
        jobs,
        progress,
    )
}

/// [`run_all`] under `conditions`, every run's random processes from `seed`
/// ([`run_in`]).
pub fn run_all_in(
    vehicle: &ComparisonVehicle,
    plan: &[RunSpec],
    settings: &RunSettings,
    conditions: &FlightConditions,
    seed: u64,
    jobs: usize,
    progress: &ProgressFn<'_>,
) -> Vec<Result<RunResult, ComparisonError>> {
    parallel_map(
        plan,
        jobs,
        |spec| run_in(vehicle, spec, settings, conditions, seed),
        progress,
    )
}

/// Relative cost per simulated second of a flyer: Clarabel's runs take about twenty times
/// as long as the others'.
fn flyer_cost(flyer: Flyer) -> f64 {
    if flyer == Flyer::Hinged(Method::QpClarabel) {
        20.0
    } else {
        1.0
    }
}

/// Something [`parallel_map`] can schedule by cost.
pub trait Costed {
    /// Relative cost (longest first).
    fn cost(&self) -> f64;
}

/// A run: its simulated time, weighted by its flyer.
impl Costed for RunSpec {
    fn cost(&self) -> f64 {
        self.scenario.duration() * flyer_cost(self.flyer)
    }
}

/// A campaign's (draw, flyer): the flyer's weight (the draws' scenarios are flown in turn).
impl Costed for (usize, Flyer) {
    fn cost(&self) -> f64 {
        flyer_cost(self.1)
    }
}

/// Flies `f` over `items` on `jobs` threads (at least one), longest first, calling
/// `progress(done, total, result)` as items finish; results come back in `items` order.
pub fn parallel_map<I: Costed + Sync, F>(
    items: &[I],
    jobs: usize,
    f: F,
    progress: &ProgressFn<'_>,
) -> Vec<Result<RunResult, ComparisonError>>
where
    F: Fn(&I) -> Result<RunResult, ComparisonError> + Sync,
{
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunResult, ComparisonError>>>> =
        Mutex::new((0..items.len()).map(|_| None).collect());
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by(|a, b| items[*b].cost().total_cmp(&items[*a].cost()));
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(items.len().max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(j) else { break };
                let r = f(&items[i]);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(n, items.len(), &r);
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|r| r.unwrap_or(Err(ComparisonError::Interrupted)))
        .collect()
}
