//! `FlightContext` / `FlightState`: the library's configuration states with every
//! transition (an illegal one raises `IllegalTransitionError` and leaves the state as it
//! was), `control` and `control_with_hinges`; `VehicleState`, `Setpoint`, `ControlOutput`.

use std::ptr::NonNull;
use std::sync::Mutex;

use nalgebra::{UnitQuaternion, Vector3, Vector4};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, vector, wxyz};
use crate::errors;
use crate::rust::{
    method, AllocationProblem, AllocationSettings, Allocator, ComparisonVehicle, Configuration,
    ControlFault, ControlOutput, FlightContext, FlightState, HingeState, IllegalTransition, Method,
    PositionSetpoint, QpSettings, Vehicle, VehicleModel, VehicleState,
};
use crate::vehicle::PyVehicle;

/// The allocators of a flight context: any method, boxed.
pub type Alloc = Box<dyn Allocator<f64> + Send>;
type Context = FlightContext<f64, Alloc>;

/// The estimated state of the vehicle, as the controller takes it: the centre of mass's
/// position and velocity (frame E, m, m/s), the attitude `R^{EB}` as `(w, x, y, z)`, the
/// body rate and its rate of change (frame B, rad/s, rad/s²).
#[pyclass(name = "VehicleState", module = "hinged_quad", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyVehicleState(pub VehicleState<f64>);

#[pymethods]
impl PyVehicleState {
    #[new]
    #[pyo3(signature = (position, velocity = None, attitude = None, angular_velocity = None, angular_acceleration = None))]
    fn new(
        position: &Bound<'_, PyAny>,
        velocity: Option<&Bound<'_, PyAny>>,
        attitude: Option<&Bound<'_, PyAny>>,
        angular_velocity: Option<&Bound<'_, PyAny>>,
        angular_acceleration: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let v3 = |what, x: Option<&Bound<'_, PyAny>>| {
            x.map_or(Ok(Vector3::zeros()), |x| convert::vector3(what, x))
        };
        Ok(PyVehicleState(VehicleState {
            position_e: convert::vector3("position", position)?,
            velocity_e: v3("velocity", velocity)?,
            attitude: attitude.map_or(Ok(UnitQuaternion::identity()), |q| {
                convert::quaternion("attitude", q)
            })?,
            angular_velocity_b: v3("angular_velocity", angular_velocity)?,
            angular_acceleration_b: v3("angular_acceleration", angular_acceleration)?,
        }))
    }

    /// Centre of mass, frame E, m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.position_e.as_slice())
    }
    /// Its velocity, frame E, m/s.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.velocity_e.as_slice())
    }
    /// `R^{EB}` as `(w, x, y, z)`.
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &wxyz(&self.0.attitude))
    }
    /// Body rate, frame B, rad/s.
    #[getter]
    fn angular_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.angular_velocity_b.as_slice())
    }
    /// Its rate of change, frame B, rad/s².
    #[getter]
    fn angular_acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.angular_acceleration_b.as_slice())
    }
    /// The heading of `x_B` about `z_E`, rad.
    #[getter]
    fn yaw(&self) -> f64 {
        crate::rust::yaw_of(&self.0.attitude)
    }
}

/// A position setpoint with feed-forward: position, velocity, acceleration (frame E) and
/// the yaw with its rate and acceleration (rad, rad/s, rad/s²).
#[pyclass(name = "Setpoint", module = "hinged_quad", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PySetpoint(pub PositionSetpoint<f64>);

#[pymethods]
impl PySetpoint {
    #[new]
    #[pyo3(signature = (position, velocity = None, acceleration = None, yaw = 0.0, yaw_rate = 0.0, yaw_acceleration = 0.0))]
    fn new(
        position: &Bound<'_, PyAny>,
        velocity: Option<&Bound<'_, PyAny>>,
        acceleration: Option<&Bound<'_, PyAny>>,
        yaw: f64,
        yaw_rate: f64,
        yaw_acceleration: f64,
    ) -> PyResult<Self> {
        let v3 = |what, x: Option<&Bound<'_, PyAny>>| {
            x.map_or(Ok(Vector3::zeros()), |x| convert::vector3(what, x))
        };
        Ok(PySetpoint(PositionSetpoint {
            position_e: convert::vector3("position", position)?,
            velocity_e: v3("velocity", velocity)?,
            acceleration_e: v3("acceleration", acceleration)?,
            yaw,
            yaw_rate,
            yaw_acceleration,
        }))
    }
    /// Desired position, frame E, m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.position_e.as_slice())
    }
    /// Desired velocity, frame E, m/s.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.velocity_e.as_slice())
    }
    /// Feed-forward acceleration, frame E, m/s².
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.acceleration_e.as_slice())
    }
    /// Desired yaw, rad.
    #[getter]
    fn yaw(&self) -> f64 {
        self.0.yaw
    }
    /// Feed-forward yaw rate, rad/s.
    #[getter]
    fn yaw_rate(&self) -> f64 {
        self.0.yaw_rate
    }
    /// Feed-forward yaw acceleration, rad/s².
    #[getter]
    fn yaw_acceleration(&self) -> f64 {
        self.0.yaw_acceleration
    }
}

/// What one control step produces: the requested `(f_Σ, τ)`, the commanded thrusts (N) and
/// propeller speeds (rad/s), the allocation (a dict: thrusts, raw thrusts, achieved,
/// shortfall, status, termination, iterations, active rows, holding shortfall; `None`
/// during a four-arms change, on the ground and after a fault), the desired attitude
/// `(w, x, y, z)` and the fault (`None`, `"non_finite_state"`, `"non_finite_setpoint"`,
/// `"implausible_state"`, `"implausible_setpoint"`, `"non_finite_command"`) with the field
/// an implausible one names (`fault_field`).
#[pyclass(name = "ControlOutput", module = "hinged_quad", frozen)]
pub struct PyControlOutput(ControlOutput<f64>);

#[pymethods]
impl PyControlOutput {
    /// Requested `(f_Σ, τ_x, τ_y, τ_z)`, N and N m.
    #[getter]
    fn request<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.request.as_slice())
    }
    /// Commanded thrusts, N.
    #[getter]
    fn thrusts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.thrusts.as_slice())
    }
    /// Propeller speed commands, rad/s (negative: reverse).
    #[getter]
    fn speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.0.speeds.as_slice())
    }
    /// The desired attitude `(w, x, y, z)`.
    #[getter]
    fn desired_attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &wxyz(&self.0.desired_attitude))
    }
    /// `None`, `"non_finite_state"`, `"non_finite_setpoint"`, `"implausible_state"`,
    /// `"implausible_setpoint"` or `"non_finite_command"`.
    #[getter]
    fn fault(&self) -> Option<&'static str> {
        self.0.fault.map(|f| match f {
            ControlFault::NonFiniteState => "non_finite_state",
            ControlFault::NonFiniteSetpoint => "non_finite_setpoint",
            ControlFault::ImplausibleState { .. } => "implausible_state",
            ControlFault::ImplausibleSetpoint { .. } => "implausible_setpoint",
            ControlFault::NonFiniteCommand => "non_finite_command",
        })
    }
    /// The input an implausible fault names (`"state.angular_velocity_b"`,
    /// `"setpoint.yaw"`, …), or `None`.
    #[getter]
    fn fault_field(&self) -> Option<&'static str> {
        match self.0.fault {
            Some(ControlFault::ImplausibleState { field })
            | Some(ControlFault::ImplausibleSetpoint { field }) => Some(field),
            _ => None,
        }
    }
    /// The allocator's answer (a dict), or `None`.
    #[getter]
    fn allocation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(a) = &self.0.allocation else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("thrusts", vector(py, a.thrusts.as_slice()))?;
        d.set_item("raw_thrusts", vector(py, a.raw_thrusts.as_slice()))?;
        d.set_item("achieved", vector(py, a.achieved.as_slice()))?;
        d.set_item("shortfall", vector(py, a.shortfall.as_slice()))?;
        d.set_item("status", a.status.to_string())?;
        d.set_item("termination", a.termination.label())?;
        d.set_item("iterations", a.iterations)?;
        d.set_item(
            "active",
            a.active
                .iter()
                .map(hinged_quad::allocation::ConstraintSet::name)
                .collect::<Vec<_>>(),
        )?;
        d.set_item("holding_shortfall", a.holding_shortfall)?;
        d.set_item("margin_relaxed", a.margin_relaxed)?;
        d.set_item(
            "folding_violated",
            a.folding_violated.iter().map(|i| i + 1).collect::<Vec<_>>(),
        )?;
        Ok(Some(d))
    }
}

/// How to build a flight context: the vehicle (its gains: the generated ones for the
/// embedded vehicle, LQR for any other), the allocation method in every configuration, the
/// folding bounds, the margins and the controller's loop period and motor time constant.
#[derive(Clone)]
struct Recipe {
    vehicle: ComparisonVehicle,
    model: VehicleModel<f64>,
    method: Method,
    allocation: AllocationSettings<f64>,
    control_period: f64,
    motor_time_constant: f64,
    collective_share: f64,
}

impl Recipe {
    /// A context as `comparison` flies one: the method's allocator (boxed) with
    /// `QpSettings::recommended` in every configuration.
    fn build(&self) -> Result<Context, hinged_quad::states::ContextError> {
        let mut settings = self.vehicle.controller;
        settings.control_period = self.control_period;
        settings.motor_time_constant = self.motor_time_constant;
        settings.transitions.approach.collective_share = self.collective_share;
        let (method, allocation) = (self.method, self.allocation);
        FlightContext::new(self.model, self.vehicle.gains, settings, |cfg, model| {
            let problem = AllocationProblem::new(model, cfg, &allocation)?;
            method::boxed_for(
                method,
                problem,
                model,
                &allocation,
                QpSettings::recommended(cfg),
            )
        })
    }
}

/// Everything the controller needs, checked once: the vehicle's model with the folding
/// bounds, one allocator per configuration (`method`), the attitude gains, the settings.
/// `start()` and `resume()` give flight states (each with its own copy of the context).
#[pyclass(name = "FlightContext", module = "hinged_quad", frozen)]
pub struct PyFlightContext {
    recipe: Recipe,
}

#[pymethods]
impl PyFlightContext {
    #[new]
    #[pyo3(signature = (vehicle = None, method = "qp-active-set", *, bounds = "exact", margin = 0.0, idle_margin = 0.0, relax_unreachable_margins = false, control_period = 1e-3, motor_time_constant = 0.02, collective_share = 0.5))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        vehicle: Option<&PyVehicle>,
        method: &str,
        bounds: &str,
        margin: f64,
        idle_margin: f64,
        relax_unreachable_margins: bool,
        control_period: f64,
        motor_time_constant: f64,
        collective_share: f64,
    ) -> PyResult<Self> {
        let v: Vehicle = PyVehicle::or_experimental(vehicle);
        let cv = comparison_vehicle(py, &v)?;
        let model = VehicleModel::with_settings(v.params, convert::bounds(bounds)?)
            .map_err(|e| errors::model(py, &e))?;
        let recipe = Recipe {
            vehicle: cv,
            model,
            method: convert::method(method)?,
            allocation: AllocationSettings {
                idle_margin,
                folding_margin: margin,
                relax_unreachable_margins,
            },
            control_period,
            motor_time_constant,
            collective_share,
        };
        recipe.build().map_err(|e| errors::context(py, &e))?;
        Ok(PyFlightContext { recipe })
    }

    /// The initial state of a flight: unfolded.
    fn start(&self, py: Python<'_>) -> PyResult<PyFlightState> {
        let owned = OwnedFlight::new(
            self.recipe.build().map_err(|e| errors::context(py, &e))?,
            |ctx| Ok(FlightState::start(ctx)),
        )
        .map_err(|e: PyErr| e)?;
        Ok(PyFlightState(Mutex::new(owned)))
    }

    /// The recovery entry: the sustained configuration whose stops the measured hinge
    /// angles (rad, 0 unfolded, π/2 folded) lie on; `holds_payload` for arms 2 and 4
    /// folded around the payload. Raises `ValueError` for an arm between its stops or a
    /// pattern that is no configuration.
    #[pyo3(signature = (hinge_angles, holds_payload = false))]
    fn resume(
        &self,
        py: Python<'_>,
        hinge_angles: [f64; 4],
        holds_payload: bool,
    ) -> PyResult<PyFlightState> {
        let ctx = self.recipe.build().map_err(|e| errors::context(py, &e))?;
        let owned = OwnedFlight::new(ctx, |ctx| {
            ctx.resume(hinge_angles, holds_payload)
                .map_err(|e| PyValueError::new_err(e.to_string()))
        })?;
        Ok(PyFlightState(Mutex::new(owned)))
    }

    /// The method flown in every configuration.
    #[getter]
    fn method(&self) -> &'static str {
        self.recipe.method.name()
    }

    /// `"exact"` or `"paper"`.
    #[getter]
    fn bounds(&self) -> &'static str {
        self.recipe.model.settings.name()
    }

    /// The zero-torque thrusts of a configuration (hover thrust where it can hover).
    fn safe_thrusts<'py>(
        &self,
        py: Python<'py>,
        configuration: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = convert::configuration(configuration)?;
        let p = AllocationProblem::new(&self.recipe.model, c, &self.recipe.allocation)
            .map_err(|e| errors::allocation(py, &e))?;
        Ok(vector(py, p.safe_thrusts.as_slice()))
    }
}

/// The comparison's vehicle: the embedded one with its generated gains, or any other with
/// LQR gains.
pub fn comparison_vehicle(py: Python<'_>, v: &Vehicle) -> PyResult<ComparisonVehicle> {
    if *v == Vehicle::experimental() {
        return Ok(ComparisonVehicle::experimental());
    }
    ComparisonVehicle::new(v).map_err(|e| errors::unnamed(py, "VehicleError", e.to_string()))
}

/// A flight state together with the context it borrows. The context is boxed and never
/// moves; the state holds the only reference to it and is dropped first.
struct OwnedFlight {
    /// `Box::into_raw` of the context; freed in `Drop`, after `state`.
    context: NonNull<Context>,
    /// Borrows `*context` (the `'static` stands for "as long as `context`"); `None` only
    /// while a transition runs.
    state: Option<FlightState<'static, f64, Alloc>>,
}

// SAFETY: the context (allocators `Send`, plain data otherwise) and the state (a `&mut` to
// it) are `Send`; the raw pointer is owned by this value alone, and reached only through
// `state`, so moving the pair to another thread moves both together.
unsafe impl Send for OwnedFlight {}

impl OwnedFlight {
    fn new(
        context: Context,
        enter: impl FnOnce(&'static mut Context) -> PyResult<FlightState<'static, f64, Alloc>>,
    ) -> PyResult<Self> {
        let context = NonNull::from(Box::leak(Box::new(context)));
        // SAFETY: the box is leaked (it lives until `Drop`), and this is the only reference
        // made from the pointer; `Drop` drops the state (the reference) before the box.
        let state = match enter(unsafe { &mut *context.as_ptr() }) {
            Ok(s) => s,
            Err(e) => {
                // SAFETY: `enter` failed and returned no state: nothing borrows the box.
                drop(unsafe { Box::from_raw(context.as_ptr()) });
                return Err(e);
            }
        };
        Ok(OwnedFlight {
            context,
            state: Some(state),
        })
    }

    fn state(&mut self) -> &mut FlightState<'static, f64, Alloc> {
        match self.state.as_mut() {
            Some(s) => s,
            None => unreachable!("a state is always put back after a transition"),
        }
    }

    /// Runs a transition: the result replaces the state; an illegal one puts the unchanged
    /// state back and raises.
    fn transition(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(
            FlightState<'static, f64, Alloc>,
        ) -> Result<
            FlightState<'static, f64, Alloc>,
            IllegalTransition<'static, f64, Alloc>,
        >,
    ) -> PyResult<()> {
        let Some(state) = self.state.take() else {
            unreachable!("a state is always put back after a transition")
        };
        match f(state) {
            Ok(next) => {
                self.state = Some(next);
                Ok(())
            }
            Err(e) => {
                let (requested, name) = (e.requested, e.state.name());
                let invalid = e.invalid_argument;
                self.state = Some(e.state);
                Err(errors::illegal_transition(
                    py,
                    requested,
                    name,
                    invalid.as_ref(),
                ))
            }
        }
    }
}

impl Drop for OwnedFlight {
    fn drop(&mut self) {
        self.state = None;
        // SAFETY: the state, the only borrow of the context, is gone; the pointer came from
        // `Box::leak` and is freed once.
        drop(unsafe { Box::from_raw(self.context.as_ptr()) });
    }
}

/// The current state of a flight (a configuration, or a change under way), with the
/// paper's transitions; an illegal one raises `IllegalTransitionError` and leaves the state
/// as it was. `kind` names it (`unfolded`, `folding_two_arms_24`, ..., `landed`,
/// `grasping`).
#[pyclass(name = "FlightState", module = "hinged_quad", frozen)]
pub struct PyFlightState(Mutex<OwnedFlight>);

impl PyFlightState {
    fn with<R>(&self, f: impl FnOnce(&mut OwnedFlight) -> R) -> R {
        let mut guard = self.0.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut guard)
    }
}

#[pymethods]
impl PyFlightState {
    /// The state's name.
    #[getter]
    fn kind(&self) -> &'static str {
        self.with(|o| o.state().name())
    }

    /// The sustained configuration in force, or `None` during a change, landed or
    /// grasping.
    #[getter]
    fn configuration(&self) -> Option<&'static str> {
        self.with(|o| o.state().configuration().map(Configuration::name))
    }

    /// The change under way as `(from, to)`, or `None`.
    #[getter]
    fn change(&self) -> Option<(&'static str, &'static str)> {
        self.with(|o| o.state().kind().change().map(|(a, b)| (a.name(), b.name())))
    }

    /// The yaw offset added to setpoints (re-based at two-arms changes), rad.
    #[getter]
    fn yaw_offset(&self) -> f64 {
        self.with(|o| o.state().yaw_offset())
    }

    /// Unfolded → folding two arms (`configuration`: `two_arms_folded_24` or `_13`).
    #[pyo3(signature = (configuration, current_yaw = 0.0, setpoint_yaw = 0.0))]
    fn fold_two_arms(
        &self,
        py: Python<'_>,
        configuration: &str,
        current_yaw: f64,
        setpoint_yaw: f64,
    ) -> PyResult<()> {
        let c = convert::configuration(configuration)?;
        self.with(|o| o.transition(py, |s| s.fold_two_arms(c, current_yaw, setpoint_yaw)))
    }

    /// Two arms folded (with or without payload) → unfolding.
    #[pyo3(signature = (current_yaw = 0.0, setpoint_yaw = 0.0))]
    fn unfold_two_arms(&self, py: Python<'_>, current_yaw: f64, setpoint_yaw: f64) -> PyResult<()> {
        self.with(|o| o.transition(py, |s| s.unfold_two_arms(current_yaw, setpoint_yaw)))
    }

    /// Unfolded → folding all four arms (constant −1 N on every propeller).
    fn begin_fold_four(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::begin_fold_four))
    }

    /// Four arms folded → unfolding (constant +1 N).
    fn begin_unfold_four(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::begin_unfold_four))
    }

    /// Unfolded → landed (motors off).
    fn land(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::land))
    }

    /// Landed → unfolded, in the air.
    fn take_off(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::take_off))
    }

    /// Landed → grasping the payload (the vehicle must have one).
    fn grasp(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::grasp))
    }

    /// Completes a configuration change (the caller saw the arms settle).
    fn complete(&self, py: Python<'_>) -> PyResult<()> {
        self.with(|o| o.transition(py, FlightState::complete))
    }

    /// Completes a change with the yaw target re-based on the current yaw.
    #[pyo3(signature = (current_yaw, setpoint_yaw))]
    fn complete_rebased(
        &self,
        py: Python<'_>,
        current_yaw: f64,
        setpoint_yaw: f64,
    ) -> PyResult<()> {
        self.with(|o| o.transition(py, |s| s.complete_rebased(current_yaw, setpoint_yaw)))
    }

    /// Advances a change's (or the grasp's) clock by `dt` (s); a change completes when its
    /// timeout passes. No effect on other states.
    fn advance(&self, dt: f64) {
        self.with(|o| {
            if let Some(s) = o.state.take() {
                o.state = Some(s.advance(dt));
            }
        })
    }

    /// One control step: the cascade in the hovering configurations and during two-arms
    /// changes, level attitude with four arms folded, the constant command of a four-arms
    /// change, the grasp's command, motors off when landed.
    fn control(&self, state: &PyVehicleState, setpoint: &PySetpoint) -> PyControlOutput {
        self.with(|o| PyControlOutput(o.state().control(&state.0, &setpoint.0)))
    }

    /// `control` with the hinges measured (angles 0 unfolded, π/2 folded, rad; rates
    /// rad/s): during a two-arms unfold the approach law limits the unfolding propellers.
    fn control_with_hinges(
        &self,
        state: &PyVehicleState,
        setpoint: &PySetpoint,
        hinge_angles: [f64; 4],
        hinge_rates: [f64; 4],
    ) -> PyControlOutput {
        let hinges = HingeState {
            angle: hinge_angles,
            rate: hinge_rates,
        };
        self.with(|o| {
            PyControlOutput(
                o.state()
                    .control_with_hinges(&state.0, &setpoint.0, &hinges),
            )
        })
    }

    /// The folding offsets `c(ω) + T max(ċ, 0)` the controller gives a configuration's
    /// allocator at `state` (N m).
    fn folding_offsets<'py>(
        &self,
        py: Python<'py>,
        configuration: &str,
        state: &PyVehicleState,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = convert::configuration(configuration)?;
        let v: Vector4<f64> = self.with(|o| o.state().context().folding_offsets(c, &state.0));
        Ok(vector(py, v.as_slice()))
    }

    fn __repr__(&self) -> String {
        format!("FlightState({:?})", self.kind())
    }
}
