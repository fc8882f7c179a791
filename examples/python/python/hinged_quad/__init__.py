"""hinged_quad: the hinged-quad library from Python.

Vehicles and their models, every allocator by name (batched over numpy arrays with the
GIL released), the flight states with their transitions and control steps, the five-body
simulator, comparisons and Monte Carlo campaigns (records a DataFrame takes directly).
``hinged_quad.testing`` holds Hypothesis strategies and invariant checkers,
``hinged_quad.mujoco`` the vehicle's MJCF and flights in MuJoCo, ``hinged_quad.dask`` a
campaign's shards as Dask tasks.

>>> import numpy as np, hinged_quad as hq
>>> vehicle = hq.Vehicle.experimental()
>>> alloc = hq.Allocator("qp-active-set", "unfolded", vehicle)
>>> out = alloc.allocate(np.array([[6.12, 0.0, 0.0, 0.1]]))
>>> out.thrusts.shape
(1, 4)
"""

from __future__ import annotations

from . import _hinged_quad as _native
from ._allocation import Allocation
from ._errors import (
    CampaignError,
    HingedQuadError,
    IllegalTransitionError,
    ValidationError,
    VehicleError,
)
from ._hinged_quad import (
    AXES,
    BOUNDS,
    Allocator,
    CONFIGURATIONS,
    CONSTRAINTS,
    METHODS,
    STATUSES,
    TERMINATIONS,
    Campaign,
    CampaignResult,
    ConfigurationModel,
    ControlOutput,
    FlightContext,
    FlightState,
    Model,
    Problem,
    Scenario,
    Setpoint,
    Simulator,
    Vehicle,
    VehicleState,
    check_certificate,
    compare,
    merge_campaigns,
    run_campaign,
)
from ._hinged_quad import stop_angles_of as stop_angles

__all__ = [
    "AXES",
    "BOUNDS",
    "CONFIGURATIONS",
    "CONSTRAINTS",
    "METHODS",
    "STATUSES",
    "TERMINATIONS",
    "Allocation",
    "Allocator",
    "Campaign",
    "CampaignError",
    "CampaignResult",
    "ConfigurationModel",
    "ControlOutput",
    "FlightContext",
    "FlightState",
    "HingedQuadError",
    "IllegalTransitionError",
    "Model",
    "Problem",
    "Scenario",
    "Setpoint",
    "Simulator",
    "ValidationError",
    "Vehicle",
    "VehicleError",
    "VehicleState",
    "check_certificate",
    "compare",
    "merge_campaigns",
    "run_campaign",
    "stop_angles",
]

