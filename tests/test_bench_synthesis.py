"""benchmarks/bench_synthesis.py's independent refusal check (its collision part).

The check decides whether a refusal of the synthesis is backed by evidence,
so it must agree with the synthesis on a grasp the synthesis returns (clear)
and see a finger pushed into the object (not clear).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from multifinger.model import resolve_hand
from multifinger.objects import Sphere
from multifinger.synthesis import synthesize
from multifinger.synthesis.candidates import PosedObject

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_synthesis.py"
SPHERE = Sphere(mass=0.05, radius=0.025)
CENTER = np.array([0.0, 0.17, -0.035])  # tripod-hold's sphere


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_synthesis", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_synthesis"] = module
    spec.loader.exec_module(module)
    return module


def test_the_collision_check_agrees_with_a_synthesized_grasp_and_sees_a_finger_inside(bench):
    hand = resolve_hand("three")
    grasp = synthesize(hand, SPHERE, position=CENTER, friction=0.6)
    angles = [grasp.q[hand.finger_slices[k]] for k in range(hand.n_fingers)]
    check = bench._Collisions(hand, PosedObject.at(SPHERE, CENTER), None)
    assert all(check.finger_clear(k, angles[k]) for k in range(3))
    assert all(check.pair_clear(a, angles[a], b, angles[b]) for a, b in ((0, 1), (0, 2), (1, 2)))
    # the sphere moved 8 mm towards finger 0's tip: its distal link is 8 mm deep, beyond the
    # 1 mm the distal capsule may press in
    tip = hand.fingertip_positions(grasp.q)[0]
    toward = (tip - CENTER) / np.linalg.norm(tip - CENTER)
    moved = bench._Collisions(hand, PosedObject.at(SPHERE, CENTER + 0.008 * toward), None)
    assert not moved.finger_clear(0, angles[0])


def test_a_refusal_out_of_reach_is_confirmed_as_no_grasp(bench):
    hand = resolve_hand("three")
    obj = {"shape": "sphere", "radius": 0.02, "mass": 0.05, "position": [0.0, 0.6, 0.0],
           "quaternion": [0.0, 0.0, 0.0, 1.0], "lift": 0.01}  # fmt: skip
    verdict = bench.refusal_check(hand, obj, hand.tip_radii, None)
    assert verdict["confirmed"] and verdict["basis"] == "no grasp"
    assert verdict["reachable"] == [0, 0, 0]


def test_the_reach_sampler_counts_the_fingers_that_follow(bench):
    """The tripod's sphere: every fingertip reaches it (as the synthesis' grasp shows) and
    can follow it 5 mm; none can follow a 30 cm lift (the fingers are 11 cm long)."""
    hand = resolve_hand("three")
    reach = bench.Reach(hand, samples=20_000)
    posed = PosedObject.at(SPHERE, CENTER)
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    assert reach.followers(posed, hand.tip_radii, 0.005 * up) == 3
    assert reach.followers(posed, hand.tip_radii, 0.3 * up) == 0
