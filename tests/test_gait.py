"""In-air finger gaiting (src/multifinger/gait/): the hand, the planner, the plan file, the run.

Independent truths used here: the gait hand's joint axes are vertical, so no
joint moves a fingertip vertically (the Jacobian's vertical rows vanish);
Newton on the held cube (the forces the planner's release check found sum to
the weight, with no moment, inside the friction cones and force bounds); a
released finger's allocated force is zero while it still touches; the
allocation's support of the cube during every hand-over covers its weight.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from multifinger.exceptions import GaitPlanningError
from multifinger.gait import load_plan, plan_from_dict, plan_gait, save_plan
from multifinger.gait.execute import run_plan
from multifinger.grasp import make_allocator
from multifinger.model import resolve_hand
from multifinger.objects import Box

ROOT = Path(__file__).resolve().parent.parent
HAND = str(ROOT / "benchmarks" / "hands" / "gait_four.toml")
CENTER = (0.0, 0.06, -0.1)  # [m], the cube's centre the hand is built round
Q_START = np.tile([0.75, -1.82, 1.07], 4)  # [rad], the fingers bent, for the first IK


@pytest.fixture(scope="module")
def plan():
    """A 35 deg gait: turn 30 deg, regrip all four fingers, turn 5 deg."""
    return plan_gait(HAND, position=CENTER, target_yaw=math.radians(35.0), q_start=Q_START)


@pytest.fixture(scope="module")
def one_step(plan):
    """The plan's first turn and finger 0's release, reposition and join, as a file holds it."""
    short = replace(plan, phases=plan.phases[:4])
    return short.rounded()


@pytest.fixture(scope="module")
def one_step_run(one_step):
    return run_plan(one_step)


def test_gait_hand_moves_its_tips_only_horizontally():
    hand = resolve_hand(HAND)
    assert hand.n_fingers == 4
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, hand.nq)
        jac = hand.fingertip_jacobians(q).reshape(hand.n_fingers, 3, hand.nv)
        assert np.abs(np.einsum("i,kij->kj", up, jac)).max() < 1e-12


def test_plan_turns_to_the_target_in_steps_within_the_cap(plan):
    turns = [ph for ph in plan.phases if ph.kind == "turn"]
    assert [round(math.degrees(ph.yaw_end - ph.yaw_start), 6) for ph in turns] == [30.0, 5.0]
    assert turns[-1].yaw_end == pytest.approx(math.radians(35.0))
    kinds = [ph.kind for ph in plan.phases]
    assert kinds == ["turn"] + ["release", "reposition", "join"] * 4 + ["turn"]
    assert [ph.finger for ph in plan.phases if ph.kind == "release"] == [0, 1, 2, 3]
    for ph in plan.phases:  # each phase names its contact set and its exit condition
        expected = tuple(k for k in range(4) if k != ph.finger or ph.kind in ("turn", "join"))
        assert ph.contacts == expected
        assert ph.exit in ("time", "ramp done", "touch and ramp done")


def test_release_check_is_newton_on_the_cube(plan):
    """The three fingers left hold the weight (times the margin) inside their cones and bounds."""
    hand = resolve_hand(HAND)
    ctrl, mu = plan.controller, plan.controller["friction"]
    cube = Box(size=(plan.cube["edge"],) * 3, mass=plan.cube["mass"])
    allocator = make_allocator(
        "qp", 4, friction=mu, facets=ctrl["facets"],
        min_normal_force=ctrl["min_normal_force"], max_normal_force=ctrl["max_normal_force"],
    )  # fmt: skip
    p = np.array(plan.cube["position"])
    for ph in plan.phases:
        if ph.kind != "release":
            continue
        rot = Rotation.from_quat(ph.pose["quaternion"]).as_matrix()
        centres = hand.fingertip_positions(np.array(ph.q))
        _, points, normals = cube.sphere_contact(p, rot, centres, hand.tip_radii)
        active = np.array([k != ph.finger for k in range(4)])
        weight = -ph.check["mass_checked_kg"] * hand.gravity_vector
        f = allocator.solve(points, -normals, np.r_[weight, 0, 0, 0], center=p, active=active)
        assert np.abs(f[ph.finger]).max() == 0.0
        np.testing.assert_allclose(f.sum(axis=0), weight, atol=1e-6)
        np.testing.assert_allclose(np.cross(points - p, f).sum(axis=0), 0.0, atol=1e-7)
        fn = -np.einsum("ij,ij->i", f, normals)[active]
        ft = np.linalg.norm(f[active] + fn[:, None] * normals[active], axis=1)
        assert np.all(ft <= mu * fn + 1e-7)
        assert np.all(fn >= ctrl["min_normal_force"] - 1e-7)
        assert np.all(fn <= ctrl["max_normal_force"] + 1e-7)
        assert ph.check["support_N"] == pytest.approx(float(np.linalg.norm(weight)))


def test_released_finger_lets_go_only_after_its_force_is_zero(one_step_run):
    run = one_step_run
    release = np.flatnonzero(run.phase == 1)
    move = np.flatnonzero(run.phase == 2)
    force = np.linalg.norm(run.forces[:, 0], axis=1)
    assert force[release[0]] > 0.1  # [N]: it carried load when the release began
    zero = release[0] + int(np.argmax(force[release] == 0.0))
    assert force[zero] == 0.0
    assert run.depth[zero, 0] > 0.0  # still touching when its force reached zero
    broken = move[0] + int(np.argmax(run.depth[move, 0] <= 0.0))
    assert run.depth[broken, 0] <= 0.0 and broken > zero
    assert np.all(force[zero:broken] == 0.0)  # and no force until it lets go
    joined = move[-1]
    assert force[joined] > 0.1 and run.depth[joined, 0] > 0.0  # back in the grasp at the end


def test_support_never_falls_below_the_weight_during_the_hand_over(one_step, one_step_run):
    run = one_step_run
    hand = resolve_hand(HAND)
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    weight = one_step.controller["mass"] * float(np.linalg.norm(hand.gravity_vector))
    over = run.phase >= 1
    support = np.einsum("knj,j->k", run.forces[over], up)
    assert support.min() >= 0.99 * weight, (support.min(), weight)


def test_one_finger_step_keeps_the_cube(one_step, one_step_run):
    run = one_step_run
    assert run.failure == "" and not run.dropped
    assert run.max_distance < 3e-3  # [m] from its planned centre
    assert run.yaw == pytest.approx(math.radians(30.0), abs=0.02)
    assert run.tilt < 0.02
    assert [e[5] for e in run.events] == ["done"] * 4


def test_replaying_the_plan_file_gives_the_same_run(one_step, one_step_run, tmp_path):
    path = save_plan(one_step, tmp_path / "gait.json")
    text = path.read_text()
    assert save_plan(load_plan(path), tmp_path / "again.json").read_text() == text
    replayed = run_plan(load_plan(path))
    for name in ("t", "position", "quaternion", "depth", "forces", "phase"):
        np.testing.assert_array_equal(getattr(replayed, name), getattr(one_step_run, name))
    assert replayed.events == one_step_run.events


def test_bad_inputs_name_the_field(one_step):
    with pytest.raises(GaitPlanningError, match=r"target_yaw = 7\.0 is invalid: .*\[-6\.28"):
        plan_gait(HAND, position=CENTER, target_yaw=7.0)
    with pytest.raises(GaitPlanningError, match=r"hand = 'three'.*>= 4 fingers"):
        plan_gait("three", position=CENTER)
    with pytest.raises(GaitPlanningError, match=r"position = .*can grasp with every finger"):
        plan_gait(HAND, position=(0.0, 0.11, -0.1), q_start=Q_START)  # above the tips' plane
    data = one_step.as_dict()
    data["phases"][1]["finger"] = 7
    with pytest.raises(GaitPlanningError, match=r"phases\[1\]\.finger = 7 is invalid: .*0 \.\. 3"):
        plan_from_dict(data, n_fingers=4)
    data = json.loads(json.dumps(one_step.as_dict()))
    data["phases"][0]["kind"] = "spin"
    with pytest.raises(GaitPlanningError, match=r"phases\[0\]\.kind = 'spin'"):
        plan_from_dict(data)


def test_a_turn_beyond_one_grasp_without_regrips_is_refused_naming_the_limit():
    """One grasp turns this cube +85 deg at most (finger 0's distal link meets it at 90)."""
    with pytest.raises(GaitPlanningError, match=r"target_yaw = .*reached 0\.0 deg.*collision"):
        plan_gait(
            HAND, position=CENTER, target_yaw=math.pi / 2, max_step=math.pi / 2,
            min_step=math.pi / 2, q_start=Q_START,
        )  # fmt: skip


def test_the_committed_90_degree_plan_is_what_the_planner_makes():
    """docs/data/gait-plan-90deg.json (the benchmark's plan) is checked fresh."""
    committed = load_plan(ROOT / "docs" / "data" / "gait-plan-90deg.json")
    assert Path(committed.hand) == Path(HAND).resolve()
    fresh = plan_gait(HAND, position=CENTER, target_yaw=math.pi / 2, q_start=Q_START).rounded()
    assert len(fresh.phases) == len(committed.phases) == 40
    for a, b in zip(fresh.phases, committed.phases):
        assert (a.kind, a.finger, a.contacts, a.exit) == (b.kind, b.finger, b.contacts, b.exit)
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        for ka, kb in zip(a.knots, b.knots):
            assert ka["name"] == kb["name"]
            np.testing.assert_allclose(ka["q"], kb["q"], atol=1e-9)
