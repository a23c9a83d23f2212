"""Frictional contact against textbook truths.

* the CoulombContact law term by term (normal laws, stick spring, cone, reset);
* a box on an inclined plane: sticks below tan θ = μ, slides with
  a = g (sin θ - μ cos θ) above;
* a solid ball on an incline: rolls with a = 5/7 g sin θ (the slip spring
  does not resist rolling), slides and spins when μ < 2/7 tan θ;
* a viscous (regularised) Coulomb law creeps where ours holds;
* the explicit stiffness limit: the error's numbers, a stable run just below,
  a divergent one far above.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from multifinger.contact import (
    STABLE_OMEGA_DT,
    CoulombContact,
    check_contact_stiffness,
    max_contact_stiffness,
)
from multifinger.exceptions import ContactStiffnessError, SpecError
from multifinger.objects import BodyState, Box, Ground, ObjectScene, Sphere, integrate_free_bodies

G = 9.81
UP = np.array([[0.0, 0.0, 1.0]])


# ---------------------------------------------------------------- the law, term by term
def test_linear_normal_force_and_clipping() -> None:
    law = CoulombContact(1000.0, 10.0, 0.5)
    depth = np.array([0.01, 0.01, 0.01, -0.01, 0.0])
    vz = np.array([-0.2, 0.3, 2.0, -5.0, -1.0])  # approaching, separating, separating fast, open
    rel = np.zeros((5, 3))
    rel[:, 2] = vz
    force, sliding = law.forces(depth, np.tile(UP, (5, 1)), rel, np.zeros((5, 3)), 1e-3)
    assert np.allclose(force[:, 2], [10.0 + 2.0, 10.0 - 3.0, 0.0, 0.0, 0.0])
    assert np.allclose(force[:, :2], 0.0)
    assert not sliding.any()


def test_hunt_crossley_normal_force() -> None:
    law = CoulombContact(2e5, 300.0, 0.0, law="hunt_crossley", exponent=1.5)
    depth = np.array([4e-4, 4e-4])
    rel = np.array([[0.0, 0.0, -0.1], [0.0, 0.0, 0.0]])
    force, _ = law.forces(depth, np.tile(UP, (2, 1)), rel, np.zeros((2, 3)), 1e-3)
    dp = 4e-4**1.5
    assert np.allclose(force[:, 2], [2e5 * dp + 300.0 * dp * 0.1, 2e5 * dp])
    assert law.normal_stiffness(2e5 * dp) == pytest.approx(1.5 * 2e5 * 4e-4**0.5)
    assert CoulombContact(1e3, 1.0, 0.1).normal_stiffness(5.0) == 1e3


def test_stick_spring_integrates_the_tangential_slip_velocity() -> None:
    law = CoulombContact(1e3, 2.0, 0.8, tangential_stiffness=400.0, tangential_damping=3.0)
    n = np.array([[0.0, 0.6, 0.8]])
    rel = np.array([[0.01, -0.008, 0.006]])  # v·n = 0: purely tangential
    u0 = np.array([[1e-4, 0.0, 0.0]])
    u = u0.copy()
    force, sliding = law.forces(np.array([0.01]), n, rel, u, 1e-3)
    assert np.allclose(u, u0 + rel * 1e-3)
    assert np.allclose(force, 10.0 * n - 400.0 * u - 3.0 * rel)
    assert not sliding[0]
    # zero relative velocity (rolling): the spring keeps its load, nothing accumulates
    before = u.copy()
    force, _ = law.forces(np.array([0.01]), n, np.zeros((1, 3)), u, 1e-3)
    assert np.allclose(u, before)
    assert np.allclose(force, 10.0 * n - 400.0 * before)


def test_spring_is_reprojected_on_the_current_tangent_plane() -> None:
    law = CoulombContact(1e3, 0.0, 1.0)
    u = np.array([[1e-4, 0.0, 0.0]])
    tilted = np.array([[math.sin(0.1), 0.0, math.cos(0.1)]])
    law.forces(np.array([0.01]), tilted, np.zeros((1, 3)), u, 1e-3)
    assert abs(u[0] @ tilted[0]) < 1e-20
    assert np.allclose(u, 1e-4 * (np.array([1, 0, 0]) - math.sin(0.1) * tilted))


def test_sliding_contact_is_on_the_cone_and_resets_the_spring() -> None:
    law = CoulombContact(1e3, 0.0, 0.3, tangential_damping=1.0)
    rel = np.array([[0.5, 0.2, 0.0]])
    u = np.array([[0.01, 0.0, 0.0]])
    depth = np.array([0.002])  # λ = 2 N, cone 0.6 N
    force, sliding = law.forces(depth, UP, rel, u, 1e-3)
    assert sliding[0]
    ft = force[0, :2]
    assert np.linalg.norm(ft) == pytest.approx(0.6, rel=1e-12)
    trial = -1e3 * (np.array([0.01, 0.0]) + 1e-3 * rel[0, :2]) - 1.0 * rel[0, :2]
    assert np.allclose(ft / np.linalg.norm(ft), trial / np.linalg.norm(trial))
    assert np.allclose(1e3 * u[0], -force[0] + [0, 0, 2.0])  # k_t u = -f_t
    assert force[0, 2] == pytest.approx(2.0)


def test_opening_contact_zeroes_force_and_spring() -> None:
    law = CoulombContact(1e3, 5.0, 0.5)
    u = np.array([[1e-3, 2e-3, 0.0], [1e-3, 0.0, 0.0]])
    rel = np.array([[0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])
    force, sliding = law.forces(np.array([-1e-4, 0.0]), np.tile(UP, (2, 1)), rel, u, 1e-3)
    assert np.array_equal(force, np.zeros((2, 3)))
    assert np.array_equal(u, np.zeros((2, 3)))
    assert not sliding.any()


def test_frictionless_contact_has_no_tangential_force() -> None:
    law = CoulombContact(1e3, 0.0, 0.0)
    u = np.zeros((1, 3))
    force, sliding = law.forces(np.array([0.01]), UP, np.array([[1.0, 0, 0]]), u, 1e-3)
    assert np.allclose(force, [[0, 0, 10.0]]) and sliding[0]


def test_defaults() -> None:
    law = CoulombContact(4e3, 10.0, 0.5)
    assert law.tangential_stiffness == 4e3 and law.tangential_damping == 10.0
    soft = CoulombContact(4e3, 10.0, 0.5, tangential_stiffness=1e3)
    assert soft.tangential_damping == pytest.approx(5.0)
    assert law.law == "linear" and law.exponent == 1.5


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"friction": -0.1}, r"friction = -0.1 is invalid: must be >= 0"),
        ({"friction": math.nan}, r"friction = nan is invalid: must be a finite"),
        ({"stiffness": 0.0}, r"stiffness = 0.0 is invalid: must be > 0 \[N/m\]"),
        ({"damping": -1.0}, r"damping = -1.0 is invalid: must be >= 0"),
        ({"tangential_stiffness": -5.0}, r"tangential_stiffness = -5.0 is invalid"),
        ({"tangential_damping": math.inf}, r"tangential_damping = inf is invalid"),
        ({"law": "soft"}, r"law = 'soft' is invalid: must be 'linear' or 'hunt_crossley'"),
        ({"exponent": 0.0}, r"exponent = 0.0 is invalid: must be > 0"),
    ],
)
def test_bad_law_parameters(kwargs: dict, message: str) -> None:
    fields = {"stiffness": 1e3, "damping": 1.0, "friction": 0.5} | kwargs
    with pytest.raises(SpecError, match=message):
        CoulombContact(**fields)


# ---------------------------------------------------------------- inclined plane
K_GROUND = 5e3  # [N/m]


def incline(obj, theta: float, mu: float, duration: float, law=None, damping=None):
    """Simulate ``obj`` released at rest on a plane tilted by θ about x; return (t, s, scene).

    ``s`` is the COM displacement along the downhill direction [m].
    """
    normal = (0.0, -math.sin(theta), math.cos(theta))
    d = math.sqrt(K_GROUND * obj.min_apparent_mass) if damping is None else damping
    ground = Ground((0, 0, 0), normal, mu, K_GROUND, d)
    scene = ObjectScene([obj], ground, (0, 0, -G), law)
    rotation = pin.exp3(np.array([theta, 0.0, 0.0]))
    height = obj.radius if obj.kind == "sphere" else obj.size[2] / 2
    scene.reset([BodyState.from_pose(rotation @ [0, 0, height], rotation)])
    down = -np.array([0.0, math.cos(theta), math.sin(theta)])
    times, s, sliding = [], [], []
    for _ in range(round(duration / 1e-3)):
        contacts = scene.step(1e-3)
        times.append(scene.time)
        s.append(scene.positions[0] @ down)
        sliding.append(contacts.sliding[contacts.touching].any())
    return np.array(times), np.array(s), scene, np.array(sliding)


def fitted_acceleration(t: np.ndarray, s: np.ndarray, start: float = 0.2) -> float:
    keep = t >= start
    return 2.0 * np.polyfit(t[keep], s[keep], 2)[0]


BOX = Box(0.5, (0.05, 0.05, 0.05))
BALL = Sphere(0.2, 0.03)


@pytest.mark.parametrize("mu", [0.3, 0.5, 0.8])
def test_box_sticks_below_the_friction_angle(mu: float) -> None:
    theta = math.atan(mu) - 0.01
    t, s, _, sliding = incline(BOX, theta, mu, 1.5)
    settled = t >= 0.5
    # after the contact settles (0.5 s), it stays put for 1 s (measured: < 5e-10 m)
    assert np.max(np.abs(s[settled] - s[settled][0])) < 1e-5
    assert not sliding[settled].any()


@pytest.mark.parametrize("theta, mu", [(0.5, 0.3), (0.6, 0.2), (0.7, 0.5), (0.4, 0.0)])
def test_box_slides_with_g_sin_minus_mu_cos(theta: float, mu: float) -> None:
    t, s, _, sliding = incline(BOX, theta, mu, 1.0)
    expected = G * (math.sin(theta) - mu * math.cos(theta))
    # measured: 2e-13 relative (the cone holds the friction at exactly mu lambda)
    assert fitted_acceleration(t, s) == pytest.approx(expected, rel=1e-6)
    assert sliding[t >= 0.2].all()


@pytest.mark.parametrize("theta, mu", [(0.3, 0.5), (0.5, 0.2), (0.25, 0.08)])
def test_ball_rolls_without_slipping(theta: float, mu: float) -> None:
    assert mu >= 2.0 / 7.0 * math.tan(theta)
    t, s, scene, sliding = incline(BALL, theta, mu, 1.0)
    # measured: 5/7 g sin θ to 7e-15 relative; the slip spring does not brake the rolling
    assert fitted_acceleration(t, s) == pytest.approx(5.0 / 7.0 * G * math.sin(theta), rel=1e-6)
    assert not sliding[t >= 0.2].any()
    # rolling: the contact point is at rest, v = ω × r
    point = scene.positions[0] - BALL.radius * np.array(scene.ground.normal)
    assert np.linalg.norm(scene.point_velocity(0, point[None])) < 1e-4 * np.linalg.norm(
        scene.velocities[0]
    )


@pytest.mark.parametrize("theta, mu", [(0.3, 0.05), (0.5, 0.1)])
def test_ball_slides_and_spins_when_mu_is_small(theta: float, mu: float) -> None:
    assert mu < 2.0 / 7.0 * math.tan(theta)
    t, s, scene, sliding = incline(BALL, theta, mu, 1.0)
    assert fitted_acceleration(t, s) == pytest.approx(
        G * (math.sin(theta) - mu * math.cos(theta)), rel=1e-6
    )
    assert sliding[t >= 0.2].all()
    # friction μ m g cos θ at lever r spins it up: α = 5 μ g cos θ / (2 r)
    spin = np.linalg.norm(scene.angular_velocities[0])
    expected_spin = 5.0 * mu * G * math.cos(theta) / (2.0 * BALL.radius) * scene.time
    assert spin == pytest.approx(expected_spin, rel=1e-6)  # measured 1e-15


class ViscousCoulomb(CoulombContact):
    """Regularised Coulomb friction, f_t = -μ λ v_t / max(|v_t|, v_ε): the rejected alternative."""

    def forces(self, depth, normal, rel_velocity, slip_state, dt):
        touching = depth > 0
        vn = np.einsum("ij,ij->i", rel_velocity, normal)
        lam = np.where(touching, np.maximum(self.stiffness * depth - self.damping * vn, 0.0), 0.0)
        vt = rel_velocity - vn[:, None] * normal
        speed = np.maximum(np.linalg.norm(vt, axis=1), 1e-3)  # v_ε = 1 mm/s
        ft = -(self.friction * lam / speed)[:, None] * vt
        return lam[:, None] * normal + ft, np.zeros(len(depth), bool)


def test_viscous_coulomb_creeps_where_the_stick_spring_holds() -> None:
    theta, mu = math.atan(0.5) - 0.05, 0.5
    d = math.sqrt(K_GROUND * BOX.min_apparent_mass)
    viscous = ViscousCoulomb(K_GROUND, d, mu)
    t, s, _, _ = incline(BOX, theta, mu, 1.5, law=viscous)
    settled = t >= 0.5
    creep = abs(s[settled][-1] - s[settled][0])
    t, s, _, _ = incline(BOX, theta, mu, 1.5)
    held = abs(s[settled][-1] - s[settled][0])
    assert creep > 1e-3  # measured 6.6 mm in 1 s (ours: 1e-12 m)
    assert held < 1e-5 and held < creep / 100


# ---------------------------------------------------------------- stiffness limit
def test_check_contact_stiffness_numbers() -> None:
    # ω = sqrt(1e4 / 0.1) = 316 rad/s, ω dt = 0.316 > 0.3
    with pytest.raises(ContactStiffnessError) as info:
        check_contact_stiffness(1e4, 0.1, 1e-3, field="contact.stiffness")
    error = info.value
    assert error.field == "contact.stiffness" and error.stiffness == 1e4
    assert error.max_stiffness == pytest.approx(0.1 * (0.3 / 1e-3) ** 2)  # 9000 N/m
    assert error.substeps == 2
    assert "largest stable stiffness is 9000 N/m" in str(error)
    assert "substeps >= 2" in str(error)
    assert check_contact_stiffness(1e4, 0.1, 1e-3, substeps=2) == pytest.approx(0.158, abs=1e-3)
    assert check_contact_stiffness(9000.0, 0.1, 1e-3) == pytest.approx(STABLE_OMEGA_DT)
    assert max_contact_stiffness(0.1, 1e-3, 4) == pytest.approx(0.1 * 1200.0**2)
    with pytest.raises(ContactStiffnessError, match=r"substeps >= 11"):
        check_contact_stiffness(1e6, 0.1, 1e-3, substeps=3)
    with pytest.raises(SpecError, match="substeps"):
        check_contact_stiffness(1e3, 0.1, 1e-3, substeps=0)
    with pytest.raises(SpecError, match=r"mass = -1"):
        check_contact_stiffness(1e3, -1.0, 1e-3)


def test_scene_refuses_a_too_stiff_or_too_damped_ground() -> None:
    ball = Sphere(0.1, 0.02)  # apparent mass m / 3.5
    m_app = ball.min_apparent_mass
    assert m_app == pytest.approx(0.1 / 3.5)
    k_max = max_contact_stiffness(m_app, 1e-3)
    scene = ObjectScene([ball], Ground((0, 0, 0), (0, 0, 1), 0.5, 1.05 * k_max, 0.0), (0, 0, -G))
    with pytest.raises(ContactStiffnessError, match=r"ground.stiffness = .* largest stable"):
        scene.step(1e-3)
    scene.step(0.5e-3)  # half the step is fine
    with pytest.raises(SpecError, match=r"ground.damping = 40.0 is invalid: must be <= 28.57"):
        ObjectScene([ball], Ground((0, 0, 0), (0, 0, 1), 0.5, 100.0, 40.0), (0, 0, -G)).step(1e-3)
    law = CoulombContact(100.0, 0.0, 0.5, tangential_stiffness=1.05 * k_max)
    scene = ObjectScene([ball], Ground((0, 0, 0), (0, 0, 1), 0.5, 100.0, 0.0), (0, 0, -G), law)
    with pytest.raises(ContactStiffnessError, match=r"law.tangential_stiffness"):
        scene.step(1e-3)


def bounce(omega_dt: float, zeta: float, m: float = 0.1, dt: float = 1e-3, steps: int = 2000):
    """A body dropped onto a unilateral spring at zero depth: depth history / (mg/k).

    Uses the law and the integrator directly (the scene would refuse the stiff cases).
    """
    k = m * (omega_dt / dt) ** 2
    law = CoulombContact(k, 2 * zeta * math.sqrt(k * m), 0.5)
    p, r, v = np.zeros((1, 3)), np.eye(3)[None].copy(), np.zeros((1, 3))
    angular, w, slip = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3))
    out = []
    for _ in range(steps):
        f, _ = law.forces(-p[:, 2], UP, v, slip, dt)
        f[0, 2] -= m * G
        integrate_free_bodies(
            p, r, v, angular, w, np.array([[1 / m]]), np.eye(3)[None], f, 0 * f, dt
        )
        out.append(-p[0, 2])
        if not np.isfinite(p).all() or abs(p[0, 2]) > 1.0:
            break
    return np.array(out) / (m * G / k)


def test_just_below_the_limit_is_stable_and_far_above_diverges() -> None:
    damped = bounce(0.29, 0.5)
    assert damped[-1] == pytest.approx(1.0, rel=1e-6)  # rests at mg/k
    assert damped.min() > 0  # never leaves the ground
    undamped = bounce(0.29, 0.0)
    assert undamped.max() < 2.05  # energy conserved: 0 .. 2 mg/k
    assert bounce(2.5, 0.0).size < 2000 or abs(bounce(2.5, 0.0)[-1]) > 1e3  # diverged
    assert abs(bounce(1.5, 0.5)[-1]) > 1e3  # damped explicit contact diverges earlier
