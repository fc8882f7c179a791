"""The issue's smallest example, as printed, and its answer bit for bit against
`hinged-quad allocate` (the JSON lines interface) for every method and configuration."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import hinged_quad as hq
import hinged_quad.testing  # noqa: F401 (hq.testing)


def test_the_smallest_example_runs_as_printed():
    import numpy as np, hinged_quad as hq  # noqa: E401, F811 (as the README prints it)

    vehicle = hq.Vehicle.experimental()
    alloc = hq.Allocator("qp-active-set", "unfolded", vehicle)
    out = alloc.allocate(np.array([[6.12, 0.0, 0.0, 0.1]]))
    assert out.thrusts.shape == (1, 4) and out.thrusts.dtype == np.float64
    # The README's `allocate` line: thrusts [0.552, 2.526, 0.552, 2.526], fold1 and fold3
    # active, f_Σ and τ_z reduced.
    assert np.allclose(out.thrusts, [[0.552, 2.526, 0.552, 2.526]], atol=5e-4)
    assert out.active_names(0) == ["fold1", "fold3"]
    assert list(out.status) == ["reduced(f_sigma,tau_z)"]


def _cli_answers(cli, method, configuration, requests, omega, extra=()):
    lines = []
    for v, w in zip(requests, omega):
        line = {"f_sigma": float(v[0]), "tau": [float(x) for x in v[1:]]}
        if w is not None:
            line["omega"] = [float(x) for x in w]
        lines.append(json.dumps(line))
    run = subprocess.run(
        [str(cli), "allocate", "--method", method, "--configuration", configuration, *extra],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        check=True,
    )
    return [json.loads(x) for x in run.stdout.splitlines()]


def _requests(configuration, n, seed):
    problem = hq.Problem(configuration)
    rng = np.random.default_rng(seed)
    kinds = hq.testing.REQUEST_KINDS
    return np.array([problem.request_for(kinds[k % 4], rng.random(9)) for k in range(n)])


@pytest.mark.parametrize("method", ["pinv", "hierarchical", "qp-active-set", "qp-active-set-f32", "qp-clarabel"])
@pytest.mark.parametrize("configuration", hq.CONFIGURATIONS)
def test_every_answer_is_bit_identical_to_the_command_line(cli, method, configuration):
    requests = _requests(configuration, 60, 7)
    rng = np.random.default_rng(11)
    omega = rng.uniform(-3.0, 3.0, size=(len(requests), 3))
    out = hq.Allocator(method, configuration).allocate(requests, omega)
    answers = _cli_answers(cli, method, configuration, requests, omega)
    assert len(answers) == len(requests)
    for k, a in enumerate(answers):
        assert out.thrusts[k].tolist() == a["thrusts"], (k, out.thrusts[k], a["thrusts"])
        assert out.achieved[k].tolist() == a["achieved"]
        assert out.shortfall[k].tolist() == a["shortfall"]
        assert out.status[k] == a["status"]
        assert out.termination[k] == a["termination"]
        assert int(out.iterations[k]) == a["iterations"]
        assert out.active_names(k) == a["active"]
        assert float(out.holding_shortfall[k]) == a["holding_shortfall_nm"]
        assert [i + 1 for i in range(4) if out.folding_violated[k, i]] == a["folding_violated"]
        assert [i + 1 for i in range(4) if out.clipped[k, i]] == a["clipped"]


@pytest.mark.parametrize("method", ["hierarchical", "qp-active-set"])
def test_f32_answers_and_settings_are_bit_identical_to_the_command_line(cli, method):
    configuration = "two_arms_folded_24"
    requests = _requests(configuration, 40, 3)
    omega = [None] * len(requests)
    out = hq.Allocator(method, configuration, f32=True, margin=0.002, idle_margin=0.1, bounds="paper").allocate(requests)
    answers = _cli_answers(cli, method, configuration, requests, omega, ["--f32", "--margin", "0.002", "--idle-margin", "0.1", "--bounds", "paper"])
    for k, a in enumerate(answers):
        assert out.thrusts[k].tolist() == a["thrusts"]
        assert out.status[k] == a["status"]
    weighted = hq.Allocator("qp-active-set", configuration, weights=(1, 10, 10, 40), regularization=1e-6).allocate(requests)
    answers = _cli_answers(cli, "qp-active-set", configuration, requests, omega, ["--weights", "1,10,10,40", "--regularization", "1e-6"])
    assert [a["thrusts"] for a in answers] == weighted.thrusts.tolist()


def test_an_unreachable_margin_is_refused_naming_it_unless_relaxed_as_the_command_line(cli):
    # δ = 0.5 N m is above every zero-torque collective's holding torque unfolded (full
    # thrust gives 0.45 N m); an idle margin of 8 N is beyond the propellers' 7.8 N.
    for kwargs, field, value in [(dict(margin=0.5), "allocation.folding_margin", 0.5),
                                 (dict(idle_margin=8.0), "allocation.idle_margin", 8.0)]:
        for make in (lambda: hq.Allocator("qp-active-set", "unfolded", **kwargs),
                     lambda: hq.Problem("unfolded", **kwargs),
                     lambda: hq.FlightContext(**kwargs)):
            with pytest.raises(hq.ValidationError) as e:
                make()
            assert (e.value.field, e.value.value, e.value.problem) == (field, value, "unreachable_margin")
            assert field in str(e.value)
    requests = _requests("unfolded", 30, 5)
    for method in ("hierarchical", "qp-active-set"):
        relaxed = hq.Allocator(method, "unfolded", margin=0.5, relax_unreachable_margins=True)
        assert relaxed.problem.margin_relaxed and relaxed.problem.folding_margin == 0.0
        out = relaxed.allocate(requests)
        assert out.margin_relaxed
        plain = hq.Allocator(method, "unfolded").allocate(requests)
        assert not plain.margin_relaxed
        assert out.thrusts.tolist() == plain.thrusts.tolist()  # relaxed to 0: δ = 0's answers
        lines = "".join(json.dumps({"f_sigma": float(v[0]), "tau": [float(x) for x in v[1:]]}) + "\n" for v in requests)
        run = subprocess.run(
            [str(cli), "allocate", "--method", method, "--configuration", "unfolded", "--margin", "0.5",
             "--relax-unreachable-margins"], input=lines, capture_output=True, text=True)
        assert run.returncode == 5, run.stderr  # answered, with the margins relaxed
        answers = [json.loads(x) for x in run.stdout.splitlines()]
        assert [a["thrusts"] for a in answers] == out.thrusts.tolist()
        assert all(a["margin_relaxed"] for a in answers)
    ctx = hq.FlightContext(margin=0.5, relax_unreachable_margins=True)
    out = ctx.start().control(hq.VehicleState([0.0, 0.0, 1.0]), hq.Setpoint([0.0, 0.0, 1.0]))
    assert out.allocation["margin_relaxed"] is True
    out = hq.FlightContext().start().control(hq.VehicleState([0.0, 0.0, 1.0]), hq.Setpoint([0.0, 0.0, 1.0]))
    assert out.allocation["margin_relaxed"] is False
