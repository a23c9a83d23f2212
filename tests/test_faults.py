"""Model and world uncertainties: per-link masses, the object's believed mass, random pushes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from multifinger import HandModel, preset
from multifinger.exceptions import SpecError
from multifinger.objects.disturbance import RandomPushes
from multifinger.scenarios import MismatchSpec, scenario
from multifinger.simulation.mismatch import with_link_masses


def test_per_link_masses_scale_each_links_contribution_to_m() -> None:
    """M is linear in each link's inertia: scaling link j by (1 + f) adds f times its part."""
    hand = HandModel.from_spec(preset("paper"))
    q = np.array([0.3, 0.5, 0.2, -0.1, 0.4, 0.6])
    m0 = hand.mass_matrix(q)
    for j in range(hand.nq):
        f = np.zeros(hand.nq)
        f[j] = 1.0  # twice as heavy
        mj = with_link_masses(hand, f).mass_matrix(q) - m0  # link j's part of M
        f[j] = 0.25
        assert np.allclose(with_link_masses(hand, f).mass_matrix(q) - m0, 0.25 * mj, atol=1e-15)
        assert np.abs(mj).max() > 0
    with pytest.raises(SpecError, match=r"link_mass_fractions .* one fraction per joint \(6\)"):
        with_link_masses(hand, [0.1])


def test_link_mass_mismatch_reaches_the_controller_only() -> None:
    sc = dataclasses.replace(scenario("paper-test1-step"), duration=0.3)
    off = dataclasses.replace(sc, mismatch=MismatchSpec(link_mass_fractions=(0.5, 0, 0, 0, 0, 0)))
    sim, _ = off.build()
    assert sim.controller.model is not sim.plant
    q = np.zeros(6)
    assert sim.controller.model.mass_matrix(q)[0, 0] > sim.plant.mass_matrix(q)[0, 0]
    exact, wrong = sc.run(), off.run()
    assert not np.allclose(exact.q, wrong.q)  # the joint error no longer obeys eq. (35) exactly


def test_an_object_heavier_than_believed_sags_by_the_missing_weight() -> None:
    """The object PD pays the missing weight with position error: dm g / (m k_p)."""
    sc = dataclasses.replace(scenario("tripod-hold"), duration=1.0, disturbance=())
    sc = dataclasses.replace(sc, grasp=dataclasses.replace(sc.grasp, waypoints=()))
    belief = dataclasses.replace(sc, grasp=dataclasses.replace(sc.grasp, object_mass=0.04))
    sag = belief.run().objects.position[-1, 1] - sc.run().objects.position[-1, 1]
    predicted = -0.01 * 9.81 / (0.04 * sc.grasp.kp)  # 10 g missing, believed 40 g
    assert sag < 0 and sag == pytest.approx(predicted, rel=0.35)  # the finger loops carry part


def test_random_pushes_are_seeded_and_horizontal_when_asked() -> None:
    g = np.array([0.0, -9.81, 0.0])
    pushes = RandomPushes(
        count=20,
        magnitude_low=0.1,
        magnitude_high=0.3,
        duration=0.05,
        start=0.5,
        end=3.0,
        direction="horizontal",
        seed=4,
    )
    a, b = pushes.draw(g), pushes.draw(g)
    assert a == b and len(a) == 20
    forces = np.array([d.force for d in a])
    assert np.allclose(forces[:, 1], 0.0, atol=1e-15)  # perpendicular to gravity
    assert np.all((np.linalg.norm(forces, axis=1) >= 0.1) & (np.linalg.norm(forces, axis=1) <= 0.3))
    assert all(0.5 <= d.start and d.start + d.duration <= 3.0 for d in a)
    assert dataclasses.replace(pushes, seed=5).draw(g) != a


def test_random_pushes_move_the_held_object() -> None:
    sc = dataclasses.replace(scenario("tripod-hold"), duration=1.0, disturbance=())
    sc = dataclasses.replace(sc, grasp=dataclasses.replace(sc.grasp, waypoints=()))
    pushed = dataclasses.replace(
        sc,
        random_pushes=RandomPushes(
            count=2, magnitude_low=0.3, magnitude_high=0.3, duration=0.1, start=0.2, end=0.8, seed=1
        ),
    )
    calm, moved = sc.summary(sc.run()), pushed.summary(pushed.run())
    assert moved["object"]["max_position_error_mm"] > 3 * calm["object"]["max_position_error_mm"]
    assert not moved["object"]["dropped"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"count": 0}, r"count = 0"),
        ({"magnitude_low": 1.0, "magnitude_high": 0.5}, r"magnitude_high"),
        ({"direction": "up"}, r"direction = 'up'"),
        ({"start": 0.0, "end": 0.05, "duration": 0.1}, r"end = 0.05"),
    ],
)
def test_bad_random_pushes_name_the_field(kwargs, match) -> None:
    with pytest.raises(SpecError, match=match):
        RandomPushes(**kwargs)
