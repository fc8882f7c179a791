"""The vehicle in MuJoCo, flown by the library's ``FlightState``.

:func:`mjcf` writes any vehicle's MJCF: a free central body and four arms on hinges about
their hinge frames' ``y`` axes with stops at 0 (unfolded) and π/2 (folded), the arms'
inertias and poses from the parameters (``Vehicle.multibody()``: the same bodies the
library's simulator integrates), a site per propeller on its thrust axis with two
actuators (thrust along the site's ``z``, the reaction torque about it) and, for the
payload configuration, the payload welded to the body as a point mass.

MuJoCo's joint limits are soft constraints: the stops are made stiff and overdamped
(``solref = (2 dt, 1)``, ``solimp`` close to 1) with a small step (``dt`` = 0.1 ms, ten
steps per 1 ms control period), so an arm pushed into its stop stays within a few
thousandths of a degree of it and an arriving arm stops without rebound, as the library's
simulator's inelastic stops do.

:func:`fly` flies a scenario (``"hover"``, or a ``hinged_quad.Scenario`` name such as
``"tunnel"`` or ``"figure-eight:2.25"``) with the library's controller in MuJoCo or in the
library's own simulator (``engine="builtin"``), through the same Python loop: the
scenario's script as the comparison's pilot flies it (``comparison::pilot``), first-order
motors with the simulator's reversal delay, the hinges measured. It returns the trajectory
and the unintended hinge motion (the comparison's metric: an arm further than 0.01° from
the stop its configuration puts it on, outside a change).

Requires ``mujoco`` (``pip install "./examples/python[test]"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _hinged_quad as _native

__all__ = ["mjcf", "MujocoVehicle", "Motors", "Pilot", "Flight", "fly", "unintended_hinge_motion"]

FOLDED = math.pi / 2


def _fmt(x: Sequence[float]) -> str:
    return " ".join(repr(float(v)) for v in x)


def _quat_of(r: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(r, dtype=float).reshape(9))
    return q


def _fullinertia(j: np.ndarray) -> str:
    return _fmt([j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2]])


def mjcf(
    vehicle: Optional["_native.Vehicle"] = None,
    *,
    payload: bool = False,
    timestep: float = 1e-4,
    stop_timeconst: Optional[float] = None,
    stop_impedance: Tuple[float, float, float] = (0.999, 0.9999, 1e-4),
) -> str:
    """The MJCF of ``vehicle`` (default: the experimental one); ``payload`` welds its
    payload to the body. ``stop_timeconst`` (default ``2 timestep``, the stiffest MuJoCo
    allows) and ``stop_impedance`` (``solimp``'s ``d0, dwidth, width``) shape the stops."""
    v = vehicle or _native.Vehicle.experimental()
    mb = v.multibody()
    tc = stop_timeconst if stop_timeconst is not None else 2.0 * timestep
    solref = f"{tc!r} 1"
    solimp = f"{stop_impedance[0]!r} {stop_impedance[1]!r} {stop_impedance[2]!r} 0.5 2"
    g = mb["gravity"]
    arms = []
    actuators = []
    for i in range(4):
        quat = _quat_of(mb["hinge_frame"][i])
        arms.append(
            f"""      <body name="arm{i + 1}" pos="{_fmt(mb['hinge_position'][i])}" quat="{_fmt(quat)}">
        <joint name="hinge{i + 1}" type="hinge" axis="0 1 0" limited="true" range="0 {FOLDED!r}"
               solreflimit="{solref}" solimplimit="{solimp}" damping="0" armature="0" frictionloss="0"/>
        <inertial pos="{_fmt(mb['arm_com_in_hinge'])}" mass="{mb['arm_mass']!r}" fullinertia="{_fullinertia(mb['arm_inertia'])}"/>
        <geom type="capsule" fromto="0 0 0 {_fmt(mb['propeller_in_hinge'])}" size="0.005" contype="0" conaffinity="0" mass="0"/>
        <site name="propeller{i + 1}" pos="{_fmt(mb['propeller_in_hinge'])}" size="0.01"/>
      </body>"""
        )
        actuators.append(
            f"""    <general name="thrust{i + 1}" site="propeller{i + 1}" gear="0 0 1 0 0 0" ctrllimited="false"/>
    <general name="reaction{i + 1}" site="propeller{i + 1}" gear="0 0 0 0 0 1" ctrllimited="false"/>"""
        )
    pl = mb["payload"]
    welded = ""
    if payload:
        if pl is None:
            raise ValueError("the vehicle has no payload")
        welded = f"""      <body name="payload" pos="{_fmt(pl['position'])}">
        <inertial pos="0 0 0" mass="{pl['mass']!r}" diaginertia="1e-9 1e-9 1e-9"/>
      </body>
"""
    nl = "\n"
    return f"""<mujoco model="hinged-quad: {v.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" gravity="0 0 {-g!r}" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="body" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{mb['body_mass']!r}" fullinertia="{_fullinertia(mb['body_inertia'])}"/>
      <geom type="box" size="0.03 0.03 0.01" contype="0" conaffinity="0" mass="0"/>
{welded}{nl.join(arms)}
    </body>
  </worldbody>
  <actuator>
{nl.join(actuators)}
  </actuator>
</mujoco>
"""


class Motors:
    """First-order motors with a reversal delay, stepped once per control period: the
    library simulator's motor model (``Simulator::update_motors``)."""

    def __init__(self, vehicle: "_native.Vehicle", thrust: Sequence[float], time_constant: float = 0.02, reversal_delay: float = 0.1) -> None:
        mb = vehicle.multibody()
        self.low, self.high = mb["thrust_min"], mb["thrust_max"]
        self.tau, self.delay = time_constant, reversal_delay
        self.thrust = [float(x) for x in thrust]
        self.wait = [0.0] * 4

    def step(self, command: Sequence[float], h: float) -> None:
        for i in range(4):
            target = min(max(float(command[i]), self.low), self.high)
            f = self.thrust[i]
            reversing = target * f < 0.0 or (f == 0.0 and self.wait[i] > 0.0)
            if reversing and f != 0.0:
                nxt = f + (0.0 - f) * min(h / self.tau, 1.0)
                self.thrust[i] = 0.0 if abs(nxt) < 0.05 else nxt
                if self.thrust[i] == 0.0:
                    self.wait[i] = self.delay
            elif self.wait[i] > 0.0:
                self.wait[i] = max(self.wait[i] - h, 0.0)
            else:
                follow = 1.0 - math.exp(-h / self.tau)
                self.thrust[i] = f + (target - f) * follow


class MujocoVehicle:
    """The vehicle in MuJoCo: its state as the controller sees it, its hinges, and one
    control period (motors, then ``substeps`` MuJoCo steps) at a time."""

    def __init__(
        self,
        vehicle: Optional["_native.Vehicle"] = None,
        configuration: str = "unfolded",
        *,
        position: Sequence[float] = (0.0, 0.0, 0.0),
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        attitude: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        thrust: Optional[Sequence[float]] = None,
        control_period: float = 1e-3,
        substeps: int = 10,
        motor_time_constant: float = 0.02,
        reversal_delay: float = 0.1,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.vehicle = vehicle or _native.Vehicle.experimental()
        self.h = control_period
        self.substeps = substeps
        payload = configuration == "two_arms_folded_24_payload"
        self.xml = mjcf(self.vehicle, payload=payload, timestep=control_period / substeps)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "body")
        self.hinge_qpos = [self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"hinge{i + 1}")] for i in range(4)]
        self.hinge_dof = [self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"hinge{i + 1}")] for i in range(4)]
        mb = self.vehicle.multibody()
        self.sign = mb["reaction_sign"]
        self.kappa = (mb["kappa_forward"], mb["kappa_reverse"])
        stops = _native.stop_angles_of(configuration)
        for i in range(4):
            self.data.qpos[self.hinge_qpos[i]] = stops[i]
        q = np.asarray(attitude, dtype=float)
        self.data.qpos[3:7] = q
        mujoco.mj_forward(self.model, self.data)
        # Place the whole vehicle's centre of mass at `position`.
        com = self.data.subtree_com[self.body].copy()
        self.data.qpos[0:3] += np.asarray(position, dtype=float) - com
        self.data.qvel[0:3] = np.asarray(velocity, dtype=float)
        mujoco.mj_forward(self.model, self.data)
        if thrust is None:
            thrust = _native.FlightContext(self.vehicle).safe_thrusts(configuration)
        self.motors = Motors(self.vehicle, thrust, motor_time_constant, reversal_delay)
        self._omega_before = np.zeros(3)
        self.angular_acceleration = np.zeros(3)
        self.time = 0.0

    @property
    def hinge_angles(self) -> np.ndarray:
        return np.array([self.data.qpos[a] for a in self.hinge_qpos])

    @property
    def hinge_rates(self) -> np.ndarray:
        return np.array([self.data.qvel[a] for a in self.hinge_dof])

    @property
    def attitude(self) -> np.ndarray:
        return self.data.qpos[3:7].copy()

    def vehicle_state(self) -> "_native.VehicleState":
        """The whole vehicle's centre of mass and its velocity, the body's attitude and rate
        (frame B), and the rate's change over the last period."""
        mj = self._mj
        mj.mj_subtreeVel(self.model, self.data)
        q = self.data.qpos[3:7]
        return _native.VehicleState(
            self.data.subtree_com[self.body].copy(),
            self.data.subtree_linvel[self.body].copy(),
            q / np.linalg.norm(q),
            self.data.qvel[3:6].copy(),
            self.angular_acceleration.copy(),
        )

    def step(self, command: Sequence[float]) -> None:
        """One control period: the motors follow ``command`` (N), then MuJoCo integrates
        with the thrusts and reaction torques held."""
        self.motors.step(command, self.h)
        ctrl = self.data.ctrl
        for i in range(4):
            f = self.motors.thrust[i]
            kappa = self.kappa[0] if f >= 0.0 else self.kappa[1]
            ctrl[2 * i] = f
            ctrl[2 * i + 1] = self.sign[i] * kappa * f
        omega = self.data.qvel[3:6].copy()
        self._mj.mj_step(self.model, self.data, nstep=self.substeps)
        self.angular_acceleration = (self.data.qvel[3:6] - omega) / self.h
        self.time += self.h


class _BuiltinVehicle:
    """The library's simulator behind the same interface."""

    def __init__(self, vehicle, configuration, *, position, velocity, attitude, control_period, motor_time_constant, reversal_delay, thrust=None):
        self.sim = _native.Simulator(
            vehicle,
            configuration,
            position=position,
            velocity=velocity,
            attitude=attitude,
            thrust=thrust,
            step=control_period,
            motor_time_constant=motor_time_constant,
            reversal_delay=reversal_delay,
        )

    hinge_angles = property(lambda self: self.sim.hinge_angles)
    hinge_rates = property(lambda self: self.sim.hinge_rates)
    attitude = property(lambda self: self.sim.state["attitude"])

    def vehicle_state(self):
        return self.sim.vehicle_state()

    def step(self, command):
        self.sim.step(list(command))

    def settled_on(self, stops) -> bool:
        a = self.sim.hinge_angles
        return all(r and abs(a[i] - stops[i]) < 1e-6 for i, r in enumerate(self.sim.resting))


def _yaw(q: Sequence[float]) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


_FOUR_ARMS = ("four_arms_folded", "folding_four_arms", "unfolding_four_arms")
_TWO_ARMS_UNFOLDS = ("unfolding_two_arms_24", "unfolding_two_arms_13", "unfolding_two_arms_24_payload")
GAP_RECOVERY = 3.0


class Hover:
    """Hold a point (frame E) at a heading for ``duration`` s: the scenario ``"hover"``."""

    def __init__(self, position: Sequence[float] = (0.0, 0.0, 1.0), yaw: float = 0.0, duration: float = 3.0) -> None:
        self.position, self.yaw, self.duration = list(position), yaw, duration
        self.name, self.start_configuration = "hover", "unfolded"
        self.initial_attitude = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])

    def reference(self, t: float) -> "_native.Setpoint":
        return _native.Setpoint(self.position, yaw=self.yaw)

    def yaw_rate_and_acceleration(self, t: float) -> Tuple[float, float]:
        return (0.0, 0.0)

    def actions(self) -> List[Any]:
        return []


class Pilot:
    """The scenario's script as ``comparison::pilot`` flies it: the scripted changes as
    the state's transitions, a change completed once the arms rest on their new stops
    (two-arms unfolds re-based on the current yaw), four arms held for the scripted time,
    the gap's hold point, and the setpoint with the yaw feed-forward."""

    def __init__(self, scenario: Any, settled) -> None:
        self.scenario = scenario
        self.actions = list(reversed(scenario.actions()))
        self.four_arms_hold: Optional[float] = None
        self.four_arms_since: Optional[float] = None
        self.hold_point: Optional[np.ndarray] = None
        self.end_time = scenario.duration
        self.settled = settled

    def fly(self, flight: "_native.FlightState", t: float, h: float, vehicle: Any) -> None:
        while self.actions and t + 0.5 * h >= self.actions[-1][0]:
            _, action, argument = self.actions.pop()
            yaw_now = _yaw(vehicle.attitude)
            ref_yaw = self.scenario.reference(t).yaw
            if action == "fold_two_arms":
                flight.fold_two_arms(argument, yaw_now, ref_yaw)
            elif action == "unfold_two_arms":
                flight.unfold_two_arms(yaw_now, ref_yaw)
            else:
                self.four_arms_hold = argument
                flight.begin_fold_four()
        change = flight.change
        if change is not None and self.settled(vehicle, _native.stop_angles_of(change[1])):
            kind = flight.kind
            if kind in _TWO_ARMS_UNFOLDS:
                flight.complete_rebased(_yaw(vehicle.attitude), self.scenario.reference(t).yaw)
            else:
                flight.complete()
            if kind == "unfolding_four_arms":
                self.hold_point = vehicle.vehicle_state().position
                self.end_time = t + GAP_RECOVERY
        if flight.kind == "four_arms_folded":
            if self.four_arms_since is None:
                self.four_arms_since = t
            if self.four_arms_hold is not None and t - self.four_arms_since >= self.four_arms_hold:
                self.four_arms_hold = None
                flight.begin_unfold_four()
        else:
            self.four_arms_since = None

    def setpoint(self, t: float, kind: str) -> "_native.Setpoint":
        r = self.scenario.reference(t)
        if self.hold_point is not None:
            return _native.Setpoint(self.hold_point, yaw=r.yaw)
        if kind not in _FOUR_ARMS:
            rate, acc = self.scenario.yaw_rate_and_acceleration(t)
            return _native.Setpoint(r.position, r.velocity, r.acceleration, r.yaw, rate, acc)
        return r


@dataclass
class Flight:
    """A flown scenario: per control period the time, the centre of mass and the
    reference (frame E, m), the yaw, the hinge angles (rad), the state's name and whether
    the instant is tracked (a hovering configuration outside a change, on the reference);
    the unintended hinge motion (events, largest angle off the stop, deg) and the largest
    penetration of an arm into its stop (deg; MuJoCo's soft limits)."""

    engine: str
    scenario: str
    time: np.ndarray
    position: np.ndarray
    reference: np.ndarray
    yaw: np.ndarray
    hinge_angles: np.ndarray
    mode: List[str]
    tracked: np.ndarray
    unintended_events: int = 0
    unintended_max_deg: float = 0.0
    penetration_max_deg: float = 0.0
    transitions: List[Tuple[float, str]] = field(default_factory=list)

    def columns(self) -> Dict[str, Any]:
        """Equal-length columns (``pandas.DataFrame(flight.columns())``)."""
        cols: Dict[str, Any] = {"time": self.time}
        for k, a in enumerate("xyz"):
            cols[a] = self.position[:, k]
            cols[f"reference_{a}"] = self.reference[:, k]
        cols["yaw"] = self.yaw
        for i in range(4):
            cols[f"hinge_deg_{i + 1}"] = np.degrees(self.hinge_angles[:, i])
        cols["mode"] = self.mode
        cols["tracked"] = self.tracked
        return cols


def unintended_hinge_motion(time: np.ndarray, angles: np.ndarray, modes: Sequence[str], tolerance_deg: float = 0.01, settle_s: float = 0.05) -> Tuple[int, float]:
    """The comparison's metric (``metrics::UnintendedHingeMotion``): events of an arm
    further than ``tolerance_deg`` from the stop its configuration puts it on, outside a
    change (an arm back on its stop for ``settle_s`` ends one), and the largest angle."""
    tol = math.radians(tolerance_deg)
    lifted: List[Optional[Optional[float]]] = [None] * 4
    events, largest = 0, 0.0
    configurations = set(_native.CONFIGURATIONS)
    for t, beta, mode in zip(time, angles, modes):
        stops = _native.stop_angles_of(mode) if mode in configurations else None
        for i in range(4):
            if stops is None:
                lifted[i] = None
                continue
            d = abs(beta[i] - stops[i])
            state = lifted[i]
            if state is None and d > tol:
                events += 1
                lifted[i] = False
            elif state is not None and d > 0.0:
                lifted[i] = False
            elif state is False:
                lifted[i] = t
            elif state is not None and state is not False and t - state >= settle_s:
                lifted[i] = None
            if lifted[i] is not None and d > 0.0:
                largest = max(largest, math.degrees(d))
    return events, largest


def _mujoco_settled(vehicle: MujocoVehicle, stops: Sequence[float]) -> bool:
    """The arms rest on the stops: within 0.01° and 0.01 rad/s (MuJoCo's stops are soft,
    so never exactly on them)."""
    a, r = vehicle.hinge_angles, vehicle.hinge_rates
    return all(abs(a[i] - stops[i]) < math.radians(0.01) and abs(r[i]) < 0.01 for i in range(4))


def fly(
    scenario: Any = "hover",
    *,
    engine: str = "mujoco",
    vehicle: Optional["_native.Vehicle"] = None,
    method: str = "qp-active-set",
    bounds: str = "exact",
    control_period: float = 1e-3,
    substeps: int = 10,
    motor_time_constant: float = 0.02,
    reversal_delay: float = 0.1,
    duration: Optional[float] = None,
) -> Flight:
    """Flies ``scenario`` (``"hover"``, a ``Hover``, a scenario name or a
    ``hinged_quad.Scenario``) with the library's controller (``FlightContext`` with
    ``method`` and ``bounds``, the hinges measured) in MuJoCo (``engine="mujoco"``) or the
    library's simulator (``engine="builtin"``); see the module docs."""
    if isinstance(scenario, str):
        scenario = Hover() if scenario == "hover" else _native.Scenario(scenario)
    v = vehicle or _native.Vehicle.experimental()
    context = _native.FlightContext(v, method, bounds=bounds, control_period=control_period, motor_time_constant=motor_time_constant)
    start = scenario.start_configuration
    r0 = scenario.reference(0.0)
    common = dict(position=r0.position, velocity=r0.velocity, attitude=scenario.initial_attitude)
    if engine == "mujoco":
        plant: Any = MujocoVehicle(v, start, control_period=control_period, substeps=substeps, motor_time_constant=motor_time_constant, reversal_delay=reversal_delay, **common)
        settled = _mujoco_settled
    elif engine == "builtin":
        plant = _BuiltinVehicle(v, start, control_period=control_period, motor_time_constant=motor_time_constant, reversal_delay=reversal_delay, **common)
        settled = _BuiltinVehicle.settled_on
    else:
        raise ValueError(f"unknown engine {engine!r}; expected mujoco or builtin")
    flight = context.start() if start == "unfolded" else context.resume(list(plant.hinge_angles), start == "two_arms_folded_24_payload")
    pilot = Pilot(scenario, settled)
    end = duration if duration is not None else pilot.end_time
    h = control_period
    rows_t, rows_p, rows_r, rows_y, rows_b, modes, tracked, changes = [], [], [], [], [], [], [], []
    penetration = 0.0
    k = 0
    last_kind = flight.kind
    while k * h <= (end if duration is not None else pilot.end_time) + 0.5 * h:
        t = k * h
        pilot.fly(flight, t, h, plant)
        vs = plant.vehicle_state()
        kind = flight.kind
        if kind != last_kind:
            changes.append((t, kind))
            last_kind = kind
        sp = pilot.setpoint(t, kind)
        angles, rates = plant.hinge_angles, plant.hinge_rates
        out = flight.control_with_hinges(vs, sp, list(angles), list(rates))
        rows_t.append(t)
        rows_p.append(vs.position)
        rows_r.append(sp.position if kind not in _FOUR_ARMS else np.full(3, np.nan))
        rows_y.append(vs.yaw)
        rows_b.append(angles)
        modes.append(kind)
        on_reference = pilot.hold_point is None
        tracked.append(flight.configuration not in (None, "four_arms_folded") and on_reference)
        penetration = max(penetration, math.degrees(max(-min(angles), max(angles) - FOLDED, 0.0)))
        plant.step(out.thrusts)
        flight.advance(h)
        k += 1
    time = np.array(rows_t)
    b = np.array(rows_b)
    events, largest = unintended_hinge_motion(time, b, modes)
    return Flight(
        engine=engine,
        scenario=scenario.name,
        time=time,
        position=np.array(rows_p),
        reference=np.array(rows_r),
        yaw=np.array(rows_y),
        hinge_angles=b,
        mode=modes,
        tracked=np.array(tracked),
        unintended_events=events,
        unintended_max_deg=largest,
        penetration_max_deg=penetration,
        transitions=changes,
    )
