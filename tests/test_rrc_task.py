"""The RRC move-cube task: samplers against the task's ranges, cost by hand, success, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from multifinger.exceptions import ArgumentError, InvalidGoalError, SpecError
from multifinger.rrc import task
from multifinger.rrc.task import Goal, Pose

N = 1000  # samples per statistical check (a fixed seed: the verdicts are reproducible)


def test_the_task_constants() -> None:
    assert task.MAX_CENTRE_RADIUS == pytest.approx(0.13871, abs=1e-5)  # 0.195 - 0.065 sqrt(3)/2
    assert task.CUBE_HALF_DIAGONAL == pytest.approx(0.05629, abs=1e-5)
    assert task.LEVEL2_POSITION == pytest.approx((0.0, 0.0, 0.0825))
    # the six base orientations put six different body axes up
    ups = {
        tuple(np.round(Rotation.from_quat(q).inv().apply([0, 0, 1])).astype(int))
        for q in task.BASE_ORIENTATIONS
    }
    assert ups == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)}


def uniform_in_disk(xy: np.ndarray, radius: float) -> None:
    """KS tests: (r/R)^2 and the polar angle are uniform for points uniform in a disk."""
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.max() <= radius
    assert stats.kstest((r / radius) ** 2, "uniform").pvalue > 0.01
    phi = np.arctan2(xy[:, 1], xy[:, 0])
    assert stats.kstest((phi + math.pi) / (2 * math.pi), "uniform").pvalue > 0.01


def test_initial_poses_rest_on_a_random_face_anywhere_in_the_circle() -> None:
    rng = task.make_rng(1)
    poses = [task.sample_initial_pose(rng) for _ in range(N)]
    p = np.array([x.position for x in poses])
    assert np.all(p[:, 2] == task.MIN_HEIGHT)
    uniform_in_disk(p[:, :2], task.MAX_CENTRE_RADIUS)
    r = Rotation.from_quat([x.quaternion for x in poses]).as_matrix()  # (N, 3, 3)
    # a face is up: the four lowest corners lie on the floor
    z = np.sort(np.einsum("nj,kj->nk", r[:, 2], task.CUBE_CORNERS) + task.MIN_HEIGHT, axis=1)
    np.testing.assert_allclose(z[:, :4], 0.0, atol=1e-12)
    # which body axis points up (the third row of R), against the six base orientations
    bases = Rotation.from_quat(task.BASE_ORIENTATIONS).as_matrix()  # (6, 3, 3)
    face = np.argmax(np.einsum("nj,fj->nf", r[:, 2], bases[:, 2]), axis=1)
    np.testing.assert_allclose(np.einsum("nj,nj->n", r[:, 2], bases[face, 2]), 1.0, atol=1e-12)
    assert stats.chisquare(np.bincount(face, minlength=6)).pvalue > 0.01  # each face 1/6
    # what is left after undoing that face's base orientation is a yaw, uniform in [0, 2 pi)
    yaw = Rotation.from_matrix(r @ np.transpose(bases[face], (0, 2, 1))).as_rotvec()
    np.testing.assert_allclose(yaw[:, :2], 0.0, atol=1e-9)
    assert stats.kstest((yaw[:, 2] % (2 * math.pi)) / (2 * math.pi), "uniform").pvalue > 0.01


def test_level_1_to_3_goals_in_their_ranges() -> None:
    rng = task.make_rng(2)
    one = np.array([task.sample_goal(1, rng).pose.position for _ in range(N)])
    assert np.all(one[:, 2] == task.MIN_HEIGHT)
    uniform_in_disk(one[:, :2], task.MAX_CENTRE_RADIUS)
    two = task.sample_goal(2, rng)
    assert two.pose.position == task.LEVEL2_POSITION and two.pose.quaternion == (0, 0, 0, 1)
    goals = [task.sample_goal(3, rng) for _ in range(N)]
    three = np.array([g.pose.position for g in goals])
    uniform_in_disk(three[:, :2], task.MAX_CENTRE_RADIUS)
    z = (three[:, 2] - task.MIN_HEIGHT) / (task.MAX_HEIGHT - task.MIN_HEIGHT)
    assert z.min() >= 0 and z.max() <= 1
    assert stats.kstest(z, "uniform").pvalue > 0.01
    assert all(g.pose.quaternion == (0, 0, 0, 1) for g in goals)  # orientation ignored


def test_level_4_goals_are_uniform_rotations_with_every_corner_above_the_floor() -> None:
    # (a KS test at p > 0.01 rejects 1 % of seeds of a correct sampler: seed 3 is one,
    # p = 0.003 on the angles; seeds 0-2, 4, 5 give 0.70-0.95)
    rng = task.make_rng(0)
    goals = [task.sample_goal(4, rng) for _ in range(N)]
    p = np.array([g.pose.position for g in goals])
    uniform_in_disk(p[:, :2], task.MAX_CENTRE_RADIUS)
    z = (p[:, 2] - task.CUBE_HALF_DIAGONAL) / (task.MAX_HEIGHT - task.CUBE_HALF_DIAGONAL)
    assert z.min() >= 0 and z.max() <= 1 and stats.kstest(z, "uniform").pvalue > 0.01
    assert min(g.pose.corners()[:, 2].min() for g in goals) >= 0.0
    # Haar measure: the rotation angle has the CDF (theta - sin theta) / pi ...
    angles = np.array([g.pose.rotation.magnitude() for g in goals])
    assert stats.kstest(angles, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.01
    # ... and the mean rotation matrix is zero (each entry has variance 1/3)
    mean = np.mean([g.pose.rotation.as_matrix() for g in goals], axis=0)
    assert np.abs(mean).max() < 4 * math.sqrt(1 / 3 / N)
    # the uniform-angle distribution is rejected by the same test (it can fail)
    assert stats.kstest(angles / math.pi, "uniform").pvalue < 1e-6


def test_the_same_seed_gives_the_same_trials() -> None:
    a, b, c = task.make_rng(7), task.make_rng(7), task.make_rng(8)
    draw = [(task.sample_initial_pose(a), task.sample_goal(4, a)) for _ in range(5)]
    again = [(task.sample_initial_pose(b), task.sample_goal(4, b)) for _ in range(5)]
    other = [(task.sample_initial_pose(c), task.sample_goal(4, c)) for _ in range(5)]
    assert draw == again and draw != other


def test_cost_by_hand() -> None:
    goal = Pose((0.0, 0.0, 0.0825))
    # 3.9 cm sideways, 1 cm up: (0.039 / 0.39 + 0.01 / 0.1) / 2 = 0.1
    actual = Pose((0.039, 0.0, 0.0925))
    assert task.cost(goal, actual, 3) == pytest.approx(0.1, abs=1e-15)
    # the xy distance is Euclidean: (0.03, 0.04) is 5 cm
    assert task.cost(goal, Pose((0.03, -0.04, 0.0825)), 1) == pytest.approx(0.05 / 0.39 / 2)
    # level 4 adds the angle: a 90 deg turn about z costs (0.1 + 0.5) / 2
    turned = Pose(actual.position, tuple(Rotation.from_euler("z", 90, degrees=True).as_quat()))
    assert task.cost(goal, turned, 4) == pytest.approx(0.3, abs=1e-12)
    assert task.cost(goal, turned, 2) == pytest.approx(0.1, abs=1e-15)  # ignored below 4
    # on the goal: zero; q and -q are the same orientation
    q = Rotation.from_euler("xyz", [0.3, 1.0, -2.0]).as_quat()
    assert task.cost(Pose((0.05, 0, 0.07), tuple(q)), Pose((0.05, 0, 0.07), tuple(-q)), 4) < 1e-12
    # 180 deg: the largest rotation term, 1/2 of the cost
    flipped = Pose(goal.position, (1.0, 0.0, 0.0, 0.0))
    assert task.cost(goal, flipped, 4) == pytest.approx(0.5, abs=1e-12)


def test_success_within_2_cm_and_at_level_4_within_0_4_rad() -> None:
    goal = Goal(4, Pose((0.0, 0.0, 0.08), (0.0, 0.0, 0.0, 1.0)))
    near = Pose((0.0, 0.0199, 0.08), tuple(Rotation.from_rotvec([0, 0, 0.39]).as_quat()))
    score = goal.evaluate(near)
    assert score.success and score.position_error == pytest.approx(0.0199)
    assert score.rotation_error == pytest.approx(0.39)
    assert not goal.evaluate(Pose((0.0, 0.0201, 0.08), near.quaternion)).success
    wrong_turn = Pose(near.position, tuple(Rotation.from_rotvec([0, 0, 0.41]).as_quat()))
    assert not goal.evaluate(wrong_turn).success
    assert task.evaluate(goal.pose, wrong_turn, 3).success  # level 3 ignores the orientation


@pytest.mark.parametrize("level", [0, 5, -1, 2.0, "3", True, None])
def test_a_level_out_of_range_names_the_field(level) -> None:
    with pytest.raises(SpecError, match=r"^level = .* must be one of 1, 2, 3, 4"):
        task.sample_goal(level, task.make_rng(0))
    with pytest.raises(SpecError, match=r"^level = "):
        task.cost(Pose((0, 0, 0.05)), Pose((0, 0, 0.05)), level)


def test_goals_outside_the_task_are_refused() -> None:
    with pytest.raises(InvalidGoalError, match=r"goal\.position = .* from the arena's centre"):
        Goal(3, Pose((0.1, 0.1, 0.05)))  # 0.141 m > 0.1387 m
    with pytest.raises(InvalidGoalError, match=r"height 0\.12 m must be in \[0\.0325, 0\.1\]"):
        Goal(3, Pose((0.0, 0.0, 0.12)))
    with pytest.raises(InvalidGoalError, match=r"height 0\.03 m"):
        Goal(1, Pose((0.0, 0.0, 0.03)))
    # 45 deg about x at 4 cm: the lowest edge is 0.0325 sqrt(2) = 46 mm below the centre
    tilted = tuple(Rotation.from_euler("x", 45, degrees=True).as_quat())
    with pytest.raises(InvalidGoalError, match=r"goal\.quaternion = .* mm below the floor") as e:
        Goal(4, Pose((0.0, 0.0, 0.04), tilted))
    assert e.value.position == (0.0, 0.0, 0.04)
    # the same turn high enough is a valid goal
    assert Goal(4, Pose((0.0, 0.0, 0.047), tilted)).level == 4


def test_bad_arguments() -> None:
    with pytest.raises(ArgumentError, match="rng"):
        task.sample_goal(1, np.random.RandomState(0))
    with pytest.raises(ArgumentError, match="seed"):
        task.make_rng(-1)
    with pytest.raises(SpecError, match=r"quaternion = .* norm is 2"):
        Pose((0, 0, 0.05), (0, 0, 0, 2))
    with pytest.raises(SpecError, match=r"position\[2\]"):
        Pose((0, 0, float("nan")))


def test_goals_round_trip_through_json() -> None:
    rng = task.make_rng(4)
    for level in task.LEVELS:
        goal = task.sample_goal(level, rng)
        again = Goal.from_dict(json.loads(json.dumps(goal.as_dict())))
        assert again.level == goal.level
        np.testing.assert_allclose(again.pose.position, goal.pose.position, rtol=0, atol=0)
        np.testing.assert_allclose(again.pose.quaternion, goal.pose.quaternion, atol=1e-15)
    with pytest.raises(SpecError, match=r"^pose = "):
        Goal.from_dict({"level": 1, "position": [0, 0, 0.0325]})
    with pytest.raises(SpecError, match=r"^level = 7"):
        Goal.from_dict({"level": 7, "position": [0, 0, 0.0325], "quaternion": [0, 0, 0, 1]})
    with pytest.raises(InvalidGoalError):
        Goal.from_dict({"level": 1, "position": [0.2, 0, 0.0325], "quaternion": [0, 0, 0, 1]})
