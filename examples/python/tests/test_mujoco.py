"""The library's FlightState flown in MuJoCo through the bindings, against the library's
own simulator on the same references: zero unintended hinge events, centre-of-mass
positions within 2 cm; and the Python loop with the built-in simulator equals
`hinged-quad compare` bit for bit (the pilot's port is exact)."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import hinged_quad as hq  # noqa: E402
from hinged_quad import mujoco as hm  # noqa: E402

# Measured (examples/mujoco_flight.py, log benches/logs/python_mujoco.log): hover 9e-12 m,
# the tunnel's fold and unfold 1.4 cm, the figure eight at 2.25 rad/s 7.3e-9 m.
LIMIT_M = 0.02


def test_the_mjcf_has_a_free_body_four_limited_hinges_and_propeller_actuators():
    model = mujoco.MjModel.from_xml_string(hm.mjcf())
    assert (model.nq, model.nv, model.nu, model.njnt) == (11, 10, 8, 5)
    v = hq.Vehicle.experimental()
    mb = v.multibody()
    assert model.body_mass.sum() == pytest.approx(mb["body_mass"] + 4 * mb["arm_mass"], rel=1e-12)
    for i in range(1, 5):
        j = model.joint(f"hinge{i}")
        assert j.limited and np.allclose(j.range, [0.0, np.pi / 2])
    with_payload = mujoco.MjModel.from_xml_string(hm.mjcf(payload=True))
    assert with_payload.body_mass.sum() == pytest.approx(0.624 + 0.083, rel=1e-12)
    # A perturbed vehicle's MJCF carries its own parameters.
    d = v.to_dict()
    d["mass"]["body_kg"] = 0.4
    d["arm"]["hinge_from_arm_com_m"][0] = -0.08
    other = hq.Vehicle.from_dict(d)
    heavier = mujoco.MjModel.from_xml_string(hm.mjcf(other))
    assert heavier.body("body").mass[0] == pytest.approx(0.4)
    assert heavier.body("arm3").ipos[0] == pytest.approx(0.08)


@pytest.mark.parametrize("scenario, duration", [("hover", None), ("tunnel", None), ("figure-eight:2.25", 6.0)])
def test_mujoco_flies_the_library_s_controller_as_the_built_in_simulator(scenario, duration):
    builtin = hm.fly(scenario, engine="builtin", duration=duration)
    flown = hm.fly(scenario, engine="mujoco", duration=duration)
    assert flown.unintended_events == 0 and builtin.unintended_events == 0
    assert [k for _, k in flown.transitions] == [k for _, k in builtin.transitions]
    difference = np.linalg.norm(flown.position - builtin.position, axis=1).max()
    assert difference <= LIMIT_M, difference
    # The arms rest within a few thousandths of a degree of their stops while held.
    if scenario != "tunnel":
        assert flown.penetration_max_deg < 0.01


@pytest.mark.slow
def test_the_whole_figure_eight_in_mujoco():
    builtin = hm.fly("figure-eight:2.25", engine="builtin")
    flown = hm.fly("figure-eight:2.25", engine="mujoco")
    assert flown.unintended_events == 0
    assert np.linalg.norm(flown.position - builtin.position, axis=1).max() <= LIMIT_M


@pytest.mark.parametrize("scenario", ["tunnel", "figure-eight:2.25"])
def test_the_python_loop_on_the_built_in_simulator_is_compare_bit_for_bit(scenario):
    _, runs = hq.compare([scenario], ["qp-active-set"])
    duration = 6.0 if scenario.startswith("figure") else None
    flown = hm.fly(scenario, engine="builtin", duration=duration)
    t = runs[0]["time"]
    t = t[t <= flown.time[-1]]
    index = np.round(t / 1e-3).astype(int)
    recorded = np.stack([runs[0][a][: len(t)] for a in "xyz"], axis=1)
    assert np.array_equal(flown.position[index], recorded)
