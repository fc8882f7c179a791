"""The exceptions of hinged_quad. Every refused input names what was wrong."""

from __future__ import annotations

from typing import Optional

__all__ = [
    "HingedQuadError",
    "ValidationError",
    "VehicleError",
    "IllegalTransitionError",
    "CampaignError",
]


class HingedQuadError(Exception):
    """Base class of every error hinged_quad raises."""


class ValidationError(HingedQuadError, ValueError):
    """A value was refused: ``field`` names it (a vehicle-file path such as
    ``"mass.arm_kg"``, or a setting such as ``"qp.regularization"``), ``value`` is the
    offending number (or, for a matrix, the number that shows the problem) and ``problem``
    says what is wrong (``"not_positive"``, ``"not_finite"``, ...). ``field`` is ``None``
    only when no single input is to blame (a singular mixer, a TOML syntax error)."""

    def __init__(
        self,
        message: str,
        field: Optional[str] = None,
        value: Optional[float] = None,
        problem: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.problem = problem


class VehicleError(ValidationError):
    """A vehicle (file, TOML text or dict) that is malformed or not physical."""


class IllegalTransitionError(HingedQuadError):
    """A transition refused; the state is unchanged. ``requested`` is the transition
    asked for, ``state`` the state's name. The state either has no such transition
    (``field`` is ``None``) or has it but refuses an argument: ``field`` names it (e.g.
    ``"setpoint_yaw"``), ``value`` is the number and ``problem`` says what is wrong
    (``"not_finite"``, ``"out_of_range"``)."""

    def __init__(
        self,
        message: str,
        requested: str,
        state: str,
        field: Optional[str] = None,
        value: Optional[float] = None,
        problem: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.requested = requested
        self.state = state
        self.field = field
        self.value = value
        self.problem = problem


class CampaignError(HingedQuadError, ValueError):
    """A campaign that cannot be flown, or shards that cannot be merged."""
