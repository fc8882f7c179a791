//! `Simulator` (the five-body simulator: step, state, hinge angles, stop events) and
//! `Scenario` (the paper's experiments as references and scripted changes).

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{self, vector, wxyz};
use crate::errors;
use crate::flight::{PySetpoint, PyVehicleState};
use crate::rust::{
    stop_angles, Action, MultibodyModel, Scenario, SimState, Simulator, SimulatorSettings,
};
use crate::vehicle::PyVehicle;

/// A stop event: an arm left its stop or came to rest on one.
struct StopEvent {
    time: f64,
    arm: usize,
    left: bool,
    angle: f64,
}

/// The five-body simulator of the library (`simulation`): central body and four arms on
/// free hinges with hard stops, first-order motors with a reversal delay, RK4 at `step`.
/// It starts at rest (or at `velocity`) with its centre of mass at `position` (frame E, m),
/// in `attitude` `(w, x, y, z)`, the arms on the stops of `configuration`, the propellers at
/// `thrust` (default: the configuration's zero-torque thrusts). The payload configuration
/// welds the vehicle's payload to the body.
#[pyclass(name = "Simulator", module = "hinged_quad")]
pub struct PySimulator {
    sim: Simulator,
    resting: [bool; 4],
    events: Vec<StopEvent>,
    plain: MultibodyModel,
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (vehicle = None, configuration = "unfolded", *, position = None, velocity = None, attitude = None, thrust = None, step = 1e-3, motor_time_constant = 0.02, reversal_delay = 0.1, gravity = true, hinges_locked = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        vehicle: Option<&PyVehicle>,
        configuration: &str,
        position: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        attitude: Option<&Bound<'_, PyAny>>,
        thrust: Option<[f64; 4]>,
        step: f64,
        motor_time_constant: f64,
        reversal_delay: f64,
        gravity: bool,
        hinges_locked: bool,
    ) -> PyResult<Self> {
        let v = PyVehicle::or_experimental(vehicle);
        let c = convert::configuration(configuration)?;
        let positive = |field: &str, x: f64| {
            if x > 0.0 && x.is_finite() {
                Ok(())
            } else {
                Err(errors::named(
                    py,
                    "ValidationError",
                    format!("{field} = {x}: must be a finite time > 0"),
                    field,
                    "not_positive",
                ))
            }
        };
        positive("step", step)?;
        positive("motor_time_constant", motor_time_constant)?;
        if !(reversal_delay >= 0.0 && reversal_delay.is_finite()) {
            return Err(errors::named(
                py,
                "ValidationError",
                format!("reversal_delay = {reversal_delay}: must be a finite time ≥ 0"),
                "reversal_delay",
                "negative",
            ));
        }
        let no_body = || {
            errors::unnamed(
                py,
                "VehicleError",
                "the central body's inertia derived from the unfolded one is not positive definite"
                    .into(),
            )
        };
        let plain = MultibodyModel::new(&v.params).ok_or_else(no_body)?;
        let model = if c.holds_payload() {
            MultibodyModel::with_payload(&v.params).ok_or_else(|| {
                errors::unnamed(py, "VehicleError", "the vehicle has no payload".into())
            })?
        } else {
            plain.clone()
        };
        let thrust = match thrust {
            Some(t) => t,
            None => {
                let vm =
                    hinged_quad::VehicleModel::new(v.params).map_err(|e| errors::model(py, &e))?;
                let p = crate::rust::AllocationProblem::new(&vm, c, &Default::default())
                    .map_err(|e| errors::allocation(py, &e))?;
                p.safe_thrusts.into()
            }
        };
        let mut s0 = SimState::at_rest(Vector3::zeros(), c.fold_pattern(), thrust);
        if let Some(q) = attitude {
            s0.attitude = convert::quaternion("attitude", q)?;
        }
        let com = match position {
            Some(p) => convert::vector3("position", p)?,
            None => Vector3::zeros(),
        };
        s0.position = com - s0.attitude * model.vehicle_com(&s0.hinge_angle);
        if let Some(v) = velocity {
            s0.velocity = convert::vector3("velocity", v)?;
        }
        let settings = SimulatorSettings {
            step,
            motor_time_constant,
            reversal_delay,
            gravity,
            hinges_locked,
            ..SimulatorSettings::default()
        };
        let sim = Simulator::new(model, settings, s0);
        let resting = core::array::from_fn(|i| sim.resting_on_stop(i));
        Ok(PySimulator {
            sim,
            resting,
            events: Vec::new(),
            plain,
        })
    }

    /// `n` integration steps with the motors commanded to `command` (four thrusts, N).
    #[pyo3(signature = (command, n = 1))]
    fn step(&mut self, command: [f64; 4], n: usize) {
        for _ in 0..n {
            self.sim.step(&command);
            for i in 0..4 {
                let now = self.sim.resting_on_stop(i);
                if now != self.resting[i] {
                    self.events.push(StopEvent {
                        time: self.sim.state.time,
                        arm: i,
                        left: !now,
                        angle: self.sim.state.hinge_angle[i],
                    });
                    self.resting[i] = now;
                }
            }
        }
    }

    /// The payload falls away (the simulated vehicle continues without it).
    fn drop_payload(&mut self) {
        self.sim.replace_model(self.plain.clone());
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.state.time
    }

    /// Integration step, s.
    #[getter]
    fn step_size(&self) -> f64 {
        self.sim.settings.step
    }

    /// Hinge angles `β_i`, rad (0 unfolded, π/2 folded).
    #[getter]
    fn hinge_angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sim.state.hinge_angle)
    }

    /// Hinge rates, rad/s.
    #[getter]
    fn hinge_rates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sim.state.hinge_rate)
    }

    /// The motors' actual thrusts, N.
    #[getter]
    fn thrust<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sim.state.thrust)
    }

    /// Whether each arm rests on a stop.
    #[getter]
    fn resting(&self) -> [bool; 4] {
        self.resting
    }

    /// The stop torque on each arm in the last evaluation, N m (0 when free).
    #[getter]
    fn stop_torques(&self) -> [f64; 4] {
        self.sim.stop_torque
    }

    /// The full state: time, body position (B, frame E), velocity, attitude `(w, x, y, z)`,
    /// body rate (frame B), hinge angles and rates, thrusts, reversal waits.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.sim.state;
        let d = PyDict::new(py);
        d.set_item("time", s.time)?;
        d.set_item("position", vector(py, s.position.as_slice()))?;
        d.set_item("velocity", vector(py, s.velocity.as_slice()))?;
        d.set_item("attitude", vector(py, &wxyz(&s.attitude)))?;
        d.set_item(
            "angular_velocity",
            vector(py, s.angular_velocity.as_slice()),
        )?;
        d.set_item("hinge_angles", vector(py, &s.hinge_angle))?;
        d.set_item("hinge_rates", vector(py, &s.hinge_rate))?;
        d.set_item("thrust", vector(py, &s.thrust))?;
        d.set_item("reversal_wait", vector(py, &s.reversal_wait))?;
        Ok(d)
    }

    /// The state as the controller sees it: the whole vehicle's centre of mass, the body's
    /// attitude and rate, and the rate's change over the last step.
    fn vehicle_state(&self) -> PyVehicleState {
        PyVehicleState(self.sim.vehicle_state())
    }

    /// The stop events so far: dicts with `time` (s), `arm` (1–4), `event` (`"left"` a
    /// stop or `"rested"` on one) and `angle_deg`; `clear` empties the list.
    #[pyo3(signature = (clear = false))]
    fn events<'py>(&mut self, py: Python<'py>, clear: bool) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for e in &self.events {
            let d = PyDict::new(py);
            d.set_item("time", e.time)?;
            d.set_item("arm", e.arm + 1)?;
            d.set_item("event", if e.left { "left" } else { "rested" })?;
            d.set_item("angle_deg", e.angle.to_degrees())?;
            out.append(d)?;
        }
        if clear {
            self.events.clear();
        }
        Ok(out)
    }

    /// Total mechanical energy, J.
    fn energy(&self) -> f64 {
        self.sim.energy()
    }
}

/// One of the paper's experiments (or a stress manoeuvre): `figure-eight:2.25`, `tunnel`,
/// `gap`, `payload`, ... (the names of `hinged-quad compare --scenario`).
#[pyclass(name = "Scenario", module = "hinged_quad", frozen)]
pub struct PyScenario(pub Scenario);

#[pymethods]
impl PyScenario {
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let all = Scenario::parse(name).map_err(PyValueError::new_err)?;
        match all.as_slice() {
            [one] => Ok(PyScenario(*one)),
            _ => Err(PyValueError::new_err(format!(
                "{name:?} names {} scenarios; `Scenario.all(name)` gives them",
                all.len()
            ))),
        }
    }

    /// Every scenario a name stands for (`sweep`, `all`, `stress`, ...).
    #[staticmethod]
    fn all(name: &str) -> PyResult<Vec<PyScenario>> {
        Ok(Scenario::parse(name)
            .map_err(PyValueError::new_err)?
            .into_iter()
            .map(PyScenario)
            .collect())
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.0.name()
    }

    /// How long it runs, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.0.duration()
    }

    /// `ω` of a figure eight, rad/s.
    #[getter]
    fn omega(&self) -> Option<f64> {
        self.0.omega()
    }

    /// The configuration it starts in.
    #[getter]
    fn start_configuration(&self) -> &'static str {
        self.0.start_configuration().name()
    }

    /// The initial attitude `(w, x, y, z)`.
    #[getter]
    fn initial_attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &wxyz(&self.0.initial_attitude()))
    }

    /// When the payload falls away unannounced, s, if it does.
    #[getter]
    fn payload_drop_time(&self) -> Option<f64> {
        self.0.payload_drop_time()
    }

    /// The reference at `t` (position, velocity, feed-forward acceleration, yaw).
    fn reference(&self, t: f64) -> PySetpoint {
        PySetpoint(self.0.reference(t))
    }

    /// The reference's yaw rate and acceleration at `t` (the feed-forward).
    fn yaw_rate_and_acceleration(&self, t: f64) -> (f64, f64) {
        self.0.yaw_rate_and_acceleration(t)
    }

    /// The scripted configuration changes: `(time, action, argument)` with action
    /// `fold_two_arms` (argument: the configuration), `unfold_two_arms`, or
    /// `fold_four_arms_and_back` (argument: the hold time, s).
    fn actions(&self, py: Python<'_>) -> PyResult<Vec<(f64, &'static str, Py<PyAny>)>> {
        self.0
            .actions()
            .into_iter()
            .map(|(t, a)| {
                Ok(match a {
                    Action::FoldTwoArms(c) => (
                        t,
                        "fold_two_arms",
                        c.name().into_pyobject(py)?.into_any().unbind(),
                    ),
                    Action::UnfoldTwoArms => (t, "unfold_two_arms", py.None()),
                    Action::FoldFourArmsAndBack { hold } => (
                        t,
                        "fold_four_arms_and_back",
                        hold.into_pyobject(py)?.into_any().unbind(),
                    ),
                })
            })
            .collect()
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?})", self.0.name())
    }
}

/// The hinge angles (rad) of the stops a configuration puts the arms on.
#[pyfunction]
pub fn stop_angles_of(configuration: &str) -> PyResult<[f64; 4]> {
    Ok(stop_angles(
        convert::configuration(configuration)?.fold_pattern(),
    ))
}
