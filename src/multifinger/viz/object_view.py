r"""What the viewer draws around a free object: its shape, the friction cones, the ground.

A free object (a scenario's ``[object]``, a run's
:class:`~multifinger.simulation.object_series.ObjectSeries`) is drawn as its
real shape and moved to the recorded pose of every frame; these are the pieces
that do not depend on the hand:

* :func:`shape_geometry`: the Meshcat geometry of a sphere, box, cylinder,
  capsule (trimesh's triangulated capsule) or convex mesh (its hull's
  triangles) in body axes (Meshcat's cylinder is along its y axis, ours along
  body z: the mesh gets a fixed :math:`R_x(+90°)` under the body node);
* :class:`FrictionCones` and :func:`cone_mesh`: the friction cone drawn at a
  touching contact, apex at the contact point, axis along the OUTWARD normal
  (the mirror image of the cone of forces on the object, drawn outside it
  where the body does not hide it: a force arrow, which points into the
  object, is inside the cone when its line continued outward runs inside the
  pyramid), half-angle :math:`\arctan\mu`; it is the inscribed pyramid of the
  controller's ``[grasp]`` (its ``friction`` and ``facets``: exactly what the
  force allocator enforces), or, without a ``[grasp]``, a 32-facet pyramid
  (within 0.5 % of the cone) of the plant's ``[contact].friction``;
* :class:`GroundView`: the ground plane, drawn as a thin box whose top face is
  the plane;
* :class:`ObjectFrame`: one sample of the object and its contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import meshcat.geometry as mg
import numpy as np

from multifinger.exceptions import SpecError
from multifinger.grasp import pyramid_edges
from multifinger.grasp.contact_frame import frames_of_unit_normals
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.viz._errors import ViewerError

#: Shapes a free object can have.
FREE_SHAPES = ("box", "capsule", "cylinder", "mesh", "sphere")
#: Facets of the pyramid drawn for the plant's Coulomb cone (no ``[grasp]``).
CONE_FACETS = 32
#: Meshcat's cylinder axis (y) onto ours (body z): a rotation of +90 deg about x.
Y_TO_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class ObjectFrame(NamedTuple):
    """One sample of a free object and its contacts (hand base frame, SI units).

    Attributes:
        position: Centre of mass (3,) [m].
        quaternion: Orientation (4,), x y z w.
        contact_points: Contact point of each fingertip (N, 3) [m].
        contact_normals: Outward surface normal at each contact (N, 3).
        contact_depth: Penetration of each fingertip (N,) [m] (> 0: touching).
    """

    position: np.ndarray
    quaternion: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    contact_depth: np.ndarray

    @classmethod
    def at(cls, series: Any, k: int) -> ObjectFrame:
        """Sample ``k`` of an :class:`~multifinger.simulation.object_series.ObjectSeries`."""
        return cls(
            np.asarray(series.position[k], dtype=float),
            np.asarray(series.quaternion[k], dtype=float),
            np.asarray(series.contact_points[k], dtype=float),
            np.asarray(series.contact_normals[k], dtype=float),
            np.asarray(series.contact_depth[k], dtype=float),
        )

    @property
    def touching(self) -> np.ndarray:
        """Which fingertips touch the object (N,) bool."""
        return self.contact_depth > 0.0

    def rotation(self) -> np.ndarray:
        """Body-to-hand rotation matrix (3, 3)."""
        return quaternion_to_rotation(self.quaternion)


def shape_geometry(
    shape: str,
    radius: float,
    size: tuple[float, float, float] | None,
    length: float,
    mesh: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Any, np.ndarray]:
    """The Meshcat geometry of a free object and the rotation that puts it in body axes.

    Args:
        shape: ``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"`` or ``"mesh"``.
        radius: Sphere, cylinder or capsule radius [m].
        size: Box full edge lengths [m].
        length: Cylinder length, or a capsule's segment, along body z [m].
        mesh: A mesh's hull ``(vertices (V, 3) [m], triangles (F, 3))`` in body axes.

    Returns:
        ``(geometry, rotation)``: the mesh is drawn at ``rotation`` under the
        body node (identity, or :data:`Y_TO_Z` for a cylinder).
    """
    if shape == "sphere":
        return mg.Sphere(radius), np.eye(3)
    if shape == "box":
        assert size is not None
        return mg.Box(list(size)), np.eye(3)
    if shape == "cylinder":
        return mg.Cylinder(length, radius), Y_TO_Z
    if shape == "capsule":
        import trimesh

        capsule = trimesh.creation.capsule(height=length, radius=radius, count=[24, 24])
        return mg.TriangularMeshGeometry(capsule.vertices, capsule.faces), np.eye(3)
    if shape == "mesh":
        if mesh is None:
            raise SpecError("object.file", "<missing>", "a mesh needs its vertices and faces")
        vertices, faces = mesh
        return mg.TriangularMeshGeometry(
            np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.uint32)
        ), np.eye(3)
    raise SpecError("object.shape", shape, f"must be one of {', '.join(FREE_SHAPES)}")


def cone_mesh(friction: float, facets: int, height: float) -> mg.TriangularMeshGeometry:
    r"""A pyramid of ``facets`` sides in a contact frame (t1, t2, n): apex at 0, axis +z.

    Its edges are :func:`~multifinger.grasp.pyramid_edges` scaled to
    ``height`` [m] along the axis: half-angle :math:`\arctan\mu` at the
    edges (the inscribed pyramid), closed by its base.
    """
    edges = pyramid_edges(friction, facets) * height
    vertices = np.vstack([np.zeros(3), edges, [0.0, 0.0, height]])
    base = facets + 1
    faces = []
    for j in range(facets):
        a, b = 1 + j, 1 + (j + 1) % facets
        faces.append([0, a, b])  # side
        faces.append([base, b, a])  # base
    return mg.TriangularMeshGeometry(vertices, np.array(faces, dtype=np.uint32))


def contact_rotations(normals: np.ndarray) -> np.ndarray:
    """Contact frames (N, 3, 3), columns (t1, t2, n) with n the INWARD normal.

    ``normals`` are the recorded outward normals; a zero or non-finite one
    (no contact) gets the frame of +z.
    """
    n = -np.asarray(normals, dtype=float)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    ok = np.isfinite(norm) & (norm > 1e-12)
    unit = np.where(ok, n / np.where(ok, norm, 1.0), np.array([0.0, 0.0, 1.0]))
    return frames_of_unit_normals(unit)


@dataclass(frozen=True)
class FrictionCones:
    """The friction cones to draw at the touching contacts.

    Attributes:
        friction: The coefficient μ (half-angle atan μ).
        facets: Sides of the pyramid drawn.
        source: Where μ came from, e.g. ``"[grasp].friction"``.
    """

    friction: float
    facets: int = CONE_FACETS
    source: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise SpecError("friction", self.friction, "must be a number >= 0")
        if isinstance(self.facets, bool) or not isinstance(self.facets, int) or self.facets < 3:
            raise SpecError("facets", self.facets, "must be an integer >= 3")

    @classmethod
    def from_scenario(cls, sc: Any) -> FrictionCones:
        """μ of ``[grasp].friction`` (the controller's belief) or else ``[contact].friction``.

        With a ``[grasp]`` the pyramid is the allocator's own (its facets);
        without one, a :data:`CONE_FACETS`-sided pyramid of the plant's μ.

        Raises:
            ViewerError: If the scenario has no free object.
        """
        if getattr(sc, "object", None) is None:
            raise ViewerError(
                f"friction cones need a free object: scenario {sc.name!r} has no [object] "
                "(its contact is a fixed-object law)"
            )
        if sc.grasp is not None:
            return cls(float(sc.grasp.friction), int(sc.grasp.facets), "[grasp].friction")
        return cls(float(sc.contact.friction), CONE_FACETS, "[contact].friction")

    @property
    def label(self) -> str:
        """The scene-tree name, e.g. ``friction cones: mu = 0.6 ([grasp].friction)``."""
        src = f" ({self.source})" if self.source else ""
        return f"friction cones: mu = {self.friction:g}{src}"

    @property
    def half_angle(self) -> float:
        """The half-angle atan μ [rad]."""
        return math.atan(self.friction)


@dataclass(frozen=True)
class GroundView:
    """A ground plane to draw.

    Attributes:
        point: A point of the plane [m], hand base frame.
        normal: Its unit normal, out of the ground.
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    @classmethod
    def from_any(cls, ground: Any) -> GroundView:
        """From a :class:`~multifinger.scenarios.GroundSpec`, a ``Ground``, a dict or a view."""
        if isinstance(ground, GroundView):
            return ground
        if isinstance(ground, dict):
            point, normal = ground.get("point"), ground.get("normal")
        else:
            point, normal = getattr(ground, "point", None), getattr(ground, "normal", None)
        p = np.asarray(point if point is not None else [np.nan], dtype=float)
        n = np.asarray(normal if normal is not None else [np.nan], dtype=float)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise SpecError("ground.point", point, "must be 3 finite numbers [m]")
        norm = float(np.linalg.norm(n)) if n.shape == (3,) else 0.0
        if not (math.isfinite(norm) and norm > 1e-12):
            raise SpecError("ground.normal", normal, "must be a nonzero 3-vector")
        unit = n / norm
        return cls(
            (float(p[0]), float(p[1]), float(p[2])),
            (float(unit[0]), float(unit[1]), float(unit[2])),
        )

    def box_pose(self, near: np.ndarray, thickness: float) -> tuple[np.ndarray, np.ndarray]:
        """Rotation (box z along the normal) and centre of the box under ``near`` [m].

        The box's top face lies in the plane, centred on the projection of
        ``near`` onto it.
        """
        n, p = np.asarray(self.normal), np.asarray(self.point)
        on_plane = near - float(np.dot(near - p, n)) * n
        z = np.array([0.0, 0.0, 1.0])
        c = float(np.dot(z, n))
        if c > 1 - 1e-12:
            rot = np.eye(3)
        elif c < -1 + 1e-12:
            rot = np.diag([1.0, -1.0, -1.0])
        else:
            axis = np.cross(z, n)
            s = float(np.linalg.norm(axis))
            k = axis / s
            kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            rot = np.eye(3) + s * kx + (1 - c) * kx @ kx
        return rot, on_plane - 0.5 * thickness * n


__all__ = [
    "CONE_FACETS",
    "FREE_SHAPES",
    "FrictionCones",
    "GroundView",
    "ObjectFrame",
    "cone_mesh",
    "contact_rotations",
    "shape_geometry",
]
