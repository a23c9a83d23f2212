"""The move-cube push and the staged plan: geometry by hand, physics of a simulated push, replay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from multifinger.exceptions import SpecError
from multifinger.rrc import execute, push
from multifinger.rrc.task import CUBE_EDGE, CUBE_MASS, TORQUE_LIMIT, Goal, Pose
from multifinger.trajectory import JointWaypoints

#: The robot these trials were chosen on (the Edu, where a rim cube is out of most
#: fingers' reach; tests/test_rrc_pro.py has the TriFingerPro's).
EDU = "edu"


def _pose(x: float, y: float, yaw_deg: float = 0.0) -> Pose:
    q = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
    return Pose((x, y, CUBE_EDGE / 2), tuple(float(c) for c in q))


def test_push_direction_by_hand():
    # straight along a face normal: the +x face, pushed along -x by the whole distance
    n, d, stroke = push.push_direction(_pose(0.1, 0.0), np.array([-0.07, 0.0]))
    assert (
        np.allclose(n, [1, 0, 0]) and np.allclose(d, [-1, 0, 0]) and stroke == pytest.approx(0.07)
    )
    # 45 deg off every normal: the inward normal turned by PUSH_CONE towards the goal,
    # the stroke the displacement's projection on it
    u = np.array([-1.0, -1.0]) / math.sqrt(2)
    n, d, stroke = push.push_direction(_pose(0.1, 0.1), 0.1 * u)
    assert math.acos(-n @ d) == pytest.approx(push.PUSH_CONE)
    assert stroke == pytest.approx(0.1 * math.cos(math.pi / 4 - push.PUSH_CONE))
    # within the cone: exactly the displacement; a face-up turn keeps the side normals level
    tilted = Pose(
        (0.1, 0.0, CUBE_EDGE / 2),
        tuple(Rotation.from_euler("xz", [90, 10], degrees=True).as_quat()),
    )
    normals = push.side_normals(tilted)
    assert normals.shape == (4, 3) and np.allclose(normals[:, 2], 0.0)
    n, d, stroke = push.push_direction(tilted, np.array([-0.05, 0.0]))
    assert np.allclose(d, [-1, 0, 0]) and stroke == pytest.approx(0.05)
    assert math.degrees(math.acos(-n @ d)) == pytest.approx(10.0)


def test_joint_waypoints_reach_each_knot_at_rest_and_derivatives_match():
    traj = JointWaypoints((0.0, 1.0), (0.5, 1.5), ((1.0, 0.0), (-1.0, 2.0)))
    for t, k in ((0.5, (1.0, 0.0)), (1.5, (-1.0, 2.0)), (9.0, (-1.0, 2.0)), (-1.0, (0.0, 1.0))):
        q, qd, qdd = traj.at(t)
        assert np.allclose(q, k, atol=1e-15) and np.allclose(qd, 0.0) and np.allclose(qdd, 0.0)
    t = np.linspace(0.01, 1.49, 149)
    h = 1e-6
    q, qd, qdd = traj.sample(t)
    qp, qdp, _ = traj.sample(t + h)
    qm, qdm, _ = traj.sample(t - h)
    assert np.allclose(qd, (qp - qm) / (2 * h), atol=1e-6)
    # the jerk jumps at a knot (t = 0.5): there the central difference is off by ~jerk h
    assert np.allclose(qdd, (qdp - qdm) / (2 * h), atol=1e-3)
    with pytest.raises(SpecError, match="times"):
        JointWaypoints((0.0,), (0.5, 0.5), ((1.0,), (2.0,)))
    with pytest.raises(SpecError, match="knots"):
        JointWaypoints((0.0,), (0.5,), ((1.0, 2.0),))


@pytest.fixture(scope="module")
def pushed():
    """A level-1 trial whose goal is 80 mm inwards: one push, run once for the file."""
    initial = _pose(0.11, 0.0, 5.0)
    goal = Goal(1, Pose((0.03, 0.0, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)))
    ex = execute.execute_trial(1, initial, goal, 15.0, robot=EDU)
    return initial, goal, ex


@pytest.mark.slow
def test_a_push_slides_the_cube_where_planned_within_the_friction_cone(pushed):
    ex = pushed[2]
    assert ex.pushes >= 1 and ex.stages[0]["kind"] == "push"
    stage = ex.stages[0]
    plan = stage["push"]
    # the plant's link capsules are fatter than the meshes (trifinger-lift's note): with
    # them the lower link's capsule meets the face 3 mm before the fingertip does; the
    # same stage with fingertip contacts only shows the fingertip's force, and moves the
    # cube the same way
    doc = {**stage["scenario"], "contact": {**stage["scenario"]["contact"], "links": False}}
    _, result = execute.run_stage(doc)
    with_links = np.array(stage["cube_end"]["position"]) - np.array(stage["cube_start"]["position"])
    o = result.objects
    moved = o.position[-1] - o.position[0]
    # the cube slides along the planned direction (within 10 deg), on the floor, untipped
    d = np.array(plan["direction"])
    assert math.degrees(math.acos(moved @ d / np.linalg.norm(moved))) < 10.0
    assert np.linalg.norm(moved[:2]) > 0.5 * plan["stroke_m"]
    assert np.linalg.norm(moved - with_links) < 5e-3
    assert np.abs(o.position[:, 2] - CUBE_EDGE / 2).max() < 1e-3
    up0 = Rotation.from_quat(o.quaternion[0]).as_matrix()[:, 2]
    ups = Rotation.from_quat(o.quaternion[::50]).as_matrix()[:, :, 2]
    assert np.degrees(np.arccos(np.clip(ups @ up0, -1.0, 1.0))).max() < 2.0  # no tipping
    # while the pushing fingertip touches, it sticks: its force stays inside the friction cone
    k = plan["finger"]
    touching = o.contact_depth[:, k] > 0.0
    assert touching.sum() > 0.5 / (result.t[1] - result.t[0])  # >= 0.5 s of contact
    assert o.contact_sliding[touching, k].mean() < 0.05
    # the cube slid, so the push reached the floor's friction mu m g (1000 N/m contact)
    assert 1000.0 * o.contact_depth[:, k].max() > 0.5 * 9.81 * CUBE_MASS
    # the other fingers never touch; the cube ends at rest; torques within the platform's limit
    others = [j for j in range(3) if j != k]
    assert (o.contact_depth[:, others] <= 0.0).all()
    assert np.linalg.norm(o.velocity[-1]) < execute.REST_SPEED
    assert np.abs(result.tau).max() <= TORQUE_LIMIT + 1e-12
    assert stage["saturated_fraction"] == 0.0


@pytest.mark.slow
def test_pushes_bring_the_cube_to_a_floor_goal_and_a_replay_equals_the_run(pushed):
    _, goal, ex = pushed
    assert goal.evaluate(ex.final).success, ex.final
    # every stage starts where the previous one left the cube
    for a, b in zip(ex.stages, ex.stages[1:]):
        assert b["scenario"]["object"]["position"] == a["cube_end"]["position"] or np.allclose(
            b["scenario"]["object"]["position"], a["cube_end"]["position"], atol=1e-6
        )
    # the plan is data: replayed from its stage documents (JSON-ready), the same run
    import json

    stages = json.loads(json.dumps(ex.stages))
    again = execute.replay(stages)
    assert again.position == ex.final.position and again.quaternion == ex.final.quaternion


def test_push_targets_and_bad_replay():
    goal = Goal(2, Pose((0.0, 0.0, 0.0825), (0.0, 0.0, 0.0, 1.0)))
    assert np.allclose(execute.push_target(2, _pose(0.1, 0.0), goal, EDU), [0, 0])
    far = Goal(3, Pose((0.1, 0.0, 0.05), (0.0, 0.0, 0.0, 1.0)))
    reach = execute.GRASP_RADIUS[EDU]
    assert np.allclose(execute.push_target(3, _pose(0.1, 0.0), far, EDU), [reach, 0])
    assert np.allclose(
        execute.push_target(1, _pose(0.1, 0.0), Goal(1, _pose(0.1, 0.05)), EDU), [0.1, 0.05]
    )
    # the Pro grasps farther out: the same goal is pushed to 90 mm, the goal at 100 mm
    # (out of its grasp's 90 mm) is grasped, not pushed to on the floor
    assert np.allclose(execute.push_target(3, _pose(0.1, 0.0), far, "pro"), [0.09, 0])
    assert not execute.floor_goal(3, far, "pro")
    # a level-3 goal out of the grasp's reach but 10 mm up: pushed to on the floor, where
    # the cube within PUSH_TOLERANCE under it is sqrt(10^2 + 10^2) = 14 mm off (< 2 cm)
    low = Goal(3, Pose((0.1, 0.0, CUBE_EDGE / 2 + 0.01), (0.0, 0.0, 0.0, 1.0)))
    assert execute.floor_goal(3, low, EDU) and not execute.floor_goal(2, Goal(2, low.pose), EDU)
    assert np.allclose(execute.push_target(3, _pose(0.0, 0.1), low, EDU), [0.1, 0.0])
    assert math.hypot(execute.PUSH_TOLERANCE, execute.FLOOR_GOAL_HEIGHT) == pytest.approx(0.02)
    near = Goal(3, Pose((0.05, 0.0, CUBE_EDGE / 2 + 0.01), (0.0, 0.0, 0.0, 1.0)))
    assert not execute.floor_goal(3, near, EDU) and not execute.floor_goal(3, far, EDU)  # grasped
    with pytest.raises(ValueError, match="at least one stage"):
        execute.replay([])


def test_tilt_by_hand():
    for axis, angle, want in (
        ("x", 10.0, 10.0),
        ("y", -30.0, 30.0),
        ("x", 90.0, 0.0),
        ("x", 45.0, 45.0),
    ):
        q = Rotation.from_euler(axis, angle, degrees=True).as_quat()
        pose = Pose((0.0, 0.0, CUBE_EDGE / 2), tuple(float(c) for c in q))
        assert math.degrees(execute.tilt(pose)) == pytest.approx(want, abs=1e-9)
    # a face-up turn then a yaw: still on a face
    assert execute.tilt(_pose(0.0, 0.0, 37.0)) == pytest.approx(0.0, abs=1e-7)


def test_a_link_landing_on_the_cube_is_not_a_clear_path():
    """The distal link's capsule (radius 16.9 mm) around a fingertip 2 mm above the top face."""
    home = push.raised_configuration(EDU)
    cube = _pose(0.0, 0.0)
    centre, rotation = np.array(cube.position), cube.rotation.as_matrix()
    # the raised hand clears a cube at the centre (tips 122 mm up, the top at 65 mm)
    assert push._path_clear(home, home, rotation, centre, centre, robot=EDU)
    top = centre + np.array([0.0, 0.0, CUBE_EDGE / 2 + 0.0095 + 0.002])
    q, miss = push._seek(home, 1, top, EDU)
    assert miss < push.REACH_TOLERANCE
    assert not push._path_clear(home, q, rotation, centre, centre, robot=EDU)
    # the fingertip sphere itself is 2 mm clear: what the check sees is the link's capsule
    assert np.linalg.norm(push.fingertip_centers(q, EDU)[1] - top) < push.REACH_TOLERANCE
    depth = push._link_contacts(q, centre, rotation, EDU)[0]
    assert depth[3 * 1 + 2] > push.LINK_CLEARANCE
    # and with the cube moved 10 cm away the same move is clear
    away = centre + np.array([0.1, -0.1, 0.0])
    assert push._path_clear(home, home, rotation, away, away, robot=EDU)


def test_a_push_along_the_face_normal_when_the_direct_push_falls_short():
    """Level 1, seed 0, trial 7: the cube 95 mm out on -x, its goal 209 mm away.

    Only finger 0 reaches the face most opposite the goal, and pushing along
    the goal's direction (6 deg off the face's normal) it stops after 54 mm of
    the 209 (its joint limits); straight along the face's normal it strokes
    73 mm, which brings the cube closer: the planner takes that one (the old
    planner found no push at all here).
    """
    cube = Pose((-0.09480248, -0.006771783, 0.0325), (-0.1363386, 0.6938384, 0.1363386, 0.6938384))
    target = np.array([0.08834414, 0.09310377])
    p = np.array(cube.position)
    n0, d0, _ = push.push_direction(cube, target - p[:2])
    assert math.degrees(math.acos(-n0 @ d0)) == pytest.approx(6.0, abs=1.0)
    plan = push.plan_push(cube, target, robot=EDU)
    assert plan is not None and not np.allclose(plan.direction, d0, atol=1e-6)
    n, d = np.array(plan.normal), np.array(plan.direction)
    # a vertical face of the cube, pushed within PUSH_CONE of its inward normal
    assert any(np.allclose(n, m, atol=1e-6) for m in push.side_normals(cube))
    assert np.allclose(d, -n, atol=1e-6) and np.allclose(n, n0, atol=1e-6)
    before = np.linalg.norm(target - p[:2])
    after = np.linalg.norm(target - (p[:2] + plan.stroke * d[:2]))
    assert before - after >= push.MIN_PROGRESS
    # the fingertip touches that face (2 mm pressed in) at the planned contact
    touch = plan.knots[plan.phases.index("touch")]
    tip = push.fingertip_centers(np.array(touch), EDU)[plan.finger]
    assert np.linalg.norm(tip - (np.array(plan.contact) - push.PRESS_DEPTH * n)) < 2e-3
    assert (np.array(plan.contact) - p) @ n == pytest.approx(CUBE_EDGE / 2 + 0.0095, abs=1e-6)


@pytest.mark.slow
def test_a_detour_by_the_centre_where_no_push_gets_closer():
    """Level 1, seed 0, trial 39 after its first push: the cube on the rim (154 mm out),
    its goal 32 mm away along the rim, where no finger reaches a face to push.

    The trial pushes it towards the arena's centre instead (one detour), which a
    finger can (along a face's normal, mostly along the rim: 79 mm, 14 mm
    inwards); from where the simulated push leaves it, a push to the goal exists.
    """
    cube = Pose((0.1247657, 0.08992883, 0.03226946), (-0.2688267, 0.6540124, -0.6540124, 0.2688267))
    goal = Goal(1, Pose((0.1189524, 0.05884495, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)))
    assert push.plan_push(cube, np.array(goal.pose.position[:2]), robot=EDU) is None
    ex = execute.execute_trial(1, cube, goal, 3.75, robot=EDU)  # room for one push only
    assert ex.pushes == 1 and ex.stages[0]["push"]["target"] == [0.0, 0.0]
    start, end = np.array(cube.position[:2]), np.array(ex.final.position[:2])
    assert np.linalg.norm(end) < np.linalg.norm(start) - push.MIN_PROGRESS
    assert push.plan_push(ex.final, np.array(goal.pose.position[:2]), robot=EDU) is not None
    assert execute.tilt(ex.final) < math.radians(1.0) and not ex.tipped


def test_no_detour_for_a_cube_already_within_the_task_tolerance():
    """Level 1, seed 0, trial 49 after three pushes: 10.1 mm from its goal on the rim.

    No finger can push it closer; a detour would take it away from a goal it
    already meets (2 cm), so the trial stops there, a success, with no stage.
    """
    cube = Pose((0.1409321, 0.03575213, 0.03226946), (-0.2637691, 0.9645859, 0.0, 0.0))
    goal = Goal(1, Pose((0.1331578, 0.02923209, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)))
    gap = np.linalg.norm(np.subtract(cube.position[:2], goal.pose.position[:2]))
    assert execute.PUSH_TOLERANCE < gap < 0.02
    assert push.plan_push(cube, np.array(goal.pose.position[:2]), robot=EDU) is None
    ex = execute.execute_trial(1, cube, goal, 15.0, robot=EDU)
    assert ex.pushes == 0 and ex.stages == [] and goal.evaluate(ex.final).success
