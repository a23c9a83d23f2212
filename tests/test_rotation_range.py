"""The rotation range of a grasp: where the quasi-static sweep stops, and why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import symmetric_tripod
from multifinger.control.rotation_range import rotation_range
from multifinger.exceptions import SpecError
from multifinger.scenarios import scenario
from multifinger.scenarios.grasp_range import grasp_rotation_range
from multifinger.trajectory import solve_fingertips


@pytest.fixture(scope="module")
def trifinger():
    return scenario("trifinger-lift")


def test_trifinger_yaw_range_stops_at_a_joint_limit_and_at_the_torque_limit(trifinger) -> None:
    rr = grasp_rotation_range(trifinger, (0, 0, 1), at=4.0, step=math.radians(2.0))
    # the 2020 winners yawed at most 120 deg per grasp; the synthesized grasp spans
    # 38 + 54 deg (the hand-computed one before issue 18: 49 + 76)
    assert math.degrees(rr.span) == pytest.approx(92.0, abs=6.0)
    assert rr.negative.reason == "joint limit" and "upper_joint" in rr.negative.detail
    assert rr.positive.reason == "torque" and "> 0.396 N m" in rr.positive.detail
    assert rr.positive.max_torque <= 0.396  # the angles that passed stay within the limit
    assert rr.negative.angle < 0 < rr.positive.angle


def test_lifting_a_limit_moves_the_stop(trifinger) -> None:
    """Without the torque limit the positive sweep passes its 76 deg stop (causality)."""
    sc = trifinger
    sim, _ = sc.build()
    c = sim.controller
    target = sc.object_target()
    t = np.array([4.0])
    q_plan = sim.reference.sample(t)[0][0]
    p = target.sample(t)[0][0]
    tips = c.model.fingertip_positions(q_plan) + (p - target.position)
    q = solve_fingertips(c.model, q_plan, tips, tolerance=1e-12, iterations=50, strict=False)
    common = dict(
        q=q, position=p, rotation=target.rotation, shape=sc.object.body(), tip_radii=c.tip_radii,
        mass=c.mass, axis=(0, 0, 1), lower=sim.limits.lower, upper=sim.limits.upper,
        step=math.radians(2.0), max_angle=math.radians(100.0),
    )  # fmt: skip
    limited = rotation_range(c.model, c.allocator, effort=sim.limits.effort, **common)
    free = rotation_range(c.model, c.allocator, effort=np.full(c.model.nv, np.inf), **common)
    assert limited.positive.reason == "torque"
    assert free.positive.angle > limited.positive.angle and free.positive.reason != "torque"
    assert free.negative == limited.negative  # the joint limit was first there, torque or not
    with pytest.raises(SpecError, match="axis"):
        rotation_range(
            c.model, c.allocator, effort=sim.limits.effort, **{**common, "axis": (0, 0, 0)}
        )


def test_a_symmetric_grasp_has_a_symmetric_range() -> None:
    """The symmetric tripod's planar fingers follow a tilt about x only 9 deg each way.

    (0.1 mm reach.) The grasp tripod-hold synthesizes is not symmetric (its
    fingers' postures differ): the symmetric one is the hand-computed grasp.
    """
    sc = symmetric_tripod({"disturbance": []})
    rr = grasp_rotation_range(sc, (1, 0, 0), at=0.5, step=math.radians(1.0))
    assert rr.negative.angle == pytest.approx(-rr.positive.angle, abs=1e-12)
    assert rr.positive.reason == "reach"
    assert math.degrees(rr.positive.angle) == pytest.approx(9.0, abs=2.0)


def test_a_pinch_cannot_turn_its_object_about_the_contact_line() -> None:
    """Two point contacts exert no moment about their line: zero range, however free."""
    sc = scenario("pinch-hold")
    rr = grasp_rotation_range(sc, (1, 0, 0), at=1.0)
    assert rr.span == 0.0 and rr.positive.reason == rr.negative.reason == "actuation"
    # about the vertical the same pinch turns until a finger joint reaches its limit
    rr = grasp_rotation_range(sc, (0, 0, 1), at=1.0, step=math.radians(2.0))
    assert rr.positive.reason == "joint limit" and rr.positive.angle > math.radians(10)
