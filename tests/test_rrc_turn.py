"""The level-4 turn on the floor: the decomposition, a tip, a floor yaw, a replayed plan."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from multifinger.control.contact_phases import ContactPhase
from multifinger.exceptions import SpecError
from multifinger.rrc import turn
from multifinger.rrc.task import CUBE_EDGE, Pose, make_rng, sample_goal, sample_initial_pose

_UP = np.array([0.0, 0.0, 1.0])


def _horizontal_tips(rotation: Rotation) -> list[Rotation]:
    """Every 90 deg tip about a horizontal axis of a cube resting on a face (both senses)."""
    out = []
    for a in rotation.apply(turn.BODY_AXES):
        if abs(a[2]) < 0.5:
            out.append(Rotation.from_rotvec(a * math.pi / 2))
    return out


def _fewest_tips(r0: Rotation, face: int) -> int:
    """Brute force: the fewest 90 deg tips about horizontal edges that put ``face`` up."""
    for n in range(3):
        for seq in itertools.product(range(4), repeat=n):
            r = r0
            for i in seq:
                r = _horizontal_tips(r)[i] * r
            if r.apply(turn.BODY_AXES[face])[2] > 1.0 - 1e-9:
                return n
    raise AssertionError("no sequence of two tips puts the face up")


def test_the_decomposition_recomposes_random_goals_with_the_fewest_tips():
    rng = make_rng(7)
    counts = [0, 0, 0]
    for _ in range(300):
        initial = sample_initial_pose(rng)
        goal = sample_goal(4, rng).pose
        d = turn.decompose(initial, goal)
        # R_goal = R_air R_z(psi) T_k .. T_1 R_0, to rounding
        assert (d.compose(initial).inv() * goal.rotation).magnitude() < 1e-12
        # the face the goal turns nearest the vertical, found independently
        assert d.up_face == int(np.argmax(goal.rotation.apply(turn.BODY_AXES)[:, 2]))
        # tips: each 90 deg about a horizontal axis, as few as any sequence needs
        assert d.n_tips == _fewest_tips(initial.rotation, d.up_face)
        for t in d.tips:
            assert t.magnitude() == pytest.approx(math.pi / 2, abs=1e-12)
            assert abs(t.as_rotvec()[2]) < 1e-12
        after_tips = initial.rotation
        for t in d.tips:
            after_tips = t * after_tips
        up = after_tips.apply(turn.BODY_AXES[d.up_face])
        assert up @ _UP == pytest.approx(1.0, abs=1e-12)  # the tips put the goal's face up
        assert -math.pi < d.yaw <= math.pi
        # the in-air rest only tilts the face up to the goal's: at most arccos(1/sqrt 3)
        assert d.residual.magnitude() <= turn.MAX_RESIDUAL + 1e-12
        tilt = math.acos(np.clip(goal.rotation.apply(turn.BODY_AXES[d.up_face])[2], -1, 1))
        assert d.residual.magnitude() == pytest.approx(tilt, abs=1e-9)
        counts[d.n_tips] += 1
    # a uniformly random goal keeps the face up 1/6 of the time, wants the bottom 1/6
    assert all(c > 25 for c in counts), counts


def test_tips_by_hand_and_bad_faces():
    flat = Pose((0.0, 0.0, CUBE_EDGE / 2))
    # +x up: roll over the bottom edge on the -x side, +90 deg about -y
    t = turn.tip_rotation(flat, 0)
    assert np.allclose(t.as_rotvec(), [0.0, -math.pi / 2, 0.0])
    assert np.allclose(t.apply([1.0, 0.0, 0.0]), _UP)
    with pytest.raises(SpecError, match="side face"):
        turn.tip_rotation(flat, 4)
    # the opposite face through a chosen side face; a bad one is refused, naming it
    goal = Rotation.from_euler("x", 180, degrees=True)
    d = turn.decompose(flat, goal, via=2)
    assert d.n_tips == 2 and d.residual.magnitude() < 1e-12
    assert np.allclose(d.tips[0].apply([0.0, 1.0, 0.0]), _UP)
    with pytest.raises(SpecError, match="via"):
        turn.decompose(flat, goal, via=4)
    # a pure yaw: no tip, no residual
    d = turn.decompose(flat, Rotation.from_euler("z", -100, degrees=True))
    assert d.n_tips == 0 and d.yaw == pytest.approx(math.radians(-100))
    assert d.residual.magnitude() < 1e-12


def test_a_placing_phase_releases_every_finger_onto_the_support_only():
    ph = ContactPhase(1.0, release=(0, 1, 2), place=True)
    assert ph.place and ph.release == (0, 1, 2)
    with pytest.raises(SpecError, match=r"place.*joins none"):
        ContactPhase(1.0, release=(0,), join=(1,), place=True)
    with pytest.raises(SpecError, match="place"):
        ContactPhase(1.0, release=(0,), place="yes")


@pytest.fixture(scope="module")
def turned():
    """A cube near the centre whose goal wants +x up and 60 deg of yaw: a tip, then yaws."""
    start = Pose((0.01, -0.01, CUBE_EDGE / 2))
    tip = turn.tip_rotation(start, 0)
    goal = Pose(
        (0.0, 0.0, 0.07), tuple((Rotation.from_euler("z", 60, degrees=True) * tip).as_quat())
    )
    stages = turn.turn_on_floor(start, goal, 0.0, 30.0, 0.0, hand="trifinger")
    return start, goal, stages


def _pose(record: dict, key: str) -> Pose:
    return Pose.from_dict(record[key])


@pytest.mark.slow
def test_a_tip_stage_puts_the_wanted_face_up_at_rest(turned):
    out = turned[2]
    record = out.stages[0]
    assert record["kind"] == "tip" and out.tips >= 1
    before, after = _pose(record, "cube_start"), _pose(record, "cube_end")
    # +x (body) points up within 2 deg, from the final quaternion alone
    up = after.rotation.apply([1.0, 0.0, 0.0])
    assert math.degrees(math.acos(min(1.0, up[2]))) < 2.0
    # on a face, at rest, where it was (the turn is about its centre, in the air)
    assert abs(after.position[2] - CUBE_EDGE / 2) < 1e-3
    assert np.linalg.norm(np.subtract(after.position[:2], before.position[:2])) < 5e-3
    assert record["end_speed_m_s"] < 1e-3
    # the hand let go: no finger force at the end, torques within the platform's limit
    assert record["max_torque_Nm"] <= 0.396 + 1e-9
    assert record["regrasp"]["check"]["face_error_rad"] < math.radians(2.0)


@pytest.mark.slow
def test_a_floor_yaw_stage_turns_the_cube_by_its_planned_yaw(turned):
    _, goal, out = turned
    yaws = [r for r in out.stages if r["kind"] == "yaw"]
    assert yaws and out.note == ""
    for record in yaws:
        before, after = _pose(record, "cube_start"), _pose(record, "cube_end")
        turned_by = after.rotation * before.rotation.inv()
        planned = record["regrasp"]["angle_rad"] * np.asarray(record["regrasp"]["axis"])
        # about the vertical, by the planned angle within 2 deg; still on its face
        assert np.degrees(np.abs(turned_by.as_rotvec() - planned)).max() < 2.0
        assert turn.up_axis(after) == turn.up_axis(before)
        assert abs(after.position[2] - CUBE_EDGE / 2) < 1e-3
    # the goal's face up and its yaw within the tolerance: only the tilt is left (none here)
    rest = goal.rotation * out.final.rotation.inv()
    assert rest.magnitude() < turn.YAW_TOLERANCE + math.radians(2.0)


@pytest.mark.slow
def test_turn_stages_replayed_from_their_json_equal_the_run(turned):
    from multifinger.rrc.benchmark import dumps
    from multifinger.rrc.execute import replay

    _, _, out = turned
    stages = json.loads(dumps(out.stages))
    final = replay(stages)
    assert final.position == out.final.position
    assert final.quaternion == out.final.quaternion
