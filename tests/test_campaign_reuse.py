"""A campaign chunk's shared hand models and undiagnosed failures give the same runs.

:func:`multifinger.robustness.run_chunk` runs its cases inside
:func:`~multifinger.model.reuse.reusing_models` (each hand and its link
capsules built once per chunk) and
:func:`~multifinger.control.grasp_controller.counting_failures_only` (no
linear-program diagnosis of the first allocation failure). Both must leave
every run as it is: the truth here is the same cases run one by one, each
with its own freshly built hand and the diagnosis on.
"""

from __future__ import annotations

import numpy as np
import pytest

from multifinger.control.grasp_controller import counting_failures_only
from multifinger.model import resolve_hand
from multifinger.model.reuse import reused, reusing, reusing_models
from multifinger.objects.body_state import quaternion_to_rotation, quaternions_to_rotations
from multifinger.robustness import prepare, run_trial
from multifinger.robustness.campaign import run_chunk
from multifinger.scenarios import scenario

VARY = ("contact.friction=0.2:0.9", "object.mass=0.02:0.2")
#: Seed-0 trials of the docs' campaign: held (0), dropped after allocation failures
#: (2, 5; with tripod-hold's synthesized grasp no drop of the first 48 trials at
#: 0.25 s comes without failures), refused by its checks is not among them.
CASES = (0, 2, 5)


@pytest.fixture(scope="module")
def campaign():
    sc = scenario("tripod-hold", {"duration": 0.25})
    return prepare(sc, 8, VARY, seed=0)


def _numbers(entry: dict) -> dict:
    return {k: v for k, v in entry.items() if k not in ("wall_s", "cpu_s")}


def test_chunk_equals_cases_run_alone(campaign):
    alone = [run_trial(campaign, c) for c in CASES]  # fresh hands, first failure diagnosed
    chunk = run_chunk(campaign, CASES)
    assert [_numbers(e) for e in chunk] == [_numbers(e) for e in alone]
    # the cases cover what the contexts change: a held run, a drop, allocation failures
    assert any(e["status"] == "ok" and not e["dropped"] for e in alone)
    assert any(e["dropped"] and e["allocation_failures"] > 0 for e in alone)
    assert not reusing()  # the chunk's cache is gone with it


def test_failures_counted_not_diagnosed(campaign):
    sc = campaign.variant(5)
    diagnosed = sc.run()
    with counting_failures_only():
        counted = sc.run()
    a, b = diagnosed.metadata["allocation"], counted.metadata["allocation"]
    assert a["failures"] == b["failures"] > 0
    assert a["fallbacks"] == b["fallbacks"]
    assert "diagnose=False" in b["first_error"] and "diagnose=False" not in a["first_error"]
    np.testing.assert_array_equal(counted.q, diagnosed.q)
    np.testing.assert_array_equal(counted.contact_force, diagnosed.contact_force)


def test_reused_hand_is_built_once_and_only_inside():
    outside = resolve_hand("three"), resolve_hand("three")
    assert outside[0] is not outside[1]
    with reusing_models():
        first = resolve_hand("three")
        assert resolve_hand("three") is first
        assert resolve_hand("three", gravity=1.62) is not first  # other arguments: another hand
        with reusing_models():  # nested: the outer cache
            assert resolve_hand("three") is first
    assert resolve_hand("three") is not first


def test_reused_entry_belongs_to_its_owner():
    built = []
    with reusing_models():
        a, b = object(), object()
        x = reused("k", lambda: built.append(1) or "x", owner=a)
        assert reused("k", lambda: "other", owner=a) == x
        assert reused("k", lambda: built.append(1) or "y", owner=b) == "y"  # another owner
    assert built == [1, 1]


def test_quaternions_to_rotations():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = quaternions_to_rotations(q)
    # independent truth: R v = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    v = rng.normal(size=(500, 3))
    u, w = q[:, :3], q[:, 3:]
    uv = np.cross(u, v)
    expected = v + 2.0 * w * uv + 2.0 * np.cross(u, uv)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", r, v), expected, atol=1e-12)
    np.testing.assert_allclose(
        r @ np.transpose(r, (0, 2, 1)), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )
    # and the per-sample Pinocchio call's matrices, exactly (same arithmetic)
    assert np.array_equal(r, np.array([quaternion_to_rotation(x) for x in q]))
