"""Candidate contacts on the object's surface: the posed object and the seed points of IK.

The object is a :class:`~multifinger.objects.RigidObject` (sphere, box,
cylinder) at a pose in the hand base frame. Grasp synthesis needs two things
of it: the closest surface point and outward normal to any point (a
fingertip centre), and a spread of seed points on its surface that a finger
is sent towards first (:func:`seed_points`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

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


#: A pinned contact point may lie this far off the object's surface [m].
CONTACT_PIN_TOLERANCE = 1e-3
#: A pinned contact is met when the contact found is this close to the pinned point [m].
CONTACT_PIN_REACH = 1e-3
#: A contact is on a pinned face when its normal is within this angle of the face's [rad].
FACE_ANGLE = 1e-3
#: The faces of a box, as ``[grasp] contacts`` names them: body axis and side.
FACES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0),
         "+z": (2, 1.0), "-z": (2, -1.0)}  # fmt: skip
#: Seeds on a pinned face stay within this fraction of its half edges from its centre.
FACE_SEED_SPREAD = 0.6


@dataclass(frozen=True, eq=False)
class ContactPin:
    """One finger's pinned contact: a point on the object, or a face of a box.

    Args:
        point: The contact point (a point pin) or the face centre (a face
            pin), on the surface, in the hand base frame [m].
        normal: The outward surface normal there (world axes).
        face: The face's name (``"+x"``, ...), or None for a point pin.
        axes: A face pin's two in-face unit axes (world) and their half
            extents [m] (``(2, 3)`` and ``(2,)``), else None.
    """

    point: NDArray
    normal: NDArray
    face: str | None = None
    axes: tuple[NDArray, NDArray] | None = None

    def seeds(self, count: int, rng: np.random.Generator) -> tuple[NDArray, NDArray]:
        """``count`` seed points and normals: the point, or the face centre then points on it.

        A face's seeds after its centre are uniform over the middle
        :data:`FACE_SEED_SPREAD` of its half edges: the search chooses where.
        """
        points = np.repeat(self.point[None], count, axis=0)
        if self.axes is not None and count > 1:
            axes, half = self.axes
            u = rng.uniform(-FACE_SEED_SPREAD, FACE_SEED_SPREAD, size=(count - 1, 2)) * half
            points[1:] += u @ axes
        return points, np.repeat(self.normal[None], count, axis=0)

    def met(self, point: NDArray, normal: NDArray) -> bool:
        """Whether a contact at ``point`` [m] with outward ``normal`` meets the pin."""
        if self.face is not None:
            return float(normal @ self.normal) >= math.cos(FACE_ANGLE)
        return float(np.linalg.norm(point - self.point)) <= CONTACT_PIN_REACH


def contact_pins(obj: PosedObject, contacts: Sequence[Any], count: int) -> list[ContactPin]:
    """The pinned contacts, one per used finger, checked against the object.

    Args:
        obj: The posed object.
        contacts: One entry per used finger: an object-frame point ``[x, y,
            z]`` [m] on the surface (within :data:`CONTACT_PIN_TOLERANCE`), or
            a box's face ``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``, ``"+z"``,
            ``"-z"`` (the search chooses the point on it, its centre first).
        count: The number of fingers used.

    Raises:
        ArgumentError: Naming ``contacts``: another count, a point off the
            surface, a face of a shape without faces or an unknown face, or
            two fingers pinned to one point or face centre.
    """
    if isinstance(contacts, (str, bytes)) or not isinstance(contacts, (list, tuple)):
        raise ArgumentError(
            "contacts", contacts, "a list: one object-frame point [x, y, z] [m] or face per finger"
        )
    if len(contacts) != count:
        raise ArgumentError(
            "contacts",
            contacts,
            f"one contact per finger used: {count} (in the order of fingers), not {len(contacts)}",
        )
    body, rot = obj.body, obj.rotation
    pins = []
    for c in contacts:
        if isinstance(c, str):
            if body.kind != "box":
                raise ArgumentError(
                    "contacts", c, f"a point [x, y, z] [m]: a {body.kind} has no named faces "
                    "(faces \"+x\" ... \"-z\" are a box's)"
                )  # fmt: skip
            if c not in FACES:
                raise ArgumentError("contacts", c, f"a face of the box: {', '.join(FACES)}")
            axis, side = FACES[c]
            half = 0.5 * np.asarray(body.size, dtype=float)  # type: ignore[attr-defined]
            local = np.zeros(3)
            local[axis] = side * half[axis]
            others = [i for i in range(3) if i != axis]
            axes = rot[:, others].T.copy()
            point = obj.position + rot @ local
            pins.append(ContactPin(point, rot[:, axis] * side, c, (axes, half[others])))
            continue
        if (
            not isinstance(c, (list, tuple, np.ndarray))
            or len(c) != 3
            or not all(
                isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool)
                for x in c
            )
            or not np.all(np.isfinite(np.asarray(c, dtype=float)))
        ):
            raise ArgumentError(
                "contacts", c, 'an object-frame point [x, y, z] [m] or a box\'s face ("+x", ...)'
            )
        world = obj.position + rot @ np.asarray(c, dtype=float)
        distance, point, normal = obj.surface(world[None])
        if abs(float(distance[0])) > CONTACT_PIN_TOLERANCE:
            raise ArgumentError(
                "contacts",
                list(c),
                f"a point on the {body.kind}'s surface (within {CONTACT_PIN_TOLERANCE * 1e3:g} mm; "
                f"it is {float(distance[0]) * 1e3:+.3g} mm off it)",
            )
        pins.append(ContactPin(point[0].copy(), normal[0].copy()))
    for i in range(len(pins)):
        for j in range(i):
            same_face = pins[i].face is not None and pins[i].face == pins[j].face
            if same_face or np.linalg.norm(pins[i].point - pins[j].point) < CONTACT_PIN_REACH:
                raise ArgumentError(
                    "contacts",
                    contacts,
                    f"conflicting: contacts {j} and {i} pin two fingers to one "
                    + ("face (pin them as points on it)" if same_face else "point")
                    + f" (at least {CONTACT_PIN_REACH * 1e3:g} mm apart)",
                )
    return pins


__all__ = ["CONTACT_PIN_TOLERANCE", "FACES", "ContactPin", "PosedObject", "contact_pins",
           "seed_points"]  # fmt: skip
