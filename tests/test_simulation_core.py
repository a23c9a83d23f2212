"""The simulation core: explicit state, reset/step/record, and the controller interface."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pinocchio as pin
import pytest

from multifinger.control import ControlIO, Controller, ControlPlan
from multifinger.exceptions import ArgumentError, NotBatchableError, SimulationStateError
from multifinger.scenarios import scenario
from multifinger.simulation import BatchSimulator, ForceNoise, SimState, Simulator


def _sim(name: str = "paper-test2", **changes) -> tuple[Simulator, np.ndarray]:
    return dataclasses.replace(scenario(name), **changes).build()


def test_run_is_reset_then_steps() -> None:
    sim, q0 = _sim()
    result = sim.run(0.4, q0)
    after_run = sim.state
    sim.reset(q0)
    for _ in range(len(result.t)):
        state = sim.step()
    assert state.step == len(result.t) == after_run.step
    assert np.array_equal(state.q, after_run.q) and np.array_equal(state.v, after_run.v)
    assert state.t == pytest.approx(len(result.t) * sim.dt)


@pytest.mark.parametrize("noisy", [False, True])
def test_records_join_without_repeating_a_sample(noisy: bool) -> None:
    sim, q0 = _sim()
    if noisy:
        sim.noise = ForceNoise(20.0, 1e-4, seed=5)
    whole = sim.run(0.5, q0)
    sim.reset(q0)
    first = sim.record(123)
    second = sim.record(len(whole.t) - 123)
    for name in ("t", "q", "v", "tau", "q_ref", "tip_ref", "contact_force", "measured_force"):
        joined = np.concatenate([getattr(first, name), getattr(second, name)])
        assert np.array_equal(joined, getattr(whole, name)), name
    if noisy:  # the noise really is there, and continues across records
        assert not np.array_equal(whole.measured_force, whole.contact_force)


def test_stepping_plans_ahead_in_blocks_like_one_record() -> None:
    """step() plans the reference 1000 steps at a time; the states equal one record's."""
    sim, q0 = _sim(duration=3.0)
    whole = sim.run(2.5, q0)
    sim.reset(q0)
    for k in range(0, len(whole.t), 250):
        state = sim.state
        assert np.array_equal(state.q, whole.q[k]) and np.array_equal(state.v, whole.v[k])
        sim.step(min(250, len(whole.t) - k))


def test_state_survives_pickle_and_reset() -> None:
    sim, q0 = _sim()
    sim.reset(q0)
    sim.step(150)
    saved = sim.state
    clone = pickle.loads(pickle.dumps(sim))
    twin = copy.deepcopy(sim)
    a, b, c = sim.step(200), clone.step(200), twin.step(200)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.q, c.q) and a.step == b.step == 350
    sim.reset(saved)  # back to step 150
    d = sim.step(200)
    assert np.array_equal(a.q, d.q) and np.array_equal(a.v, d.v)
    assert isinstance(saved, SimState) and saved.step == 150


def test_misuse_is_refused() -> None:
    sim, q0 = _sim()
    with pytest.raises(SimulationStateError, match="reset"):
        sim.step()
    sim.reset(q0)
    with pytest.raises(ArgumentError, match=r"argument n = 0 is invalid"):
        sim.step(0)
    with pytest.raises(ArgumentError, match="v0"):
        sim.reset(sim.state, np.zeros(6))


class _PD(Controller):
    """Computed torque written out by hand: tau = M(q) (Kp (q_d - q) - Kd v) + h(q, v)."""

    def __init__(self, model, kp: float, kd: float) -> None:
        self.model, self.kp, self.kd = model, kp, kd

    def bind(self, plan: ControlPlan, io: ControlIO):
        m, d = self.model.model, self.model.data

        def kernel(i: int, out: np.ndarray) -> np.ndarray:
            mass = pin.crba(m, d, io.q)
            mass = np.triu(mass) + np.triu(mass, 1).T
            h = pin.nonLinearEffects(m, d, io.q, io.v)
            out[:] = mass @ (self.kp * (plan.q_d[i] - io.q) - self.kd * io.v) + h
            return out

        return kernel


def test_any_controller_runs_and_settles_where_its_law_says() -> None:
    """A controller the simulator knows nothing about follows eq. (35)'s closed form."""
    sim, q0 = _sim("paper-test1-step", contact=None)
    pd = _PD(sim.plant, kp=100.0, kd=20.0)  # critically damped, omega_n = 10 rad/s
    custom = Simulator(sim.plant, pd, sim.reference, None, dt=1e-4)
    result = custom.run(1.0, q0)
    e0 = result.q_ref[-1] - q0  # a step at t = 0: e(t) = e0 (1 + wn t) exp(-wn t)
    t = result.t[-1]
    expected = e0 * (1 + 10 * t) * np.exp(-10 * t)
    assert np.allclose(result.q_ref[-1] - result.q[-1], expected, atol=2e-3 * np.abs(e0).max())
    with pytest.raises(NotBatchableError, match="no batched form"):
        BatchSimulator(sim.plant, pd, sim.reference)


def test_batch_refuses_a_controller_of_another_model() -> None:
    sim, _ = _sim(mismatch=dataclasses.replace(scenario("paper-test2").mismatch, mass_fraction=0.1))
    assert sim.controller.model is not sim.plant
    with pytest.raises(NotBatchableError, match="mismatch"):
        BatchSimulator(sim.plant, sim.controller, sim.reference, sim.contact)
