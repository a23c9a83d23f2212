"""The built-in grasp scenarios synthesize their grasps: against the hand-computed ones.

Until issue 18 the built-in grasp scenarios carried hand-computed joint
angles; they now give none and synthesize their grasp at load
(multifinger.synthesis.scenario_grasp, docs/synthesis.md). The old angles
are kept here only as the regression comparison: the synthesized grasp
touches with as many fingertips, each on the object's surface at the
contact depth (closed-form geometry), inside the joint limits, and its
Ferrari-Canny epsilon (multifinger.grasp, from the contact geometry alone)
is close to the hand-computed grasp's (pinch-hold, two fingers: epsilon is 0
for both, and its contacts, pinned on the +-x faces, are the hand-computed
grasp's face centres). The verdicts (held, lifted) are
asserted where the scenarios are run: tests/test_grasp_loop.py (tripod,
five-finger, pinch), tests/test_trifinger_lift.py, tests/test_object_trajectory.py
(trifinger-yaw), tests/test_soft_finger.py
and tests/test_crosscheck_mujoco.py (allegro-hold, tripod-hold).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import numpy as np
import pinocchio as pin
import pytest

from conftest import TRIPOD_SYMMETRIC_Q0
from multifinger.exceptions import GraspNotFoundError
from multifinger.grasp import ferrari_canny
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.scenarios import loads_scenario, scenario
from multifinger.synthesis import scenario_grasp

MU = 0.6
DEPTH = 5e-4  # [m], the synthesized contact depth
#: The hand-computed grasps the files carried (q0, or trifinger-lift's reference.final).
HAND_COMPUTED = {
    "tripod-hold": TRIPOD_SYMMETRIC_Q0,
    "five-finger-hold": (1.077503, 1.078774, 1.011496, 1.002923, 1.223581, 1.216158, 1.028586,
                         1.151668, 1.131508, 1.117839, 1.119279, 0.341606, 0.862308, 1.105667,
                         1.095078),
    "allegro-hold": (-0.093925, 1.021690, 0.614886, 0.606389, 1.188018, 0.799654, 0.805696,
                     0.622194, 0.000000, 0.827469, 0.476593, 0.545582, 0.093925, 1.021690,
                     0.614886, 0.606389),
    "trifinger-lift": (-0.07215, 0.486762, -1.338067, -0.156132, 0.662505, -1.403258,
                       -0.094635, 0.587625, -1.375809),
    "pinch-hold": (1.051862, 1.054631, 0.995830, 1.051862, 1.054631, 0.995830),
    "trifinger-yaw": (-0.07215, 0.486762, -1.338067, -0.156132, 0.662505, -1.403258,
                      -0.094635, 0.587625, -1.375809),
}  # fmt: skip
SYNTHESIZED = tuple(HAND_COMPUTED)
#: The synthesized grasp's epsilon at least this fraction of the hand-computed one's
#: (measured: 0.99, 0.88, 0.92, 0.77, and trifinger-yaw's 1.00: its contacts pinned at
#: the hand-computed grasp's face centres; trifinger-lift's seed 3, the first whose tips can
#: follow all four goals, has the larger sigma_min, 0.97 against 0.77).
EPSILON_RATIO = {"tripod-hold": 0.95, "five-finger-hold": 0.85, "allegro-hold": 0.9,
                 "trifinger-lift": 0.75, "trifinger-yaw": 0.99}  # fmt: skip
#: Two-finger grasps have no force closure (epsilon = 0 for both): their contacts,
#: pinned on the faces the hand-computed grasp touches, are compared instead [m].
PINNED_POINTS = {"pinch-hold": 1e-4}


def _document(name: str) -> dict:
    text = (resources.files("multifinger.scenarios") / "data" / f"{name}.toml").read_text()
    return tomllib.loads(text)


def _contacts(sc, q):
    """Tips touching the object at ``q``: (points, inward normals, signed distances of all)."""
    hand = sc.plant()
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, np.asarray(q, dtype=float))
    tips = np.array([data.oMf[f].translation.copy() for f in hand.tip_frame_ids])
    radius = sc.contact.tip_radius or float(hand.tip_radii[0])
    obj = sc.object
    rot = quaternion_to_rotation(np.asarray(obj.quaternion, dtype=float))
    local = (tips - np.asarray(obj.position)) @ rot  # body axes
    if obj.shape == "sphere":  # closed forms: a sphere, an axis-aligned box in body axes
        norm = np.linalg.norm(local, axis=1)
        distance = norm - obj.radius
        normal_local = local / norm[:, None]
    else:
        half = 0.5 * np.asarray(obj.size)
        excess = np.abs(local) - half
        face = np.argmax(excess, axis=1)  # tips outside the box, nearest a face
        distance = excess[np.arange(len(local)), face]
        normal_local = np.zeros_like(local)
        normal_local[np.arange(len(local)), face] = np.sign(local[np.arange(len(local)), face])
    normals = normal_local @ rot.T
    touching = np.abs(distance - (radius - DEPTH)) < 1e-4
    points = tips[touching] - (distance[touching] + 0.0)[:, None] * normals[touching]
    return points, -normals[touching], distance - radius


@pytest.mark.parametrize("name", SYNTHESIZED)
def test_the_file_gives_no_joint_angles(name: str) -> None:
    doc = _document(name)
    assert "q0" not in doc and "reference" not in doc
    assert "object" in doc and "grasp" in doc


def test_pinch_hold_needs_its_contacts_pinned() -> None:
    """Why pinch-hold pins contacts = ["+x", "-x"] (docs/synthesis.md): unpinned, no synthesized
    pinch follows the lift.

    Seed 0 finds one grasp that resists the weight and the push; its tips cannot follow
    the 2 cm lift within the joint limits (reach).
    """
    doc = _document("pinch-hold")
    assert doc["grasp"]["contacts"] == ["+x", "-x"]
    grasp = {k: v for k, v in doc["grasp"].items() if k not in ("fingers", "contacts")}
    with pytest.raises(GraspNotFoundError, match="reach"):
        scenario_grasp.synthesized_scenario({**doc, "grasp": grasp})


@pytest.mark.parametrize("name", SYNTHESIZED)
def test_the_synthesized_grasp_against_the_hand_computed_one(name: str) -> None:
    sc = scenario(name)
    hand = sc.plant()
    q = np.array(sc.reference.final)  # the grasp (with a ground q0 is its pre-grasp)
    assert np.all(q >= hand.model.lowerPositionLimit)
    assert np.all(q <= hand.model.upperPositionLimit)
    points, inward, _ = _contacts(sc, q)
    old_points, old_inward, _ = _contacts(sc, HAND_COMPUTED[name])
    assert len(points) == len(old_points)  # the same grasp type: as many fingertips touch
    center = np.asarray(sc.object.position)
    if name in PINNED_POINTS:  # the hand-computed grasp's face centres, pinned as faces
        np.testing.assert_allclose(points, old_points, rtol=0, atol=PINNED_POINTS[name])
        return
    eps = ferrari_canny(points, inward, MU, center=center)
    eps_old = ferrari_canny(old_points, old_inward, MU, center=center)
    assert eps >= EPSILON_RATIO[name] * eps_old > 0.0
    if sc.ground is not None:  # the pre-grasp: every tip off the object, none below the floor
        _, _, gap = _contacts(sc, sc.q0)
        assert np.all(gap > 5e-3)


def test_a_loaded_grasp_is_kept_for_the_process() -> None:
    """A second load (with other overrides) synthesizes nothing and gets the same grasp."""
    first = scenario("tripod-hold")
    count = len(scenario_grasp._SYNTHESIZED)
    again = scenario("tripod-hold", {"object.mass": 0.07})
    assert len(scenario_grasp._SYNTHESIZED) == count
    assert again.q0 == first.q0 and again.object.mass == 0.07
    # the same document under another name is another key (and not committed): synthesized
    text = (resources.files("multifinger.scenarios") / "data" / "tripod-hold.toml").read_text()
    other = loads_scenario(text.replace('name = "tripod-hold"', 'name = "tripod-copy"'))
    assert len(scenario_grasp._SYNTHESIZED) == count + 1
    np.testing.assert_allclose(other.q0, first.q0, rtol=0, atol=1e-6)  # as committed


def test_a_built_in_loads_its_committed_grasp_without_a_search(monkeypatch) -> None:
    """The committed grasp of a built-in document is used as it is: no synthesis runs."""

    def no_search(*args, **kwargs):
        raise AssertionError("synthesized although the grasp is committed")

    monkeypatch.setattr(scenario_grasp, "_SYNTHESIZED", {})
    monkeypatch.setattr(scenario_grasp, "_synthesized_start", no_search)
    committed = json.loads(scenario_grasp.BUILTIN_GRASPS.read_text(encoding="utf-8"))
    assert sorted(e["scenario"] for e in committed.values()) == sorted(SYNTHESIZED)
    for name in SYNTHESIZED:
        entry = committed[scenario_grasp.document_hash(_document(name))]
        sc = scenario(name)
        assert (
            list(sc.q0) == entry["q0"] and list(sc.reference.final) == entry["reference"]["final"]
        )
    # a changed document is not the committed one: it is searched
    doc = _document("tripod-hold")
    doc["object"]["mass"] = 0.06
    with pytest.raises(AssertionError, match="synthesized although"):
        scenario_grasp.synthesized_scenario(doc)


@pytest.mark.slow
def test_the_committed_grasps_are_what_the_synthesis_finds_now() -> None:
    """Generated and checked fresh (python -m multifinger.synthesis.scenario_grasp): 1e-6 rad."""
    committed = json.loads(scenario_grasp.BUILTIN_GRASPS.read_text(encoding="utf-8"))
    stale = scenario_grasp.grasp_differences(committed, scenario_grasp.builtin_grasps())
    assert stale == [], "stale: python -m multifinger.synthesis.scenario_grasp\n" + "\n".join(stale)
    changed = json.loads(json.dumps(committed))
    entry = next(iter(changed.values()))
    entry["q0"][0] += 1e-5
    assert scenario_grasp.grasp_differences(committed, changed)[0].endswith("rad")
