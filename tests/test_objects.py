"""Free rigid objects against independent truths.

* default inertias against a brute-force voxel integration of each solid;
* ``sphere_contact`` against signed-distance formulas written here
  independently (hypothesis), and hand-made face/edge/corner/rim/inside cases;
* the free-body integrator: world angular momentum over 10 s of tumbling,
  the analytic torque-free precession of an axisymmetric body, Pinocchio's
  ``aba`` on ``pinocchio_model()`` for the accelerations, a thrown body's
  parabola;
* the scene: resting penetrations mg/k, mg/(4k), mg/(16k); bad inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from multifinger.contact import CoulombContact
from multifinger.exceptions import ShapeError, SpecError
from multifinger.objects import (
    CYLINDER_RIM_SAMPLES,
    OBJECT_TYPES,
    BodyState,
    Box,
    Cylinder,
    FreeBody,
    Ground,
    ObjectScene,
    RigidObject,
    Sphere,
    make_object,
    point_wrench,
)

G = np.array([0.0, 0.0, -9.81])
SHAPES = {
    "sphere": Sphere(0.3, 0.04),
    "box": Box(0.5, (0.1, 0.06, 0.03)),
    "cylinder": Cylinder(0.2, 0.03, 0.12),
}


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return pin.exp3(rng.normal(size=3))


# ---------------------------------------------------------------- shapes and inertia
def voxel_inertia(obj: RigidObject, n: int = 60) -> tuple[np.ndarray, float]:
    """Inertia and volume of the uniform solid from a voxel grid (independent of the classes)."""
    if obj.kind == "sphere":
        half = np.full(3, obj.radius)
    elif obj.kind == "box":
        half = np.array(obj.size) / 2
    else:
        half = np.array([obj.radius, obj.radius, obj.length / 2])
    x, y, z = np.meshgrid(*[((np.arange(n) + 0.5) / n * 2 - 1) * h for h in half], indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    if obj.kind == "sphere":
        inside = np.linalg.norm(pts, axis=1) <= obj.radius
    elif obj.kind == "box":
        inside = np.all(np.abs(pts) <= np.array(obj.size) / 2, axis=1)
    else:
        inside = (np.hypot(pts[:, 0], pts[:, 1]) <= obj.radius) & (
            np.abs(pts[:, 2]) <= obj.length / 2
        )
    p = pts[inside]
    dm = obj.mass / len(p)
    inertia = dm * (np.sum(p * p) * np.eye(3) - p.T @ p)
    return inertia, len(p) * np.prod(2 * half / n)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_default_inertia_and_volume_match_voxel_integration(shape: str) -> None:
    obj = SHAPES[shape]
    inertia, volume = voxel_inertia(obj)
    assert np.allclose(obj.inertia_body, inertia, rtol=0.03, atol=1e-3 * np.max(inertia))
    assert obj.volume == pytest.approx(volume, rel=0.03)
    assert obj.kind == shape
    assert OBJECT_TYPES[shape] is type(obj)


def test_closed_form_inertias() -> None:
    assert np.allclose(Sphere(2.0, 0.1).inertia_body, np.eye(3) * 0.4 * 2.0 * 0.01)
    a, b, c = 0.1, 0.2, 0.3
    assert np.allclose(
        Box(1.2, (a, b, c)).inertia_body,
        np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 10,
    )
    cyl = Cylinder(3.0, 0.1, 0.4)
    assert np.allclose(cyl.inertia_body, np.diag([0.0475, 0.0475, 0.015]))
    assert Box(1.0, (0.1, 0.2, 0.2)).bounding_radius == pytest.approx(0.15)
    assert cyl.bounding_radius == pytest.approx(math.hypot(0.1, 0.2))


def test_custom_inertia_and_world_inertia(rng: np.random.Generator) -> None:
    inertia = ((0.02, 0.001, 0.0), (0.001, 0.03, 0.0), (0.0, 0.0, 0.04))
    box = Box(1.0, (0.1, 0.1, 0.1), inertia=inertia)
    assert np.allclose(box.inertia_body, inertia)
    rotation = random_rotation(rng)
    world = box.inertia_world(rotation)
    assert np.allclose(world, rotation @ np.array(inertia) @ rotation.T)
    assert np.allclose(box.inverse_inertia_body @ box.inertia_body, np.eye(3))


def test_make_object() -> None:
    assert make_object("sphere", mass=0.1, radius=0.02) == Sphere(0.1, 0.02)
    assert make_object("cylinder", mass=0.1, radius=0.02, length=0.1).length == 0.1
    with pytest.raises(
        SpecError,
        match=r"shape = 'cone' is invalid: must be one of box, capsule, cylinder, mesh, sphere",
    ):
        make_object("cone", mass=1.0)
    with pytest.raises(SpecError, match="bad fields"):
        make_object("box", mass=1.0, radius=0.1)


@pytest.mark.parametrize(
    "build, field, message",
    [
        (lambda: Sphere(0.0, 0.1), "mass", r"must be in \[1 mg, 100 kg\]"),
        (lambda: Sphere(-1.0, 0.1), "mass", r"must be in"),
        (lambda: Sphere(math.nan, 0.1), "mass", r"finite"),
        (lambda: Sphere(5e3, 0.1), "mass", r"must be in"),
        (lambda: Sphere(1.0, 0.0), "radius", r"must be in \[1 mm, 2 m\]"),
        (lambda: Box(1.0, (0.1, 0.1)), "size", r"list of 3"),
        (lambda: Box(1.0, (0.1, -0.1, 0.1)), "size", r"every edge must be in"),
        (lambda: Box(1.0, (0.1, math.nan, 0.1)), r"size\[1\]", r"finite"),
        (lambda: Cylinder(1.0, 0.1, 0.0), "length", r"must be in"),
        (lambda: Cylinder(1.0, math.inf, 0.1), "radius", r"finite"),
        (
            lambda: Sphere(1.0, 0.1, inertia=np.diag([1.0, 1.0, 3.0])),
            "inertia",
            r"triangle inequality.*1 \+ 1 < 3",
        ),
        (
            lambda: Sphere(1.0, 0.1, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]),
            "inertia",
            r"not symmetric",
        ),
        (lambda: Sphere(1.0, 0.1, inertia=np.diag([1.0, -1.0, 1.0])), "inertia", r"not all > 0"),
        (
            lambda: Sphere(1.0, 0.1, inertia=np.diag([1.0, math.nan, 1.0])),
            "inertia",
            r"NaN or inf",
        ),
        (lambda: Sphere(1.0, 0.1, inertia=np.eye(2)), "inertia", r"shape \(2, 2\)"),
        (lambda: Sphere(1.0, 0.1, inertia="heavy"), "inertia", r"symmetric"),
    ],
)
def test_bad_object_fields_raise_spec_error(build, field: str, message: str) -> None:
    with pytest.raises(SpecError, match=rf"^{field} = .* is invalid: .*{message}") as info:
        build()
    assert info.value.field == field.replace("\\", "")


def test_triangle_inequality_boundary_is_accepted() -> None:
    # a flat plate: I_z = I_x + I_y exactly
    Sphere(1.0, 0.1, inertia=np.diag([1.0, 2.0, 3.0]))


# ---------------------------------------------------------------- sphere_contact geometry
def sdf(obj: RigidObject, x: np.ndarray) -> np.ndarray:
    """Signed distance to the surface, body frame (the textbook formulas, written here)."""
    if obj.kind == "sphere":
        return np.linalg.norm(x, axis=1) - obj.radius
    if obj.kind == "box":
        q = np.abs(x) - np.array(obj.size) / 2
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    d = np.stack(
        [np.hypot(x[:, 0], x[:, 1]) - obj.radius, np.abs(x[:, 2]) - obj.length / 2], axis=1
    )
    return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)


@settings(max_examples=60, deadline=None)
@given(
    shape=st.sampled_from(sorted(SHAPES)),
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([0.3, 1.0, 2.0]),
    radius=st.floats(0.0, 0.03),
)
def test_sphere_contact_matches_signed_distance(
    shape: str, seed: int, scale: float, radius: float
) -> None:
    obj = SHAPES[shape]
    rng = np.random.default_rng(seed)
    position = rng.uniform(-1, 1, 3)
    rotation = random_rotation(rng)
    body = rng.uniform(-1, 1, (40, 3)) * obj.bounding_radius * scale
    centers = body @ rotation.T + position
    depth, point, normal = obj.sphere_contact(position, rotation, centers, radius)
    assert depth.shape == (40,) and point.shape == normal.shape == (40, 3)
    distance = sdf(obj, body)
    assert np.allclose(depth, radius - distance, atol=1e-12)
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    # the point is on the surface, and the centre lies along the normal from it
    point_body = (point - position) @ rotation
    assert np.allclose(sdf(obj, point_body), 0.0, atol=1e-12)
    assert np.allclose(point + (radius - depth)[:, None] * normal, centers, atol=1e-12)
    # the point is the nearest surface point: no other sampled surface point is closer
    far = distance > 0
    if far.any():
        brute = surface_samples(obj)
        nearest = np.min(np.linalg.norm(body[far, None, :] - brute[None], axis=2), axis=1)
        assert np.all(distance[far] <= nearest + 1e-12)
        assert np.allclose(distance[far], nearest, atol=0.05 * obj.bounding_radius)


def surface_samples(obj: RigidObject, n: int = 40) -> np.ndarray:
    """Dense points on the surface (brute-force nearest-point truth)."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(20000, 3))
    if obj.kind == "sphere":
        return obj.radius * x / np.linalg.norm(x, axis=1, keepdims=True)
    if obj.kind == "box":
        h = np.array(obj.size) / 2
        p = rng.uniform(-1, 1, (20000, 3)) * h
        axis = rng.integers(0, 3, 20000)
        p[np.arange(20000), axis] = np.sign(rng.uniform(-1, 1, 20000)) * h[axis]
        return p
    angle = rng.uniform(0, 2 * math.pi, 20000)
    z = rng.uniform(-1, 1, 20000) * obj.length / 2
    side = np.stack([obj.radius * np.cos(angle), obj.radius * np.sin(angle), z], axis=1)
    rho = obj.radius * np.sqrt(rng.uniform(0, 1, 20000))
    cap = np.stack([rho * np.cos(angle), rho * np.sin(angle), np.sign(z) * obj.length / 2], axis=1)
    return np.vstack([side, cap])


def test_box_faces_edges_corners_and_inside() -> None:
    box = Box(1.0, (0.2, 0.4, 0.6))  # half (0.1, 0.2, 0.3)
    a = 0.01
    centers = np.array(
        [
            [0.1 + a, 0.0, 0.0],  # +x face
            [0.0, -0.2 - a, 0.05],  # -y face
            [0.1 + a, 0.2 + a, 0.0],  # +x+y edge
            [-0.1 - a, 0.2 + a, -0.3 - a],  # corner
            [0.0, 0.0, 0.0],  # centre inside: nearest face is x (half 0.1)
            [0.0, 0.15, 0.0],  # inside, nearer the +y face
        ]
    )
    depth, point, normal = box.sphere_contact(np.zeros(3), np.eye(3), centers, 0.02)
    s2, s3 = 1 / math.sqrt(2), 1 / math.sqrt(3)
    assert np.allclose(
        normal,
        [[1, 0, 0], [0, -1, 0], [s2, s2, 0], [-s3, s3, -s3], [1, 0, 0], [0, 1, 0]],
    )
    assert np.allclose(
        depth, [0.01, 0.01, 0.02 - a * math.sqrt(2), 0.02 - a * math.sqrt(3), 0.12, 0.07]
    )
    assert np.allclose(point[3], [-0.1, 0.2, -0.3])
    assert np.allclose(point[2], [0.1, 0.2, 0.0])
    assert np.allclose(point[4], [0.1, 0.0, 0.0])


def test_cylinder_side_caps_rim_and_inside() -> None:
    cyl = Cylinder(1.0, 0.05, 0.2)  # half length 0.1
    a = 0.01
    centers = np.array(
        [
            [0.05 + a, 0.0, 0.03],  # side
            [0.02, 0.01, -0.1 - a],  # bottom cap
            [0.0, 0.05 + a, 0.1 + a],  # rim
            [0.0, 0.0, 0.0],  # centre: the side (0.05) is nearer than the caps (0.1)
            [0.0, 0.0, 0.09],  # on the axis near the top cap
            [0.0, 0.0, 0.5],  # on the axis, above
        ]
    )
    depth, point, normal = cyl.sphere_contact(np.zeros(3), np.eye(3), centers, 0.02)
    s2 = 1 / math.sqrt(2)
    assert np.allclose(
        normal[[0, 1, 2, 4, 5]], [[1, 0, 0], [0, 0, -1], [0, s2, s2], [0, 0, 1], [0, 0, 1]]
    )
    assert np.allclose(depth, [0.01, 0.01, 0.02 - a * math.sqrt(2), 0.07, 0.03, -0.38])
    assert np.allclose(point[2], [0.0, 0.05, 0.1])
    assert np.allclose(np.linalg.norm(normal[3]), 1.0) and normal[3, 2] == 0.0


def test_sphere_contact_posed_and_per_sphere_radius(rng: np.random.Generator) -> None:
    ball = Sphere(1.0, 0.1)
    position = np.array([0.3, -0.2, 0.5])
    centers = position + np.array([[0.0, 0.0, 0.15], [0.12, 0.0, 0.0]])
    depth, point, normal = ball.sphere_contact(
        position, random_rotation(rng), centers, np.array([0.06, 0.01])
    )
    assert np.allclose(depth, [0.01, -0.01])
    assert np.allclose(normal, [[0, 0, 1], [1, 0, 0]])
    assert np.allclose(point, position + np.array([[0, 0, 0.1], [0.1, 0, 0]]))


# ---------------------------------------------------------------- plane contact
@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_plane_contact_matches_signed_distance_of_lowest_points(
    shape: str, rng: np.random.Generator
) -> None:
    obj = SHAPES[shape]
    for _ in range(5):
        rotation = random_rotation(rng)
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        plane_point = rng.uniform(-0.1, 0.1, 3)
        position = plane_point + normal * rng.uniform(-0.02, 0.05)
        depth, point = obj.plane_contact(position, rotation, plane_point, normal)
        assert depth.shape == (obj.n_ground_points,)
        assert np.allclose(depth, (plane_point - point) @ normal)
        # the deepest point is the object's lowest surface point (exact for box and sphere)
        body = surface_samples(obj)
        lowest = np.max((plane_point - (body @ rotation.T + position)) @ normal)
        tol = obj.bounding_radius * (1 - math.cos(math.pi / CYLINDER_RIM_SAMPLES))
        assert lowest - (tol if shape == "cylinder" else 1e-12) <= depth.max() <= lowest + 1e-3
        assert np.allclose(sdf(obj, (point - position) @ rotation), 0.0, atol=1e-12)
    assert SHAPES["box"].n_ground_points == 8
    assert SHAPES["cylinder"].n_ground_points == 2 * CYLINDER_RIM_SAMPLES == 32
    assert SHAPES["sphere"].n_ground_points == 1


# ---------------------------------------------------------------- BodyState
def test_body_state_quaternion_and_round_trips(rng: np.random.Generator) -> None:
    s = math.sqrt(0.5)
    state = BodyState((1, 2, 3), (0.0, 0.0, s, s), (0.1, 0, 0), (0, 0, 1))
    assert np.allclose(state.rotation @ [1, 0, 0], [0, 1, 0])  # 90° about z
    assert BodyState.from_array(state.as_array()) == state
    rotation = random_rotation(rng)
    again = BodyState.from_pose((0, 0, 1), rotation)
    assert np.allclose(again.rotation, rotation)
    assert again.quaternion[3] >= 0
    nearly = BodyState(quaternion=(0.0, 0.0, 0.0, 1.0 + 5e-4))
    assert nearly.quaternion == (0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"quaternion": (0, 0, 0, 0)}, r"quaternion = .* unit quaternion .*not zero"),
        ({"quaternion": (0, 0, 0, 2)}, r"quaternion = .*its norm is 2"),
        ({"quaternion": (0, 0, 1)}, r"quaternion = .*list of 4"),
        ({"position": (0, math.nan, 0)}, r"position\[1\] = nan is invalid: must be a finite"),
        ({"velocity": (0, 0, math.inf)}, r"velocity\[2\] = inf"),
        ({"angular_velocity": "fast"}, r"angular_velocity = 'fast'"),
    ],
)
def test_body_state_refuses_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        BodyState(**kwargs)


def test_body_state_from_pose_refuses_non_rotation() -> None:
    with pytest.raises(SpecError, match=r"rotation = .* must be a 3x3 rotation matrix"):
        BodyState.from_pose(rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(SpecError, match="must be 13 numbers"):
        BodyState.from_array(np.zeros(12))


# ---------------------------------------------------------------- free flight
@pytest.mark.slow
def test_tumbling_box_keeps_world_angular_momentum_over_10_s() -> None:
    box = SHAPES["box"]
    body = FreeBody(
        box, BodyState(velocity=(0.1, 0, 0), angular_velocity=(3.0, 0.2, 5.0)), (0, 0, 0)
    )
    L0, p0, E0 = body.angular_momentum, body.linear_momentum, body.kinetic_energy
    w0 = np.array(body.state.angular_velocity)
    for _ in range(10000):  # 10 s at 1 ms
        body.step(1e-3)
    assert np.linalg.norm(body.angular_momentum - L0) <= 1e-6 * np.linalg.norm(L0)
    assert np.allclose(body.linear_momentum, p0, rtol=0, atol=1e-15)
    # measured 3.7e-7 (docs/objects.md); first-order Lie-Euler drifts 3 %
    assert abs(body.kinetic_energy - E0) <= 2e-6 * E0
    # it did tumble: the angular velocity moved a lot
    assert np.linalg.norm(np.array(body.state.angular_velocity) - w0) > 1.0
    assert np.allclose(body.rotation @ body.rotation.T, np.eye(3), atol=1e-12)


def test_axisymmetric_body_precesses_as_the_closed_form() -> None:
    """Torque-free cylinder: body-frame ω⊥ turns at λ = (I3 - I1)/I1 ω3, ω3 constant."""
    cyl = SHAPES["cylinder"]
    i1, i3 = cyl.inertia_body[0, 0], cyl.inertia_body[2, 2]
    w_body0 = np.array([1.5, 0.0, 4.0])
    body = FreeBody(cyl, BodyState(angular_velocity=tuple(w_body0)), (0, 0, 0))
    dt, steps = 1e-3, 2000
    for _ in range(steps):
        body.step(dt)
    t = dt * steps
    lam = (i3 - i1) / i1 * w_body0[2]
    expected = np.array(
        [1.5 * math.cos(lam * t), 1.5 * math.sin(lam * t), 4.0]
    )  # dω1/dt = -λ ω2, dω2/dt = λ ω1
    w_body = body.rotation.T @ np.array(body.state.angular_velocity)
    assert np.allclose(w_body, expected, atol=2e-4)


def aba_accelerations(obj, state, force, torque, gravity):
    """World COM and angular accelerations from Pinocchio's ABA on the free-flyer model."""
    model = obj.pinocchio_model(gravity)
    data = model.createData()
    rotation = state.rotation
    q = np.concatenate([state.position, state.quaternion])
    w_local = rotation.T @ np.array(state.angular_velocity)
    v_local = rotation.T @ np.array(state.velocity)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[1] = pin.Force(rotation.T @ force, rotation.T @ torque)
    a = pin.aba(model, data, q, np.concatenate([v_local, w_local]), np.zeros(6), fext)
    linear = rotation @ (a[:3] + np.cross(w_local, v_local))  # spatial -> classical
    return linear, rotation @ a[3:]


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_accelerations_match_pinocchio_aba(shape: str, rng: np.random.Generator) -> None:
    obj = SHAPES[shape]
    for _ in range(5):
        state = BodyState.from_pose(
            rng.uniform(-1, 1, 3),
            random_rotation(rng),
            rng.uniform(-1, 1, 3),
            rng.uniform(-5, 5, 3),
        )
        force, torque = rng.uniform(-2, 2, 3), rng.uniform(-0.05, 0.05, 3)
        linear, angular = aba_accelerations(obj, state, force, torque, G)
        body = FreeBody(obj, state, G)
        ours_linear, ours_angular = body.acceleration(force, torque)
        assert np.allclose(ours_linear, linear, rtol=1e-10, atol=1e-10)
        assert np.allclose(ours_angular, angular, rtol=1e-9, atol=1e-9)
        # and the integrator itself: one tiny step is the same acceleration
        h = 1e-6
        body.step(h, force, torque)
        after = body.state
        assert np.allclose((np.array(after.velocity) - state.velocity) / h, linear, rtol=1e-6)
        fd = (np.array(after.angular_velocity) - state.angular_velocity) / h
        assert np.allclose(fd, angular, rtol=1e-4, atol=1e-4 * np.linalg.norm(angular))


def test_thrown_body_follows_the_parabola() -> None:
    p0, v0 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.5, 4.0])
    dt = 1e-3
    errors = []
    for scale in (1, 2):
        h = dt / scale
        scene = ObjectScene([SHAPES["sphere"]], None, G)
        scene.reset([BodyState(tuple(p0), velocity=tuple(v0), angular_velocity=(0, 3, 0))])
        for _ in range(800 * scale):
            scene.step(h)
        t = scene.time
        assert t == pytest.approx(0.8)
        n = 800 * scale
        # the exact discrete solution of semi-implicit Euler ...
        discrete = p0 + v0 * t + G * h * h * n * (n + 1) / 2
        assert np.allclose(scene.positions[0], discrete, rtol=0, atol=1e-12)
        assert np.allclose(scene.velocities[0], v0 + G * t, atol=1e-12)
        # ... is the parabola plus the first-order lag g t h / 2
        exact = p0 + v0 * t + 0.5 * G * t * t
        errors.append(np.linalg.norm(scene.positions[0] - exact))
        assert errors[-1] == pytest.approx(0.5 * 9.81 * t * h, rel=1e-6)
    assert errors[1] == pytest.approx(errors[0] / 2, rel=1e-6)


def test_scene_free_flight_equals_free_body(rng: np.random.Generator) -> None:
    objects = list(SHAPES.values())
    states = [
        BodyState.from_pose(
            rng.uniform(-1, 1, 3), random_rotation(rng), rng.normal(size=3), rng.normal(size=3) * 3
        )
        for _ in objects
    ]
    scene = ObjectScene(objects, None, G)
    scene.reset(states)
    bodies = [FreeBody(o, s, G) for o, s in zip(objects, states)]
    force, torque = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)) * 0.01
    for _ in range(200):
        scene.step(1e-3, force, torque)
        for i, b in enumerate(bodies):
            b.step(1e-3, force[i], torque[i])
    for i, b in enumerate(bodies):
        assert np.allclose(scene.positions[i], b.state.position, atol=1e-14)
        assert np.allclose(scene.rotations[i], b.rotation, atol=1e-14)
        assert np.allclose(scene.angular_velocities[i], b.state.angular_velocity, atol=1e-12)
        assert np.allclose(scene.state(i).as_array(), b.state.as_array(), atol=1e-12)


# ---------------------------------------------------------------- resting on the ground
def settle(obj, state, k=1e3, mu=0.5, steps=3000, dt=1e-3):
    ground = Ground((0, 0, 0), (0, 0, 1), mu, k, math.sqrt(k * obj.min_apparent_mass))
    scene = ObjectScene([obj], ground, G)
    scene.reset([state])
    for _ in range(steps):
        contacts = scene.step(dt)
    return scene, contacts


def test_resting_sphere_penetrates_mg_over_k() -> None:
    ball = Sphere(0.2, 0.03)
    scene, contacts = settle(ball, BodyState((0, 0, 0.03)))
    assert contacts.depth[0] == pytest.approx(0.2 * 9.81 / 1e3, rel=1e-6)
    assert scene.positions[0, 2] == pytest.approx(0.03 - 0.2 * 9.81 / 1e3, rel=1e-6)
    assert np.allclose(contacts.points[0], scene.positions[0] - [0, 0, 0.03])
    assert np.allclose(contacts.forces[0], [0, 0, 0.2 * 9.81], rtol=1e-6, atol=1e-9)


def test_resting_box_four_corners_mg_over_4k() -> None:
    box = Box(0.4, (0.05, 0.08, 0.03))
    _, contacts = settle(box, BodyState((0, 0, 0.015)))
    touching = contacts.touching
    assert touching.sum() == 4
    assert np.allclose(contacts.depth[touching], 0.4 * 9.81 / (4 * 1e3), rtol=1e-6)
    assert np.allclose(contacts.forces[touching, 2], 0.4 * 9.81 / 4, rtol=1e-6)
    assert np.allclose(contacts.total_force(1), [[0, 0, 0.4 * 9.81]], rtol=1e-6, atol=1e-9)
    assert not contacts.sliding.any()
    assert np.array_equal(contacts.owner, np.zeros(8))


def test_standing_cylinder_sixteen_rim_points_mg_over_16k() -> None:
    cyl = Cylinder(0.3, 0.02, 0.06)
    _, contacts = settle(cyl, BodyState((0, 0, 0.03)))
    assert contacts.touching.sum() == CYLINDER_RIM_SAMPLES
    assert np.allclose(contacts.depth[contacts.touching], 0.3 * 9.81 / (16 * 1e3), rtol=1e-6)


# ---------------------------------------------------------------- the scene's API
def test_point_wrench() -> None:
    points = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.0]])
    forces = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 2.0]])
    force, torque = point_wrench(points, forces, np.zeros(3))
    assert np.allclose(force, [0, 1, 2])
    assert np.allclose(torque, [0.4, 0.0, 0.1])  # (0.1 x) × (1 y) = 0.1 z; (0.2 y) × (2 z) = 0.4 x
    force, torque = point_wrench([0.1, 0, 0], [0, 1, 0], [0.1, 0, 0])
    assert np.allclose(torque, 0.0)


def test_scene_wrench_turns_into_motion_and_point_velocity() -> None:
    ball = Sphere(1.0, 0.1)  # I = 0.004
    scene = ObjectScene([ball], None, np.zeros(3))
    force, torque = point_wrench([0.0, 0.1, 0.0], [1.0, 0.0, 0.0], np.zeros(3))
    scene.step(1e-3, force[None], torque[None])
    assert np.allclose(scene.velocities[0], [1e-3, 0, 0])
    assert np.allclose(scene.angular_momenta[0], [0, 0, -1e-4])
    assert np.allclose(scene.angular_velocities[0], [0, 0, -1e-4 / 0.004])
    v = scene.point_velocity(0, scene.positions[0] + np.array([[0.1, 0.0, 0.0]]))
    assert np.allclose(v, [[1e-3, 0.1 * -0.025, 0]])
    assert scene.kinetic_energy()[0] == pytest.approx(0.5 * 1e-6 + 0.5 * 0.004 * 0.025**2)


def test_scene_refuses_bad_setups() -> None:
    ground = Ground((0, 0, 0), (0, 0, 1), 0.5, 1e3, 1.0)
    scene = ObjectScene([SHAPES["box"]], ground, G)
    # default tolerance: max(1 mm, 2 m g / k) = 9.81 mm
    with pytest.raises(SpecError, match=r"states\[0\].position = .* box starts 0.015 m below"):
        scene.reset([BodyState((0, 0, 0.0))])  # half height 0.015
    with pytest.raises(SpecError, match=r"at most 0.00981 m below \(start_tolerance\)"):
        scene.reset([BodyState((0, 0, 0.005))])
    scene.reset([BodyState((0, 0, 0.0145))])  # 0.5 mm: within the tolerance
    with pytest.raises(SpecError, match=r"may start at most 0.0002 m below"):
        ObjectScene([SHAPES["box"]], ground, G, start_tolerance=2e-4).reset(
            [BodyState((0, 0, 0.0145))]
        )
    soft = Ground((0, 0, 0), (0, 0, 1), 0.5, 100.0, 1.0)  # 2 m g / k = 98 mm
    ObjectScene([SHAPES["box"]], soft, G).reset([BodyState((0, 0, -0.05))])
    with pytest.raises(SpecError, match="must be 1 BodyState"):
        scene.reset([])
    with pytest.raises(ShapeError, match=r"force has shape \(3,\), expected \(1, 3\)"):
        scene.step(1e-3, np.zeros(3))
    with pytest.raises(ShapeError, match="torque"):
        scene.step(1e-3, None, np.zeros((2, 3)))
    with pytest.raises(SpecError, match="objects"):
        ObjectScene([], ground, G)
    with pytest.raises(SpecError, match=r"gravity = .*list of 3"):
        ObjectScene([SHAPES["box"]], ground, (0, -9.81))
    with pytest.raises(SpecError, match="must equal the ground's"):
        ObjectScene([SHAPES["box"]], ground, G, CoulombContact(1e3, 1.0, 0.4))
    law = CoulombContact(1e3, 1.0, 0.5, tangential_stiffness=500.0)
    assert ObjectScene([SHAPES["box"]], ground, G, law).law is law


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"normal": (0, 0, 0)}, r"normal = \(0, 0, 0\) is invalid: must be a nonzero"),
        ({"normal": (0, math.nan, 1)}, r"normal\[1\] = nan"),
        ({"friction": -0.1}, r"friction = -0.1 is invalid: must be >= 0"),
        ({"stiffness": 0.0}, r"stiffness = 0.0 is invalid: must be > 0"),
        ({"damping": -1.0}, r"damping = -1.0 is invalid: must be >= 0"),
        ({"point": (0, 0)}, r"point = \(0, 0\) is invalid"),
    ],
)
def test_ground_refuses_bad_values(kwargs: dict, message: str) -> None:
    fields = {
        "point": (0, 0, 0),
        "normal": (0, 0, 1),
        "friction": 0.5,
        "stiffness": 1e3,
        "damping": 1.0,
    }
    fields.update(kwargs)
    with pytest.raises(SpecError, match=message):
        Ground(**fields)


def test_ground_normalises_its_normal() -> None:
    ground = Ground((0, 0, 1), (0, 3, 4), 0.5, 1e3, 1.0)
    assert ground.normal == pytest.approx((0, 0.6, 0.8))
    assert ground.height(np.array([[0, 0, 2.0]])) == pytest.approx([0.8])


def test_several_objects_do_not_interact(rng: np.random.Generator) -> None:
    ground = Ground((0, 0, 0), (0, 0, 1), 0.4, 1e3, 2.0)
    objects = [SHAPES["box"], SHAPES["sphere"], SHAPES["cylinder"]]
    states = [
        BodyState((0, 0, 0.05), velocity=(0.3, 0, 0)),
        BodyState((1, 0, 0.06), angular_velocity=(0, 2, 0)),
        BodyState.from_pose((2, 0, 0.1), random_rotation(rng)),
    ]
    together = ObjectScene(objects, ground, G)
    together.reset(states)
    alone = [ObjectScene([o], ground, G) for o in objects]
    for scene, s in zip(alone, states):
        scene.reset([s])
    for _ in range(300):
        contacts = together.step(1e-3)
        for scene in alone:
            scene.step(1e-3)
    for i, scene in enumerate(alone):
        assert np.allclose(together.positions[i], scene.positions[0], atol=1e-14)
        assert np.allclose(together.angular_momenta[i], scene.angular_momenta[0], atol=1e-14)
    assert len(contacts.depth) == 8 + 1 + 32
    assert np.array_equal(np.bincount(contacts.owner), [8, 1, 32])


def test_slip_state_round_trip_resumes_a_run() -> None:
    ground = Ground((0, 0, 0), (0, math.sin(0.2), math.cos(0.2)), 0.5, 1e3, 2.0)
    box = SHAPES["box"]
    start = BodyState.from_pose((0, 0, 0.015), pin.exp3(np.array([-0.2, 0.0, 0.0])))
    scene = ObjectScene([box], ground, G)
    scene.reset([start])
    for _ in range(200):
        scene.step(1e-3)
    saved, slip = scene.state(0), np.array(scene.slip_state)
    assert np.abs(slip).max() > 0  # holding the box on the slope
    for _ in range(100):
        scene.step(1e-3)
    resumed = ObjectScene([box], ground, G)
    resumed.reset([saved])
    resumed.set_slip_state(slip)
    for _ in range(100):
        resumed.step(1e-3)
    assert np.allclose(resumed.positions, scene.positions, atol=1e-12)
    with pytest.raises(ShapeError, match=r"slip has shape \(3,\), expected \(8, 3\)"):
        resumed.set_slip_state(np.zeros(3))
    with pytest.raises(SpecError, match=r"slip = .* must be finite"):
        resumed.set_slip_state(np.full((8, 3), math.nan))
