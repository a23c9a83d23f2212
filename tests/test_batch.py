"""The batched lockstep simulator is the single-run simulator, many times over."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from multifinger import HandModel, preset
from multifinger.control import ImpedanceGains
from multifinger.exceptions import ModelError, SimulationDivergedError, SpecError
from multifinger.model import allegro_hand
from multifinger.model.planar_kernels import torque_bound
from multifinger.scenarios import LimitsSpec, scenario
from multifinger.simulation import BatchSimulator, ForceNoise, PlanarFingers

GAINS = np.array(
    [[1.8089, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0], [5.0, 2.0, 3.0, 4.0], [0.5, 0.1, 10.0, 2.0]]
)


def _batch_for(name: str, **changes):
    sc = dataclasses.replace(scenario(name), **changes)
    sim, q0 = sc.build()
    batch = BatchSimulator(
        sim.plant,
        sim.controller,
        sim.reference,
        sim.contact,
        dt=sim.dt,
        noise=sim.noise,
        limits=sim.limits,
    )
    return sc, batch, q0


@pytest.mark.parametrize("name", ["paper-test2", "tripod-grasp"])
def test_batch_equals_single_runs(name: str) -> None:
    sc, batch, q0 = _batch_for(name, duration=0.8)
    result = batch.run(GAINS, sc.duration, q0)
    assert not result.diverged.any()
    for i, g in enumerate(GAINS):
        single = dataclasses.replace(sc, impedance=ImpedanceGains(*g)).run()
        assert np.allclose(result.q[i], single.q, rtol=0, atol=1e-11)
        assert np.allclose(result.tip_positions[i], single.tip_positions, atol=1e-13)
        assert np.allclose(result.tip_velocities[i], single.tip_velocities, atol=1e-11)
        assert np.allclose(result.measured_force[i], single.measured_force, atol=1e-12)
    assert np.array_equal(result.t, single.t)


def _planar(hand: HandModel) -> tuple[PlanarFingers, np.ndarray]:
    """The hand's planar fingers and its gravity in their planes (the model's, not the state's)."""
    fingers = PlanarFingers.from_model(hand)
    return fingers, fingers.in_plane(hand.model.gravity.linear)


def _torque_bounds(
    hand: HandModel,
    v: np.ndarray,
    a: np.ndarray,
    planar: tuple[PlanarFingers, np.ndarray] | None = None,
) -> np.ndarray:
    """The planar bound of every joint; ``planar``: :func:`_planar` of the hand, if at hand."""
    fingers, g = _planar(hand) if planar is None else planar
    out = np.empty((hand.n_fingers, 3))
    for f in range(hand.n_fingers):
        inertial = (fingers.masses, fingers.com_radii, fingers.izz, fingers.armature)
        torque_bound(v[None], a[None], 0, f, fingers.lengths, *inertial, g[3 * f], out[f])
    return out.ravel()


@pytest.mark.parametrize("name", ["paper", "three", "five"])
@pytest.mark.parametrize("perturbed", [False, True])
@pytest.mark.parametrize("regime", ["gravity", "speed", "acceleration", "all"])
def test_torque_bound_holds_for_every_state_and_is_tight(
    name: str, perturbed: bool, regime: str
) -> None:
    """|RNEA(q, v, a)| <= the planar bound at random states; at some, nearly equal.

    Each regime isolates terms (only gravity, only joint speeds, only
    accelerations), so that a term missing from the bound shows.
    """
    rng = np.random.default_rng(7)
    hand = HandModel.from_spec(preset(name))
    m = hand.model
    if perturbed:  # centres of mass off the link axis, rotors, gravity out of the plane
        for j in range(1, m.njoints):
            inertia = m.inertias[j]
            inertia.lever = inertia.lever + rng.uniform(-0.01, 0.01, 3)
            m.inertias[j] = inertia
        m.armature = rng.uniform(0.0, 1e-4, m.nv)
        m.gravity = pin.Motion(np.append(rng.normal(size=3) * 5.0, np.zeros(3)))
    if regime in ("speed", "acceleration"):
        m.gravity = pin.Motion.Zero()
    data = m.createData()
    planar = _planar(hand)  # of the (perturbed) model: once, not per state
    worst = 0.0
    for _ in range(400):
        q = rng.uniform(-np.pi, np.pi, m.nq)
        v = rng.normal(0.0, 30.0, m.nv) if regime in ("speed", "all") else np.zeros(m.nv)
        a = rng.normal(0.0, 300.0, m.nv) if regime in ("acceleration", "all") else np.zeros(m.nv)
        tau = np.abs(pin.rnea(m, data, q, v, a))
        bound = _torque_bounds(hand, v, a, planar)
        assert np.all(tau <= bound * (1 + 1e-12)), tau / bound
        worst = max(worst, float(np.max(tau / bound)))
    tight = {"gravity": 0.99, "speed": 0.5, "acceleration": 0.5, "all": 0.4}[regime]
    assert worst > (0.25 if perturbed else tight)  # not a uselessly loose bound


def test_nominal_test2_needs_no_inverse_dynamics() -> None:
    """The paper's gains never come near the 10 N m motors: every step takes the one-call path."""
    sc, batch, q0 = _batch_for("paper-test2", duration=0.8)
    assert batch.run(GAINS, sc.duration, q0).explicit_torque_steps == 0


def test_batch_applies_the_plant_limits_as_the_single_run() -> None:
    """Weak motors (4 mN m): torques saturate and joints hit their stops, in both."""
    sc, batch, q0 = _batch_for("paper-test2", duration=0.8, limits=LimitsSpec(effort=0.004))
    result = batch.run(GAINS[:1], sc.duration, q0)
    assert result.explicit_torque_steps > 100  # the runs' own torques, where they may saturate
    for i, g in enumerate(GAINS[:1]):  # (without impedance the fingers flail: chaotic)
        single = dataclasses.replace(sc, impedance=ImpedanceGains(*g)).run()
        assert np.abs(single.tau_command).max() > 10 * 0.004  # the limits bind
        assert (np.abs(single.q) > np.pi / 2).any()
        # rounding (1e-16) grows to ~1e-11 over the stops' stiff springs
        assert np.allclose(result.q[i], single.q, rtol=0, atol=1e-10)
        assert np.allclose(result.tip_velocities[i], single.tip_velocities, atol=1e-9)


def test_batch_with_noise_equals_single_run() -> None:
    sc, _, q0 = _batch_for("paper-test2", duration=0.5)
    sim, q0 = sc.build()
    noise = ForceNoise(20.0, 1e-4, seed=3)
    sim.noise = noise
    single = sim.run(0.5, q0)
    batch = BatchSimulator(sim.plant, sim.controller, sim.reference, sim.contact, noise=noise)
    result = batch.run(GAINS[:1], 0.5, q0)
    assert np.allclose(result.q[0], single.q, atol=1e-11)
    assert np.allclose(result.measured_force[0], single.measured_force, atol=1e-12)


def test_rows_do_not_depend_on_batch_composition() -> None:
    """Row i of a batch is the same whatever else runs beside it (serial = parallel)."""
    sc, batch, q0 = _batch_for("paper-test2", duration=0.3)
    full = batch.run(GAINS, sc.duration, q0)
    for i in range(len(GAINS)):
        alone = batch.run(GAINS[i : i + 1], sc.duration, q0)
        assert np.array_equal(alone.q[0], full.q[i])


def test_rows_do_not_depend_on_batch_composition_when_motors_saturate() -> None:
    """Also when some runs take the explicit-torque path and others not."""
    sc, batch, q0 = _batch_for("paper-test2", duration=0.3, limits=LimitsSpec(effort=0.004))
    full = batch.run(GAINS, sc.duration, q0)
    assert full.explicit_torque_steps > 0
    for i in range(len(GAINS)):
        alone = batch.run(GAINS[i : i + 1], sc.duration, q0)
        assert np.array_equal(alone.q[0], full.q[i])


def test_a_subclass_with_its_own_batched_law_is_not_split() -> None:
    """Overriding bind_batch opts out of the computed-torque form (its law is another)."""
    from multifinger.control import HandController

    class Doubled(HandController):
        def bind_batch(self, plan, io, variants):  # type: ignore[no-untyped-def]
            inner = super().bind_batch(plan, io, variants)

            def kernel(i: int, out: np.ndarray) -> np.ndarray:
                inner(i, out)
                out *= 2.0
                return out

            return kernel

    sc, batch, q0 = _batch_for("paper-test2", duration=0.2)
    base = batch.controller
    doubled = Doubled(base.model, base.joint_gains, contact_stiffness=1.0)
    assert doubled.bind_batch_computed_torque(None, None, None) is None  # type: ignore[arg-type]
    other = BatchSimulator(batch.plant, doubled, batch.reference, batch.contact, dt=batch.dt)
    plain = batch.run(GAINS[1:2], sc.duration, q0)
    twice = other.run(GAINS[1:2], sc.duration, q0)
    assert twice.explicit_torque_steps == twice.steps  # the two-call path throughout
    assert not np.allclose(twice.q, plain.q)


def test_diverging_runs_are_flagged_not_raised() -> None:
    sc, batch, q0 = _batch_for("paper-test2", duration=0.3)
    gains = np.array([[1.8089, 1.0, 1.0, 1.0], [0.0, 0.0, 1e9, 1e9]])
    result = batch.run(gains, sc.duration, q0)
    assert result.diverged.tolist() == [False, True]
    assert np.isfinite(result.q[0]).all()


@pytest.mark.parametrize("gains", [[0.0, 0.0, 1e9, 1e9], [27.0, 43.08, 11.67, 7.2]])
def test_divergence_step_is_the_single_runs(gains: list[float]) -> None:
    """A diverging row is flagged at the step Simulator names in its error."""
    sc, batch, q0 = _batch_for("paper-test2", duration=0.5)
    result = batch.run(np.array([gains]), sc.duration, q0)
    sim, _ = dataclasses.replace(sc, impedance=ImpedanceGains(*gains)).build()
    with pytest.raises(SimulationDivergedError) as err:
        sim.run(sc.duration, q0)
    assert result.diverged.tolist() == [True]
    assert result.diverged_step[0] == err.value.step


def test_planar_geometry_comes_from_the_model() -> None:
    hand = HandModel.from_spec(preset("five"))
    fingers = PlanarFingers.from_model(hand)
    for i, f in enumerate(hand.spec.fingers):
        assert np.allclose(fingers.lengths[i], f.lengths, atol=1e-15)
        assert np.allclose(fingers.origins[i], f.base_position, atol=1e-15)
        assert np.allclose(fingers.x_axes[i], f.base_rotation()[:, 0], atol=1e-15)
    with pytest.raises(ModelError, match="planar chain"):
        PlanarFingers.from_model(allegro_hand())


def test_bad_gain_shape_is_rejected() -> None:
    _, batch, q0 = _batch_for("paper-test2", duration=0.1)
    with pytest.raises(SpecError, match=r"gains .* must be \(P, 4\)"):
        batch.run(np.ones((3, 3)), 0.1, q0)
