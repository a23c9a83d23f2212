"""One conformance suite for every plant of the closed-loop driver (simulation/driver.py).

Each test runs the same scenario, controller and stages over Pinocchio's plant
and MuJoCo's (``MujocoGrasp.simulator()``) and checks what the driver promises
for any plant: the motors saturate and the joints stop (the limit stage), the
sensor faults reach the controller (the sensing stage), pushes reach the object
and the object's momentum balances the logged contact forces, a run in chunks
or restored from a saved state equals the whole run bit for bit (one process),
and a plant that blows up is reported as a divergence at its step. The
lockstep batch of grasp runs (``BatchPinocchioPlant``) passes the checks that
apply to whole runs (it refuses sensors and runs whole runs only).
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from multifinger.control.controller import Controller
from multifinger.exceptions import SimulationDivergedError
from multifinger.scenarios import scenario
from multifinger.simulation import SimState
from multifinger.simulation.plants import PinocchioPlant, Plant

pytest.importorskip("mujoco")
from multifinger.crosscheck import MujocoGrasp
from multifinger.crosscheck.mujoco_plant import MujocoPlant

PLANTS = ["pinocchio", "mujoco"]
PUSH = {"start": 0.1, "duration": 0.1, "force": [0.3, 0.0, 0.0]}
BASE = {"duration": 0.3, "disturbance": [PUSH], "grasp.waypoints": []}


def build(kind: str, overrides: dict | None = None):
    """The scenario's closed loop over plant ``kind`` and its start angles."""
    sc = scenario("tripod-hold", {**BASE, **(overrides or {})})
    if kind == "pinocchio":
        sim, q0 = sc.build()
        return sc, sim, q0
    grasp = MujocoGrasp(sc)
    return sc, grasp.simulator(), grasp.q0


@pytest.fixture(scope="module", params=PLANTS)
def whole(request):
    """Each plant's whole 0.3 s run (a push from 0.1 s to 0.2 s)."""
    sc, sim, q0 = build(request.param)
    return request.param, sc, sim.run(sc.duration, q0)


def test_each_plant_is_a_plant():
    for kind, cls in (("pinocchio", PinocchioPlant), ("mujoco", MujocoPlant)):
        _, sim, _ = build(kind)
        assert isinstance(sim.physics, cls) and isinstance(sim.physics, Plant)


def test_the_grasp_holds_and_the_fingertips_carry_the_weight(whole):
    """At rest (before the push), the fingertips' forces carry m g: the plant's statics."""
    kind, sc, run = whole
    still = run.t < 0.1
    weight = sc.object.mass * 9.81
    lift = -run.contact_force[still].sum(axis=1)[:, 1]  # the object's weight is along -y
    assert np.abs(-lift.mean() - weight) < 0.03 * weight, (kind, lift.mean())
    assert np.linalg.norm(run.objects.position[-1] - run.objects.position[0]) < 5e-3


def test_pushes_reach_the_object_and_its_momentum_balances_the_logged_forces(whole):
    """m Δv over the push equals ∫ (Σ F + m g + push) dt: the push is in, the forces are real."""
    kind, sc, run = whole
    m, dt = sc.object.mass, sc.dt
    g = np.array([0.0, -9.81, 0.0])
    a, b = round(0.08 / dt), round(0.25 / dt)
    push = np.zeros((len(run.t), 3))
    on = (run.t >= PUSH["start"] - 1e-12) & (run.t < PUSH["start"] + PUSH["duration"] - 1e-12)
    push[on] = PUSH["force"]
    total = run.contact_force.sum(axis=1) + m * g + push
    # MuJoCo reads the forces solved over the step before the sample; ours, over the step after
    window = slice(a + 1, b + 1) if kind == "mujoco" else slice(a, b)
    impulse = total[window].sum(axis=0) * dt
    change = m * (run.objects.velocity[b] - run.objects.velocity[a])
    assert np.linalg.norm(change - impulse) < 0.1 * 0.3 * 0.1, (kind, change, impulse)
    # and the push moved it: the balance is not zero = zero
    assert np.abs(run.objects.position[b, 0] - run.objects.position[a, 0]) > 1e-5


def test_the_motors_saturate_and_the_joints_stop():
    """The logged (motor) torque is the command clipped; a joint beyond its end is pushed back."""
    for kind in PLANTS:
        _, sim, q0 = build(kind)
        effort = np.full(sim.plant.nq, 0.004)
        sim.limits = dataclasses.replace(sim.limits, effort=effort)
        run = sim.run(0.02, q0)
        assert np.array_equal(run.tau, np.clip(run.tau_command, -effort, effort)), kind
        assert (np.abs(run.tau_command) > effort).any(), kind  # the limit mattered
        ends = {}
        for stop in (False, True):
            _, sim, q0 = build(kind)
            upper = sim.limits.upper.copy()
            if stop:
                upper[2] = q0[2] - 0.03  # the first distal joint starts 30 mrad beyond its end
            sim.limits = dataclasses.replace(sim.limits, upper=upper)
            ends[stop] = sim.run(0.05, q0).q[-1, 2]
        end = q0[2] - 0.03
        assert ends[False] > end + 0.015, (kind, ends)  # free, it settles 10 mrad lower only
        assert ends[True] < end + 2e-3, (kind, ends)  # the stop spring brings it to its end


def test_sensor_faults_reach_the_controller_on_every_plant():
    """Quantised, biased readings: multiples of the step, and at t = 0 the true force's."""
    step, bias = 0.01, np.array([0.02, 0.0, 0.0])
    for kind in PLANTS:
        _, clean, q0 = build(kind)
        truth = clean.run(0.0, q0).measured_force[0]  # what a perfect sensor reads at t = 0
        _, sim, q0 = build(
            kind, {"sensors": {"force_quantization": step, "force_bias": bias.tolist()}}
        )
        run = sim.run(0.05, q0)
        ticks = run.measured_force / step
        assert np.allclose(ticks, np.round(ticks), atol=1e-9), kind
        assert np.array_equal(run.measured_force[0], step * np.round((truth + bias) / step)), kind
        assert not np.array_equal(run.measured_force, run.contact_force), kind


def _equal(a, b) -> None:
    for name in ("t", "q", "v", "tau", "contact_force", "measured_force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.objects.position, b.objects.position)


def _joined(parts):
    from multifinger.simulation.simulator import _joined as join

    return join(parts, 1)


def test_chunks_and_restored_states_equal_the_whole_run(whole):
    """Cut anywhere, restored into a fresh loop, the run is the whole run, bit for bit."""
    kind, _, full = whole
    n = len(full.t)
    _, sim, q0 = build(kind)
    sim.reset(q0)
    first = sim.record(120)  # inside the push window's start
    saved: SimState = sim.state
    _, other, _ = build(kind)  # a fresh loop, a fresh engine
    other.reset(saved)
    rest = other.record(n - 120)
    _equal(_joined([first, rest]), full)
    if kind == "pinocchio":
        again = pickle.loads(pickle.dumps(sim))
        _equal(_joined([first, again.record(n - 120)]), full)
    else:
        with pytest.raises(TypeError, match="not pickled"):
            pickle.dumps(sim.physics)


class _Runaway(Controller):
    """A controller that commands a torque no motor gives: the plant must blow up."""

    def __init__(self, model):
        self.model = model

    def bind(self, plan, io):
        def kernel(i, out):
            out[:] = 1e12
            return out

        return kernel


def test_a_plant_that_blows_up_is_a_divergence_at_its_step():
    for kind in PLANTS:
        _, sim, q0 = build(kind)
        sim.controller, sim.limits = _Runaway(sim.controller.model), None
        with pytest.raises(SimulationDivergedError) as err:
            sim.run(0.2, q0)
        assert 0 < err.value.step < 64, (kind, err.value)


def test_the_state_after_steps_is_the_recorded_sample(whole):
    """step(k) returns the state a record logs at sample k: joints and object together."""
    kind, _, full = whole
    _, sim, q0 = build(kind)
    sim.reset(q0)
    state = sim.step(37)
    assert np.array_equal(state.q, full.q[37]) and np.array_equal(state.v, full.v[37])
    assert np.array_equal(state.objects[0, :3], full.objects.position[37])


def test_the_lockstep_batch_passes_the_same_checks():
    """``BatchPinocchioPlant`` (simulation/lockstep.py): each run of a batch is checked as above.

    Three tripod-hold runs in one lockstep batch (the suite's push; a heavier
    object; motors limited to 4 mN m): the first carries the weight and its
    momentum balances the logged forces and the push; the third's logged
    torque is its command clipped to the limit, which mattered; and each
    equals its run alone to 1e-9.
    """
    from multifinger.simulation.lockstep import prepare_run, run_prepared

    scenarios = [
        scenario("tripod-hold", BASE),
        scenario("tripod-hold", {**BASE, "object.mass": 0.07}),
        scenario("tripod-hold", {**BASE, "limits.effort": 0.004}),
    ]
    batch = run_prepared([prepare_run(sc, False, k) for k, sc in enumerate(scenarios)])
    first = ("lockstep", scenarios[0], batch[0])
    test_the_grasp_holds_and_the_fingertips_carry_the_weight(first)
    test_pushes_reach_the_object_and_its_momentum_balances_the_logged_forces(first)
    limited = batch[2]
    assert np.array_equal(limited.tau, np.clip(limited.tau_command, -0.004, 0.004))
    assert (np.abs(limited.tau_command) > 0.004).any()
    for sc, run in zip(scenarios, batch, strict=True):
        alone = sc.run()
        for name in ("q", "v", "tau", "contact_force"):
            np.testing.assert_allclose(getattr(run, name), getattr(alone, name), rtol=0, atol=1e-9)
