"""The capsule and the convex mesh against independent truths.

* capsule: inertia and volume against a voxel integration, the signed
  distance against the textbook formula (a segment's distance minus r) and a
  brute-force nearest surface sample, exact on a plane (lying: two ends carry
  mg/2 each);
* mesh box (trimesh's 12 triangles) against the analytic :class:`Box`:
  mass properties, ground points, and the geometry of 2 000 points inside and
  outside (depths, points, normals to 1e-9), in numpy and compiled;
* an icosphere against the analytic sphere: the three-finger hold's
  contact forces within 1 % (a closed-loop run of both);
* a mesh whose origin is not its centre of mass, non-convex (a warning
  naming the file, its hull used) and open (a MeshError naming the field and
  the file) meshes, scale, scenario files (paths relative to the scenario).
"""

from __future__ import annotations

import logging
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from multifinger.exceptions import MeshError, SpecError
from multifinger.objects import (
    OBJECT_TYPES,
    BodyState,
    Box,
    Capsule,
    ConvexMesh,
    Ground,
    ObjectScene,
    Sphere,
    kernels,
    make_object,
)
from multifinger.scenarios import load_scenario, loads_scenario, scenario

G = np.array([0.0, 0.0, -9.81])
CAPSULE = Capsule(0.2, 0.02, 0.06)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return pin.exp3(rng.normal(size=3))


def _mesh_of(t: trimesh.Trimesh, mass: float) -> ConvexMesh:
    return ConvexMesh(mass, tuple(map(tuple, t.vertices)))


# ---------------------------------------------------------------- capsule
def capsule_sdf(x: np.ndarray, r: float, ell: float) -> np.ndarray:
    """Distance to the segment (0, 0, ±ℓ/2) minus r (written here, independently)."""
    a, b = np.array([0, 0, -ell / 2]), np.array([0, 0, ell / 2])
    t = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(x - (a + t[:, None] * (b - a)), axis=1) - r


def test_capsule_inertia_and_volume_match_voxels() -> None:
    r, ell, n = CAPSULE.radius, CAPSULE.length, 70
    half = np.array([r, r, ell / 2 + r])
    axes = [((np.arange(n) + 0.5) / n * 2 - 1) * h for h in half]
    p = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    p = p[capsule_sdf(p, r, ell) <= 0]
    inertia = CAPSULE.mass / len(p) * (np.sum(p * p) * np.eye(3) - p.T @ p)
    assert np.allclose(CAPSULE.inertia_body, inertia, rtol=0.02, atol=1e-3 * inertia.max())
    assert CAPSULE.volume == pytest.approx(len(p) * np.prod(2 * half / n), rel=0.02)
    # closed-form limits: ℓ -> 0 is a sphere, r -> 0 a rod m ℓ²/12
    ball = Capsule(1.0, 0.05, 1e-3)
    assert ball.inertia_body[2, 2] == pytest.approx(0.4 * 0.05**2, rel=5e-3)
    rod = Capsule(1.0, 1e-3, 1.0)
    assert rod.inertia_body[0, 0] == pytest.approx(1.0 / 12.0, rel=1e-2)
    assert OBJECT_TYPES["capsule"] is Capsule and CAPSULE.kind == "capsule"
    assert make_object("capsule", mass=0.2, radius=0.02, length=0.06) == CAPSULE
    assert CAPSULE.bounding_radius == pytest.approx(0.05)


def test_capsule_contact_matches_the_segment_distance(rng: np.random.Generator) -> None:
    r, ell = CAPSULE.radius, CAPSULE.length
    position, rotation = rng.normal(size=3) * 0.1, _rotation(rng)
    body = rng.uniform(-0.08, 0.08, (150, 3))
    body[:20, :2] = 0.0  # on the axis, inside and beyond the ends
    centers = body @ rotation.T + position
    depth, point, normal = CAPSULE.sphere_contact(position, rotation, centers, 0.01)
    distance = capsule_sdf(body, r, ell)
    assert np.allclose(depth, 0.01 - distance, atol=1e-15)
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    point_body = (point - position) @ rotation
    assert np.allclose(capsule_sdf(point_body, r, ell), 0.0, atol=1e-15)
    assert np.allclose(point + (0.01 - depth)[:, None] * normal, centers, atol=1e-15)
    # nearest: no dense surface sample is nearer than the point returned
    u = rng.normal(size=(4000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    caps = r * u + np.outer(np.sign(u[:, 2]), [0, 0, ell / 2])  # the two hemispheres
    a, z = rng.uniform(0, 2 * math.pi, 4000), rng.uniform(-ell / 2, ell / 2, 4000)
    side = np.column_stack([r * np.cos(a), r * np.sin(a), z])
    samples = np.vstack([caps, side])
    assert np.allclose(capsule_sdf(samples, r, ell), 0.0, atol=1e-15)
    far = distance > 0
    nearest = np.min(np.linalg.norm(body[far, None] - samples[None], axis=2), axis=1)
    assert np.all(distance[far] <= nearest + 1e-12)


def test_capsule_on_a_plane_is_exact_and_rests_on_its_two_ends() -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        rotation, n = _rotation(rng), rng.normal(size=3)
        n /= np.linalg.norm(n)
        depth, points = CAPSULE.plane_contact(np.zeros(3), rotation, -0.04 * n, n)
        ends = np.array([[0, 0, -0.03], [0, 0, 0.03]]) @ rotation.T
        assert depth.max() == pytest.approx(CAPSULE.radius - 0.04 - np.min(ends @ n), abs=1e-15)
        assert np.allclose(points, ends - CAPSULE.radius * n)
    lying = BodyState.from_pose((0, 0, 0.02), pin.exp3(np.array([math.pi / 2, 0, 0])))
    scene = ObjectScene([CAPSULE], Ground((0, 0, 0), (0, 0, 1), 0.5, 1e3, 5.0), G)
    scene.reset([lying])
    for _ in range(1000):
        contacts = scene.step(1e-3)
    assert contacts.touching.sum() == 2
    assert np.allclose(contacts.forces[:, 2], 0.2 * 9.81 / 2, rtol=1e-6)


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: Capsule(0.1, 0.0, 0.05), "radius"),
        (lambda: Capsule(0.1, 0.02, 3.0), "length"),
        (lambda: Capsule(0.1, 0.02, math.nan), "length"),
    ],
)
def test_capsule_refuses_bad_sizes(build, field: str) -> None:
    with pytest.raises(SpecError, match=rf"^{field} = .* is invalid"):
        build()


# ---------------------------------------------------------------- mesh box = box
BOX = Box(0.3, (0.06, 0.04, 0.02))
MESH_BOX = _mesh_of(trimesh.creation.box(BOX.size), 0.3)


def test_mesh_box_has_the_box_mass_properties() -> None:
    assert MESH_BOX.volume == pytest.approx(BOX.volume, rel=1e-12)
    assert np.allclose(MESH_BOX.inertia_body, BOX.inertia_body, rtol=1e-12, atol=1e-20)
    assert np.allclose(MESH_BOX.com_in_mesh, 0.0, atol=1e-15)
    corners = {tuple(np.round(p, 12)) for p in BOX.ground_points()}
    assert {tuple(np.round(p, 12)) for p in MESH_BOX.ground_points()} == corners
    assert MESH_BOX.bounding_radius == pytest.approx(BOX.bounding_radius, rel=1e-12)
    assert MESH_BOX.kind == "mesh" and OBJECT_TYPES["mesh"] is ConvexMesh


def test_mesh_box_geometry_is_the_box_in_numpy_and_compiled(rng: np.random.Generator) -> None:
    position, rotation = rng.normal(size=3) * 0.1, _rotation(rng)
    body = rng.uniform(-1.0, 1.0, (2000, 3)) * np.array([0.05, 0.04, 0.03])
    centers = body @ rotation.T + position
    radius = rng.uniform(0.0, 0.01, len(centers))
    want = BOX.sphere_contact(position, rotation, centers, radius)
    assert (want[0] > radius).sum() > 100 and (want[0] < 0).sum() > 100  # inside and out
    got = MESH_BOX.sphere_contact(position, rotation, centers, radius)
    depth, points, normals = np.empty(len(centers)), np.empty_like(centers), np.empty_like(centers)
    kernels.sphere_contacts(
        kernels.shape_parameters(MESH_BOX), position, rotation, centers, radius, depth, points,
        normals,
    )  # fmt: skip
    for compiled in (False, True):
        values = (depth, points, normals) if compiled else got
        for a, b in zip(values, want):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_mesh_box_rests_as_the_box() -> None:
    ground = Ground((0, 0, 0), (0, 0, 1), 0.5, 1e3, 5.0)
    forces = []
    for obj in (BOX, MESH_BOX):
        scene = ObjectScene([obj], ground, G)
        scene.reset([BodyState((0, 0, 0.01))])
        for _ in range(500):
            contacts = scene.step(1e-3)
        forces.append(np.sort(contacts.forces[:, 2]))
    np.testing.assert_allclose(forces[1], forces[0], rtol=0, atol=1e-9)
    assert np.allclose(forces[0][-4:], 0.3 * 9.81 / 4, rtol=1e-6)


# ---------------------------------------------------------------- mesh sphere = sphere
def test_icosphere_hold_forces_within_one_percent_of_the_sphere(tmp_path: Path) -> None:
    """tripod-hold for 0.2 s with its sphere, then with a 20 480-face icosphere of it.

    The hull's faces sit up to 7 µm inside the sphere and its normals turn by
    up to 0.02 rad: the allocated forces stay within 1 % of the sphere's (0.6 %
    measured; 1.3 % with 5 120 faces).
    """
    trimesh.creation.icosphere(subdivisions=5, radius=0.025).export(tmp_path / "ball.stl")
    text = (resources.files("multifinger.scenarios") / "data" / "tripod-hold.toml").read_text()
    mesh_text = text.replace(
        'shape = "sphere"\nradius = 0.025', 'shape = "mesh"\nfile = "ball.stl"\n#'
    )
    assert mesh_text != text
    short = {"duration": 0.2, "disturbance": []}
    sphere_sc = scenario("tripod-hold", short)
    # the same grasp on both: the sphere's synthesized one, written into the mesh's file
    q0 = list(sphere_sc.q0)
    mesh_text = f'q0 = {q0}\n{mesh_text}\n[reference]\ntype = "step"\nfinal = {q0}\n'
    (tmp_path / "ball.toml").write_text(mesh_text)
    runs = [sphere_sc.run(), load_scenario(tmp_path / "ball.toml", short).run()]
    sphere, mesh = (np.asarray(r.contact_force[-1]) for r in runs)
    scale = np.linalg.norm(sphere, axis=1)
    assert np.all(scale > 0.4)  # held: each fingertip presses ~0.53 N
    assert np.all(np.linalg.norm(mesh - sphere, axis=1) <= 0.01 * scale)


def test_icosphere_mass_properties_approach_the_sphere() -> None:
    ball = Sphere(0.1, 0.03)
    for subdivisions, tol in ((2, 0.04), (4, 4e-3)):  # the hull lies inside the sphere
        mesh = _mesh_of(trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.03), 0.1)
        assert mesh.volume == pytest.approx(ball.volume, rel=tol)
        assert np.allclose(mesh.inertia_body, ball.inertia_body, rtol=tol, atol=1e-12)


# ---------------------------------------------------------------- frames, files, errors
def test_a_mesh_off_its_origin_is_moved_to_its_centre_of_mass(rng: np.random.Generator) -> None:
    shift = np.array([0.1, -0.05, 0.02])
    moved = trimesh.creation.box(BOX.size)
    moved.apply_transform(trimesh.transformations.rotation_matrix(0.3, [0, 0, 1]))
    moved.apply_translation(shift)
    mesh = _mesh_of(moved, 0.3)
    assert np.allclose(mesh.com_in_mesh, shift, atol=1e-15)
    assert np.allclose(mesh.hull_vertices.mean(axis=0), 0.0, atol=1e-15)
    turn = trimesh.transformations.rotation_matrix(0.3, [0, 0, 1])[:3, :3]
    assert np.allclose(mesh.inertia_body, turn @ BOX.inertia_body @ turn.T, atol=1e-18)
    # the same geometry as the box turned by 0.3 rad about its COM
    x = rng.uniform(-0.05, 0.05, (200, 3))
    want = BOX.sphere_contact(np.zeros(3), turn, x, 0.0)
    for a, b in zip(mesh.sphere_contact(np.zeros(3), np.eye(3), x, 0.0), want):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_mesh_files_scale_and_refusals(tmp_path: Path, caplog) -> None:
    box = trimesh.creation.box((60.0, 40.0, 20.0))  # millimetres
    box.export(tmp_path / "box.stl")
    box.export(tmp_path / "box.obj")
    for name in ("box.stl", "box.obj"):
        mesh = ConvexMesh.from_file(tmp_path / name, 0.3, scale=1e-3)
        assert mesh.volume == pytest.approx(BOX.volume, rel=1e-9)
        assert mesh.source.endswith(name)
    with pytest.raises(SpecError, match=r"scale = .* every extent of the mesh must be in"):
        ConvexMesh.from_file(tmp_path / "box.stl", 0.3)  # 60 m
    with pytest.raises(SpecError, match=r"^scale = 0\.0 is invalid"):
        ConvexMesh.from_file(tmp_path / "box.stl", 0.3, scale=0)
    # non-convex: an icosphere with one vertex pushed in (a dent; still closed)
    ell = trimesh.creation.icosphere(subdivisions=2, radius=0.03)
    dented = ell.vertices.copy()
    dented[0] *= 0.5
    ell = trimesh.Trimesh(dented, ell.faces)
    assert ell.is_watertight and not ell.is_convex
    ell.export(tmp_path / "ell.stl")
    with caplog.at_level(logging.WARNING, logger="multifinger.objects.convex_mesh"):
        hull = ConvexMesh.from_file(tmp_path / "ell.stl", 0.1)
    assert "ell.stl is not convex: using its convex hull" in caplog.text
    assert hull.volume == pytest.approx(ell.convex_hull.volume, rel=1e-6)  # STL: float32
    assert hull.volume > ell.volume
    # open: a box with one face removed
    open_box = trimesh.creation.box((0.06, 0.04, 0.02))
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)
    open_box.export(tmp_path / "open.stl")
    with pytest.raises(MeshError, match=r"^file = '.*open\.stl' is invalid: is an open mesh"):
        ConvexMesh.from_file(tmp_path / "open.stl", 0.1)
    with pytest.raises(MeshError, match=r"no such file"):
        ConvexMesh.from_file(tmp_path / "none.stl", 0.1)
    (tmp_path / "bad.stl").write_bytes(b"solid x\nnot a facet\n")
    with pytest.raises(MeshError, match=r"bad\.stl"):
        ConvexMesh.from_file(tmp_path / "bad.stl", 0.1)
    with pytest.raises(MeshError, match=r"must be a mesh file \(\.stl, \.obj"):
        ConvexMesh.from_file(tmp_path / "box.step", 0.1)
    with pytest.raises(SpecError, match=r"^vertices = .* must span a volume"):
        ConvexMesh(0.1, ((0, 0, 0), (0.01, 0, 0), (0, 0.01, 0), (0.01, 0.01, 0)))


OBJECT_SCENARIO = """
name = "shapes"
hand = "three"
duration = 0.1
q0 = [0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018]
[reference]
type = "step"
final = [0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018]
[object]
{object}
mass = 0.05
position = [0.0, 0.17, -0.035]
[contact]
model = "coulomb"
stiffness = 1000.0
damping = 1.0
friction = 0.8
"""


def test_scenario_files_take_a_capsule_and_a_mesh(tmp_path: Path) -> None:
    capsule = loads_scenario(
        OBJECT_SCENARIO.format(object='shape = "capsule"\nradius = 0.02\nlength = 0.01')
    )
    assert capsule.object.body() == Capsule(0.05, 0.02, 0.01)
    (tmp_path / "meshes").mkdir()
    trimesh.creation.icosphere(2, radius=25.0).export(tmp_path / "meshes" / "ball.stl")
    text = OBJECT_SCENARIO.format(object='shape = "mesh"\nfile = "meshes/ball.stl"\nscale = 0.001')
    (tmp_path / "sc.toml").write_text(text)
    sc = load_scenario(tmp_path / "sc.toml")  # relative to the scenario's folder
    body = sc.object.body()
    assert isinstance(body, ConvexMesh) and body.bounding_radius == pytest.approx(0.025)
    assert sc.object.description()["file"] == str(tmp_path / "meshes" / "ball.stl")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["ball.stl", "meshes", "sc.toml"]


@pytest.mark.parametrize(
    "table, message",
    [
        ('shape = "capsule"\nradius = 0.02', r"object\.length = '<missing>'.*capsule needs"),
        ('shape = "mesh"', r"object\.file = '<missing>' is invalid: a mesh needs file"),
        ('shape = "mesh"\nfile = "nowhere.stl"', r"object\.file = '.*nowhere\.stl'.*no such file"),
        ('shape = "sphere"\nradius = 0.02\nscale = 2.0', r"object\.scale = 2\.0.*not a field"),
        ('shape = "mesh"\nfile = "a.stl"\nradius = 0.02', r"object\.radius.*takes file, scale"),
        ('shape = "cone"', r"object\.shape = 'cone'.*capsule.*mesh"),
    ],
)
def test_scenario_object_errors_name_the_field(table: str, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        loads_scenario(OBJECT_SCENARIO.format(object=table))


@pytest.mark.parametrize(
    "body", [CAPSULE, Capsule(0.1, 0.03, 0.01), MESH_BOX], ids=["capsule", "short", "mesh"]
)
def test_synthesis_ray_casts_and_collision_shapes_of_the_new_shapes(body) -> None:
    """Grasp synthesis' surface rays end on the surface, along the ray; coal's shape agrees."""
    import coal

    from multifinger.synthesis.candidates import PosedObject
    from multifinger.synthesis.collision import _object_shape

    rng = np.random.default_rng(2)
    posed = PosedObject(body, rng.normal(size=3) * 0.1, _rotation(rng))
    d = rng.normal(size=(300, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    points, _ = posed.surface_along(d)
    depth = body.sphere_contact(posed.position, posed.rotation, points, 0.0)[0]
    assert np.abs(depth).max() < 1e-15
    assert np.linalg.norm(np.cross(points - posed.position, d), axis=1).max() < 1e-15
    # coal's distance from a small sphere to the shape is our signed distance
    shape, probe = _object_shape(posed), coal.Sphere(1e-4)
    body_points = rng.uniform(-0.06, 0.06, (20, 3))
    ours = -body.sphere_contact(np.zeros(3), np.eye(3), body_points, 1e-4)[0]
    for x, want in zip(body_points, ours):
        if want <= 1e-3:
            continue  # coal's convex distance is for separated shapes
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        here = coal.Transform3s(np.eye(3), np.asarray(x, dtype=float))
        got = coal.distance(shape, coal.Transform3s(), probe, here, request, result)
        assert got == pytest.approx(want, abs=1e-7)
