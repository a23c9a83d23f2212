"""The whole state in the state: a run in chunks, pickled or restored equals the whole run.

Bit for bit, within this process (tests/README.md): the tripod holds its
sphere with every fault section on (force noise, bias, delay, dropout,
quantisation, encoder noise), the impedance loop, random pushes and a moving
grasp (its IK chained from step to step), so every stateful part of the
closed loop (sensors, random streams, controller memory, the allocator's warm
start, the contact anchors) must carry over.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from multifinger.scenarios import scenario
from multifinger.simulation import SimState, SimulationResult

FAULTS = {
    "duration": 0.4,
    "impedance": {"kf1": 0.005, "kf2": 0.0, "kp": 100.0, "kv": 1.0},
    "noise": {"snr_db": 30.0, "signal_power": 1e-2, "seed": 3},
    "sensors": {
        "force_bias": [0.01, 0.0, -0.02],
        "force_delay": 2,
        "force_dropout": 0.2,
        "force_quantization": 0.001,
        "encoder_position_std": 1e-5,
        "encoder_velocity_std": 1e-4,
        "seed": 5,
    },
    "random_pushes": {
        "count": 2,
        "magnitude_high": 0.2,
        "duration": 0.05,
        "start": 0.05,
        "end": 0.35,
        "seed": 1,
    },
    "disturbance": [],
    # the grasp moves from 0.1 s on: its IK runs every step, chained
    "grasp.waypoints": [{"time": 0.5, "position": [0.0, 0.175, -0.035], "duration": 0.4}],
}


def _build(sc):
    """The scenario's simulator with its force noise (Scenario.run adds it; build does not)."""
    sim, q0 = sc.build()
    sim.noise = sc.noise.resolve(sc.noise.signal_power)
    return sim, q0


@pytest.fixture(scope="module")
def faulty():
    sc = scenario("tripod-hold", FAULTS)
    sim, q0 = _build(sc)
    whole = sim.run(sc.duration, q0)
    return sc, q0, whole


def _series(r: SimulationResult) -> dict[str, np.ndarray]:
    out = {
        f.name: getattr(r, f.name)
        for f in dataclasses.fields(r)
        if isinstance(getattr(r, f.name), np.ndarray)
    }
    for f in dataclasses.fields(r.objects):
        value = getattr(r.objects, f.name)
        if isinstance(value, np.ndarray):
            out[f"objects.{f.name}"] = value
    return out


def _assert_continues(parts: list[SimulationResult], whole: SimulationResult, start: int = 0):
    """The parts, joined, are samples ``start ..`` of the whole run, bit for bit."""
    joined = {k: np.concatenate([_series(p)[k] for p in parts]) for k in _series(whole)}
    for key, value in _series(whole).items():
        assert np.array_equal(joined[key], value[start:]), key


def test_the_faults_are_on_and_matter(faulty) -> None:
    sc, _, whole = faulty
    assert sc.sensors.active and sc.sensors.encoder_noise and sc.noise is not None
    measured, true = whole.measured_force, whole.contact_force
    assert np.abs(measured - true).max() > 1e-3  # the controller sees other forces
    # without the force noise the measurements differ: it is on
    quiet, q0 = sc.build()
    assert not np.array_equal(quiet.run(0.05, q0).measured_force, whole.measured_force[:51])
    moved = whole.objects.position[-1] - whole.objects.position[0]
    assert np.linalg.norm(moved) > 1e-4  # the grasp moved the object


def test_a_run_in_chunks_equals_the_whole_run(faulty) -> None:
    sc, q0, whole = faulty
    sim, _ = _build(sc)
    sim.reset(q0)
    n = len(whole.t)
    sizes = [1, 36, 150, 7]
    parts = [sim.record(k) for k in sizes] + [sim.record(n - sum(sizes))]
    _assert_continues(parts, whole)


def test_steps_planned_ahead_then_a_record_equal_the_whole_run(faulty) -> None:
    """step() plans 1000 steps ahead; a record after 40 steps rewinds the rest."""
    sc, q0, whole = faulty
    sim, _ = _build(sc)
    sim.reset(q0)
    sim.step(25)
    sim.step(15)
    _assert_continues([sim.record(len(whole.t) - 40)], whole, start=40)


def test_a_pickled_simulator_continues_the_run(faulty) -> None:
    sc, q0, whole = faulty
    sim, _ = _build(sc)
    sim.reset(q0)
    first = sim.record(123)
    clone = pickle.loads(pickle.dumps(sim))
    rest = len(whole.t) - 123
    _assert_continues([first, clone.record(rest)], whole)
    _assert_continues([first, sim.record(rest)], whole)


def test_a_saved_state_restored_in_a_new_simulator_continues_the_run(faulty) -> None:
    sc, q0, whole = faulty
    sim, _ = _build(sc)
    sim.reset(q0)
    sim.record(200)
    saved = sim.state
    assert isinstance(saved, SimState) and set(saved.parts) >= {"controller", "sensors", "noise"}
    fresh, _ = _build(sc)  # a new simulator, controller and allocator
    fresh.reset(pickle.loads(pickle.dumps(saved)))
    _assert_continues([fresh.record(len(whole.t) - 200)], whole, start=200)
    # and the state is a copy: continuing the original run does not change it
    before = pickle.dumps(saved)
    sim.record(10)
    assert pickle.dumps(saved) == before


def test_a_restart_from_the_beginning_forgets_the_previous_run(faulty) -> None:
    sc, q0, whole = faulty
    sim, _ = _build(sc)
    sim.run(0.1, q0)
    again = sim.run(sc.duration, q0)
    _assert_continues([again], whole)
