"""Hypothesis properties: every allocator in every configuration keeps every bound
(experimental and perturbed vehicles, both bounds, margins, idle margins, per-call
offsets, requests of every kind), and a deliberately broken Python allocator is caught by
the same strategies and checkers. The long run (10^4 examples) is marked `slow`."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

import hinged_quad as hq
from hinged_quad import testing as hqt

# Tolerances of tests/allocation_perturbed.rs (raw thrusts, folding rows): f64 1e-9 f_max,
# Clarabel 1e-6 f_max, the f32 active set against the f64 model its stated accuracy.
F_MAX = 7.8
TOLERANCES = {
    "hierarchical": (1e-9 * F_MAX, 1e-9 * F_MAX),
    "qp_active_set": (1e-9 * F_MAX, 1e-9 * F_MAX),
    "qp_clarabel": (1e-6 * F_MAX, 1e-6 * F_MAX),
    "qp_active_set_f32": (3.4e-3, 4e-4),
}


# Strategies built once (building them per example costs Hypothesis more than the test).
PROBLEMS = hqt.problems()
REQUESTS = hqt.request_arguments()
OFFSETS = hqt.offsets()
METHODS = ["pinv", "hierarchical", "qp_active_set", "qp_active_set_f32", "qp_clarabel"]

# The examples checked, by (method, configuration): the runs assert what they covered.
CHECKED: Counter = Counter()


def _check_ours(data, method):
    problem = data.draw(PROBLEMS, label="problem")
    configuration = problem.configuration
    request = problem.request_for(*data.draw(REQUESTS, label="request"))
    c = data.draw(OFFSETS, label="offsets")
    try:
        alloc = problem.allocator(method)
    except hq.VehicleError:
        # A perturbed vehicle whose mixer is singular in this configuration at the method's
        # precision (the f32 model's determinant under its threshold): refused by the
        # library, named; not a problem to allocate for.
        reject()
    out = alloc.allocate(request, offsets=c[None, :])
    answer = {
        "raw_thrusts": out.raw_thrusts[0],
        "thrusts": out.thrusts[0],
        "holding_shortfall": out.holding_shortfall[0],
    }
    if method == "pinv":
        hqt.check_finite(out.thrusts)
        hqt.check_thrust_bounds(alloc.problem, request, out.raw_thrusts[0], out.thrusts[0], raw_tol=float("inf"))
        hqt.check_reported(alloc.problem, out.thrusts[0], out.folding_violated[0], c)
    else:
        hqt.check_answer(alloc.problem, request, answer, c, TOLERANCES[method])
    assert configuration == alloc.configuration
    CHECKED[(method, configuration)] += 1


def _property(max_examples):
    @settings(max_examples=max_examples, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(data=st.data(), method=st.sampled_from(METHODS))
    def prop(data, method):
        _check_ours(data, method)

    return prop


def _run_and_count(max_examples):
    """Runs the property; returns how many examples were checked, asserting every method
    met every configuration."""
    CHECKED.clear()
    _property(max_examples)()
    assert {m for m, _ in CHECKED} == set(METHODS)
    assert {c for _, c in CHECKED} == set(hq.CONFIGURATIONS)
    return sum(CHECKED.values())


def test_every_allocator_keeps_every_bound():
    assert _run_and_count(400) >= 400


@pytest.mark.slow
def test_every_allocator_keeps_every_bound_in_ten_thousand_examples():
    # Hypothesis may end a run early when it has nothing new to try: count what ran.
    assert _run_and_count(10_000) >= 10_000


def _clipped_pseudoinverse(problem, request, offsets):
    """A plausible Python allocator that forgets the folding bounds: M⁻¹ v (or the torque
    pseudoinverse with four arms folded) clipped to the thrust box."""
    lo, hi = problem.thrust_bounds
    m = problem.M
    u = np.linalg.lstsq(m, request, rcond=None)[0]
    return np.clip(u, lo, hi)


def _qp_without_fold_row_3(problem, request, offsets):
    """Ours with one planted bug: arm 3's folding bound released."""
    alloc = problem.allocator("qp_active_set")
    return alloc.allocate(request, offsets=offsets[None, :], held=[True, True, False, True]).raw_thrusts[0]


@pytest.mark.parametrize("broken", [_clipped_pseudoinverse, _qp_without_fold_row_3])
def test_a_broken_python_allocator_is_caught(broken):
    with pytest.raises(AssertionError, match="G u"):
        hqt.allocator_property(broken, max_examples=300)()


def test_a_correct_python_allocator_passes():
    """The hierarchical clamp through the same harness a researcher uses."""
    def ours(problem, request, offsets):
        out = problem.allocator("hierarchical").allocate(request, offsets=offsets[None, :])
        return {"raw_thrusts": out.raw_thrusts[0], "thrusts": out.thrusts[0], "holding_shortfall": out.holding_shortfall[0]}

    hqt.allocator_property(ours, max_examples=150)()
