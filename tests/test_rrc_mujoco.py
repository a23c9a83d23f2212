"""A move-cube trial's stages with MuJoCo as the plant: a push moves MuJoCo's cube as planned."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from multifinger.rrc import execute, push
from multifinger.rrc.mujoco_replay import compare_trial, mujoco_replay, run_mujoco_stage
from multifinger.rrc.task import CUBE_EDGE, Goal, Pose

pytest.importorskip("mujoco")


def _pose(x: float, y: float, yaw_deg: float = 0.0) -> Pose:
    q = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
    return Pose((x, y, CUBE_EDGE / 2), tuple(float(c) for c in q))


@pytest.fixture(scope="module")
def one_push():
    """A 50 mm push of a cube 110 mm out, towards the centre: (pose, push, document)."""
    pose = _pose(0.11, 0.0, 5.0)
    planned = push.plan_push(pose, np.array([0.06, 0.0]), robot="edu")
    assert planned is not None
    return pose, planned, execute.push_document(pose, planned, "edu")


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(min(1.0, max(-1.0, float(c)))))


def test_a_push_moves_mujocos_cube_as_planned_and_as_ours(one_push):
    pose, planned, document = one_push
    plan = planned.as_dict()
    d = np.array(plan["direction"])
    stage = run_mujoco_stage(document)
    assert stage.kind == "push" and stage.diverged_at is None
    assert np.allclose(stage.start.position, pose.position, atol=1e-4)  # the document's cube
    moved = np.array(stage.end.position) - np.array(stage.start.position)
    # against the plan: along its direction (within 10 deg), by about its stroke (the
    # capsule meets the face a few mm before the fingertip: a little more, not less)
    assert _angle_deg(moved[:2], d[:2]) < 10.0
    assert 0.8 * plan["stroke_m"] < np.linalg.norm(moved[:2]) < 1.3 * plan["stroke_m"]
    # on the floor, untipped, at rest
    assert abs(stage.end.position[2] - CUBE_EDGE / 2) < 1e-3
    assert math.degrees(execute.tilt(stage.end)) < 2.0
    assert stage.end_speed < execute.REST_SPEED
    # against our simulator's run of the same document: the same move within 10 mm
    _, result = execute.run_stage(document)
    ours = result.objects.position[-1] - result.objects.position[0]
    assert np.linalg.norm(moved - ours) < 0.01
    assert _angle_deg(moved[:2], ours[:2]) < 10.0


@pytest.mark.slow
def test_the_replay_carries_mujocos_cube_and_compares_verdicts(one_push):
    pose, _, document = one_push
    # the same push twice: the second stage's cube starts where MuJoCo's first left it
    # (rounded to 7 digits), not at the document's pose
    stages = json.loads(json.dumps([{"scenario": document}, {"scenario": document}]))
    rep = mujoco_replay(stages)
    first, second = rep.stages
    assert np.allclose(second.start.position, first.end.position, atol=1e-6)
    apart = mujoco_replay(stages, carry=False)  # each stage from its document: both the same
    assert np.allclose(apart.stages[1].end.position, first.end.position, atol=1e-9)
    # a one-push trial judged by the task's rule in both engines: a goal where our cube ended
    # (on the floor: the cube sinks 0.2 mm into it)
    _, result = execute.run_stage(document)
    end = result.objects.position[-1]
    goal = Goal(1, Pose((float(end[0]), float(end[1]), CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)))
    trial = {
        "trial": 0,
        "goal_position": list(goal.pose.position),
        "goal_quaternion": [0.0, 0.0, 0.0, 1.0],
        "final_position": [float(x) for x in end],
        "final_quaternion": [float(x) for x in result.objects.quaternion[-1]],
        "stages": [
            {
                "scenario": document,
                "cube_start": {"position": list(pose.position)},
                "cube_end": {"position": [float(x) for x in end]},
            }
        ],
    }
    row = compare_trial(trial, 1)
    assert row["ours"]["success"] and row["ours"]["position_error"] < 1e-3
    assert row["mujoco"]["success"] == (row["mujoco"]["position_error"] <= 0.02)
    assert row["agree"] and row["final_distance"] < 0.01
    assert row["final_distance"] == pytest.approx(
        np.linalg.norm(np.array(first.end.position) - end), abs=1e-12
    )
    with pytest.raises(ValueError, match="at least one stage"):
        mujoco_replay([])
    assert row["mujoco"]["success"] == goal.evaluate(first.end).success


def test_a_stage_runs_on_a_named_engine_only(one_push):
    from multifinger.exceptions import SpecError

    _, _, document = one_push
    with pytest.raises(SpecError, match="engine"):
        execute.run_stage(document, engine="bullet")
    assert execute.ENGINES == ("multifinger", "mujoco")


def test_a_trial_planned_stage_by_stage_on_mujoco_reaches_a_floor_goal():
    # the level-1 trial of test_rrc_push.py (goal 80 mm inwards), every stage run and
    # planned again on MuJoCo's cube: the closed loop over stages on the second engine
    initial = _pose(0.11, 0.0, 5.0)
    goal = Goal(1, Pose((0.03, 0.0, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)))
    ex = execute.execute_trial(1, initial, goal, 15.0, engine="mujoco", robot="edu")
    assert ex.pushes >= 1 and goal.evaluate(ex.final).success, ex.final
    for a, b in zip(ex.stages, ex.stages[1:]):  # each planned where MuJoCo left the cube
        assert np.allclose(
            b["scenario"]["object"]["position"], a["cube_end"]["position"], atol=1e-6
        )
    assert all(s["max_torque_Nm"] <= 0.396 + 1e-12 for s in ex.stages)


def test_the_pro_in_mujoco_is_our_plant_and_a_push_moves_its_cube_as_ours():
    # the TriFingerPro (the benchmark's default robot): MuJoCo loads its URDF with
    # Pinocchio's inertias (the same mass matrix), no joint damping, friction or hard
    # limits (ours has none; our LimitStage clips at the platform's 0.396 N m and stops the
    # joints), a 10 mm sphere at each fingertip frame (point tips: the cube grown by the
    # radius) and our link capsules on the same bodies
    import mujoco

    from multifinger.crosscheck import MujocoGrasp
    from multifinger.scenarios.toml_io import scenario_from_dict

    pose = _pose(0.11, 0.0, 5.0)
    planned = push.plan_push(pose, np.array([0.06, 0.0]), robot="pro")
    assert planned is not None
    document = execute.push_document(pose, planned, "pro")
    assert document["hand"] == "trifingerpro"
    grasp = MujocoGrasp(scenario_from_dict(json.loads(json.dumps(document))))
    m, plant = grasp.model, grasp.plant
    data = mujoco.MjData(m)
    data.qpos[: plant.nq] = grasp.q0
    mujoco.mj_forward(m, data)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, full)
    pin_data = plant.model.createData()
    import pinocchio as pin

    ours = pin.crba(plant.model, pin_data, np.asarray(grasp.q0, dtype=float))
    ours = np.triu(ours) + np.triu(ours, 1).T
    assert np.allclose(full[: plant.nq, : plant.nq], ours, atol=1e-12)
    assert not m.dof_damping[: plant.nq].any() and not m.dof_frictionloss[: plant.nq].any()
    assert not m.jnt_limited[: plant.nq].any()
    assert np.allclose(grasp.limits.effort, 0.396)
    pin.framesForwardKinematics(plant.model, pin_data, np.asarray(grasp.q0, dtype=float))
    for k, fid in enumerate(plant.tip_frame_ids):
        tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"multifinger_tip_{k}")
        assert np.allclose(data.geom_xpos[tip], pin_data.oMf[fid].translation, atol=1e-12)
    cube = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "multifinger_object")
    # the contact distance is the 10 mm tip's: the cube grown by it less the point tip's size
    assert np.allclose(m.geom_size[cube] + m.geom_size[tip][0], CUBE_EDGE / 2 + 0.010, atol=1e-9)
    # the push in both engines: the same move within 10 mm (the Edu test's tolerance)
    stage = run_mujoco_stage(document)
    assert stage.diverged_at is None and math.degrees(execute.tilt(stage.end)) < 2.0
    moved = np.array(stage.end.position) - np.array(stage.start.position)
    _, result = execute.run_stage(document)
    ours_moved = result.objects.position[-1] - result.objects.position[0]
    assert np.linalg.norm(ours_moved[:2]) > 0.03  # it did push
    assert np.linalg.norm(moved - ours_moved) < 0.01
    assert _angle_deg(moved[:2], ours_moved[:2]) < 10.0
