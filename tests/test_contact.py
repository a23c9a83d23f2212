"""Contact models against their force laws, computed independently in the tests.

* LinearSpring: eqs (10)-(12), F = k (x - x_obj), per fingertip;
* SpringDamper: unilateral sphere-sphere contact, penetration and normal
  recomputed here with plain numpy;
* the ContactModel interface: a new law is one small class, and the simulator
  runs it (checked against the static equilibrium it must produce).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from multifinger.contact import DEFAULT_OBJECT_STIFFNESS, ContactModel, LinearSpring, SpringDamper
from multifinger.control import HandController
from multifinger.exceptions import SpecError
from multifinger.model import HandModel
from multifinger.simulation import simulate
from multifinger.trajectory import Step

OBJ = (0.118, 0.1527, -0.025)  # the paper's Test 2 object point [m]


# ---------------------------------------------------------------- LinearSpring, eqs (10)-(12)
def test_linear_spring_is_eqs_10_to_12(rng: np.random.Generator) -> None:
    anchors = [(0.1, 0.2, -0.03), (-0.05, 0.15, 0.01), (0.0, -0.1, 0.2)]
    spring = LinearSpring(stiffness=73.5, anchors=anchors)
    assert spring.n_fingers == 3
    for _ in range(5):
        x = rng.uniform(-0.3, 0.3, (3, 3))
        xdot = rng.uniform(-1.0, 1.0, (3, 3))
        f = spring.forces(x, xdot)
        for i in range(3):
            # component by component, as eqs (10)-(12) print it
            for axis in range(3):
                assert f[i, axis] == pytest.approx(
                    73.5 * (x[i, axis] - anchors[i][axis]), rel=1e-14, abs=1e-15
                )
        # the spring force does not depend on the velocity
        assert np.array_equal(spring.forces(x, 10.0 * xdot), f)


def test_linear_spring_none_anchor_gives_zero_force(rng: np.random.Generator) -> None:
    spring = LinearSpring(50.0, [OBJ, None])
    x = rng.uniform(-1.0, 1.0, (2, 3))
    f = spring.forces(x, np.zeros((2, 3)))
    assert np.array_equal(f[1], np.zeros(3))
    assert np.allclose(f[0], 50.0 * (x[0] - np.array(OBJ)), rtol=1e-14)
    # the tip sitting on its anchor feels nothing
    x[0] = OBJ
    assert np.array_equal(spring.forces(x, np.ones((2, 3))), np.zeros((2, 3)))


def test_linear_spring_interface() -> None:
    spring = LinearSpring(DEFAULT_OBJECT_STIFFNESS, np.array([OBJ, OBJ]))  # array anchors
    assert isinstance(spring, ContactModel)
    assert DEFAULT_OBJECT_STIFFNESS > 0
    assert spring.stiffness_scale == spring.stiffness == DEFAULT_OBJECT_STIFFNESS
    assert LinearSpring(73.5, [OBJ]).stiffness_scale == 73.5
    assert np.array_equal(spring.reference_points(), np.array([OBJ, OBJ]))
    out = spring.forces(np.zeros((2, 3)), np.zeros((2, 3)))
    out += 1.0  # a new array: the model's state is unchanged
    assert np.array_equal(spring.forces(np.array([OBJ, OBJ]), np.zeros((2, 3))), np.zeros((2, 3)))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"stiffness": 0.0, "anchors": [OBJ]}, "stiffness"),
        ({"stiffness": -5.0, "anchors": [OBJ]}, "stiffness"),
        ({"stiffness": math.nan, "anchors": [OBJ]}, "stiffness"),
        ({"stiffness": 50.0, "anchors": []}, "anchors"),
        ({"stiffness": 50.0, "anchors": [None, None]}, "anchors"),
        ({"stiffness": 50.0, "anchors": [(0.0, 1.0)]}, "anchors[0]"),
        ({"stiffness": 50.0, "anchors": [OBJ, (0.0, math.inf, 0.0)]}, "anchors[1][1]"),
        ({"stiffness": 50.0, "anchors": 3.0}, "anchors"),
        ({"stiffness": 50.0, "anchors": "abc"}, "anchors[0]"),
    ],
)
def test_linear_spring_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(SpecError) as info:
        LinearSpring(**kwargs)
    assert info.value.field == field


# ---------------------------------------------------------------- SpringDamper
CENTER = np.array([0.1, 0.15, -0.025])
R, TIP_R = 0.02, 0.005


def penetration(x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, np.ndarray]:
    """delta, delta_dot and the outward object normal at the tip, computed from scratch."""
    d = x - CENTER
    dist = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    n = d / dist
    delta = R + TIP_R - dist
    delta_dot = -float(xdot @ n)
    return delta, delta_dot, n


def tip_at(direction: np.ndarray, delta: float) -> np.ndarray:
    """A tip centre at penetration ``delta`` along ``direction`` from the object centre."""
    u = direction / np.linalg.norm(direction)
    return CENTER + (R + TIP_R - delta) * u


def test_spring_damper_zero_when_not_touching(rng: np.random.Generator) -> None:
    for law in ("linear", "hunt_crossley"):
        sd = SpringDamper(1e4, 30.0, tuple(CENTER), R, TIP_R, 4, law=law)
        dirs = rng.normal(size=(4, 3))
        x = np.array([tip_at(d, -g) for d, g in zip(dirs, (1e-6, 1e-3, 0.01, 0.5))])
        xdot = rng.normal(size=(4, 3)) * 5.0  # fast approach or not: no contact yet
        assert np.array_equal(sd.forces(x, xdot), np.zeros((4, 3)))


def test_spring_damper_linear_law_when_pressing(rng: np.random.Generator) -> None:
    k, d = 2.0e4, 15.0
    sd = SpringDamper(k, d, tuple(CENTER), R, TIP_R, n_fingers=1)
    for _ in range(20):
        x = tip_at(rng.normal(size=3), rng.uniform(1e-4, 4e-3))
        xdot = rng.normal(size=3) * 0.05
        delta, delta_dot, n = penetration(x, xdot)
        assert delta > 0
        lam = max(k * delta + d * delta_dot, 0.0)
        f = sd.forces(x[None], xdot[None])[0]
        assert np.allclose(f, -lam * n, rtol=1e-12, atol=1e-15)
        # the force acts along the object normal, towards the object (it pushes the object)
        if lam > 0:
            assert np.linalg.norm(np.cross(f, n)) < 1e-12 * np.linalg.norm(f)
            assert f @ n < 0


def test_spring_damper_hunt_crossley_law_when_pressing(rng: np.random.Generator) -> None:
    k, d, p = 3.0e6, 2.0e5, 1.5
    sd = SpringDamper(k, d, tuple(CENTER), R, TIP_R, 1, law="hunt_crossley", exponent=p)
    for _ in range(20):
        x = tip_at(rng.normal(size=3), rng.uniform(1e-4, 4e-3))
        xdot = rng.normal(size=3) * 0.05
        delta, delta_dot, n = penetration(x, xdot)
        lam = max(k * delta**p * (1.0 + d / k * delta_dot), 0.0)
        f = sd.forces(x[None], xdot[None])[0]
        assert np.allclose(f, -lam * n, rtol=1e-12, atol=1e-15)


def test_spring_damper_never_pulls() -> None:
    k, d = 1e3, 50.0
    u = np.array([0.0, 1.0, 0.0])
    x = tip_at(u, 1e-3)[None]
    for law in ("linear", "hunt_crossley"):
        sd = SpringDamper(k, d, tuple(CENTER), R, TIP_R, 1, law=law, exponent=1.0)
        # separating fast (delta_dot = -30 m/s): linear k delta + d delta_dot = 1 - 1500,
        # Hunt-Crossley (k + d delta_dot) delta = 1 - 1.5: both < 0 -> clipped at 0
        assert np.array_equal(sd.forces(x, 30.0 * u[None]), np.zeros((1, 3)))
        # separating slowly: still pushing, and less than the static force
        slow = sd.forces(x, 0.001 * u[None])[0]
        static = sd.forces(x, np.zeros((1, 3)))[0]
        assert np.allclose(static, -k * 1e-3 * u, rtol=1e-12)
        assert 0 < -slow @ u < -static @ u


def test_hunt_crossley_is_continuous_at_first_touch_linear_law_jumps() -> None:
    k, d, speed = 1e4, 30.0, 2.0  # approach at 2 m/s
    u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    v_in = -speed * u[None]  # towards the centre: delta_dot = +2 m/s
    linear = SpringDamper(k, d, tuple(CENTER), R, TIP_R, 1)
    hc = SpringDamper(k, d, tuple(CENTER), R, TIP_R, 1, law="hunt_crossley", exponent=1.5)
    outside = tip_at(u, -1e-12)[None]
    inside = tip_at(u, 1e-9)[None]
    for model in (linear, hc):
        assert np.array_equal(model.forces(outside, v_in), np.zeros((1, 3)))
    # Linear (Kelvin-Voigt): a jump of d * delta_dot = 60 N across 1 nm.
    assert np.linalg.norm(linear.forces(inside, v_in)) == pytest.approx(d * speed, rel=1e-3)
    # Hunt-Crossley: (k + d delta_dot) delta^1.5 = 1e4 * 3.2e-14 N, continuous.
    hc_force = np.linalg.norm(hc.forces(inside, v_in))
    assert hc_force == pytest.approx((k + d * speed) * (1e-9) ** 1.5, rel=1e-3)
    assert hc_force < 1e-9


def test_spring_damper_several_fingers_are_independent(rng: np.random.Generator) -> None:
    sd = SpringDamper(5e3, 10.0, tuple(CENTER), R, TIP_R, n_fingers=3)
    x = np.array([tip_at(rng.normal(size=3), g) for g in (2e-3, -2e-3, 1e-3)])
    xdot = rng.normal(size=(3, 3)) * 0.01
    f = sd.forces(x, xdot)
    for i in range(3):
        single = SpringDamper(5e3, 10.0, tuple(CENTER), R, TIP_R, 1).forces(
            x[i : i + 1], xdot[i : i + 1]
        )
        assert np.array_equal(f[i], single[0])
    assert np.array_equal(f[1], np.zeros(3))
    assert np.array_equal(sd.reference_points(), np.tile(CENTER, (3, 1)))
    assert sd.stiffness_scale == 5e3


@pytest.mark.parametrize(
    "change, field",
    [
        ({"law": "coulomb"}, "law"),
        ({"law": "Linear"}, "law"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"damping": -1.0}, "damping"),
        ({"radius": -0.01}, "radius"),
        ({"tip_radius": -0.01}, "tip_radius"),
        ({"exponent": 0.0}, "exponent"),
        ({"n_fingers": 0}, "n_fingers"),
        ({"n_fingers": 2.0}, "n_fingers"),
        ({"n_fingers": True}, "n_fingers"),
        ({"center": (0.0, 0.0)}, "center"),
    ],
)
def test_spring_damper_validation(change: dict, field: str) -> None:
    kwargs = {
        "stiffness": 1e3,
        "damping": 1.0,
        "center": (0.0, 0.0, 0.0),
        "radius": 0.01,
        "tip_radius": 0.005,
        "n_fingers": 2,
        **change,
    }
    with pytest.raises(SpecError) as info:
        SpringDamper(**kwargs)
    assert info.value.field == field


# ---------------------------------------------------------------- a third model in one file
class ConstantForce(ContactModel):
    """Every fingertip pushes the object with the same constant force."""

    def __init__(self, force: tuple[float, float, float], n_fingers: int) -> None:
        self.force = np.asarray(force, dtype=float)
        self.n_fingers = n_fingers

    def forces(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        return np.tile(self.force, (len(positions), 1))

    @property
    def stiffness_scale(self) -> float:
        return 0.0

    def reference_points(self) -> np.ndarray:
        return np.zeros((self.n_fingers, 3))


def test_contact_model_is_abstract() -> None:
    with pytest.raises(TypeError):
        ContactModel()  # type: ignore[abstract]


@pytest.mark.parametrize("compensate", [True, False])
def test_new_contact_model_runs_in_the_simulator(paper_model: HandModel, compensate: bool) -> None:
    """A user-defined force law plugs into the simulator unchanged.

    The fingertips feel -F (the reaction). With eq. (34)'s J^T F feed-forward the
    controller cancels it and the joints stay on the reference; without it the
    hand settles where the PD balances the load: the plant at rest has
    tau = G + J^T F and the controller gives tau = M kp (q_d - q) + G, so
    e = (M kp)^-1 J^T F (no contact-free formula shares this value).
    """
    m = paper_model
    q_d = np.tile([0.3, 0.4, 0.2], 2)
    force = (0.02, -0.05, 0.0)
    contact = ConstantForce(force, m.n_fingers)
    ctrl = HandController(m, compensate_contact=compensate)
    res = simulate(m, ctrl, Step(tuple(q_d), tuple(q_d)), 3.0, contact)
    assert np.array_equal(res.contact_force, np.broadcast_to(force, res.contact_force.shape))
    assert np.array_equal(res.measured_force, res.contact_force)
    qf = res.q[-1]
    if compensate:
        assert np.max(np.abs(res.joint_error)) < 1e-9
    else:
        e_pred = np.linalg.solve(
            100.0 * m.mass_matrix(qf), m.fingertip_jacobian(qf).T @ np.tile(force, 2)
        )
        assert np.max(np.abs(e_pred)) > 0.05  # a visible offset [rad]
        assert np.allclose(res.joint_error[-1], e_pred, rtol=1e-6, atol=1e-9)
        assert np.max(np.abs(res.v[-1])) < 1e-6  # at rest
