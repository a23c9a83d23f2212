"""The free-object world's compiled kernels against the numpy reference path.

``multifinger.objects.kernels`` does, point by point, what the numpy methods
do on arrays; here each kernel is held to them at 1e-12 (absolute, on
quantities of order 1) over seeded random geometries (hypothesis, derandomized):

* ``sphere_contacts`` (and the world's ``tip_contacts``) against
  ``RigidObject.sphere_contact`` for the sphere, box, cylinder, capsule and a
  convex mesh (a skewed octagonal prism's hull), centres outside, inside, on
  faces, edges, corners and symmetry axes;
* ``coulomb_forces`` against ``CoulombContact.forces`` (linear and
  Hunt-Crossley, touching and open, sticking and sliding, slip springs);
* ``exp3`` against ``pin.exp3``, small angles included;
* the integrator against the numpy scheme it replaced (written out below);
* the scene's step (ground contacts + integration) against the same steps
  composed from ``plane_contact``, ``CoulombContact.forces`` and that scheme.

The textbook checks (incline, rolling, mg/k, momentum) stay in
test_objects.py and test_friction.py and run on the compiled path.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from multifinger.contact import CoulombContact
from multifinger.objects import (
    BodyState,
    Box,
    Capsule,
    ConvexMesh,
    Cylinder,
    Ground,
    ObjectScene,
    Sphere,
    integrate_free_bodies,
    kernels,
)
from multifinger.simulation.object_world import ObjectWorld

TOL = 1e-12
SHAPES = {
    "sphere": Sphere(0.05, 0.025),
    "box": Box(0.1, (0.06, 0.04, 0.02)),
    "cylinder": Cylinder(0.08, 0.02, 0.07),
    "capsule": Capsule(0.06, 0.015, 0.05),
    "mesh": ConvexMesh(  # an octagonal prism, sheared: no face is axis-aligned
        0.07,
        tuple(
            (0.03 * math.cos(a) + 0.2 * z, 0.02 * math.sin(a), z)
            for a in np.arange(8) * math.pi / 4 + 0.1
            for z in (-0.025, 0.025)
        ),
    ),
}
seeds = st.integers(0, 2**31 - 1)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return pin.exp3(rng.normal(size=3) * 2.0)


def query_points(rng: np.random.Generator, obj, m: int = 40) -> np.ndarray:
    """Body-frame points on the special cases: faces, edges, corners, axes, centre."""
    pts = []
    if obj.kind == "box":
        h = np.asarray(obj.size) / 2
        signs = rng.choice([-1.0, 0.0, 1.0], size=(m, 3))
        pts.append(signs * h)  # centres, face centres, edge midpoints, corners
        pts.append(signs * h * rng.uniform(0.5, 1.5, size=(m, 1)))
    elif obj.kind == "cylinder":
        z = rng.uniform(-obj.length, obj.length, size=m)
        pts.append(np.column_stack([np.zeros(m), np.zeros(m), z]))  # on the axis
        a = rng.uniform(0, 2 * np.pi, size=m)
        rim = np.column_stack([obj.radius * np.cos(a), obj.radius * np.sin(a)])
        pts.append(np.column_stack([rim, rng.choice([-0.5, 0.5], m) * obj.length]))  # rims
    elif obj.kind == "capsule":
        z = rng.uniform(-obj.length, obj.length, size=m)
        pts.append(np.column_stack([np.zeros(m), np.zeros(m), z]))  # on the segment's line
        pts.append(np.array([[0.0, 0.0, 0.5 * obj.length], [0.0, 0.0, -0.5 * obj.length]]))
    elif obj.kind == "mesh":
        # 1 % off the corners and edge midpoints, in and out: exactly on them the faces
        # meeting there tie (the last bit picks the normal), and much nearer the
        # normal (x - p) / |x - p| divides rounding by a tiny distance
        v, f = obj.hull_vertices, obj.hull_faces
        mid = 0.5 * (v[f[:, 0]] + v[f[:, 1]])
        for p in (v, mid):
            pts.append(p * rng.choice([1 - 1e-2, 1 + 1e-2, 1.3], size=(len(p), 1)))
        pts.append(v * rng.uniform(0.5, 1.5, size=(len(v), 1)))
        pts.append(np.zeros((1, 3)))
    else:
        pts.append(np.zeros((1, 3)))  # the sphere's centre
        pts.append(rng.normal(size=(m, 3)) * 1e-3)
    return np.vstack(pts)


@pytest.mark.parametrize("kind", SHAPES)
@settings(max_examples=15, deadline=None)
@given(seed=seeds)
def test_sphere_contacts_match_sphere_contact(kind, seed):
    """Random points about a random pose; the special points at the identity pose.

    On an edge or a face the nearest face is a tie that the last bit of the
    body-frame coordinates decides, so those points are given exactly.
    """
    obj = SHAPES[kind]
    rng = np.random.default_rng(seed)
    r = obj.bounding_radius
    position, rotation = rng.normal(size=3) * 0.1, random_rotation(rng)
    centers = rng.uniform(-1.5 * r, 1.5 * r, size=(60, 3)) @ rotation.T + position
    _check_sphere_contacts(obj, position, rotation, centers, rng)
    _check_sphere_contacts(obj, np.zeros(3), np.eye(3), query_points(rng, obj), rng)


def _check_sphere_contacts(obj, position, rotation, centers, rng):
    radius = rng.uniform(0.0, 0.01, size=len(centers))
    want = obj.sphere_contact(position, rotation, centers, radius)
    depth, points, normals = np.empty(len(centers)), np.empty_like(centers), np.empty_like(centers)
    kernels.sphere_contacts(
        kernels.shape_parameters(obj), position, rotation, centers, radius, depth, points, normals
    )
    for got, ref in zip((depth, points, normals), want):
        np.testing.assert_allclose(got, ref, rtol=0, atol=TOL)
    # and the identity of the contact: centre = point + (radius - depth) normal
    np.testing.assert_allclose(points + (radius - depth)[:, None] * normals, centers, atol=1e-12)


def law_cases():
    return [
        CoulombContact(1000.0, 5.0, 0.5),
        CoulombContact(2000.0, 1.0, 0.8, tangential_stiffness=500.0, tangential_damping=0.3),
        CoulombContact(
            1e5,
            20.0,
            0.6,
            tangential_stiffness=800.0,
            tangential_damping=0.5,
            law="hunt_crossley",
            exponent=1.5,
        ),
        CoulombContact(1000.0, 0.0, 0.0),  # frictionless
    ]


@pytest.mark.parametrize("law", law_cases(), ids=["linear", "soft-tangent", "hunt", "mu0"])
@settings(max_examples=15, deadline=None)
@given(seed=seeds)
def test_coulomb_forces_match_the_law(law, seed):
    rng = np.random.default_rng(seed)
    m = 40
    depth = rng.uniform(-2e-3, 2e-3, size=m)
    normal = rng.normal(size=(m, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    rel = rng.normal(size=(m, 3)) * rng.choice([1e-4, 1e-2, 0.3], size=(m, 1))
    slip = rng.normal(size=(m, 3)) * rng.choice([1e-5, 1e-2], size=(m, 1))
    slip2 = slip.copy()
    want, want_sliding = law.forces(depth, normal, rel, slip, 1e-3)
    force, sliding = np.empty((m, 3)), np.empty(m, dtype=bool)
    kernels.coulomb_forces(
        kernels.law_parameters(law), depth, normal, rel, slip2, 1e-3, force, sliding
    )
    np.testing.assert_allclose(force, want, rtol=0, atol=TOL * max(1.0, np.abs(want).max()))
    np.testing.assert_allclose(slip2, slip, rtol=0, atol=TOL)
    np.testing.assert_array_equal(sliding, want_sliding)
    if law.friction > 0:
        assert want_sliding.any() and (~want_sliding & (depth > 0)).any()  # both regimes drawn


@settings(max_examples=30, deadline=None)
@given(seed=seeds, scale=st.sampled_from([0.0, 1e-12, 1e-7, 5e-5, 2e-4, 0.1, 1.0, 3.0]))
def test_exp3_matches_pinocchio(seed, scale):
    w = np.random.default_rng(seed).normal(size=3) * scale
    out = np.empty((3, 3))
    kernels.exp3(w[0], w[1], w[2], out)
    np.testing.assert_allclose(out, pin.exp3(w), rtol=0, atol=1e-15)


def integrate_reference(p, r, v, lm, w, inverse_mass, inverse_inertia, force, torque, dt):
    """The numpy scheme ``integrate_free_bodies`` was before it was compiled."""
    v += force * (inverse_mass * dt)
    lm += torque * dt
    for i in range(len(r)):
        mid = pin.exp3(w[i] * 0.5 * dt) @ r[i]
        omega_mid = mid @ (inverse_inertia[i] @ (mid.T @ lm[i]))
        r[i] = pin.exp3(omega_mid * dt) @ r[i]
        w[i] = r[i] @ (inverse_inertia[i] @ (r[i].T @ lm[i]))
    p += v * dt


@settings(max_examples=15, deadline=None)
@given(seed=seeds)
def test_integrator_matches_the_numpy_scheme(seed):
    rng = np.random.default_rng(seed)
    objs = list(SHAPES.values())
    n = len(objs)
    p, v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    r = np.array([random_rotation(rng) for _ in objs])
    w = rng.normal(size=(n, 3)) * 5.0
    lm = np.array([o.inertia_world(ri) @ wi for o, ri, wi in zip(objs, r, w)])
    inverse_mass = np.array([[1.0 / o.mass] for o in objs])
    inverse = np.array([o.inverse_inertia_body for o in objs])
    force, torque = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 1e-3
    state = [a.copy() for a in (p, r, v, lm, w)]
    for _ in range(50):
        integrate_reference(*state, inverse_mass, inverse, force, torque, 1e-3)
        integrate_free_bodies(p, r, v, lm, w, inverse_mass, inverse, force, torque, 1e-3)
    for got, want in zip((p, r, v, lm, w), state):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def scene_reference(scene: ObjectScene, steps: int, dt: float):
    """The scene's steps composed from the numpy pieces; returns the last contacts."""
    ground, law = scene.ground, scene.law
    p, r = np.array(scene.positions), np.array(scene.rotations)
    v, w, lm = (
        np.array(a) for a in (scene.velocities, scene.angular_velocities, scene.angular_momenta)
    )
    slip = np.zeros((scene.n_ground_points, 3))
    normal = np.array(ground.normal)
    inverse_mass = np.array([[1.0 / o.mass] for o in scene.objects])
    inverse = np.array([o.inverse_inertia_body for o in scene.objects])
    owner = scene.ground_owner
    for _ in range(steps):
        depth, points = [], []
        for i, o in enumerate(scene.objects):
            d, x = o.plane_contact(p[i], r[i], ground.point, normal)
            depth.append(d)
            points.append(x)
        depth, points = np.concatenate(depth), np.vstack(points)
        lever = points - p[owner]
        vel = v[owner] + np.cross(w[owner], lever)
        forces, sliding = law.forces(depth, np.tile(normal, (len(depth), 1)), vel, slip, dt)
        force = np.array([o.mass * scene.gravity for o in scene.objects])
        torque = np.zeros_like(force)
        np.add.at(force, owner, forces)
        np.add.at(torque, owner, np.cross(lever, forces))
        integrate_reference(p, r, v, lm, w, inverse_mass, inverse, force, torque, dt)
    return (p, r, v, w, lm), (depth, points, forces, sliding)


@pytest.mark.parametrize("incline", [0.0, 0.35, 0.6])
def test_scene_step_matches_the_numpy_pieces(incline):
    """Every shape dropped tumbling onto a plane: 300 steps, both paths."""
    normal = (0.0, -math.sin(incline), math.cos(incline))
    ground = Ground((0.0, 0.0, 0.0), normal, 0.5, 300.0, 1.0)
    scene = ObjectScene(list(SHAPES.values()), ground, (0.0, 0.0, -9.81))
    rng = np.random.default_rng(3)
    states = [
        BodyState.from_pose(
            (0.2 * i, 0.0, 0.05), random_rotation(rng), (0.1, 0.0, 0.0), tuple(rng.normal(size=3))
        )
        for i in range(len(SHAPES))
    ]
    scene.reset(states)
    reference = ObjectScene(list(SHAPES.values()), ground, (0.0, 0.0, -9.81))
    reference.reset(states)
    (p, r, v, w, lm), (depth, points, forces, sliding) = scene_reference(reference, 300, 1e-3)
    for _ in range(300):
        contacts = scene.step(1e-3)
    assert (contacts.depth > 0).any()  # they landed
    for got, want in zip(
        (
            scene.positions,
            scene.rotations,
            scene.velocities,
            scene.angular_velocities,
            scene.angular_momenta,
        ),
        (p, r, v, w, lm),
    ):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)  # 300 steps of rounding
    np.testing.assert_allclose(contacts.depth, depth, atol=1e-9)
    np.testing.assert_allclose(contacts.points, points, atol=1e-9)
    np.testing.assert_allclose(contacts.forces, forces, atol=1e-6)  # k = 1000 N/m x 1e-9 m
    np.testing.assert_array_equal(contacts.sliding, sliding)


def world_reference(world: ObjectWorld, tips, tip_vel, h):
    """The world's contact kernel as it was in numpy (sphere_contact, the law, K and D)."""
    io, law = world.io, world.law
    dd, c, n = world.object.sphere_contact(io.position, io.rotation, tips, world.tip_radius)
    rel = tip_vel - io.velocity - np.cross(io.angular_velocity, c - io.position)
    on_tip, slides = law.forces(dd, n, rel, world.slip.copy(), h)
    touching = dd > 0.0
    nn = n[:, :, None] * n[:, None, :]
    if law.law == "hunt_crossley":
        dp = np.where(touching, dd, 0.0)
        kn = np.where(touching, law.exponent * law.stiffness * dp ** (law.exponent - 1.0), 0.0)
        dn = law.damping * dp**law.exponent
    else:
        kn, dn = law.stiffness * touching, law.damping * touching
    stick = (touching & ~slides).astype(float)
    tangent = np.eye(3) - nn
    k = kn[:, None, None] * nn + (law.tangential_stiffness * stick)[:, None, None] * tangent
    d = dn[:, None, None] * nn + (law.tangential_damping * stick)[:, None, None] * tangent
    slip_velocity = rel - (rel * n).sum(axis=1)[:, None] * n
    return dd, c, n, -on_tip, slides, slip_velocity, k, d


@pytest.mark.parametrize("kind", SHAPES)
@pytest.mark.parametrize("hunt", [False, True])
@settings(max_examples=10, deadline=None)
@given(seed=seeds)
def test_world_contact_kernel_matches_numpy(kind, hunt, seed):
    rng = np.random.default_rng(seed)
    obj = SHAPES[kind]
    law = (
        CoulombContact(
            1e5,
            10.0,
            0.7,
            tangential_stiffness=800.0,
            tangential_damping=0.4,
            law="hunt_crossley",
            exponent=rng.choice([1.0, 1.5]),
        )
        if hunt
        else CoulombContact(2000.0, 1.0, 0.7)
    )
    nf = 5
    rotation = random_rotation(rng)
    initial = BodyState.from_pose(
        rng.normal(size=3) * 0.01, rotation, rng.normal(size=3) * 0.1, rng.normal(size=3)
    )
    world = ObjectWorld(ObjectScene([obj], None, (0, -9.81, 0)), law, np.full(nf, 0.008), initial)
    directions = rng.normal(size=(nf, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    # near the surface: some pressing, some apart
    tips = initial.position + directions * (obj.bounding_radius * rng.uniform(0.5, 1.2, (nf, 1)))
    tip_vel = rng.normal(size=(nf, 3)) * rng.choice([1e-4, 0.3], size=(nf, 1))
    world.slip[:] = rng.normal(size=(nf, 3)) * 1e-4
    want = world_reference(world, tips, tip_vel, 1e-3)
    force = np.zeros((nf, 3))
    world.contact_kernel(tips, tip_vel, force, 1e-3)()
    got = (
        world.depth,
        world.points,
        world.normals,
        force,
        world.sliding > 0.5,
        world.slip_velocity,
        world.tip_stiffness,
        world.tip_damping,
    )
    for a, b in zip(got, want):
        if b.dtype == bool:
            np.testing.assert_array_equal(a, b)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))


def test_hunt_crossley_open_contact_has_no_stiffness():
    """p = 1: an open fingertip feels no stiffness (0**0 once gave it k)."""
    law = CoulombContact(
        1000.0,
        1.0,
        0.5,
        law="hunt_crossley",
        exponent=1.0,
        tangential_stiffness=1000.0,
        tangential_damping=1.0,
    )
    world = ObjectWorld(ObjectScene([SHAPES["sphere"]], None, (0, 0, 0)), law, [0.005], BodyState())
    tips, vel, force = np.array([[0.0, 0.0, 0.1]]), np.zeros((1, 3)), np.zeros((1, 3))
    world.contact_kernel(tips, vel, force, 1e-3)()
    assert world.depth[0] < 0
    assert not world.tip_stiffness.any() and not world.tip_damping.any() and not force.any()


class CountingLaw(CoulombContact):
    """The same law, with forces() its own: the scene and the world call it from Python."""

    calls = 0

    def forces(self, depth, normal, rel_velocity, slip_state, dt):
        CountingLaw.calls += 1
        return super().forces(depth, normal, rel_velocity, slip_state, dt)


def test_a_law_of_its_own_is_called_and_agrees_with_the_compiled_one():
    """A subclass overriding forces() runs from Python (the incline test's viscous law does)."""
    from multifinger.scenarios import scenario

    sc = scenario("pinch-hold", {"contact.links": False})  # (links need the compiled law)
    results = []
    for own in (False, True):
        sim, q0 = sc.build()
        world = sim.world
        if own:  # swap both laws for the counting one (same parameters)
            law = world.law
            world.law = CountingLaw(
                law.stiffness,
                law.damping,
                law.friction,
                law.tangential_stiffness,
                law.tangential_damping,
            )
        CountingLaw.calls = 0
        results.append(sim.run(0.2, q0))
        assert (CountingLaw.calls > 0) == own
    a, b = results
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.objects.position, b.objects.position, rtol=0, atol=1e-12)
    assert (np.linalg.norm(a.contact_force, axis=2) > 0.1).any()  # it touched


def test_a_ground_law_of_its_own_is_called_and_agrees():
    ground = Ground((0.0, 0.0, 0.0), (0.0, -0.5, 0.866), 0.2, 300.0, 1.0)  # slides: tan > mu
    own = CountingLaw(300.0, 1.0, 0.2)
    scenes = [ObjectScene([SHAPES["box"]], ground, (0, 0, -9.81), law=law) for law in (None, own)]
    for scene in scenes:
        scene.reset([BodyState((0.0, 0.0, 0.02), angular_velocity=(0.5, 1.0, 0.0))])
    CountingLaw.calls, slid = 0, False
    for _ in range(400):
        a, b = (scene.step(1e-3) for scene in scenes)
        slid |= bool(a.sliding.any())
    assert CountingLaw.calls == 400 and a.touching.any() and slid
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(scenes[0].positions, scenes[1].positions, atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(seed=seeds)
def test_rotations_to_quaternions_match_body_state(seed):
    """Every branch (trace > 0, each largest diagonal entry), half turns included."""
    from multifinger.objects.body_state import rotation_to_quaternion

    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(60, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 50), np.full(10, np.pi)])
    rotations = np.array([pin.exp3(a * x) for a, x in zip(angles, axes)])
    rotations = np.concatenate([rotations, np.eye(3)[None], np.diag([1.0, -1, -1])[None]])
    got = np.empty((len(rotations), 4))
    kernels.rotations_to_quaternions(rotations, got)
    want = np.array([rotation_to_quaternion(r) for r in rotations])
    # at w = 0 (a half turn) q and -q are the same rotation; rounding picks one
    flip = (np.abs(want[:, 3]) < 1e-12) & (np.sum(got * want, axis=1) < 0)
    got[flip] *= -1.0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(got[:, 3] >= 0.0)


def test_the_scene_names_are_views_of_its_packed_state():
    """positions, rotations, ... are the kernel's state rows: writing one shows in the other."""
    scene = ObjectScene(list(SHAPES.values()), None, (0, 0, -9.81))
    rotation = pin.exp3(np.array([0.3, -0.2, 0.1]))
    n = len(SHAPES)
    scene.reset([BodyState.from_pose((0.1, 0.2, 0.3), rotation, (1, 2, 3), (4, 5, 6))] * n)
    state = scene.step_buffers()[0]
    np.testing.assert_allclose(state[:, 3:12].reshape(n, 3, 3), scene.rotations, atol=1e-15)
    scene.step(1e-3)
    np.testing.assert_array_equal(state[:, 0:3], scene.positions)
    np.testing.assert_array_equal(state[:, 3:12].reshape(n, 3, 3), scene.rotations)
    np.testing.assert_array_equal(
        state[:, 12:18], np.hstack([scene.velocities, scene.angular_velocities])
    )
    np.testing.assert_array_equal(state[:, 18:21], scene.angular_momenta)
    assert all(np.shares_memory(state, a) for a in (scene.positions, scene.rotations))
