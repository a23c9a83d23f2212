"""The hand and a free object stepped together, implicit in their contacts (plants/coupled.py).

Truths: the kernel's force and velocities satisfy both bodies' momentum
equations (reconstructed here with Pinocchio and the object's inertia); the
coupled step converges to the hand-only implicit step as the step shrinks (a
second formulation); a 2 g box at the default stiffness needs no substeps where the explicit
object spins up.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import symmetric_pinch
from multifinger.exceptions import ContactStiffnessError
from multifinger.scenarios import scenario
from multifinger.simulation.plants.coupled import coupled_step


def _build(
    name: str, overrides: dict, *, coupled: bool = True, check: bool = True, symmetric=False
):
    sc = symmetric_pinch(overrides) if symmetric else scenario(name, overrides)
    if not coupled:
        sc_sim, q0 = sc.build()  # scenarios build coupled worlds; rebuild the plant uncoupled
        world = sc_sim.world
        world.coupled = False
        from multifinger.simulation import Simulator

        if not check:
            world.check_stiffness = lambda *a: None  # bypass the explicit limit on purpose
        sim = Simulator(
            sc_sim.plant,
            sc_sim.controller,
            sc_sim.reference,
            dt=sc_sim.dt,
            substeps=sc_sim.substeps,
            world=world,
            limits=sc_sim.limits,
        )
        return sc, sim, q0
    sim, q0 = sc.build()
    return sc, sim, q0


def test_the_kernel_satisfies_both_bodies_momentum_equations():
    """M Δv = h(τ - b - JᵀF'), and F' is the law linearised at the end of the step."""
    _, sim, q0 = _build("tripod-hold", {"duration": 0.05})
    sim.run(0.02, q0)  # a held, touching state
    plant, world = sim.physics, sim.world
    hand = plant.hand
    plant.kinematics()
    n, nf, h = hand.nq, hand.n_fingers, sim.dt / sim.substeps
    q, v = plant.q.copy(), plant.v.copy()
    f0 = plant.force.reshape(nf, 3).copy()
    jac_t = hand.tip_jacobian_transpose.copy(
        order="K"
    )  # its layout (F): the compiled variant the plant uses
    k, d = world.tip_stiffness.copy(), world.tip_damping.copy()
    row = world.row.copy()
    tau = np.linspace(-0.01, 0.02, n)
    mass = pin.crba(hand.model, hand.data, q).copy()
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.nonLinearEffects(hand.model, hand.data, q, v).copy()
    obj = world.object
    weight = obj.mass * np.asarray(world.scene.gravity)
    force, q1, v1 = f0.copy(), q.copy(), v.copy()
    coupled_step(
        mass, bias, tau, jac_t, k, d, force, q1, v1, row, obj.mass, obj.inertia_body,
        weight, h, np.zeros((n + 6, n + 6)), np.zeros(n + 6),
    )  # fmt: skip
    dv = v1 - v
    # the hand's equation, with the force applied over the step
    assert np.allclose(mass @ dv, h * (tau - bias - jac_t @ force.reshape(-1)), atol=1e-13)
    assert np.allclose(q1, q + h * v1, atol=1e-15)
    # the object's change of twist from its own equation with that force
    r = row[18 : 18 + 3 * nf].reshape(nf, 3) - row[:3]
    rot = row[3:12].reshape(3, 3)
    inertia = rot @ obj.inertia_body @ rot.T
    dlin = h * (force.sum(axis=0) + weight) / obj.mass
    dang = h * np.linalg.solve(inertia, np.cross(r, force).sum(axis=0))
    twist, dtwist = row[12:18], np.concatenate([dlin, dang])
    # F' = F0 + K h (J v' - Γ ν') + D (J Δv - Γ Δν), per fingertip
    jac = jac_t.T.reshape(nf, 3, n)
    for i in range(nf):
        gamma = np.hstack([np.eye(3), -pin.skew(r[i])])
        rel_next = jac[i] @ v1 - gamma @ (twist + dtwist)
        rel_change = jac[i] @ dv - gamma @ dtwist
        expect = f0[i] + h * k[i] @ rel_next + d[i] @ rel_change
        assert np.allclose(force[i], expect, atol=1e-12), i
    assert np.abs(force - f0).max() > 1e-6  # the step changed the force: not 0 = 0


def test_the_coupled_step_converges_to_the_hand_only_step():
    """The object's motion within a step matters as h²: at 8 substeps the two agree closely."""
    runs = {}
    for coupled in (True, False):
        for sub in (1, 8):
            _, sim, q0 = _build("tripod-hold", {"duration": 0.3, "substeps": sub}, coupled=coupled)
            runs[coupled, sub] = sim.run(0.3, q0).objects.position
    fine = np.abs(runs[True, 8] - runs[False, 8]).max()
    coarse = np.abs(runs[True, 1] - runs[False, 1]).max()
    assert fine < coarse / 4, (fine, coarse)
    assert coarse < 5e-5


def test_a_light_box_at_the_default_stiffness_needs_no_substeps():
    """2 g held by a 1000 N/m pinch at one substep: the explicit object spins up, coupled holds.

    The mirror-symmetric hand-computed pinch (conftest.symmetric_pinch): its fingers
    exert no net twist, so a held box does not turn at all (the synthesized pinch's
    postures differ: the coupled step holds it too, its angular velocity
    reaching 5.7e-4 rad/s in 0.8 s).
    """
    base = {"duration": 0.8, "substeps": 1, "grasp.waypoints": [], "disturbance": []}
    light = {**base, "object.mass": 0.002}
    _, sim, q0 = _build("pinch-hold", light, symmetric=True)
    run = sim.run(0.8, q0)
    assert np.linalg.norm(run.objects.position[-1] - run.objects.position[0]) < 1e-4
    assert np.abs(run.objects.angular_velocity).max() < 1e-6
    _, explicit, q0 = _build("pinch-hold", light, coupled=False, check=False, symmetric=True)
    spun = explicit.run(0.8, q0)
    assert np.abs(spun.objects.angular_velocity).max() > 1.0  # the explicit step is unstable
    with pytest.raises(ContactStiffnessError):  # which is why its check refuses even 10 g
        _build("pinch-hold", {**base, "object.mass": 0.01}, coupled=False)
