"""Candidate contacts on the object's surface: the posed object and the seed points of IK.

The object is a :class:`~multifinger.objects.RigidObject` (sphere, box,
cylinder) at a pose in the hand base frame. Grasp synthesis needs two things
of it: the closest surface point and outward normal to any point (a
fingertip centre), and a spread of seed points on its surface that a finger
is sent towards first (:func:`seed_points`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger import validation as v
from multifinger.exceptions import ArgumentError
from multifinger.objects import RigidObject
from multifinger.objects.body_state import quaternion_to_rotation


@dataclass(frozen=True, eq=False)
class PosedObject:
    """A rigid object at a pose: centre of mass ``position``, body-to-world ``rotation``.

    Args:
        body: The object (shape, mass, inertia).
        position: Centre of mass in the hand base frame (3,) [m].
        rotation: Body-to-world rotation (3, 3).
    """

    body: RigidObject
    position: NDArray
    rotation: NDArray

    def __post_init__(self) -> None:
        if not isinstance(self.body, RigidObject):
            raise ArgumentError("obj", self.body, "a RigidObject (Sphere, Box or Cylinder)")
        p = np.array(v.vector(self.position, "position", 3, "m"), dtype=float)
        r = np.asarray(self.rotation, dtype=float)
        if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-9):
            raise ArgumentError("rotation", r.tolist(), "a 3x3 rotation matrix")
        p.setflags(write=False)
        r = r.copy()
        r.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", r)

    @classmethod
    def at(
        cls, body: RigidObject, position: ArrayLike, quaternion: ArrayLike = (0.0, 0.0, 0.0, 1.0)
    ) -> PosedObject:
        """The object at ``position`` [m] with orientation ``quaternion`` (x, y, z, w)."""
        q = np.asarray(quaternion, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ArgumentError("quaternion", q.tolist(), "a unit quaternion (x, y, z, w)")
        return cls(
            body, np.asarray(position, dtype=float), quaternion_to_rotation(q / np.linalg.norm(q))
        )

    @property
    def mass(self) -> float:
        """The object's mass [kg]."""
        return float(self.body.mass)

    def surface(self, points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Signed distance, closest surface point and outward normal of world points.

        Args:
            points: (M, 3) query points in the hand base frame [m].

        Returns:
            ``(distance (M,), point (M, 3), normal (M, 3))``: signed distance
            from each point to the surface (< 0 inside) [m], the nearest
            surface point [m] and the unit outward normal there, in world axes.
        """
        depth, point, normal = self.body.sphere_contact(self.position, self.rotation, points, 0.0)
        return -depth, point, normal

    def surface_along(self, directions: NDArray) -> tuple[NDArray, NDArray]:
        """Where rays from the centre along world directions leave the object, and the normals.

        Exact ray casts for the convex shapes: a sphere at ``r d``, a
        box at ``t d`` with ``t = min_i h_i / |d_i|`` (body axes, ``h`` the
        half edges), a cylinder at the nearer of its side and its caps, a
        capsule at its side or a hemisphere, a convex mesh at the nearest
        face plane ahead, ``t = min d_i / (n_i · d)`` over ``n_i · d > 0``. The
        points are spread over the faces as the directions are over the
        sphere (not gathered on edges, as closest points to far points are).

        Args:
            directions: (M, 3) unit vectors in world axes.

        Returns:
            ``(points (M, 3), normals (M, 3))`` [m], outward normals.
        """
        body = self.body
        d = np.asarray(directions, dtype=float) @ self.rotation  # body axes
        with np.errstate(divide="ignore", invalid="ignore"):  # the branch not taken
            if body.kind == "sphere":
                t = np.full(len(d), body.radius)  # type: ignore[attr-defined]
            elif body.kind == "box":
                half = 0.5 * np.asarray(body.size)  # type: ignore[attr-defined]
                t = np.min(half / np.abs(d), axis=1)
            elif body.kind == "capsule":
                r, h = body.radius, 0.5 * body.length  # type: ignore[attr-defined]
                side = r / np.hypot(d[:, 0], d[:, 1])
                up = np.abs(d[:, 2])
                cap = h * up + np.sqrt(r * r - h * h * (1.0 - up * up))
                t = np.where(side * up <= h, side, cap)
            elif body.kind == "mesh":
                normals, offsets = body.face_planes  # type: ignore[attr-defined]
                ahead = d @ normals.T
                t = np.min(np.where(ahead > 0.0, offsets / ahead, np.inf), axis=1)
            else:  # cylinder
                rho = np.hypot(d[:, 0], d[:, 1])
                t = np.minimum(
                    body.radius / rho,  # type: ignore[attr-defined]
                    0.5 * body.length / np.abs(d[:, 2]),  # type: ignore[attr-defined]
                )
        points = self.position + (t[:, None] * d) @ self.rotation.T
        _, point, normal = self.surface(points)
        return point, normal


def seed_points(
    obj: PosedObject,
    anchor: NDArray,
    count: int,
    rng: np.random.Generator,
    gravity: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """Seed points on the object's surface for one finger, biased towards the finger.

    Half of the seeds are drawn around the direction from the object's centre
    to ``anchor`` (the finger's base: the side of the object the finger can
    reach), spread by a random amount; the other half are uniform on the unit
    sphere (a finger may reach round the object). With ``gravity``, the
    direction to the finger is taken level (its component along gravity
    removed, unless the finger is straight above or below): contacts that
    hold a weight sit round its sides, not on its top.

    Args:
        obj: The posed object.
        anchor: A point of the finger (its first joint) in the hand base frame [m].
        count: Number of seeds (>= 1).
        rng: The random stream (seeded by the caller: the result is deterministic).
        gravity: Gravity vector in the hand frame [m/s^2], or None.

    Returns:
        ``(points (count, 3), normals (count, 3))``: surface points [m] and
        their outward normals.
    """
    toward = np.asarray(anchor, dtype=float) - obj.position
    if gravity is not None and np.linalg.norm(gravity) > 0.0:
        down = np.asarray(gravity, dtype=float) / np.linalg.norm(gravity)
        level = toward - (toward @ down) * down
        if np.linalg.norm(level) > 1e-6 * np.linalg.norm(toward):
            toward = level
    norm = float(np.linalg.norm(toward))
    toward = toward / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
    noise = rng.normal(size=(count, 3))
    noise /= np.linalg.norm(noise, axis=1, keepdims=True)
    spread = rng.uniform(0.0, 1.2, size=(count, 1))
    biased = toward + spread * noise
    uniform = noise
    directions = np.where((np.arange(count) % 2 == 0)[:, None], biased, uniform)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return obj.surface_along(directions)


__all__ = ["PosedObject", "seed_points"]
