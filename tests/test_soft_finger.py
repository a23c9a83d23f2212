"""Soft-finger contacts (issue 18, part 3): the allocator's cone and the plant's patch friction.

Allocator (the linear soft-finger cone |f_t|/mu + |m|/mu_t <= f_n, linearised
as the inscribed 2k-facet bipyramid):

* its edges lie on the cone and every combination of them inside it, inside
  the elliptic cone too (the plant's limit surface: the allocation is
  conservative);
* two opposed soft contacts resist a torque about the line through them
  (point contacts cannot): pure torsion needs f_n = tau / (2 mu_t) each;
* random soft grasps against scipy's SLSQP on the physical-unit facets to 1e-6.

Plant (torsional friction over a patch of radius a, ellipsoidal limit surface):

* the constants c of M_max = c mu N a (3 pi / 16 Hertzian, 2 / 3 uniform) are
  the integrals of the pressure profiles (quadrature);
* a disc pressed on both faces with N sticks under a torque below 2 c mu N a
  and slips above it, spinning up at (T - 2 c mu N a) / I;
* a two-finger pinch of a 150 g sphere twisted about the pinch axis spins
  freely with point contacts and only by the patch's elastic twist with soft
  fingers.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize

from conftest import symmetric_pinch
from multifinger.contact import CoulombContact
from multifinger.exceptions import ArgumentError, InfeasibleGraspError, SpecError
from multifinger.grasp import (
    QPAllocator,
    contact_frames,
    grasp_matrix,
    installed_solvers,
    make_allocator,
)
from multifinger.grasp.friction_pyramid import soft_finger_facets
from multifinger.objects import BodyState, Cylinder, ObjectScene
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.objects.disturbance import Disturbance
from multifinger.objects.torsional_patch import PRESSURE_CONSTANTS, TorsionalPatch
from multifinger.scenarios import loads_scenario
from multifinger.scenarios.grasp_sections import ObjectSpec
from multifinger.simulation.object_world import ObjectWorld

SCENARIOS = Path(__file__).parents[1] / "src" / "multifinger" / "scenarios" / "data"
MU, PATCH = 0.5, 0.004  # [-], [m]
MU_T = 3 * np.pi / 16 * MU * PATCH  # Hertzian patch [m]


def opposed() -> tuple[np.ndarray, np.ndarray]:
    return np.array([[-0.03, 0, 0], [0.03, 0, 0]]), np.array([[1.0, 0, 0], [-1.0, 0, 0]])


@pytest.mark.parametrize("k", [4, 8])
def test_the_bipyramid_is_inscribed_in_the_linear_and_the_elliptic_cone(k: int) -> None:
    rows = soft_finger_facets(MU, MU_T, k)
    theta = 2 * np.pi * np.arange(k) / k
    edges = np.vstack(
        [np.stack([MU * np.cos(theta), MU * np.sin(theta), np.ones(k), np.zeros(k)], 1),
         [[0, 0, 1, MU_T], [0, 0, 1, -MU_T]]]
    )  # fmt: skip
    scale = np.abs(rows).max()
    assert (rows @ edges.T).max() <= 1e-15 * scale  # every edge inside
    assert np.allclose((np.abs(rows @ edges.T) < 1e-12 * scale).sum(axis=1), 3)  # on each facet
    rng = np.random.default_rng(1)
    x = rng.exponential(size=(2000, k + 2)) @ edges  # inside the bipyramid
    ft, fn, m = np.linalg.norm(x[:, :2], axis=1), x[:, 2], np.abs(x[:, 3])
    assert (rows @ x.T).max() <= 1e-12
    assert (ft / MU + m / MU_T <= fn * (1 + 1e-12)).all()
    assert ((ft / MU) ** 2 + (m / MU_T) ** 2 <= fn**2 * (1 + 1e-12)).all()
    outside = np.array([0.0, 0.0, 1.0, 1.01 * MU_T])  # a moment beyond mu_t f_n
    assert (rows @ outside).max() > 0


@pytest.mark.parametrize("solver", installed_solvers())
def test_two_soft_fingers_resist_torque_about_their_line(solver: str) -> None:
    points, normals = opposed()
    tau = 0.02  # [N m] about x, the line through the contacts
    wrench = np.array([0, 0, 0, tau, 0, 0])
    with pytest.raises(InfeasibleGraspError, match="cannot produce a torque about the line"):
        QPAllocator(2, friction=MU).solve(points, normals, wrench)
    soft = QPAllocator(2, friction=MU, torsional_friction=MU_T, min_normal_force=0.1, solver=solver)
    forces = soft.solve(points, normals, wrench)
    # minimum norm: the moment splits, each patch at its torsional limit
    assert soft.moments == pytest.approx([tau / 2, -tau / 2], abs=1e-9)
    assert forces[0] == pytest.approx([tau / (2 * MU_T), 0, 0], abs=1e-7)
    assert soft.check(points, normals, forces, wrench).ok


def test_weight_and_torsion_share_the_soft_cone() -> None:
    """f_n = f_t / mu + |m| / mu_t on a facet through a tangential edge (f_t along t1)."""
    points, normals = opposed()
    frames = contact_frames(normals)
    weight, tau = 2.0, 0.01  # [N], [N m]
    t1 = frames[0][:, 0]  # contact 0's first tangent: an edge direction of its k-gon
    wrench = np.concatenate([weight * t1, [tau, 0, 0]])
    soft = QPAllocator(2, friction=MU, torsional_friction=MU_T, facets=8)
    forces = soft.solve(points, normals, wrench)
    fn = forces @ np.array([1.0, 0, 0]) * np.array([1, -1])
    assert fn == pytest.approx(2 * [weight / 2 / MU + tau / 2 / MU_T], rel=1e-7)


def random_soft_grasp(seed: int):
    rng = np.random.default_rng(seed)
    angles = 2 * np.pi * np.arange(3) / 3 + rng.uniform(-0.3, 0.3, 3)
    lat = rng.uniform(-0.4, 0.4, 3)
    outward = np.stack([np.cos(angles) * np.cos(lat), np.sin(angles) * np.cos(lat), np.sin(lat)], 1)
    wrench = np.concatenate([rng.normal(0, 1.0, 3), rng.normal(0, 0.03, 3)])
    return 0.03 * outward, -outward, wrench, rng.uniform(0.5, 2.0, 3) * MU_T


@pytest.mark.parametrize("seed", range(3))
def test_soft_allocation_equals_slsqp_in_physical_units(seed: int) -> None:
    points, normals, wrench, mu_t = random_soft_grasp(seed)
    lo = 0.2
    alloc = QPAllocator(3, friction=MU, torsional_friction=mu_t, min_normal_force=lo)
    forces = alloc.solve(points, normals, wrench)
    frames, g = contact_frames(normals), grasp_matrix(points)
    k = alloc.facets
    # unknowns (f_t1, f_t2, f_n, m) per contact, cost |f|^2 + |m / (mu_t / mu)|^2
    a = np.zeros((6, 12))
    rows = np.zeros((3 * 2 * k, 12))
    for i in range(3):
        a[:, 4 * i : 4 * i + 3] = g[:, 3 * i : 3 * i + 3] @ frames[i]
        a[3:, 4 * i + 3] = frames[i][:, 2]
        rows[2 * k * i : 2 * k * (i + 1), 4 * i : 4 * i + 4] = soft_finger_facets(MU, mu_t[i], k)
    weight = np.ones(12)
    weight[3::4] = (MU / mu_t) ** 2
    res = minimize(
        lambda x: 0.5 * (weight * x) @ x, np.tile([0, 0, 1.0, 0], 3),
        jac=lambda x: weight * x, method="SLSQP",
        bounds=[(None, None), (None, None), (lo, None), (None, None)] * 3,
        constraints=[{"type": "eq", "fun": lambda x: a @ x - wrench, "jac": lambda x: a},
                     {"type": "ineq", "fun": lambda x: -rows @ x, "jac": lambda x: -rows}],
        options={"ftol": 1e-15, "maxiter": 500},
    )  # fmt: skip
    assert res.success or res.status == 8, res.message
    x = res.x.reshape(3, 4)
    expected = np.einsum("iab,ib->ia", frames, x[:, :3])
    assert np.abs(forces - expected).max() < 1e-6
    assert np.abs(alloc.moments - x[:, 3]).max() < 1e-6 * MU_T / MU
    assert alloc.check(points, normals, forces, wrench).ok
    # the closest feasible answer of a feasible problem meets the wrench
    alloc.closest_feasible(points, normals, wrench)
    assert np.abs(alloc.last_residual).max() < 1e-4


def test_soft_fingers_need_the_qp_allocator() -> None:
    with pytest.raises(ArgumentError, match=r"torsional_friction.*point contacts only"):
        make_allocator("pinv", 2, friction=MU, torsional_friction=MU_T)
    with pytest.raises(ArgumentError, match="torsional_friction"):
        QPAllocator(2, friction=MU, torsional_friction=-1.0)


# ---------------------------------------------------------------- the plant's patch
def twisted_disc(pressure: str, pushes: tuple[Disturbance, ...], steps: int, damping=None):
    """A 20 g disc (r 3 cm) pressed on its two faces with 1 N each, twisted about its axis.

    Two fixed fingertips, no gravity, torques about the axis from ``pushes``;
    ``damping`` is the patches' torsional damping [N m s/rad]. Returns per
    step whether a contact slid and the spin rate [rad/s], the normal force
    [N] and the world.
    """
    law = CoulombContact(stiffness=1000.0, damping=0.0, friction=MU)
    disc = Cylinder(mass=0.02, radius=0.03, length=0.01)
    scene = ObjectScene([disc], None, (0.0, 0.0, 0.0))
    patch = TorsionalPatch(PATCH, pressure, damping=damping)  # type: ignore[arg-type]
    world = ObjectWorld(scene, law, np.full(2, 0.008), BodyState(), pushes, patch)
    depth = 1e-3  # [m]: 1 N each
    tips = np.array([[0, 0, 0.005 + 0.008 - depth], [0, 0, -0.005 - 0.008 + depth]])
    velocities, force, h = np.zeros((2, 3)), np.zeros((2, 3)), 1e-3
    contacts = world.contact_kernel(tips, velocities, force, h)
    advance = world.advance_kernel(h, force)
    slid, spin = np.zeros(steps, dtype=bool), np.zeros(steps)
    for k in range(steps):
        contacts()
        slid[k] = world.sliding.any()
        advance()
        spin[k] = world.io.angular_velocity[2]
    return slid, spin, float(np.abs(force[:, 2]).mean()), world


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_the_patch_constants_are_the_integrals_of_its_pressure(pressure: str) -> None:
    """c = int rho p dA / (N a) for p uniform or Hertzian (p ~ sqrt(1 - rho^2/a^2))."""
    profile = {"uniform": lambda r: 1.0, "hertz": lambda r: np.sqrt(1 - r * r)}[pressure]
    load = quad(lambda r: profile(r) * 2 * np.pi * r, 0, 1)[0]
    moment = quad(lambda r: r * profile(r) * 2 * np.pi * r, 0, 1)[0]
    assert PRESSURE_CONSTANTS[pressure] == pytest.approx(moment / load, rel=1e-12)
    patch = TorsionalPatch(PATCH, pressure)  # type: ignore[arg-type]
    assert patch.torsional_friction(MU) == pytest.approx(moment / load * MU * PATCH)


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_a_pressed_disc_slips_in_torsion_at_c_mu_n_a(pressure: str) -> None:
    """It sticks under 0.97 x 2 c mu N a (two faces) and slips under 1.03 x.

    The patches are damped well above critical (zeta ~ 5, 2e-3 N m s/rad each)
    so that the twist creeps to its static value without the moment
    overshooting the applied torque (an undamped step overshoots to 2 T).
    """
    limit = 2 * PRESSURE_CONSTANTS[pressure] * MU * 1.0 * PATCH  # [N m], N = 1 N per face
    outcome = {}
    for factor in (0.97, 1.03):
        push = Disturbance(start=0, duration=10.0, force=(0, 0, 0), torque=(0, 0, factor * limit))
        slid, spin, normal, world = twisted_disc(pressure, (push,), 800, damping=2e-3)
        assert normal == pytest.approx(1.0, rel=1e-9)
        outcome[factor] = slid.any()
        if factor < 1.0:  # creeping onto an elastic twist T / (2 k_theta), k_theta = k_t a^2 / 2
            k_theta = TorsionalPatch(PATCH).parameters(world.law)[1]
            twist = np.arctan2(world.io.rotation[1, 0], world.io.rotation[0, 0])
            assert 0.9 < twist / (factor * limit / (2 * k_theta)) < 1.0
            assert abs(spin[-1]) < 0.05
    assert outcome == {0.97: False, 1.03: True}


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_a_sliding_patch_gives_exactly_its_limit(pressure: str) -> None:
    """Under 1.5 x the limit the disc spins up at (T - 2 c mu N a) / I once it slides."""
    limit = 2 * PRESSURE_CONSTANTS[pressure] * MU * 1.0 * PATCH
    push = Disturbance(start=0.0, duration=10.0, force=(0, 0, 0), torque=(0, 0, 1.5 * limit))
    slid, spin, _, world = twisted_disc(pressure, (push,), 200)
    assert slid[100:].all()
    inertia = world.object.inertia_body[2, 2]
    rate = (spin[199] - spin[99]) / 0.1
    assert rate == pytest.approx(0.5 * limit / inertia, rel=1e-9)


def twisted_pinch(soft: bool):
    """The paper's pinch holds a 150 g sphere (r 2 cm); 1.8 mN m about the pinch axis from 0.1 s.

    Point contacts cannot resist it (the controller drops that torque); soft
    fingers (3 mm Hertzian patches in the plant, the soft-finger cone in the
    allocator) carry it by torsional friction. The mirror-symmetric
    hand-computed pinch (conftest.symmetric_pinch): the synthesized one's
    fingers stand differently, twist the sphere by their postures too, and its
    patches slip at times.
    """
    sc = symmetric_pinch()
    sphere = ObjectSpec(shape="sphere", radius=0.02, mass=0.15, position=sc.object.position)
    contact = dataclasses.replace(sc.contact, patch_radius=0.003 if soft else 0.0)
    grasp = dataclasses.replace(sc.grasp, contact_type="soft" if soft else "point", waypoints=())
    twist = Disturbance(start=0.1, duration=0.25, force=(0, 0, 0), torque=(0.0018, 0, 0))
    sc = dataclasses.replace(
        sc, duration=0.35, object=sphere, contact=contact, grasp=grasp, disturbance=(twist,)
    )
    result = sc.run()
    q = result.objects.quaternion
    start = quaternion_to_rotation(q[0])
    about_x = np.array([pin.log3(quaternion_to_rotation(x) @ start.T)[0] for x in q])
    return sc, result, about_x


def test_a_pinch_no_longer_spins_the_sphere_beyond_the_soft_finger_cone() -> None:
    _, point, spin_point = twisted_pinch(soft=False)
    sc, soft, spin_soft = twisted_pinch(soft=True)
    assert point.metadata["allocation"]["dropped_torque_steps"] > 0
    assert soft.metadata["allocation"]["dropped_torque_steps"] == 0
    assert soft.metadata["allocation"]["contact_type"] == "soft"
    mu_t = soft.metadata["contact"]["patch"]["torsional_friction"]
    assert mu_t == pytest.approx(3 * np.pi / 16 * sc.contact.friction * 0.003)
    # soft: the patches stick after the first contact (t > 20 ms), so the sphere
    # turns only by their elastic twist, at most mu_t f_n / k_theta
    after = soft.t > 0.02
    assert not soft.objects.contact_sliding[after].any()
    fn = -(soft.contact_force * soft.objects.contact_normals).sum(axis=2)
    k_theta = sc.contact.contact_law().tangential_stiffness * 0.003**2 / 2
    assert np.abs(spin_soft).max() < mu_t * fn[after].max() / k_theta
    # point contacts let it spin several times as far, and it keeps turning
    assert np.abs(spin_point).max() > 3 * np.abs(spin_soft).max()


def test_soft_contacts_in_a_scenario_file_need_a_patch_or_a_coefficient() -> None:
    text = (SCENARIOS / "pinch-hold.toml").read_text()
    soft = text.replace('allocation = "qp"', 'allocation = "qp"\ncontact_type = "soft"')
    with pytest.raises(SpecError, match=r"grasp\.contact_type = 'soft'.*patch_radius > 0"):
        loads_scenario(soft)
    patched = soft.replace("friction = 0.8", "friction = 0.8\npatch_radius = 0.003", 1)
    sc = loads_scenario(patched)
    assert sc.contact.patch().torsional_friction(0.6) == pytest.approx(3 * np.pi / 16 * 0.6 * 0.003)
    with pytest.raises(SpecError, match="patch_radius"):
        loads_scenario(text.replace("friction = 0.8", "friction = 0.8\npatch_radius = 0.2", 1))
    with pytest.raises(SpecError, match=r"torsional_friction.*contact_type = 'soft'"):
        loads_scenario(
            text.replace('allocation = "qp"', 'allocation = "qp"\ntorsional_friction = 1e-3')
        )
