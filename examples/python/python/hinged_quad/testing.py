"""Hypothesis strategies and invariant checkers for allocators, mirroring the library's
``testing`` module (``src/host/testing.rs``) and its perturbed-vehicle property
(``tests/allocation_perturbed.rs``), so an allocator written in Python can be
property-tested against the library's own.

Strategies: :func:`configurations`, :func:`thrusts`, :func:`commands`,
:func:`perturbed_vehicles`, :func:`request_kinds`, :func:`requests` (every kind: inside the
box, on its faces and vertices, far outside, near ``u = 0``; built by the library's
``request_for`` from the problem's own constraints), :func:`non_finite_requests`,
:func:`margins`, :func:`idle_margins`, :func:`offsets` and :func:`problems`.

Checkers (each raises ``AssertionError`` naming the first violation):
:func:`check_thrust_bounds`, :func:`check_holding` (folding bounds with per-call offsets
and the holding shortfall), :func:`check_answer` (all of them), :func:`check_reported`
(a non-enforcing allocator reports every folding violation).

:func:`allocator_property` turns any ``allocate(problem, request, offsets) -> thrusts``
function into a Hypothesis test of these invariants over every configuration.

Requires ``hypothesis`` (``pip install "./examples/python[test]"``).
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Optional, Sequence

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from . import _hinged_quad as _native
from ._errors import ValidationError

__all__ = [
    "REQUEST_KINDS",
    "configurations",
    "thrusts",
    "commands",
    "perturbed_vehicles",
    "request_kinds",
    "request_arguments",
    "requests",
    "non_finite_requests",
    "margins",
    "idle_margins",
    "offsets",
    "problems",
    "check_finite",
    "check_thrust_bounds",
    "check_holding",
    "check_answer",
    "check_reported",
    "allocator_property",
]

#: The kinds of ``testing::RequestKind``.
REQUEST_KINDS = ("inside", "boundary", "far_outside", "near_zero")

_unit = st.floats(0.0, 1.0, exclude_max=True, allow_nan=False)


def configurations(names: Optional[Sequence[str]] = None) -> st.SearchStrategy[str]:
    """Any configuration (``testing::configuration``), or one of ``names``."""
    return st.sampled_from(list(names or _native.CONFIGURATIONS))


def thrusts() -> st.SearchStrategy[np.ndarray]:
    """Four thrusts in ``[−5, 9]`` N, beyond both propeller limits (``testing::thrusts``)."""
    return st.lists(st.floats(-5.0, 9.0, exclude_max=True), min_size=4, max_size=4).map(np.array)


def commands() -> st.SearchStrategy[np.ndarray]:
    """A command ``(f_Σ, τ_x, τ_y, τ_z)`` spanning the feasible set and beyond
    (``testing::command``)."""
    return st.tuples(
        st.floats(-2.0, 32.0, exclude_max=True),
        st.floats(-1.0, 1.0, exclude_max=True),
        st.floats(-1.0, 1.0, exclude_max=True),
        st.floats(-0.3, 0.3, exclude_max=True),
    ).map(np.array)


def _perturbed(k: Sequence[float], theta: float) -> "_native.Vehicle":
    d = _native.Vehicle.experimental().to_dict()

    def scale(table: str, key: str, factor: float, index: Optional[int] = None) -> None:
        if index is None:
            value = d[table][key]
            d[table][key] = (
                [[x * factor for x in row] for row in value]
                if isinstance(value, list)
                else value * factor
            )
        else:
            d[table][key][index] *= factor

    scale("mass", "arm_kg", k[0])
    scale("mass", "body_kg", k[1])
    scale("arm", "inertia_kg_m2", k[2])
    scale("arm", "propeller_from_arm_com_m", k[3], 0)
    scale("arm", "hinge_from_arm_com_m", k[4], 0)
    scale("arm", "hinge_from_arm_com_m", k[5], 2)
    for i in range(3):
        scale("body", "com_from_hinge_1_m", k[6 + i], i)
    scale("propeller", "kappa_forward_m", k[9])
    scale("propeller", "kappa_reverse_m", k[10])
    for j, key in enumerate(
        [
            "unfolded_kg_m2",
            "two_arms_folded_24_kg_m2",
            "two_arms_folded_13_kg_m2",
            "four_arms_folded_kg_m2",
        ]
    ):
        scale("inertia", key, k[11 + j])
    scale("payload", "mass_kg", k[15])
    d["body"]["arm_angle_rad"] = theta
    return _native.Vehicle.from_dict(d)


def perturbed_vehicles() -> st.SearchStrategy["_native.Vehicle"]:
    """The experimental vehicle with its geometric and inertial parameters scaled by
    factors in ``[0.8, 1.25]`` and an arm angle in ``(−0.3, 0.3)`` rad
    (``testing::perturbed_vehicle``); a draw the library refuses is rejected."""

    def build(args: Any) -> Optional["_native.Vehicle"]:
        try:
            return _perturbed(*args)
        except ValueError:
            return None

    factors = st.lists(st.floats(0.8, 1.25, exclude_max=True), min_size=16, max_size=16)
    return (
        st.tuples(factors, st.floats(-0.3, 0.3, exclude_min=True, exclude_max=True))
        .map(build)
        .filter(lambda v: v is not None)
    )


def request_kinds() -> st.SearchStrategy[str]:
    """Every ``testing::RequestKind`` with equal weight."""
    return st.sampled_from(REQUEST_KINDS)


def request_arguments(kinds: Sequence[str] = REQUEST_KINDS) -> st.SearchStrategy[Any]:
    """``(kind, unit)`` for ``Problem.request_for``: a kind and nine numbers in ``[0, 1)``
    (one strategy for every problem: draw it, then build the request)."""
    return st.tuples(st.sampled_from(list(kinds)), st.lists(_unit, min_size=9, max_size=9))


def requests(problem: "_native.Problem", kinds: Sequence[str] = REQUEST_KINDS) -> st.SearchStrategy[np.ndarray]:
    """Requests of every kind for ``problem`` (``testing::requests``): the library's
    ``request_for`` on nine numbers in ``[0, 1)``."""
    return request_arguments(kinds).map(lambda a: problem.request_for(*a))


def non_finite_requests() -> st.SearchStrategy[np.ndarray]:
    """A request with one component NaN or ±∞ (``testing::non_finite_requests``)."""
    bad = st.sampled_from([float("nan"), float("inf"), float("-inf")])

    def put(a: Any) -> np.ndarray:
        x = np.array(a[0], dtype=float)
        x[a[1]] = a[2]
        return x

    finite = st.lists(st.floats(-10.0, 10.0), min_size=4, max_size=4)
    return st.tuples(finite, st.integers(0, 3), bad).map(put)


def margins(most: float = 0.01) -> st.SearchStrategy[float]:
    """A folding margin δ in ``[0, most]`` N m (the perturbed property's ``[0, 10 mN m]``)."""
    return st.floats(0.0, most)


def idle_margins(most: float = 0.2) -> st.SearchStrategy[float]:
    """An idle margin in ``[0, most]`` N."""
    return st.floats(0.0, most)


def offsets(most: float = 0.004) -> st.SearchStrategy[np.ndarray]:
    """Per-call folding offsets ``c`` in ``[0, most]`` N m per arm (the exact bound's
    ``c(ω)`` at a few rad/s)."""
    return st.lists(st.floats(0.0, most), min_size=4, max_size=4).map(np.array)


def problems(
    configuration: Optional[st.SearchStrategy[str]] = None,
    vehicle: Optional[st.SearchStrategy[Any]] = None,
    bounds: Sequence[str] = ("exact", "paper"),
    relax_unreachable_margins: bool = True,
) -> st.SearchStrategy["_native.Problem"]:
    """Allocation problems: a configuration, a vehicle (default: the experimental one or a
    perturbed one), the bounds, a folding margin and an idle margin. A margin no
    zero-torque thrusts of the drawn problem meet is relaxed to 0 (``margin_relaxed``;
    the checkers hold the allocators to the margin in effect), as the library's perturbed
    property does; ``relax_unreachable_margins=False`` draws only problems whose margins
    are reachable."""
    vehicles = vehicle or st.one_of(st.just(_native.Vehicle.experimental()), perturbed_vehicles())

    def build(c, v, b, m, i):
        try:
            return _native.Problem(c, v, bounds=b, margin=m, idle_margin=i,
                                   relax_unreachable_margins=relax_unreachable_margins)
        except ValidationError as e:
            if e.problem == "unreachable_margin":
                return None
            raise

    return st.builds(
        build,
        configuration or configurations(),
        vehicles,
        st.sampled_from(list(bounds)),
        margins(),
        idle_margins(),
    ).filter(lambda p: p is not None)


def check_finite(*arrays: Any) -> None:
    """Every number is finite."""
    for a in arrays:
        if not np.all(np.isfinite(np.asarray(a, dtype=float))):
            raise AssertionError(f"non-finite output {a}")


def check_thrust_bounds(
    problem: "_native.Problem",
    request: Any,
    raw_thrusts: Any,
    thrusts: Optional[Any] = None,
    raw_tol: float = 1e-9,
) -> None:
    """The final thrusts hold the box exactly and the method's raw thrusts (before any
    projection) hold it to ``raw_tol`` N (``testing::check_thrust_bounds``)."""
    msg = problem.check(
        list(request),
        list(raw_thrusts),
        None if thrusts is None else list(thrusts),
        raw_tol=raw_tol,
        fold_tol=float("inf"),
    )
    if msg is not None:
        raise AssertionError(msg)


def check_holding(
    problem: "_native.Problem",
    raw_thrusts: Any,
    offsets: Optional[Any] = None,
    holding_shortfall: float = 0.0,
    tol: float = 1e-9,
) -> None:
    """The folding bounds ``G_i u ≥ c_i + δ − shortfall`` hold to ``tol`` N m on the raw
    thrusts for every arm, and the shortfall is zero when the safe thrusts meet ``c + δ``
    (an allocator cannot claim an unreachable margin where one is reachable)."""
    c = np.zeros(4) if offsets is None else np.asarray(offsets, dtype=float)
    need = problem.folding_margin + c
    g = problem.G @ np.asarray(raw_thrusts, dtype=float)
    safe = problem.G @ problem.safe_thrusts
    held = np.any(problem.G != 0.0, axis=1)
    if np.all(safe[held] >= need[held] + 1e-9) and holding_shortfall > tol:
        raise AssertionError(
            f"holding shortfall {holding_shortfall:e} N m reported although the safe thrusts meet every offset"
        )
    for i in np.nonzero(held)[0]:
        floor = need[i] - holding_shortfall
        if not g[i] >= floor - tol:
            raise AssertionError(
                f"arm {i + 1}: G u = {g[i]:e} below c + δ − shortfall = {floor:e} by {floor - g[i]:e} N m"
            )


def check_answer(
    problem: "_native.Problem",
    request: Any,
    answer: Dict[str, Any],
    offsets: Optional[Any] = None,
    tol: Sequence[float] = (1e-9, 1e-9),
) -> None:
    """Every invariant of an answer (a dict with ``raw_thrusts``, optionally ``thrusts``
    and ``holding_shortfall``): finite, thrust bounds to ``tol[0]`` N, folding bounds with
    the offsets and the shortfall to ``tol[1]`` N m."""
    raw = np.asarray(answer["raw_thrusts"], dtype=float)
    final = answer.get("thrusts")
    shortfall = float(answer.get("holding_shortfall", 0.0))
    check_finite(raw, shortfall, *([] if final is None else [final]))
    check_thrust_bounds(problem, request, raw, final, raw_tol=tol[0])
    check_holding(problem, raw, offsets, shortfall, tol=tol[1])


def check_reported(problem: "_native.Problem", thrusts: Any, folding_violated: Any, offsets: Optional[Any] = None) -> None:
    """A non-enforcing allocator (the pseudoinverse) reports exactly the arms whose
    holding torque ``G u − c − δ`` is negative (away from rounding: ``|·| > 1e-9``)."""
    c = np.zeros(4) if offsets is None else np.asarray(offsets, dtype=float)
    s = problem.G @ np.asarray(thrusts, dtype=float) - c - problem.folding_margin
    for i in range(4):
        if abs(s[i]) > 1e-9 and bool(s[i] < 0.0) != bool(folding_violated[i]):
            raise AssertionError(f"arm {i + 1}: holding torque {s[i]:e} N m, reported violated: {bool(folding_violated[i])}")


Allocate = Callable[["_native.Problem", np.ndarray, np.ndarray], Any]


def allocator_property(
    allocate: Allocate,
    *,
    problem_strategy: Optional[st.SearchStrategy["_native.Problem"]] = None,
    max_examples: int = 200,
    tol: Sequence[float] = (1e-9, 1e-9),
    offset_scale: float = 0.004,
) -> Callable[[], None]:
    """A Hypothesis test that ``allocate(problem, request, offsets)`` keeps every bound:
    drawn problems (every configuration, the experimental and perturbed vehicles, both
    bounds, margins), requests of every kind and per-call offsets. ``allocate`` returns the
    raw thrusts (four numbers) or a dict as :func:`check_answer` reads it (with
    ``holding_shortfall`` when it can miss unreachable offsets). Call the returned function
    to run it (inside pytest, or directly); it raises ``AssertionError`` with the
    falsifying example."""
    strategy = problem_strategy or problems()
    arguments = request_arguments()
    drawn_offsets = offsets(offset_scale)

    @settings(max_examples=max_examples, deadline=None, database=None)
    @given(data=st.data())
    def prop(data: st.DataObject) -> None:
        problem = data.draw(strategy, label="problem")
        request = problem.request_for(*data.draw(arguments, label="request"))
        c = data.draw(drawn_offsets, label="offsets")
        answer = allocate(problem, request, c)
        if not isinstance(answer, dict):
            answer = {"raw_thrusts": np.asarray(answer, dtype=float)}
        check_answer(problem, request, answer, c, tol)

    return prop
