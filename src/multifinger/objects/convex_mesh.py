r"""A solid convex polytope: the convex hull of a point set, e.g. a user's STL or OBJ mesh.

The object is the convex hull of its vertices (trimesh's, qhull underneath).
Its **body frame is the mesh's frame translated to the hull's centre of
mass** (axes kept, not turned to the principal axes; the inertia is a full
3×3): a mesh whose origin is not its centre of mass is shifted, and
:attr:`ConvexMesh.com_in_mesh` keeps where the centre of mass lies in the
mesh's own frame (a scenario's ``position`` is then the centre of mass's).

Geometry against a point :math:`x` (body axes), with the hull's face planes
:math:`n_i \cdot x \le d_i`:

* inside (every :math:`s_i = n_i\cdot x - d_i \le 0`): the signed distance
  is :math:`\max_i s_i` (for a convex body, the distance to the boundary is
  the distance to the nearest face plane), the point its projection on that
  plane, the normal :math:`n_i`;
* outside: the nearest point of the triangles whose plane :math:`x` lies
  above (:math:`s_i > 0`; the nearest point of a convex body always lies on
  such a face), the normal :math:`(x - p)/|x - p|`.

Against a plane the ground points are the hull's vertices (exact for a
polytope).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import MeshError, SpecError
from multifinger.objects.rigid_object import LENGTH_RANGE, OBJECT_TYPES, ObjectKind, RigidObject

logger = logging.getLogger(__name__)

#: Mesh files read by :meth:`ConvexMesh.from_file` (trimesh's own loaders, no plugins).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off")
#: Accepted ``scale`` factors (file units to metres): 1e-6 to 1e3.
SCALE_RANGE = (1e-6, 1e3)
#: A tip closer than this to its nearest point [m] takes the face normal (no 0/0).
_TINY = 1e-15


def load_mesh_vertices(path: str | Path, scale: float = 1.0, *, field: str = "file") -> np.ndarray:
    """The vertices [m] of a closed mesh file, scaled; a non-convex mesh is convexified.

    The file is read by trimesh (STL, OBJ, PLY, OFF: geometry only, nothing
    in it runs). A mesh that is not convex is replaced by its convex hull,
    with a logged warning naming the file and the volume added.

    Args:
        path: The mesh file.
        scale: File units to metres (0.001 for a file in millimetres), in
            :data:`SCALE_RANGE`.
        field: The field name used in errors (``object.file`` in a scenario).

    Returns:
        The mesh's vertices in its own frame, (V, 3) [m].

    Raises:
        MeshError: The file is missing, not a mesh trimesh reads, or open (not
            watertight), naming ``field`` and the file.
        SpecError: ``scale`` is out of range.
    """
    import trimesh

    scale = v.number(scale, "scale")
    if not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]:
        raise SpecError("scale", scale, "must be in [1e-6, 1e3] (file units to metres)")
    path = Path(path)
    shown = str(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(field, shown, f"must be a mesh file ({', '.join(MESH_SUFFIXES)})")
    if not path.is_file():
        raise MeshError(field, shown, "no such file")
    try:
        with np.errstate(invalid="ignore", divide="ignore"):  # an open mesh's "volume"
            mesh = trimesh.load_mesh(path, process=True)
    except Exception as error:  # trimesh raises many types for a bad file
        raise MeshError(field, shown, f"is not a mesh trimesh can read ({error})") from None
    if isinstance(mesh, trimesh.Scene):  # an OBJ with several objects: one mesh
        mesh = mesh.to_mesh() if hasattr(mesh, "to_mesh") else mesh.dump(concatenate=True)
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(field, shown, "holds no triangles")
    if not mesh.is_watertight:
        raise MeshError(
            field,
            shown,
            "is an open mesh (not watertight: it has edges used by one face only), so it "
            "bounds no volume; close it (e.g. trimesh.repair.fill_holes) or export a closed solid",
        )
    if not mesh.is_convex:
        hull = mesh.convex_hull
        logger.warning(
            "%s is not convex: using its convex hull (%d of %d vertices, volume %.4g instead "
            "of %.4g file units^3)",
            shown,
            len(hull.vertices),
            len(mesh.vertices),
            hull.volume,
            abs(mesh.volume),
        )
        mesh = hull
    return np.asarray(mesh.vertices, dtype=float) * scale


@OBJECT_TYPES.register("mesh")
@dataclass(frozen=True)
class ConvexMesh(RigidObject):
    """The convex hull of ``vertices`` (a mesh's), as a uniform solid.

    Args:
        mass: Mass [kg].
        vertices: Points in the mesh's frame (V >= 4, not all in a plane) [m];
            the object is their convex hull, whatever their order or faces.
        inertia: Optional 3×3 inertia about the COM [kg m²] (keyword only).
            Default: the uniform solid hull (trimesh's mass properties at
            density ``mass / volume``).
        source: Where the vertices came from (a file), for messages (keyword only).

    Raises:
        SpecError: ``vertices`` is not (V, 3) finite, is flat, or the hull's
            extent along an axis is outside [1 mm, 2 m].
    """

    vertices: tuple[tuple[float, float, float], ...]
    source: str = field(default="", kw_only=True, compare=False)
    kind: ClassVar[ObjectKind] = "mesh"

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        mass: float,
        *,
        scale: float = 1.0,
        inertia: Any = None,
        field: str = "file",
    ) -> ConvexMesh:
        """The convex solid of a mesh file (see :func:`load_mesh_vertices`).

        Args:
            path: STL, OBJ, PLY or OFF file.
            mass: Mass [kg].
            scale: File units to metres.
            inertia: Optional 3×3 inertia about the COM [kg m²].
            field: The field name used in errors.

        Raises:
            MeshError: An unreadable or open mesh (naming ``field`` and the file).
            SpecError: A bad scale, mass or size.
        """
        points = load_mesh_vertices(path, scale, field=field)
        return cls(
            mass,
            tuple(tuple(float(x) for x in p) for p in points),
            inertia=inertia,
            source=str(path),
        )

    # ------------------------------------------------------------ the hull
    def _validate_shape(self) -> None:
        import trimesh

        where = f" ({self.source})" if self.source else ""
        try:
            points = np.array(self.vertices, dtype=float)
        except (TypeError, ValueError):
            raise SpecError(
                "vertices", "<not numbers>", "must be a (V, 3) list of points [m]"
            ) from None
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
            raise SpecError(
                "vertices", f"shape {points.shape}{where}", "must be V >= 4 points (V, 3) [m]"
            )
        if not np.all(np.isfinite(points)):
            raise SpecError("vertices", f"NaN or inf{where}", "must be finite [m]")
        object.__setattr__(self, "vertices", tuple(tuple(float(x) for x in p) for p in points))
        try:
            hull = trimesh.convex.convex_hull(points)
        except Exception:  # qhull refuses flat or degenerate point sets
            hull = None
        if hull is None or not hull.is_volume or hull.volume <= 0.0:
            raise SpecError(
                "vertices", f"{len(points)} points{where}", "must span a volume (not flat)"
            )
        extents = hull.extents
        if not (LENGTH_RANGE[0] <= extents.min() and extents.max() <= LENGTH_RANGE[1]):
            raise SpecError(
                "scale" if self.source else "vertices",
                f"extents {[round(float(e), 6) for e in extents]} m{where}",
                "every extent of the mesh must be in [1 mm, 2 m] (set scale: file units to metres)",
            )
        com = np.array(hull.center_mass, dtype=float)
        body_vertices = np.array(hull.vertices, dtype=float) - com
        faces = np.array(hull.faces, dtype=np.int64)
        triangles = body_vertices[faces]  # (F, 3, 3)
        normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        offsets = np.einsum("ij,ij->i", normals, triangles[:, 0])
        if np.any(offsets <= 0.0):  # pragma: no cover (trimesh orients hulls outward)
            raise SpecError("vertices", f"{len(points)} points{where}", "hull faces point inward")
        for name, value in (
            ("_com_in_mesh", com),
            ("_hull_vertices", body_vertices),
            ("_hull_faces", faces),
            ("_triangles", triangles),
            ("_face_normals", normals),
            ("_face_offsets", offsets),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_volume", float(hull.volume))
        object.__setattr__(self, "_unit_inertia", np.array(hull.moment_inertia) / hull.volume)
        if float(np.linalg.norm(com)) > 1e-6 * float(extents.max()):
            logger.info(
                "mesh%s: its centre of mass lies at %s m in its own frame; the body frame is "
                "moved there (com_in_mesh)",
                where,
                np.round(com, 6).tolist(),
            )

    def _solid_inertia(self) -> np.ndarray:
        return self.mass * self._unit_inertia  # type: ignore[attr-defined]

    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        normals, offsets = self._face_normals, self._face_offsets  # type: ignore[attr-defined]
        above = centers @ normals.T - offsets  # (M, F): s_i = n_i x - d_i
        rows = np.arange(len(centers))
        face = np.argmax(above, axis=1)
        height = above[rows, face]
        normal = normals[face].copy()
        point = centers - height[:, None] * normal
        distance = height.copy()
        outside = np.flatnonzero(height > 0.0)
        if len(outside):
            m, f = np.nonzero(above[outside] > 0.0)  # the faces each outside point sees
            x = centers[outside][m]
            nearest = _closest_on_triangles(x, self._triangles[f])  # type: ignore[attr-defined]
            gap = x - nearest
            dist = np.sqrt(np.einsum("ij,ij->i", gap, gap))
            order = np.lexsort((dist, m))  # by point, then by distance
            first = order[np.r_[True, m[order][1:] != m[order][:-1]]]
            rows_out = outside[m[first]]
            d = dist[first]
            distance[rows_out] = d
            point[rows_out] = nearest[first]
            ok = d > _TINY
            normal[rows_out[ok]] = gap[first][ok] / d[ok, None]
        return distance, point, normal

    def ground_points(self) -> np.ndarray:
        """The hull's vertices, (V, 3) [m]."""
        return self._hull_vertices  # type: ignore[attr-defined]

    # ------------------------------------------------------------ properties
    @property
    def hull_vertices(self) -> np.ndarray:
        """The hull's vertices in body axes (origin at the COM), (V, 3) [m] (read-only)."""
        return self._hull_vertices  # type: ignore[attr-defined]

    @property
    def hull_faces(self) -> np.ndarray:
        """The hull's triangles as vertex indices, (F, 3), counter-clockwise seen from outside."""
        return self._hull_faces  # type: ignore[attr-defined]

    @property
    def face_planes(self) -> tuple[np.ndarray, np.ndarray]:
        r"""``(normals (F, 3), offsets (F,))``: the hull is :math:`n_i \cdot x \le d_i` (body)."""
        return self._face_normals, self._face_offsets  # type: ignore[attr-defined]

    @property
    def com_in_mesh(self) -> np.ndarray:
        """The centre of mass in the mesh's own frame, (3,) [m]: body = mesh - this."""
        return self._com_in_mesh  # type: ignore[attr-defined]

    @property
    def bounding_radius(self) -> float:
        """The farthest hull vertex from the COM [m]."""
        return float(np.sqrt(np.max(np.einsum("ij,ij->i", self.hull_vertices, self.hull_vertices))))

    @property
    def volume(self) -> float:
        """The hull's volume [m³]."""
        return self._volume  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        where = f", source={self.source!r}" if self.source else ""
        return (
            f"ConvexMesh(mass={self.mass!r}, {len(self.hull_vertices)} hull vertices, "
            f"{len(self.hull_faces)} faces{where})"
        )


def _closest_on_triangles(x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Nearest point of each triangle to each point: (K, 3) points, (K, 3, 3) triangles.

    The projection on the triangle's plane when it falls inside, else the
    nearest point of its three edges.
    """
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    n = np.cross(b - a, c - a)
    t = np.einsum("ij,ij->i", x - a, n) / np.einsum("ij,ij->i", n, n)
    projected = x - t[:, None] * n
    inside = np.ones(len(x), dtype=bool)
    best = np.full(len(x), np.inf)
    nearest = projected.copy()
    for p, q in ((a, b), (b, c), (c, a)):
        edge = q - p
        inside &= np.einsum("ij,ij->i", np.cross(edge, projected - p), n) >= 0.0
        u = np.clip(np.einsum("ij,ij->i", x - p, edge) / np.einsum("ij,ij->i", edge, edge), 0, 1)
        on_edge = p + u[:, None] * edge
        gap = x - on_edge
        d2 = np.einsum("ij,ij->i", gap, gap)
        closer = d2 < best
        best = np.where(closer, d2, best)
        nearest = np.where(closer[:, None], on_edge, nearest)
    return np.where(inside[:, None], projected, nearest)


__all__ = ["MESH_SUFFIXES", "SCALE_RANGE", "ConvexMesh", "load_mesh_vertices"]
