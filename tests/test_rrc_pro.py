"""The move-cube benchmark on the TriFingerPro (``--robot pro``, the default) next to the Edu."""

from __future__ import annotations

import json

import numpy as np
import pytest

from multifinger.cli import main
from multifinger.exceptions import SpecError
from multifinger.rrc import execute, push
from multifinger.rrc.benchmark import RRCCampaign
from multifinger.rrc.robot import DEFAULT_ROBOT, HANDS, check_robot, hand_name
from multifinger.rrc.task import CUBE_EDGE, Goal, Pose
from multifinger.scenarios.toml_io import scenario_from_dict


def test_robots_and_their_hands():
    assert DEFAULT_ROBOT == "pro" and HANDS == {"pro": "trifingerpro", "edu": "trifinger"}
    assert hand_name("pro") == "trifingerpro" and check_robot("edu") == "edu"
    for bad in ("xyz", "Pro", None, 1):
        with pytest.raises(SpecError, match=r"--robot = .* must be one of: pro \(the TriFingerPro"):
            check_robot(bad, "--robot")
    with pytest.raises(SpecError, match="--robot"):
        RRCCampaign(1, 1, robot="xyz")
    c = RRCCampaign(1, 1)
    assert c.robot == "pro" and c.config()["hand"] == "trifingerpro"
    assert c.config()["robot"] == "pro" and c.config()["planning"]["grasp_radius_m"] == 0.09
    edu = RRCCampaign(1, 1, robot="edu").config()
    assert edu["hand"] == "trifinger" and edu["planning"]["grasp_radius_m"] == 0.03


@pytest.mark.parametrize("robot", ["pro", "edu"])
def test_the_raised_hand_is_derived_for_each_robot(robot):
    """The fingertip IK's raise of each tip by RAISE from the initial pose, inside the limits."""
    q = push.raised_configuration(robot)
    hand, _ = push._tools(robot)
    assert hand.model.name == hand_name(robot)
    assert np.all(q >= hand.model.lowerPositionLimit) and np.all(q <= hand.model.upperPositionLimit)
    start = hand.fingertip_positions(np.array([0.0, 0.9, -1.7] * 3))
    raised = push.fingertip_centers(q, robot)
    assert np.allclose(raised, start + np.array([0.0, 0.0, push.RAISE]), atol=push.REACH_TOLERANCE)
    # the Pro's tips start 7 mm higher (79 mm, the Edu's 72 mm): both clear the cube's top
    assert raised[:, 2].min() > CUBE_EDGE + 0.05
    assert push.robot_tip_radius(robot) == {"pro": 0.01, "edu": 0.0095}[robot]


def test_the_pros_distal_link_has_its_tip_stem_too():
    # the Pro's URDF gives the tip link a mesh of its own (its stem above the sphere)
    assert push._distal_links(0, "pro") == [2, 3] and push._distal_links(2, "pro") == [10, 11]
    assert push._distal_links(0, "edu") == [2] and push._distal_links(2, "edu") == [8]


def test_a_rim_push_the_edu_cannot_make_the_pro_makes():
    """Level 1, seed 0, trial 39's cube on the rim (test_rrc_push.py): no Edu finger reaches
    a face to push it 32 mm along the rim; a Pro finger pushes it the whole way."""
    cube = Pose((0.1247657, 0.08992883, 0.03226946), (-0.2688267, 0.6540124, -0.6540124, 0.2688267))
    target = np.array([0.1189524, 0.05884495])
    assert push.plan_push(cube, target, robot="edu") is None
    plan = push.plan_push(cube, target, robot="pro")
    assert plan is not None and plan.stroke == pytest.approx(plan.wanted, abs=1e-6)
    document = execute.push_document(cube, plan, "pro")
    assert document["hand"] == "trifingerpro"
    assert document["q0"] == [float(x) for x in push.raised_configuration("pro")]
    # the fingertip touches the face 10 mm out (the Pro's tip radius), 2 mm pressed in
    n = np.array(plan.normal)
    touch = np.array(plan.knots[plan.phases.index("touch")])
    tip = push.fingertip_centers(touch, "pro")[plan.finger]
    assert np.linalg.norm(tip - (np.array(plan.contact) - push.PRESS_DEPTH * n)) < 2e-3
    assert (np.array(plan.contact) - np.array(cube.position)) @ n == pytest.approx(
        CUBE_EDGE / 2 + 0.01, abs=1e-6
    )
    assert scenario_from_dict(document).plant().model.name == "trifingerpro"


@pytest.mark.slow
def test_a_level_2_trial_on_the_pro_end_to_end(tmp_path, capsys):
    """Level 2, seed 0, trial 0 on the Pro (the default robot): one push to under the goal,
    then the grasp lifts the cube to (0, 0, 0.0825)."""
    out = tmp_path / "out"
    args = ["rrc", "--quiet", "--level", "2", "--trials", "1"]
    assert main([*args, "--workers", "1", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith("rrc level 2 (pro): 1/1 trials succeeded")
    doc = json.loads((out / "rrc-level2.json").read_text())
    assert doc["config"]["robot"] == "pro" and doc["config"]["hand"] == "trifingerpro"
    e = doc["trials"][0]
    assert e["success"] and [s["kind"] for s in e["stages"]] == ["push", "grasp"]
    assert all(s["scenario"]["hand"] == "trifingerpro" for s in e["stages"])
    assert e["max_torque_Nm"] <= 0.396 + 1e-9


def test_the_pro_grasps_where_the_edu_pushes_first():
    """Level 3, a goal 100 mm out and 5 cm up: the Edu pushes the cube to 30 mm and can
    grasp no farther out than 60 mm; the Pro grasps where the cube lies (within 90 mm)."""
    goal = Goal(3, Pose((0.1, 0.0, 0.0825), (0.0, 0.0, 0.0, 1.0)))
    cube = Pose((0.08, 0.0, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0))
    assert np.allclose(execute.push_target(3, cube, goal, "pro"), [0.09, 0.0])
    assert np.allclose(execute.push_target(3, cube, goal, "edu"), [0.03, 0.0])
    far_low = Goal(3, Pose((0.1, 0.0, CUBE_EDGE / 2 + 0.01), (0.0, 0.0, 0.0, 1.0)))
    assert execute.floor_goal(3, far_low, "edu") and not execute.floor_goal(3, far_low, "pro")


@pytest.mark.slow
def test_level_4_takes_the_grasp_that_turns_farthest(monkeypatch):
    """Level 4, seed 0, trial 2 where its push left the cube: the synthesis' best grasp turns
    it 90 of the 128 deg the goal asks for; among its best 10 one turns
    the whole way, and the plan takes that one."""
    from multifinger.rrc import plan as rrc_plan
    from multifinger.rrc.benchmark import draw_trial

    _, goal = draw_trial(0, 4, 2)
    cube = Pose(
        (0.01749834, -0.09234981, 0.03226946),
        (1.022524e-09, 5.635721e-10, -0.4830549, 0.8755901),
    )
    best = rrc_plan.plan_trial(4, cube, goal, 15.0, robot="pro")
    assert best.rotation_limit == "end of sweep"
    assert best.rotation_planned == pytest.approx(best.rotation_needed)
    assert best.rotation_needed == pytest.approx(2.239, abs=1e-3)
    monkeypatch.setitem(rrc_plan.LEVEL4_GRASPS, "pro", 1)
    first = rrc_plan.plan_trial(4, cube, goal, 15.0, robot="pro")
    assert first.rotation_reachable < best.rotation_needed - 0.4
