//! The closed-loop comparison of allocators (`sec:experiments` in simulation): every
//! [`Scenario`] flown by the cascaded controller of `fig:control` with each
//! [`AllocatorKind`] in the multibody [`crate::simulation`], and the metrics the paper reports
//! plus the ones it could not measure (unintended hinge motion, bound activity, allocation
//! time). Host only (features `std`, `clarabel`, `lqr`). The `hinged-quad compare` command
//! runs it and writes the report ([`report`]).
//!
//! **Controller.** The same cascade as [`crate::states::FlightState::control`] — position PD
//! with feed-forward ([`position_control`]), LQR attitude ([`attitude_control`]),
//! allocation — but with the allocator chosen per run, at every simulator step (1 kHz), on
//! the simulator's exact state (no estimator, no latency). Two-arms switches are immediate
//! with the yaw target re-based on the current yaw (as the typed states do); four-arms
//! transitions command the constant thrusts of [`TransitionSettings`] and complete when the
//! simulator's arms reach their stops (or on the timeout).
//!
//! **Conventional quadcopter.** The paper's baseline (`sec:figEight`): hinges welded in the
//! simulator, the hierarchical clamp without folding bounds
//! ([`AllocationProblem::without_folding_bounds`]). It flies the figure eights only.
//!
//! **Metrics** (per run). Position error `‖p_ref − p‖` of the centre of mass and yaw error
//! `|ψ_ref − ψ|` (wrapped), mean and max over the tracked part of the run (sustained
//! configurations outside transitions; the gap only before the fold). Fraction of control
//! steps with a thrust bound and with a folding bound active (for the pseudoinverse:
//! clipped, resp. violated). Unintended hinge motion: an arm further than
//! [`RunSettings::hinge_tolerance_deg`] from the stop its configuration puts it on, outside
//! a transition — events (an arm leaving), total time, largest angle. Allocation time per
//! call, measured around the allocator call.

pub mod plots;
pub mod report;

use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3, Vector4};
use serde::Serialize;

use crate::allocation::{
    ActiveSetAllocator, AllocationError, AllocationProblem, AllocationSettings, Allocator,
    ClarabelAllocator, HierarchicalAllocator, PseudoinverseAllocator, QpSettings, Status,
};
use crate::attitude_gains::AttitudeGains;
use crate::configuration::Configuration;
use crate::control::{
    attitude_control, position_control, wrap_angle, yaw_of, PositionGains, PositionSetpoint,
};
use crate::model::VehicleModel;
use crate::scenario::{Action, Scenario, GAP_RECOVERY};
use crate::simulation::{stop_angles, MultibodyModel, SimState, Simulator};
use crate::states::TransitionSettings;
use crate::vehicle_file::Vehicle;

/// The allocators compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AllocatorKind {
    /// `u = B v` clipped to the thrust box; folding bounds not enforced.
    Pseudoinverse,
    /// The paper's hierarchical clamp (`sec:thrustLimits`).
    Hierarchical,
    /// The allocation QP on Clarabel (host reference).
    QpClarabel,
    /// The allocation QP on the `no_std` active-set solver (the flight code), f64.
    QpActiveSet,
    /// The same solver in f32, the arithmetic of a flight controller's FPU.
    QpActiveSetF32,
    /// A conventional quadcopter: hinges welded, hierarchical clamp without folding bounds.
    Conventional,
}

impl AllocatorKind {
    /// All of them, in report order.
    pub const ALL: [AllocatorKind; 6] = [
        AllocatorKind::QpActiveSet,
        AllocatorKind::QpActiveSetF32,
        AllocatorKind::QpClarabel,
        AllocatorKind::Hierarchical,
        AllocatorKind::Pseudoinverse,
        AllocatorKind::Conventional,
    ];

    /// Short name used in file names and tables.
    pub fn name(self) -> &'static str {
        match self {
            AllocatorKind::Pseudoinverse => "pinv",
            AllocatorKind::Hierarchical => "hierarchical",
            AllocatorKind::QpClarabel => "qp_clarabel",
            AllocatorKind::QpActiveSet => "qp_active_set",
            AllocatorKind::QpActiveSetF32 => "qp_active_set_f32",
            AllocatorKind::Conventional => "conventional",
        }
    }

    /// Parses a name as [`AllocatorKind::name`] gives it (dashes accepted for underscores).
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim().replace('-', "_");
        Self::ALL
            .into_iter()
            .find(|k| k.name() == t)
            .ok_or_else(|| {
                format!(
                    "unknown allocator `{text}` (expected pinv, hierarchical, qp-clarabel, qp-active-set, qp-active-set-f32 or conventional)"
                )
            })
    }

    /// Whether this allocator can fly `scenario` (the conventional quadcopter cannot fold).
    pub fn applies_to(self, scenario: &Scenario) -> bool {
        !(self == AllocatorKind::Conventional && scenario.changes_shape())
    }
}

/// One run of a comparison: a scenario, an allocator and its folding margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpec {
    /// The scenario.
    pub scenario: Scenario,
    /// The allocator.
    pub allocator: AllocatorKind,
    /// Folding margin `δ` of the allocator, N m (only the allocators that enforce the folding
    /// bounds use it).
    pub folding_margin: f64,
}

impl RunSpec {
    /// `qp_active_set` or, with a margin, `qp_active_set δ=0.005`.
    pub fn label(&self) -> String {
        allocator_label(self.allocator.name(), self.folding_margin)
    }
}

fn allocator_label(name: &str, margin: f64) -> String {
    if margin > 0.0 {
        format!("{name} δ={margin}")
    } else {
        name.to_string()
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
    /// Position controller gains.
    pub position: PositionGains<f64>,
    /// Four-arms transition thrusts and timeouts.
    pub transitions: TransitionSettings<f64>,
    /// The simulated vehicle.
    pub plant: MultibodyModel,
    /// The simulated vehicle holding its payload, if it has one.
    pub plant_with_payload: Option<MultibodyModel>,
}

/// Why a comparison could not be set up.
#[derive(Debug)]
pub enum ComparisonError {
    /// The vehicle's model could not be derived.
    Model(crate::ModelError),
    /// LQR synthesis failed for a configuration.
    Gains(Configuration, crate::lqr::LqrError),
    /// An allocator could not be built.
    Allocation(AllocationError),
    /// The central body's inertia derived from the measured unfolded inertia is not
    /// positive definite (the arms' inertia exceeds the vehicle's).
    NonPhysicalBodyInertia,
    /// The scenario needs the payload and the vehicle has none.
    NoPayload,
    /// A worker thread stopped before it finished the run.
    Interrupted,
    /// A run setting or scenario parameter is out of range (NaN, infinite, non-positive, or
    /// a run longer than an hour).
    InvalidSetting {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

impl core::fmt::Display for ComparisonError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ComparisonError::Model(e) => write!(f, "vehicle model: {e}"),
            ComparisonError::Gains(c, e) => write!(f, "LQR gains of {}: {e}", c.name()),
            ComparisonError::Allocation(e) => write!(f, "allocation: {e}"),
            ComparisonError::NonPhysicalBodyInertia => write!(
                f,
                "inertia.unfolded_kg_m2 minus the arms' contribution is not positive definite: no central body has it"
            ),
            ComparisonError::NoPayload => {
                write!(f, "the payload scenario needs a [payload] section in the vehicle file")
            }
            ComparisonError::Interrupted => write!(f, "the run's worker thread stopped early"),
            ComparisonError::InvalidSetting { field, value } => {
                write!(f, "{field} = {value}: out of range")
            }
        }
    }
}

impl std::error::Error for ComparisonError {}

impl From<AllocationError> for ComparisonError {
    fn from(e: AllocationError) -> Self {
        ComparisonError::Allocation(e)
    }
}

impl ComparisonVehicle {
    /// The embedded experimental vehicle with its generated gains.
    pub fn experimental() -> Self {
        let params = crate::VehicleParams::experimental();
        ComparisonVehicle {
            name: crate::vehicle_file::EXPERIMENTAL_NAME.to_string(),
            model: VehicleModel::experimental(),
            gains: Configuration::ALL.map(AttitudeGains::experimental),
            position: PositionGains::default(),
            transitions: TransitionSettings::for_vehicle(&params.transition_times),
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
            model,
            gains,
            position: PositionGains::default(),
            transitions: TransitionSettings::for_vehicle(&vehicle.params.transition_times),
            plant_with_payload: MultibodyModel::with_payload(&vehicle.params),
            plant,
        })
    }
}

/// Settings of a comparison run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSettings {
    /// The simulator's settings (step, motors); `hinges_locked` is set per allocator.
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
    /// Feed the reference's yaw rate and acceleration forward to the attitude controller
    /// (desired rate `ω_d = ψ̇ R^{BE} z_E`, torque `J ψ̈ R^{BE} z_E` added to the LQR's);
    /// default true. Without it the LQR regulates yaw to a moving target and lags it by tens
    /// of degrees on the figure eight.
    pub yaw_feedforward: bool,
    /// Allocation settings of every allocator (idle margin; the folding margin comes from
    /// the [`RunSpec`]); default: none, as in the paper.
    pub allocation: AllocationSettings<f64>,
}

impl RunSettings {
    /// Checks every setting: finite, positive where it is a time or a distance, a step no
    /// longer than 10 ms and a record interval no shorter than the step.
    pub fn validate(&self) -> Result<(), ComparisonError> {
        let sim = &self.simulator;
        let checks: [(&'static str, f64, bool); 9] = [
            (
                "simulator.step",
                sim.step,
                sim.step > 0.0 && sim.step <= 0.01,
            ),
            (
                "simulator.motor_time_constant",
                sim.motor_time_constant,
                sim.motor_time_constant > 0.0 && sim.motor_time_constant.is_finite(),
            ),
            (
                "simulator.reversal_delay",
                sim.reversal_delay,
                sim.reversal_delay >= 0.0 && sim.reversal_delay.is_finite(),
            ),
            (
                "record_interval",
                self.record_interval,
                self.record_interval >= sim.step && self.record_interval.is_finite(),
            ),
            (
                "hinge_tolerance_deg",
                self.hinge_tolerance_deg,
                self.hinge_tolerance_deg >= 0.0 && self.hinge_tolerance_deg.is_finite(),
            ),
            (
                "hinge_settle_s",
                self.hinge_settle_s,
                self.hinge_settle_s >= 0.0 && self.hinge_settle_s.is_finite(),
            ),
            (
                "tracking_failure_m",
                self.tracking_failure_m,
                self.tracking_failure_m > 0.0,
            ),
            ("divergence_m", self.divergence_m, self.divergence_m > 0.0),
            (
                "allocation.idle_margin",
                self.allocation.idle_margin,
                self.allocation.idle_margin >= 0.0 && self.allocation.idle_margin.is_finite(),
            ),
        ];
        for (field, value, ok) in checks {
            if !ok {
                return Err(ComparisonError::InvalidSetting { field, value });
            }
        }
        Ok(())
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
    /// Reference (or hold point), frame `E`, m; NaN while the four-arms transitions and
    /// the four-arms configuration fly without a position reference.
    pub reference: Vector3<f64>,
    /// Yaw, rad.
    pub yaw: f64,
    /// Yaw target (with the two-arms offset), rad.
    pub yaw_reference: f64,
    /// Requested `(f_Σ, τ_x, τ_y, τ_z)` (N, N m); zero during four-arms transitions.
    pub request: Vector4<f64>,
    /// Achieved `M u`.
    pub achieved: Vector4<f64>,
    /// Commanded thrusts, N.
    pub command: Vector4<f64>,
    /// The motors' actual thrusts, N.
    pub thrust: Vector4<f64>,
    /// Hinge angles, deg (0 unfolded, 90 folded).
    pub hinge_deg: [f64; 4],
    /// The mode: a configuration name or a transition.
    pub mode: &'static str,
    /// Allocation status; `None` during a four-arms transition (no allocation).
    pub status: Option<Status>,
    /// Whether this instant counts toward the tracking errors.
    pub tracked: bool,
}

/// A configuration change as flown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionRecord {
    /// What was commanded (`fold_two_arms`, `unfold_two_arms`, `fold_four_arms`,
    /// `unfold_four_arms`).
    pub name: &'static str,
    /// When, s.
    pub commanded_at_s: f64,
    /// Time until every arm rested on its new stop, s (`None`: not within the window).
    pub arms_settled_after_s: Option<f64>,
    /// Largest excursion from their stop of the arms that were to stay where they were
    /// (arms 1 and 3 in a two-arms transition), deg, during the transition.
    pub staying_arms_max_deg: f64,
}

/// The summary of one run (one row of the report).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Allocator name.
    pub allocator: &'static str,
    /// Folding margin `δ` the allocator enforced, N m.
    pub folding_margin_nm: f64,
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
    /// Arms leaving their stop outside a transition.
    pub unintended_hinge_events: u32,
    /// Total time any arm was off its stop outside a transition, s.
    pub unintended_hinge_duration_s: f64,
    /// Largest angle from the stop outside a transition, deg.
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
        allocator_label(self.allocator, self.folding_margin_nm)
    }
}

/// A run: its summary and its time series.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The summary.
    pub summary: RunSummary,
    /// The run: scenario, allocator, margin.
    pub spec: RunSpec,
    /// Samples every [`RunSettings::record_interval`].
    pub samples: Vec<Sample>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Sustained(Configuration),
    /// Constant reverse thrust until the transition window closes, then `hold` s folded.
    FoldingFour {
        hold: f64,
    },
    FourArms {
        since: f64,
        hold: f64,
    },
    /// Constant forward thrust until the transition window closes.
    UnfoldingFour,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Sustained(c) => c.name(),
            Mode::FoldingFour { .. } => "folding_four_arms",
            Mode::FourArms { .. } => "four_arms_folded",
            Mode::UnfoldingFour => "unfolding_four_arms",
        }
    }

    /// The hinge angle each arm should rest at, or `None` while arms move on purpose.
    fn intended(self) -> Option<[f64; 4]> {
        match self {
            Mode::Sustained(c) => Some(stop_angles(c.fold_pattern())),
            Mode::FourArms { .. } => Some(stop_angles(crate::FoldPattern::ALL_FOLDED)),
            _ => None,
        }
    }
}

/// An open transition window: hinge motion is intended until every arm rests on its target.
struct Window {
    record: usize,
    target: [f64; 4],
    /// Arms whose stop does not change.
    staying: [bool; 4],
    deadline: f64,
}

/// Whether every arm rests on the stop `target` gives it.
fn on_target(sim: &Simulator, target: &[f64; 4]) -> bool {
    (0..4).all(|i| sim.resting_on_stop(i) && (sim.state.hinge_angle[i] - target[i]).abs() < 1e-6)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// The allocators of one run, by configuration.
struct Allocators {
    by_configuration: [Option<Box<dyn Allocator<f64>>>; 5],
}

impl Allocators {
    fn new(
        vehicle: &ComparisonVehicle,
        kind: AllocatorKind,
        configurations: &[Configuration],
        settings: &AllocationSettings<f64>,
    ) -> Result<Self, ComparisonError> {
        let mut by_configuration: [Option<Box<dyn Allocator<f64>>>; 5] = Default::default();
        // The f32 model is derived once for every configuration.
        let single = match kind {
            AllocatorKind::QpActiveSetF32 => Some((
                VehicleModel::<f32>::new(vehicle.model.params.cast())
                    .map_err(ComparisonError::Model)?,
                AllocationSettings {
                    idle_margin: settings.idle_margin as f32,
                    folding_margin: settings.folding_margin as f32,
                },
            )),
            _ => None,
        };
        for &cfg in configurations {
            let problem = AllocationProblem::new(&vehicle.model, cfg, settings)?;
            let qp = QpSettings::recommended(cfg);
            let a: Box<dyn Allocator<f64>> = match kind {
                AllocatorKind::Pseudoinverse => Box::new(PseudoinverseAllocator::new(problem)),
                AllocatorKind::Hierarchical => Box::new(HierarchicalAllocator::new(problem)),
                AllocatorKind::QpClarabel => Box::new(ClarabelAllocator::new(problem, qp)?),
                AllocatorKind::QpActiveSet => Box::new(ActiveSetAllocator::new(problem, qp)?),
                AllocatorKind::QpActiveSetF32 => {
                    let Some((model32, settings32)) = &single else {
                        unreachable!("built above for this kind")
                    };
                    let p32 = AllocationProblem::new(model32, cfg, settings32)?;
                    Box::new(SinglePrecision {
                        problem,
                        inner: ActiveSetAllocator::new(p32, QpSettings::recommended(cfg))?,
                    })
                }
                AllocatorKind::Conventional => {
                    Box::new(HierarchicalAllocator::new(problem.without_folding_bounds()))
                }
            };
            by_configuration[cfg.index()] = Some(a);
        }
        Ok(Allocators { by_configuration })
    }
}

/// The f32 active set behind the f64 interface: requests rounded to f32, answers widened.
struct SinglePrecision {
    problem: AllocationProblem<f64>,
    inner: ActiveSetAllocator<f32>,
}

impl Allocator<f64> for SinglePrecision {
    fn problem(&self) -> &AllocationProblem<f64> {
        &self.problem
    }

    fn allocate(&mut self, request: &Vector4<f64>) -> crate::allocation::Allocation<f64> {
        let a = self.inner.allocate(&request.map(|x| x as f32));
        let wide = |v: Vector4<f32>| v.map(f64::from);
        crate::allocation::Allocation {
            thrusts: wide(a.thrusts),
            achieved: wide(a.achieved),
            shortfall: wide(a.shortfall),
            status: a.status,
            iterations: a.iterations,
            active: a.active,
            clipped: a.clipped,
            folding_violated: a.folding_violated,
            iteration_limit: a.iteration_limit,
            margin_relaxed: a.margin_relaxed,
        }
    }
}

/// The configurations a scenario passes through.
fn configurations_of(scenario: &Scenario) -> Vec<Configuration> {
    let mut v = vec![scenario.start_configuration()];
    for (_, a) in scenario.actions() {
        match a {
            Action::FoldTwoArms(c) => v.push(c),
            Action::UnfoldTwoArms => v.push(Configuration::Unfolded),
            Action::FoldFourArmsAndBack { .. } => {
                v.extend([Configuration::FourArmsFolded, Configuration::Unfolded]);
            }
        }
    }
    v.sort_by_key(|c| c.index());
    v.dedup();
    v
}

/// Flies `scenario` with `allocator` and measures it.
pub fn run(
    vehicle: &ComparisonVehicle,
    spec: &RunSpec,
    settings: &RunSettings,
) -> Result<RunResult, ComparisonError> {
    let wall = Instant::now();
    settings.validate()?;
    spec.scenario
        .validate()
        .map_err(|(field, value)| ComparisonError::InvalidSetting { field, value })?;
    if !(spec.folding_margin >= 0.0 && spec.folding_margin.is_finite()) {
        return Err(ComparisonError::InvalidSetting {
            field: "folding_margin",
            value: spec.folding_margin,
        });
    }
    let scenario = &spec.scenario;
    let allocator = spec.allocator;
    let mut allocation_settings = settings.allocation;
    allocation_settings.folding_margin = spec.folding_margin;
    let start_cfg = scenario.start_configuration();
    let plant = if start_cfg.holds_payload() {
        vehicle
            .plant_with_payload
            .clone()
            .ok_or(ComparisonError::NoPayload)?
    } else {
        vehicle.plant.clone()
    };
    let configurations = configurations_of(scenario);
    let mut allocators =
        Allocators::new(vehicle, allocator, &configurations, &allocation_settings)?;
    let mut sim_settings = settings.simulator;
    sim_settings.hinges_locked = allocator == AllocatorKind::Conventional;
    let h = sim_settings.step;
    let params = &vehicle.model.params;
    let g = params.gravity;

    // Start at rest (or on the figure eight's initial velocity) on the reference, level,
    // at hover thrust.
    let r0 = scenario.reference(0.0);
    let fold = start_cfg.fold_pattern();
    let hover = allocators.by_configuration[start_cfg.index()]
        .as_ref()
        .map_or(Vector4::zeros(), |a| a.problem().safe_thrusts);
    let mut s0 = SimState::at_rest(Vector3::zeros(), fold, hover.into());
    s0.attitude = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r0.yaw);
    let com_b = plant.vehicle_com(&s0.hinge_angle);
    s0.position = r0.position_e - s0.attitude * com_b;
    s0.velocity = r0.velocity_e;
    let mut sim = Simulator::new(plant, sim_settings, s0);

    let mut actions = scenario.actions();
    actions.reverse();
    let mut mode = Mode::Sustained(start_cfg);
    let mut yaw_offset = 0.0;
    let mut hold_point: Option<Vector3<f64>> = None;
    let mut end_time = scenario.duration();
    let mut window: Option<Window> = None;
    let mut transitions: Vec<TransitionRecord> = Vec::new();

    let mut samples = Vec::with_capacity((end_time / settings.record_interval) as usize + 2);
    let record_every = ((settings.record_interval / h).round() as usize).max(1);
    let tol = settings.hinge_tolerance_deg.to_radians();
    let (mut pos_sum, mut pos_max, mut yaw_sum, mut yaw_max, mut tracked_steps) =
        (0.0, 0.0f64, 0.0, 0.0f64, 0usize);
    let (mut thrust_active, mut folding_active, mut reduced, mut control_steps) =
        (0usize, 0usize, 0usize, 0usize);
    let mut per_constraint = [0usize; 12];
    // Per arm: `None` on its stop; `Some(since)` lifted (since: back on the stop since).
    let mut lifted: [Option<Option<f64>>; 4] = [None; 4];
    let (mut hinge_events, mut hinge_time, mut hinge_max) = (0u32, 0.0, 0.0f64);
    let mut times_us: Vec<f64> = Vec::with_capacity((end_time / h) as usize + 2);
    let mut failure: Option<String> = None;
    let transition = vehicle.transitions;

    let mut k = 0usize;
    loop {
        let t = k as f64 * h;
        if t > end_time + 0.5 * h {
            break;
        }
        // Scheduled configuration changes.
        while let Some(&(at, action)) = actions.last() {
            if t + 0.5 * h < at {
                break;
            }
            actions.pop();
            let vs = sim.vehicle_state();
            let yaw_now = yaw_of(&vs.attitude);
            let ref_yaw = scenario.reference(t).yaw;
            let times = &params.transition_times;
            match (mode, action) {
                (Mode::Sustained(Configuration::Unfolded), Action::FoldTwoArms(pair)) => {
                    mode = Mode::Sustained(pair);
                    yaw_offset = wrap_angle(yaw_now - ref_yaw);
                    window = Some(open_window(
                        &mut transitions,
                        "fold_two_arms",
                        (t, Configuration::Unfolded),
                        pair,
                        t + 2.0 * times.fold_two_arms.max(0.25),
                    ));
                }
                (Mode::Sustained(c), Action::UnfoldTwoArms) if c != Configuration::Unfolded => {
                    mode = Mode::Sustained(Configuration::Unfolded);
                    yaw_offset = wrap_angle(yaw_now - ref_yaw);
                    window = Some(open_window(
                        &mut transitions,
                        "unfold_two_arms",
                        (t, c),
                        Configuration::Unfolded,
                        t + 2.0 * times.unfold_two_arms.max(0.25),
                    ));
                }
                (
                    Mode::Sustained(Configuration::Unfolded),
                    Action::FoldFourArmsAndBack { hold },
                ) => {
                    mode = Mode::FoldingFour { hold };
                    window = Some(open_window(
                        &mut transitions,
                        "fold_four_arms",
                        (t, Configuration::Unfolded),
                        Configuration::FourArmsFolded,
                        t + transition.fold_four_timeout,
                    ));
                }
                _ => {}
            }
        }
        // A transition window closes when every arm rests on its new stop (the simulator's
        // event) or at its deadline; the four-arms transitions complete with it.
        let mut window_closed = false;
        if let Some(w) = &window {
            let r = &mut transitions[w.record];
            for i in 0..4 {
                if w.staying[i] {
                    let d = (sim.state.hinge_angle[i] - w.target[i]).abs().to_degrees();
                    r.staying_arms_max_deg = r.staying_arms_max_deg.max(d);
                }
            }
            let settled = on_target(&sim, &w.target);
            if settled || t >= w.deadline {
                if settled {
                    r.arms_settled_after_s = Some(t - r.commanded_at_s);
                }
                window = None;
                window_closed = true;
            }
        }
        match mode {
            Mode::FoldingFour { hold } if window_closed => {
                mode = Mode::FourArms { since: t, hold };
            }
            Mode::FourArms { since, hold } if t - since >= hold => {
                mode = Mode::UnfoldingFour;
                window = Some(open_window(
                    &mut transitions,
                    "unfold_four_arms",
                    (t, Configuration::FourArmsFolded),
                    Configuration::Unfolded,
                    t + transition.unfold_four_timeout,
                ));
            }
            Mode::UnfoldingFour if window_closed => {
                mode = Mode::Sustained(Configuration::Unfolded);
                hold_point = Some(sim.vehicle_state().position_e);
                end_time = t + GAP_RECOVERY;
            }
            _ => {}
        }

        // Control.
        let vs = sim.vehicle_state();
        let mut sp = scenario.reference(t);
        if let Some(p) = hold_point {
            sp = PositionSetpoint {
                position_e: p,
                velocity_e: Vector3::zeros(),
                acceleration_e: Vector3::zeros(),
                yaw: sp.yaw,
            };
        }
        sp.yaw += yaw_offset;
        // Sustained configurations: the cascade; four arms folded: attitude toward level at
        // the yaw target with the constant collective; four-arms transitions: constant
        // thrusts, no allocation.
        let target = match mode {
            Mode::Sustained(cfg) => {
                let mass = vehicle
                    .model
                    .configuration(cfg)
                    .map_or(params.total_mass(false), |m| m.geometry.total_mass);
                let cmd = position_control(&vehicle.position, &vs, &sp, mass, g);
                Some((cfg, cmd.total_thrust, cmd.attitude))
            }
            Mode::FourArms { .. } => Some((
                Configuration::FourArmsFolded,
                transition.fold_four_thrust * 4.0,
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sp.yaw),
            )),
            _ => None,
        };
        let mut request = Vector4::zeros();
        let mut allocation = None;
        if let Some((cfg, first, desired)) = target {
            let (rate_b, tau_ff) = match (settings.yaw_feedforward, mode, hold_point) {
                (true, Mode::Sustained(c), None) => {
                    let (rate, acc) = scenario.yaw_rate_and_acceleration(t);
                    let z_b = vs.attitude.inverse() * Vector3::z();
                    let j = vehicle
                        .model
                        .configuration(c)
                        .map_or(nalgebra::Matrix3::zeros(), |m| m.vehicle_inertia);
                    (z_b * rate, j * z_b * acc)
                }
                _ => (Vector3::zeros(), Vector3::zeros()),
            };
            let tau =
                attitude_control(&vehicle.gains[cfg.index()], &vs, &desired, &rate_b) + tau_ff;
            request = Vector4::new(first, tau.x, tau.y, tau.z);
            if let Some(a) = allocators.by_configuration[cfg.index()].as_mut() {
                let t0 = Instant::now();
                let out = a.allocate(&request);
                times_us.push(t0.elapsed().as_secs_f64() * 1e6);
                allocation = Some(out);
            }
        }
        let command: Vector4<f64> = match (mode, &allocation) {
            (_, Some(a)) => a.thrusts,
            (Mode::FoldingFour { .. }, None) => Vector4::repeat(transition.fold_four_thrust),
            _ => Vector4::repeat(transition.unfold_four_thrust),
        };
        if let Some(a) = &allocation {
            control_steps += 1;
            let thrust_bits = a.active.0 & 0x00ff != 0 || a.clipped != 0;
            let folding_bits = a.active.0 & 0x0f00 != 0 || a.folding_violated != 0;
            thrust_active += thrust_bits as usize;
            folding_active += folding_bits as usize;
            // A clipped thrust sits on its bound, so `active` has it; a violated folding
            // bound (pinv only) is not active but counts.
            for (k, n) in per_constraint.iter_mut().enumerate() {
                let violated = k >= 8 && a.folding_violated & (1 << (k - 8)) != 0;
                *n += (a.active.contains(k) || violated) as usize;
            }
            reduced += matches!(a.status, Status::Reduced { .. }) as usize;
        }

        // Metrics at this instant.
        // (The gap's climb reference goes on after the fold; it is not tracked because the
        // fold leaves the sustained modes and the recovery holds a point.)
        let tracked =
            matches!(mode, Mode::Sustained(_)) && window.is_none() && hold_point.is_none();
        let pos_err = (sp.position_e - vs.position_e).norm();
        let yaw = yaw_of(&vs.attitude);
        let yaw_err = wrap_angle(yaw - sp.yaw).abs().to_degrees();
        if tracked {
            pos_sum += pos_err;
            pos_max = pos_max.max(pos_err);
            yaw_sum += yaw_err;
            yaw_max = yaw_max.max(yaw_err);
            tracked_steps += 1;
        }
        let intended = if window.is_some() {
            None
        } else {
            mode.intended()
        };
        let mut any_off = false;
        // An event starts when an arm is more than `tol` off its stop and lasts until it has
        // rested on the stop again for `settle` (so chatter at the stop is one event).
        for i in 0..4 {
            let Some(d) = intended.map(|b| (sim.state.hinge_angle[i] - b[i]).abs()) else {
                lifted[i] = None;
                continue;
            };
            match lifted[i] {
                None if d > tol => {
                    hinge_events += 1;
                    lifted[i] = Some(None);
                }
                Some(_) if d > 0.0 => lifted[i] = Some(None),
                Some(None) => lifted[i] = Some(Some(t)),
                Some(Some(since)) if t - since >= settings.hinge_settle_s => lifted[i] = None,
                _ => {}
            }
            if lifted[i].is_some() && d > 0.0 {
                hinge_max = hinge_max.max(d.to_degrees());
                any_off = true;
            }
        }
        if any_off {
            hinge_time += h;
        }
        if k.is_multiple_of(record_every) {
            samples.push(Sample {
                time: t,
                position: vs.position_e,
                reference: if matches!(mode, Mode::Sustained(_)) {
                    sp.position_e
                } else {
                    Vector3::repeat(f64::NAN)
                },
                yaw,
                yaw_reference: wrap_angle(sp.yaw),
                request,
                achieved: allocation.map_or(Vector4::zeros(), |a| a.achieved),
                command,
                thrust: Vector4::from(sim.state.thrust),
                hinge_deg: sim.state.hinge_angle.map(f64::to_degrees),
                mode: mode.name(),
                status: allocation.map(|a| a.status),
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
        sim.step(&command.into());
        k += 1;
    }

    let n = tracked_steps.max(1) as f64;
    if failure.is_none() && pos_max > settings.tracking_failure_m {
        failure = Some(format!(
            "position error {pos_max:.2} m exceeds {:.2} m",
            settings.tracking_failure_m
        ));
    }
    times_us.sort_by(f64::total_cmp);
    let frac = |x: usize| x as f64 / control_steps.max(1) as f64;
    let summary = RunSummary {
        scenario: scenario.name(),
        allocator: allocator.name(),
        folding_margin_nm: spec.folding_margin,
        omega_rad_s: scenario.omega(),
        duration_s: k as f64 * h,
        failed: failure.is_some(),
        failure,
        position_error_mean_m: pos_sum / n,
        position_error_max_m: pos_max,
        yaw_error_mean_deg: yaw_sum / n,
        yaw_error_max_deg: yaw_max,
        thrust_bound_active_fraction: frac(thrust_active),
        folding_bound_active_fraction: frac(folding_active),
        reduced_fraction: frac(reduced),
        constraint_active_fraction: (0..12)
            .map(|k| {
                (
                    crate::allocation::ConstraintSet::name(k),
                    frac(per_constraint[k]),
                )
            })
            .collect(),
        unintended_hinge_events: hinge_events,
        unintended_hinge_duration_s: hinge_time,
        unintended_hinge_max_deg: hinge_max,
        allocation_time_median_us: percentile(&times_us, 0.5),
        allocation_time_p99_us: percentile(&times_us, 0.99),
        allocation_calls: times_us.len(),
        transitions,
        wall_time_s: wall.elapsed().as_secs_f64(),
    };
    Ok(RunResult {
        summary,
        spec: *spec,
        samples,
    })
}

fn open_window(
    transitions: &mut Vec<TransitionRecord>,
    name: &'static str,
    (t, from): (f64, Configuration),
    to: Configuration,
    deadline: f64,
) -> Window {
    transitions.push(TransitionRecord {
        name,
        commanded_at_s: t,
        arms_settled_after_s: None,
        staying_arms_max_deg: 0.0,
    });
    let (pattern, before) = (to.fold_pattern(), from.fold_pattern());
    Window {
        record: transitions.len() - 1,
        target: stop_angles(pattern),
        staying: core::array::from_fn(|i| pattern.is_folded(i) == before.is_folded(i)),
        deadline,
    }
}

/// The runs of a comparison: every scenario with every allocator that applies to it at
/// `δ = 0`, and the allocators that enforce the folding bounds (QP on the active set, the
/// hierarchical clamp) once more at each positive margin in `margins`.
pub fn plan(scenarios: &[Scenario], allocators: &[AllocatorKind], margins: &[f64]) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for s in scenarios {
        for &a in allocators {
            if !a.applies_to(s) {
                continue;
            }
            v.push(RunSpec {
                scenario: *s,
                allocator: a,
                folding_margin: 0.0,
            });
            if matches!(a, AllocatorKind::QpActiveSet | AllocatorKind::Hierarchical) {
                for &m in margins.iter().filter(|m| **m > 0.0) {
                    v.push(RunSpec {
                        scenario: *s,
                        allocator: a,
                        folding_margin: m,
                    });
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
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunResult, ComparisonError>>>> =
        Mutex::new((0..plan.len()).map(|_| None).collect());
    // Longest runs first: the figure eights at small ω are the longest.
    let mut order: Vec<usize> = (0..plan.len()).collect();
    order.sort_by(|a, b| {
        let cost = |r: &RunSpec| {
            r.scenario.duration()
                * if r.allocator == AllocatorKind::QpClarabel {
                    20.0
                } else {
                    1.0
                }
        };
        cost(&plan[*b]).total_cmp(&cost(&plan[*a]))
    });
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(plan.len().max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(j) else { break };
                let r = run(vehicle, &plan[i], settings);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(n, plan.len(), &r);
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
