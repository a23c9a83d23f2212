"""The GA's fitness functions: each term against a hand-computed truth, penalties, registry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from multifinger import metrics
from multifinger.exceptions import SpecError
from multifinger.scenarios import scenario
from multifinger.tuning.evaluate import evaluate_impedance
from multifinger.tuning.fitness import (
    FITNESS_FUNCTIONS,
    PENALTY,
    ContactSafetyFitness,
    ContactSafetyWeights,
    Eq75Fitness,
    FitnessWeights,
    contact_penalty,
    contact_safety_score,
    contact_terms,
    divergence_penalty,
    drop_penalty,
    fitness_function,
    run_contact_terms,
    unstable_penalty,
)

# --------------------------------------------------------------------------- synthetic contact

#: Sampling of the synthetic series: 4 ms, so that t_c = 0.525 s falls between samples.
DT = 0.004
T = np.round(np.arange(0.0, 1.0 + DT / 2, DT), 12)


def _approach(t: np.ndarray = T) -> dict[str, np.ndarray]:
    """A fingertip closing at u = 0.03 - 0.02 t [m/s] that touches at t_c = 0.525 s.

    After contact the force rises linearly to 1.3 N at 0.6 s, falls linearly
    to 1.0 N at 0.9 s (1 N/s) and stays there: overshoot 30 %, and the 2 %
    band (1.02 N) is entered for good at t = 0.88 s.
    """
    gap = 0.0105 - 0.02 * t  # [m], 0 at 0.525 s
    closing = 0.03 - 0.02 * t  # [m/s], 19.5 mm/s at 0.525 s
    rel = np.tile([0.03, 0.04, 0.0], (len(t), 1))  # 50 mm/s
    force = np.interp(t, [0.0, 0.525, 0.6, 0.9, 1.0], [0.0, 0.0, 1.3, 1.0, 1.0])
    return {"t": t, "gap": gap, "closing_speed": closing, "relative_velocity": rel, "force": force}


def test_contact_terms_of_a_hand_computed_approach() -> None:
    tm = contact_terms(**_approach())
    assert tm.contact_time_s == pytest.approx(0.525, abs=1e-12)
    assert tm.impact_speed_mm_s == pytest.approx(19.5, abs=1e-9)
    assert tm.contact_speed_mm_s == pytest.approx(50.0, abs=1e-9)
    assert tm.settled_force_n == pytest.approx(1.0, abs=1e-12)
    assert tm.peak_force_n == pytest.approx(1.3, abs=1e-12)
    assert tm.overshoot_pct == pytest.approx(30.0, abs=1e-9)
    assert tm.settling_s == pytest.approx(0.88, abs=1e-9)  # from the run's start
    assert tm.held and tm.closest_gap_mm == 0.0
    # J = 0.1 * 19.5 + 0.01 * 30 + 1 * 0.88 with the default weights
    score = contact_safety_score([tm], 1.0, ContactSafetyWeights())
    assert score == pytest.approx(1.95 + 0.30 + 0.88, abs=1e-9)
    w = ContactSafetyWeights(impact_speed=0.0, overshoot=1.0, settling=0.0)
    assert contact_safety_score([tm], 1.0, w) == pytest.approx(30.0)


def test_the_worst_fingertip_counts_for_each_term() -> None:
    slow = _approach()
    slow["closing_speed"] = slow["closing_speed"] / 2  # 9.75 mm/s, 30 % overshoot, 0.88 s
    fast = _approach()
    fast["closing_speed"] = 2 * fast["closing_speed"]  # 39 mm/s, a force without overshoot
    fast["force"] = np.interp(T, [0.0, 0.525, 0.6, 1.0], [0.0, 0.0, 1.0, 1.0])
    b, c = contact_terms(**slow), contact_terms(**fast)
    assert b.impact_speed_mm_s == pytest.approx(9.75) and c.impact_speed_mm_s == pytest.approx(39)
    # the ramp reaches 0.98 N, the band's lower edge, 0.0015 s before 0.6 s
    assert c.overshoot_pct == 0.0 and c.settling_s == pytest.approx(0.6 - 0.0015)
    score = contact_safety_score([b, c], 1.0, ContactSafetyWeights())
    assert score == pytest.approx(0.1 * 39.0 + 0.01 * 30.0 + 0.88)
    assert contact_safety_score([c], 1.0, ContactSafetyWeights()) == pytest.approx(3.9 + 0.5985)


def test_a_run_starting_in_contact_has_its_first_sample_as_contact() -> None:
    s = _approach()
    s["gap"] = s["gap"] - 0.02  # touching from t = 0
    s["force"] = np.interp(T, [0.0, 0.1, 1.0], [1.0, 1.1, 1.0])
    tm = contact_terms(**s)
    assert tm.contact_time_s == 0.0
    assert tm.impact_speed_mm_s == pytest.approx(30.0)  # u(0) = 0.03 m/s
    s["closing_speed"] = -s["closing_speed"]  # moving away: no impact
    assert contact_terms(**s).impact_speed_mm_s == 0.0


def test_an_unsettled_force_counts_the_whole_run() -> None:
    s = _approach()
    s["force"] = np.where(T > 0.525, 1.0 + 0.1 * np.sin(2 * np.pi * 20 * T + 0.3), 0.0)
    s["force"][-1] = 1.1  # outside the band at the last sample: not settled
    tm = contact_terms(**s)
    assert tm.held and tm.settling_s == math.inf
    assert contact_safety_score([tm], 1.0, ContactSafetyWeights(0.0, 0.0, 1.0)) == 1.0
    s["force"][T >= 0.95] = 1.0  # a calm end: settled after the last excursion
    tm = contact_terms(**s)
    assert tm.settled_force_n == 1.0
    k = int(np.flatnonzero(np.abs(s["force"] - 1.0) > 0.02)[-1])
    assert T[k] < tm.settling_s <= T[k + 1] <= 0.95


def test_no_contact_and_a_lost_contact_are_penalised_by_the_closest_approach() -> None:
    s = _approach()
    s["gap"] = 0.002 + 0.01 * (T - 0.5) ** 2  # closest: 2 mm at t = 0.5
    s["force"] = np.zeros_like(T)
    miss = contact_terms(**s)
    assert not miss.held and miss.contact_time_s == math.inf
    assert miss.closest_gap_mm == pytest.approx(2.0)
    score = contact_safety_score([miss], 1.0, ContactSafetyWeights())
    assert score == contact_penalty(2.0) == pytest.approx(PENALTY * (0.5 + 0.5 * 2 / 3))
    lost = _approach()
    lost["force"] = np.interp(T, [0.0, 0.525, 0.6, 0.8, 1.0], [0, 0, 1.0, 0.0, 0.0])
    tm = contact_terms(**lost)
    assert not tm.held and tm.closest_gap_mm == 0.0
    held = contact_terms(**_approach())
    assert contact_safety_score([held, tm], 1.0, ContactSafetyWeights()) == 0.5 * PENALTY


# --------------------------------------------------------------------------- penalties


def test_penalty_bands_are_ordered_and_graded() -> None:
    assert drop_penalty(0.0, 2.0) == PENALTY and drop_penalty(2.0, 2.0) == PENALTY / 2
    assert drop_penalty(1.0, 2.0) == pytest.approx(0.75 * PENALTY)
    assert drop_penalty(math.nan, 2.0) == PENALTY
    assert contact_penalty(0.0) == PENALTY / 2 < contact_penalty(1.0) < contact_penalty(10.0)
    assert contact_penalty(math.inf) == contact_penalty(math.nan) == PENALTY
    assert max(drop_penalty(0.0, 1.0), contact_penalty(1e9)) <= divergence_penalty(1.0, 1.0)
    assert divergence_penalty(0.0, 1.0) < unstable_penalty(0.0)


# --------------------------------------------------------------------------- registry, weights


def test_fitness_functions_are_registered_by_name_with_their_weights() -> None:
    assert {"eq75", "contact-safety"} <= set(FITNESS_FUNCTIONS)
    assert fitness_function("eq75") == Eq75Fitness(FitnessWeights())
    f = fitness_function("contact-safety", {"settling": 2.0})
    assert isinstance(f, ContactSafetyFitness)
    assert f.weights == ContactSafetyWeights(settling=2.0)
    assert f != ContactSafetyFitness() and f == ContactSafetyFitness({"settling": 2.0})
    assert f.describe() == {
        "name": "contact-safety",
        "weights": {"impact_speed": 0.1, "overshoot": 0.01, "settling": 2.0},
    }


@pytest.mark.parametrize(
    ("name", "weights", "match"),
    [
        ("eq-75", None, r"fitness = 'eq-75' is invalid: must be a fitness function: one of "),
        ("contact-safety", {"speed": 1.0}, r"weights\.speed .*impact_speed, overshoot, settling"),
        ("contact-safety", {"overshoot": -1.0}, r"weights\.overshoot = -1\.0 .*>= 0"),
        ("contact-safety", FitnessWeights(), r"weights = .*ContactSafetyWeights or a mapping"),
    ],
)
def test_bad_fitness_names_and_weights_are_spec_errors(name, weights, match) -> None:
    with pytest.raises(SpecError, match=match):
        fitness_function(name, weights)


# --------------------------------------------------------------------------- on simulated runs


@pytest.fixture(scope="module")
def test2_run():
    sc = scenario("paper-test2")
    return sc, sc.run()


def test_the_contact_plane_reproduces_the_test2_metrics(test2_run) -> None:
    """First contact and contact speed are docs/control.md's Test 2 metrics."""
    sc, r = test2_run
    tm = run_contact_terms(sc, r)["f1_tip"]
    target = np.array(sc.reference.targets[0].position)
    obj = np.array(sc.contact.anchors["f1_tip"])
    x, xd = r.tip_positions[:, 0], r.tip_velocities[:, 0]
    assert tm.contact_time_s == pytest.approx(metrics.contact_time(r.t, x, obj, target), abs=1e-12)
    speed = metrics.contact_speed(r.t, x, xd, obj, target) * 1e3
    assert tm.contact_speed_mm_s == pytest.approx(speed, rel=1e-12)
    n = (target - obj) / np.linalg.norm(target - obj)
    v_c = [np.interp(tm.contact_time_s, r.t, xd[:, j]) for j in range(3)]
    assert tm.impact_speed_mm_s == pytest.approx(1e3 * float(np.dot(v_c, n)), rel=1e-12)
    after = r.t >= tm.contact_time_s
    overshoot = metrics.force_overshoot_pct(r.t[after], r.contact_force[after, 0])
    assert tm.overshoot_pct == pytest.approx(overshoot, rel=1e-9, abs=1e-12)


def test_the_sphere_contact_begins_with_the_first_force() -> None:
    sc = dataclasses.replace(scenario("tripod-grasp"), duration=1.2)
    r = sc.run()
    terms = run_contact_terms(sc, r)
    assert set(terms) == {"f1_tip", "f2_tip", "f3_tip"}
    for i, frame in enumerate(r.tip_frames):
        k = int(np.argmax(np.linalg.norm(r.contact_force[:, i], axis=1) > 0.0))
        assert r.t[k - 1] < terms[frame].contact_time_s <= r.t[k]
        assert terms[frame].held


def test_a_free_object_contact_uses_the_logged_depth() -> None:
    sc = dataclasses.replace(scenario("tripod-hold"), duration=0.3)
    r = sc.run()
    terms = run_contact_terms(sc, r)
    assert r.objects is not None and (r.objects.contact_depth[0] > 0).all()
    for tm in terms.values():  # the fingertips start 0.5 mm deep, at rest
        assert tm.contact_time_s == 0.0 and tm.impact_speed_mm_s == 0.0 and tm.held


def test_batched_contact_safety_equals_single_runs() -> None:
    rows = np.array([[1.8089, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.3, 0.2, 2.0, 0.5]])
    fitness = ContactSafetyFitness()
    for name, duration in (("paper-test2", 1.5), ("tripod-grasp", 1.2)):
        sc = dataclasses.replace(scenario(name), duration=duration)
        batched = evaluate_impedance(sc, rows, fitness)
        single = evaluate_impedance(sc, rows, fitness, batched=False)
        np.testing.assert_allclose(batched[0], single[0], rtol=1e-9)
        assert batched[1] == single[1]


def test_contact_safety_refuses_a_scenario_without_a_measurable_contact() -> None:
    with pytest.raises(SpecError, match=r"contact = None .*contact-safety needs a contact"):
        ContactSafetyFitness().check(scenario("paper-test1-step"))
    for measurable in ("paper-test2", "tripod-hold"):  # a contact plane; a free object
        assert ContactSafetyFitness().check(scenario(measurable)) is None
