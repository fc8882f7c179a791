"""The bindings against the library's own numbers and behaviour: vehicles and their
validation errors, the model (the paper's W_u), the batch against single calls, the
flight states' transitions, the simulator's events, comparisons and campaigns."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import hinged_quad as hq


# ---- vehicles -------------------------------------------------------------------------

def test_the_embedded_vehicle_equals_the_shipped_file_and_its_dict(repo):
    embedded = hq.Vehicle.experimental()
    from_file = hq.Vehicle.from_file(repo / "vehicles" / "experimental.toml")
    assert from_file.name == embedded.name
    again = hq.Vehicle.from_dict(embedded.to_dict())
    assert again == embedded
    assert hq.Vehicle.from_toml(embedded.to_toml()) == embedded
    flat = {"name": "flat"}
    for table, values in embedded.to_dict().items():
        if isinstance(values, dict):
            for key, v in values.items():
                flat[f"{table}.{key}"] = v
        elif table != "name":
            flat[table] = values
    assert hq.Vehicle.from_dict(flat).to_dict()["mass"] == embedded.to_dict()["mass"]


@pytest.mark.parametrize(
    "change, field, value",
    [
        (lambda d: d["mass"].update(arm_kg=-0.067), "mass.arm_kg", -0.067),
        (lambda d: d["propeller"].update(thrust_max_n=float("nan")), "propeller.thrust_max_n", None),
        (lambda d: d["body"].update(arm_angle_rad=1.0), "body.arm_angle_rad", 1.0),
        (lambda d: d["arm"].update(inertia_kg_m2=[[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 5e-5]]), "arm.inertia_kg_m2", None),
    ],
)
def test_a_non_physical_vehicle_raises_naming_the_field_and_value(change, field, value):
    d = hq.Vehicle.experimental().to_dict()
    change(d)
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_dict(d)
    assert e.value.field == field, str(e.value)
    assert isinstance(e.value, ValueError)
    if value is not None:
        assert e.value.value == value
    assert field in str(e.value)


def test_malformed_vehicles_name_the_field():
    d = hq.Vehicle.experimental().to_dict()
    del d["mass"]["arm_kg"]
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_dict(d)
    assert (e.value.field, e.value.problem) == ("mass.arm_kg", "missing")
    d = hq.Vehicle.experimental().to_dict()
    d["mass"]["extra_kg"] = 1.0
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_dict(d)
    assert e.value.field == "mass.extra_kg"
    d = hq.Vehicle.experimental().to_dict()
    d["arm"]["hinge_from_arm_com_m"] = [0.0, 1.0]
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_dict(d)
    assert e.value.field == "arm.hinge_from_arm_com_m"
    text = hq.Vehicle.experimental().to_toml()
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_toml(text.replace("arm_kg = 0.067", "arm_kg = \"heavy\""))
    assert e.value.field == "mass.arm_kg"
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_toml(text.replace("arm_kg = 0.067", "arm_kg = -1.0"))
    assert (e.value.field, e.value.value, e.value.problem) == ("mass.arm_kg", -1.0, "not_positive")
    with pytest.raises(OSError):
        hq.Vehicle.from_file("no/such/vehicle.toml")


# ---- the model ------------------------------------------------------------------------

def test_the_model_gives_the_paper_s_w_u_and_c_of_omega():
    paper = hq.Model(bounds="paper")
    u = paper["unfolded"]
    # eq:Wu: first column 0.0144 m (README), W = G M^-1.
    assert abs(u.W[0, 0] - 0.0144) < 1e-4
    assert np.allclose(u.W, u.G @ u.M_inv, atol=1e-15)
    assert paper["four_arms_folded"].W is None and paper["four_arms_folded"].M_inv is None
    assert np.all(paper["unfolded"].C == 0.0)
    exact = hq.Model(bounds="exact")["two_arms_folded_24"]
    w = np.array([[0.7, -1.3, 4.2], [0.0, 0.0, 0.0]])
    c = exact.c(w)
    by_hand = np.einsum("j,ijk,k->i", w[0], exact.C, w[0])
    assert np.allclose(c[0], by_hand, rtol=1e-14) and np.all(c[1] == 0.0)
    hover = u.M_inv @ np.array([0.624 * 9.81, 0.0, 0.0, 0.0])
    assert np.allclose(u.holding_torques(hover), u.G @ hover)
    assert u.total_mass == pytest.approx(0.624)
    lo, hi = u.thrust_bounds
    assert np.all(lo == 0.0) and np.all(hi == 7.8)


def test_analyze_and_certify_give_the_command_line_s_numbers():
    v = hq.Vehicle.experimental()
    report = v.analyze()
    assert "configurations" in report
    certificate, summary = v.certify()
    assert summary["verified"] is True
    # tests/logs/certify_summary.txt: 93 statements, the digest, yaw authority lost 0.358667.
    assert summary["statements"] == 93
    assert summary["vehicle_digest"] == "sha256:90b351947aacea5f252a162a255b47a3075952cd2d111ab53fa9f588c9639110"
    q = summary["unfolded_yaw_authority_reduction"].split("/")
    assert abs(int(q[0]) / int(q[1]) - 0.358667) < 5e-7
    assert hq.check_certificate(certificate) == summary
    assert hq.check_certificate(json.dumps(certificate, indent=2))["verified"] is True


def test_the_checker_refuses_a_forged_certificate_naming_the_field():
    certificate, _ = hq.Vehicle.experimental().certify()
    forged = json.loads(json.dumps(certificate))
    forged["vehicle"]["arm_mass"] = "17/250"  # 0.068 kg: the digest no longer matches
    r = hq.check_certificate(forged)
    assert r["verified"] is False
    assert [f["path"] for f in r["failures"]] == ["vehicle_digest"]
    forged["vehicle"]["arm_mass"] = "0.068"  # not a rational's canonical text
    r = hq.check_certificate(forged)
    assert r["verified"] is False and r["failures"][0]["path"] == "vehicle.arm_mass"
    assert hq.check_certificate("{")["verified"] is False


def _wrong_sign_vehicle(trust=False):
    """The experimental vehicle with J_Σ,2f's product of inertia as its source prints it
    (the CAD product, the opposite sign of the tensor entry)."""
    d = hq.Vehicle.experimental().to_dict()
    j = d["inertia"]["two_arms_folded_24_kg_m2"]
    j[0][1] = j[1][0] = -j[0][1]
    if trust:
        d["inertia"]["trust_measured"] = True
    return hq.Vehicle.from_dict(d)


def test_inertia_findings_are_records_naming_the_field_and_certify_refuses_them():
    assert hq.Vehicle.experimental().inertia_findings == []
    v = _wrong_sign_vehicle()
    (f,) = v.inertia_findings  # tests/inertia_consistency.rs: one finding, both values
    assert (f["configuration"], f["field"], f["row"], f["col"], f["kind"]) == (
        "two_arms_folded_24", "inertia.two_arms_folded_24_kg_m2", 0, 1, "product_sign")
    assert f["measured"] == -1.07e-3 and abs(f["derived"] - 1.0678e-3) < 1e-7
    assert "wrong sign" in f["message"]
    with pytest.raises(hq.VehicleError) as e:
        v.certify()
    assert (e.value.field, e.value.problem) == ("inertia.two_arms_folded_24_kg_m2", "inertia_finding")
    trusted = _wrong_sign_vehicle(trust=True)
    assert trusted.trust_measured_inertia and trusted.inertia_findings == []
    assert hq.Vehicle.from_toml(trusted.to_toml()) == trusted
    assert hq.Vehicle.from_dict(trusted.to_dict()) == trusted != v
    d = hq.Vehicle.experimental().to_dict()
    d["inertia"]["trust_measured"] = "yes"
    with pytest.raises(hq.VehicleError) as e:
        hq.Vehicle.from_dict(d)
    assert e.value.field == "inertia.trust_measured"


# ---- allocators -----------------------------------------------------------------------

@pytest.mark.parametrize("method", hq.METHODS)
def test_a_batch_answers_as_the_same_calls_one_by_one(method):
    problem = hq.Problem("two_arms_folded_13")
    rng = np.random.default_rng(5)
    requests = np.array([problem.request_for(k, rng.random(9)) for k in ("inside", "boundary", "far_outside", "near_zero") * 10])
    batch = hq.Allocator(method, "two_arms_folded_13").allocate(requests)
    one = hq.Allocator(method, "two_arms_folded_13")
    for k, v in enumerate(requests):
        single = one.allocate(v)
        assert np.array_equal(single.thrusts[0], batch.thrusts[k])
        assert single.status[0] == batch.status[k]
    # Non-contiguous and integer inputs are taken as well.
    strided = np.asfortranarray(requests)
    assert np.array_equal(hq.Allocator(method, "two_arms_folded_13").allocate(strided).thrusts, batch.thrusts)


def test_offsets_omega_held_arms_and_bad_input():
    alloc = hq.Allocator("qp-active-set", "unfolded")
    v = np.array([[6.12, 0.0, 0.0, 0.1]] * 3)
    w = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 4.0], [1.0, -1.0, 3.0]])
    c = hq.Model()["unfolded"].c(w)
    by_omega = alloc.allocate(v, w)
    by_offsets = hq.Allocator("qp-active-set", "unfolded").allocate(v, offsets=c)
    assert np.array_equal(by_omega.thrusts, by_offsets.thrusts)
    alloc.reset()  # a cold start again: the same answer to 1e-12 (not bit for bit)
    assert np.allclose(alloc.allocate(v, w).thrusts, by_omega.thrusts, rtol=0, atol=1e-12)
    released = hq.Allocator("qp-active-set", "unfolded").allocate(v, held=[False, True, False, True])
    assert not released.active[:, 8].any() and not released.active[:, 10].any()
    nan = hq.Allocator("hierarchical", "unfolded").allocate([float("nan"), 0, 0, 0])
    assert list(nan.status) == ["non_finite_request"] and list(nan.termination) == ["not_run"]
    with pytest.raises(ValueError):
        alloc.allocate(np.zeros((3, 5)))
    with pytest.raises(ValueError):
        alloc.allocate(v, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="unknown allocator"):
        hq.Allocator("simplex", "unfolded")
    with pytest.raises(hq.ValidationError) as e:
        hq.Allocator("qp-active-set", "unfolded", regularization=-1.0)
    assert e.value.field == "qp.regularization"
    with pytest.raises(hq.ValidationError) as e:
        hq.Allocator("hierarchical", "unfolded", margin=-0.1)
    assert e.value.field == "allocation.folding_margin"
    cols = by_omega.columns()
    assert len({len(x) for x in cols.values()}) == 1 and "active_fold1" in cols


# ---- flight states --------------------------------------------------------------------

def _hover_state():
    return hq.VehicleState([0.0, 0.0, 1.0])


def test_every_transition_and_an_illegal_one_raises_leaving_the_state():
    ctx = hq.FlightContext()
    s = ctx.start()
    sp = hq.Setpoint([0.0, 0.0, 1.0])
    out = s.control(_hover_state(), sp)
    assert np.allclose(out.thrusts, 0.624 * 9.81 / 4, atol=1e-6)
    path = []
    s.fold_two_arms("two_arms_folded_24", 0.4, 0.0)
    path.append(s.kind)
    with pytest.raises(hq.IllegalTransitionError) as e:
        s.begin_fold_four()
    assert (e.value.requested, e.value.state, s.kind) == ("begin_fold_four", "folding_two_arms_24", "folding_two_arms_24")
    s.complete()
    path.append(s.kind)
    assert s.yaw_offset == pytest.approx(0.4)
    s.unfold_two_arms(0.0, 0.0)
    path.append(s.kind)
    out = s.control_with_hinges(_hover_state(), sp, [0.0, math.radians(30), 0.0, math.radians(30)], [0.0, -20.0, 0.0, -20.0])
    assert out.thrusts[1] == 0.0 and out.thrusts[3] == 0.0
    s.complete_rebased(0.1, 0.0)
    path.append(s.kind)
    s.fold_two_arms("two_arms_folded_13")
    s.advance(1.0)  # past the 0.5 s timeout
    path.append(s.kind)
    s.unfold_two_arms()
    s.complete()
    s.begin_fold_four()
    path.append(s.kind)
    assert list(s.control(_hover_state(), sp).thrusts) == [-1.0] * 4
    assert s.control(_hover_state(), sp).allocation is None
    s.complete()
    path.append(s.kind)
    level = s.control(_hover_state(), sp)
    assert level.allocation is not None
    s.begin_unfold_four()
    path.append(s.kind)
    s.complete()
    s.land()
    path.append(s.kind)
    with pytest.raises(hq.IllegalTransitionError):
        s.fold_two_arms("two_arms_folded_24")
    s.grasp()
    path.append(s.kind)
    assert list(s.control(_hover_state(), sp).thrusts) == [0.0, -2.0, 0.0, -2.0]
    s.advance(2.0)
    path.append(s.kind)
    s.unfold_two_arms()
    path.append(s.kind)
    s.complete()
    s.land()
    s.take_off()
    path.append(s.kind)
    assert path == [
        "folding_two_arms_24", "two_arms_folded_24", "unfolding_two_arms_24", "unfolded",
        "two_arms_folded_13", "folding_four_arms", "four_arms_folded", "unfolding_four_arms",
        "landed", "grasping", "two_arms_folded_24_payload", "unfolding_two_arms_24_payload", "unfolded",
    ]


def test_resume_classifies_hinges_and_faults_are_reported():
    ctx = hq.FlightContext(method="hierarchical")
    h = math.pi / 2
    assert ctx.resume([0.0, h, 0.0, h]).kind == "two_arms_folded_24"
    assert ctx.resume([0.0, h, 0.0, h], True).kind == "two_arms_folded_24_payload"
    with pytest.raises(ValueError, match="arm 2"):
        ctx.resume([0.0, 0.7, 0.0, 0.0])
    s = ctx.start()
    out = s.control(hq.VehicleState([float("nan"), 0.0, 0.0]), hq.Setpoint([0.0, 0.0, 0.0]))
    assert out.fault == "non_finite_state" and out.allocation is None


@pytest.mark.parametrize(
    "state, setpoint, fault, field",
    [
        (dict(angular_velocity=[200.0, 0.0, 0.0]), {}, "implausible_state", "state.angular_velocity_b"),
        (dict(velocity=[0.0, 150.0, 0.0]), {}, "implausible_state", "state.velocity_e"),
        ({}, dict(yaw=1e5), "implausible_setpoint", "setpoint.yaw"),
        ({}, dict(acceleration=[0.0, 0.0, 500.0]), "implausible_setpoint", "setpoint.acceleration_e"),
        (dict(angular_velocity=[0.0, float("inf"), 0.0]), {}, "non_finite_state", None),
        ({}, dict(yaw_rate=float("nan")), "non_finite_setpoint", None),
    ],
)
def test_implausible_inputs_are_faults_naming_the_field(state, setpoint, fault, field):
    s = hq.FlightContext().start()
    out = s.control(hq.VehicleState([0.0, 0.0, 1.0], **state), hq.Setpoint([0.0, 0.0, 1.0], **setpoint))
    assert (out.fault, out.fault_field) == (fault, field)
    assert out.allocation is None
    sane = s.control(hq.VehicleState([0.0, 0.0, 1.0]), hq.Setpoint([0.0, 0.0, 1.0]))
    assert (sane.fault, sane.fault_field) == (None, None) and sane.allocation is not None


@pytest.mark.parametrize(
    "current, setpoint, field, problem",
    [(float("nan"), 0.0, "current_yaw", "not_finite"), (0.0, 1e5, "setpoint_yaw", "too_large"),
     (-float("inf"), 0.0, "current_yaw", "not_finite")],
)
def test_a_transition_refuses_a_bad_yaw_naming_it_and_keeps_the_state(current, setpoint, field, problem):
    s = hq.FlightContext().start()
    with pytest.raises(hq.IllegalTransitionError) as e:
        s.fold_two_arms("two_arms_folded_24", current, setpoint)
    assert (e.value.requested, e.value.state, e.value.field, e.value.problem) == (
        "fold_two_arms", "unfolded", field, problem)
    assert field in str(e.value) and s.kind == "unfolded"
    s.fold_two_arms("two_arms_folded_24", 0.3, 0.0)  # the same transition, sane yaws
    s.complete()
    with pytest.raises(hq.IllegalTransitionError) as e:
        s.complete_rebased(current, setpoint)
    assert e.value.field is None  # completing a sustained state is not a transition
    with pytest.raises(hq.IllegalTransitionError) as e:
        s.unfold_two_arms(current, setpoint)
    assert (e.value.field, s.kind) == (field, "two_arms_folded_24")
    with pytest.raises(hq.IllegalTransitionError) as e:
        s.begin_unfold_four()
    assert e.value.field is None


# ---- the simulator --------------------------------------------------------------------

def test_the_simulator_hovers_on_the_hover_thrust_and_reports_stop_events():
    sim = hq.Simulator(position=[0.0, 0.0, 1.0])
    hover = sim.thrust.copy()
    sim.step(list(hover), 200)
    assert sim.time == pytest.approx(0.2)
    assert np.allclose(sim.vehicle_state().position, [0.0, 0.0, 1.0], atol=1e-9)
    assert sim.events() == []
    # Reversing arms 2 and 4 folds them: each leaves the unfolded stop and rests folded.
    sim.step([2.5, -1.0, 2.5, -1.0], 600)
    events = sim.events()
    left = {e["arm"] for e in events if e["event"] == "left"}
    rested = {e["arm"] for e in events if e["event"] == "rested" and abs(e["angle_deg"] - 90) < 1e-6}
    assert left == {2, 4} and rested == {2, 4}, events


# ---- comparisons and campaigns --------------------------------------------------------

def test_compare_returns_summaries_and_columns_of_equal_length():
    summaries, samples = hq.compare(["figure-eight:2.25"], ["qp-active-set", "hierarchical"])
    assert [s["allocator"] for s in summaries] == ["qp_active_set", "hierarchical"]
    assert all(s["unintended_hinge_events"] == 0 for s in summaries)
    cols = samples[0]
    assert len({len(v) for v in cols.values()}) == 1 and len(cols["time"]) > 1000


def test_shards_of_a_campaign_merge_into_the_unsharded_json_byte_for_byte():
    c = hq.Campaign(runs=6, seed=3)
    whole = hq.run_campaign(c, jobs=2)
    shards = [hq.run_campaign(c, (k, 3)) for k in (1, 2, 3)]
    assert [s.shard for s in shards] == [(1, 3), (2, 3), (3, 3)]
    merged = hq.merge_campaigns([s.json for s in reversed(shards)])
    assert merged.json == whole.json
    rows = whole.records()
    assert len(rows) == 12 and {r["allocator"] for r in rows} == {"qp_active_set", "hierarchical"}
    with pytest.raises(hq.CampaignError, match="missing"):
        hq.merge_campaigns([shards[0].json, shards[1].json])
    with pytest.raises(hq.CampaignError, match="twice|two inputs"):
        hq.merge_campaigns([shards[0], shards[0], shards[1], shards[2]])
    with pytest.raises(hq.CampaignError, match="runs"):
        hq.Campaign(runs=0)
