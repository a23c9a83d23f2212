"""TriFinger lifts the RRC cube within its torque limit; a heavier cube or a slippery one drops."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from multifinger.control.object_trajectory import DROP_DISTANCE
from multifinger.scenarios import scenario

LIMIT = 0.396  # [N m]


@pytest.fixture(scope="module")
def lift():
    sc = scenario("trifinger-lift", {"duration": 3.2})  # through the 5 cm lift
    return sc, sc.run()


def test_the_cube_is_lifted_5_cm_within_the_torque_limit(lift) -> None:
    sc, result = lift
    o = result.objects
    assert o.position[-1, 2] - o.position[0, 2] >= 0.049  # from the floor to 0.0825 m
    assert np.abs(result.tau).max() <= LIMIT + 1e-12  # the motors never exceed their limit
    summary = sc.summary(result)
    assert summary["torque"]["limited"] and summary["torque"]["max_abs_Nm"] < LIMIT
    assert not summary["object"]["dropped"]
    assert not result.metadata["allocation"]["released"]
    assert summary["object"]["final_position_error_mm"] < 2.0
    assert summary["allocation"]["failures"] == 0
    sim, _ = sc.build()
    assert np.allclose(sim.limits.effort, LIMIT)


def test_three_times_the_mass_is_reported_as_a_drop() -> None:
    sc = scenario("trifinger-lift", {"duration": 3.2})
    heavy = dataclasses.replace(
        sc,
        object=dataclasses.replace(sc.object, mass=3 * sc.object.mass),
        grasp=dataclasses.replace(sc.grasp, object_mass=sc.object.mass),  # still believes 94 g
    )
    result = heavy.run()
    summary = heavy.summary(result)
    assert summary["object"]["dropped"]
    # the grasp let go when the drop rule fired (the same distance from the target)
    assert result.metadata["allocation"]["released"]
    target = heavy.object_target().sample(result.t)[0]
    far = np.linalg.norm(result.objects.position - target, axis=1)
    assert far.max() > DROP_DISTANCE


def test_friction_too_low_for_the_squeeze_is_reported_as_a_drop() -> None:
    sc = scenario("trifinger-lift", {"duration": 3.2})
    slippery = dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, friction=0.1))
    summary = slippery.summary(slippery.run())
    assert summary["object"]["dropped"]
