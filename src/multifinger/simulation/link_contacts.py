r"""The fingers' links against the free object: capsules from the hand's collision geometry.

A fingertip is a sphere; without this, the rest of a finger passes through
the object it grasps. :class:`LinkContacts` gives every finger link one or
more **capsules** (a segment in the link's joint frame and a radius) that the
plant (:class:`~multifinger.simulation.plants.PinocchioPlant`) presses against
the object with the fingertips' own law (the penalty normal force with the
scenario's stiffness and damping, the stick-slip friction spring), the
reaction applied to the link through the Jacobian of its material point at
the contact point (:math:`\tau = -J_c^T F`) and to the object as a force and a
moment at the same point (:mod:`~multifinger.objects.link_kernels`).

The capsules are the collision geometry grasp synthesis already uses
(:func:`multifinger.synthesis.search.collision_for`: a generated hand's
phalanx capsules, a URDF's ``<collision>`` shapes, or capsules inferred along
the joint chain, with a logged warning), each shape turned into a capsule:

==============  ==============================================================
shape           capsule
==============  ==============================================================
capsule         itself (exact; a generated hand's phalanges)
cylinder        the same radius and segment (its flat ends rounded: it
                reaches up to one radius farther at each end)
box             along its longest edge, radius the half diagonal of the
                other two (contains the box; up to
                :math:`\sqrt{h_2^2 + h_3^2} - h_3` wider than its narrower face)
convex mesh     along the principal axis of its vertices, radius the largest
                distance of a vertex from that axis, the segment as short as
                still covers every vertex (contains the hull)
sphere          a zero-length capsule
==============  ==============================================================

A URDF mesh is a bounding capsule rather than the mesh itself because coal's
distance between two convex shapes (GJK) costs ~20–30 µs per pair from
Python (TriFinger's 21 hulls: 0.6 ms for every pair), more than a whole plant
step; a capsule against any of our shapes is a compiled 1-D convex
minimisation (~0.1–1 µs).

**A knuckle counts once.** Adjacent phalanges' capsules end on the same
sphere at their joint; the parent keeps it and the child's segment starts
one parent radius later (the same cut and sag as below).

**The fingertip owns its sphere.** A fingertip contact already acts where
the tip sphere touches; the part of a capsule on the fingertip's joint that
lies within the tip radius of the tip centre is cut off (a generated hand's
distal capsule ends at the tip centre: it is shortened by the tip radius), so
no contact is counted twice. The tip sphere itself (a URDF collision sphere
on the tip frame) is not a link. Between the shortened capsule's end and the
tip sphere the union of the two sags by at most :math:`r(1 - \sqrt3/2)
\approx 0.13\,r` below the original capsule's surface.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.model.reuse import reused, reusing
from multifinger.objects import link_kernels
from multifinger.objects.link_kernels import LINK_WIDTH

log = logging.getLogger(__name__)

#: Largest capsule radius accepted [m].
MAX_RADIUS = 0.1
#: How deep a link may start inside the object [m] before a scenario refuses it.
START_TOLERANCE = 1e-3


@dataclass(frozen=True)
class LinkCapsule:
    """One capsule of a finger link.

    Args:
        link: The link's name (its body frame in the Pinocchio model).
        start: One end of the segment in the frame of the joint that moves
            the link [m].
        end: The other end [m] (equal to ``start``: a sphere).
        radius: The capsule's radius [m], in (0, :data:`MAX_RADIUS`].
        shape: What it was made from (``"capsule"``, ``"cylinder"``,
            ``"box"``, ``"mesh"``, ``"sphere"``, ``"inferred"``), for reports.

    Raises:
        SpecError: A radius out of range or a non-finite end, naming the field.
    """

    link: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    shape: str = "capsule"

    def __post_init__(self) -> None:
        if not 0.0 < v.number(self.radius, "radius", "m") <= MAX_RADIUS:
            raise SpecError("radius", self.radius, f"must be in (0, {MAX_RADIUS:g}] [m]")
        for name in ("start", "end"):
            point = np.asarray(getattr(self, name), dtype=float)
            if point.shape != (3,) or not np.all(np.isfinite(point)):
                raise SpecError(name, getattr(self, name), "must be 3 finite coordinates [m]")
            object.__setattr__(self, name, tuple(float(x) for x in point))
        object.__setattr__(self, "radius", float(self.radius))

    @property
    def length(self) -> float:
        """The segment's length [m]."""
        return float(np.linalg.norm(np.subtract(self.end, self.start)))


class LinkContacts:
    """The capsules of a hand's finger links, packed for the plant's compiled contact kernel.

    Build it with :meth:`of` (from the hand's collision geometry), or give
    the capsules.

    Args:
        hand: The hand.
        capsules: The capsules; each one's ``link`` must be a link moved by a
            finger joint.

    Raises:
        SpecError: A link the hand does not have, or one no finger joint
            moves (``links[i].link``, listing the valid names).
    """

    def __init__(self, hand: HandModel, capsules: Sequence[LinkCapsule]) -> None:
        model = hand.model
        bodies = _finger_links(hand)
        self.capsules: tuple[LinkCapsule, ...] = tuple(capsules)
        self.n_links = len(self.capsules)
        self.table = np.zeros((self.n_links, LINK_WIDTH))
        self.support = np.zeros((self.n_links, model.nv))
        for i, c in enumerate(self.capsules):
            if not isinstance(c, LinkCapsule):
                raise SpecError(f"links[{i}]", c, "must be a LinkCapsule")
            if c.link not in bodies:
                raise SpecError(
                    f"links[{i}].link",
                    c.link,
                    f"must be a finger link of {model.name or 'the hand'}: "
                    f"{', '.join(sorted(bodies))}",
                )
            joint = bodies[c.link]
            self.table[i] = [joint, *c.start, *c.end, c.radius, 0.5 * c.length]
            for j in model.supports[joint]:
                if j > 0:
                    idx = model.joints[j].idx_v
                    self.support[i, idx : idx + model.joints[j].nv] = 1.0
        self.table.setflags(write=False)
        self.support.setflags(write=False)
        self.names = tuple(c.link for c in self.capsules)
        self._joints = tuple(int(j) for j in self.table[:, 0])

    @classmethod
    def of(
        cls,
        hand: HandModel,
        links: Sequence[str] | None = None,
        *,
        tip_radius: Sequence[float] | np.ndarray | None = None,
        field: str = "links",
    ) -> LinkContacts:
        """The capsules of a hand's finger links, from its collision geometry.

        Args:
            hand: The hand (generated, a URDF hand, TriFinger, Allegro).
            links: Only these links (body names), or None for every finger link.
            tip_radius: The fingertip spheres' radii (N,) [m] (default the
                hand's): the part of a distal capsule within them is cut off.
            field: The field named in an error (e.g. ``"contact.links"``).

        Raises:
            SpecError: A name in ``links`` that is not a finger link with
                collision geometry (listing the valid ones).
        """
        if reusing():  # a campaign's chunk: the capsules of this very hand, made once
            radii = np.asarray(hand.tip_radii if tip_radius is None else tip_radius, dtype=float)
            names = links if links is None or isinstance(links, str) else tuple(links)
            key = ("LinkContacts.of", id(hand), repr(names), radii.tobytes(), field)
            return reused(key, lambda: cls._of(hand, links, radii, field), owner=hand)
        return cls._of(hand, links, tip_radius, field)

    @classmethod
    def _of(
        cls,
        hand: HandModel,
        links: Sequence[str] | None,
        tip_radius: Sequence[float] | np.ndarray | None,
        field: str,
    ) -> LinkContacts:
        from multifinger.synthesis.search import collision_for

        radii = np.asarray(hand.tip_radii if tip_radius is None else tip_radius, dtype=float)
        capsules = _capsules(hand, collision_for(hand), radii)
        if links is not None:
            if isinstance(links, str) or not all(isinstance(x, str) for x in links):
                raise SpecError(field, links, "must be true, false or a list of link names")
            known = sorted({c.link for c in capsules})
            for name in links:
                if name not in known:
                    raise SpecError(
                        field,
                        name,
                        f"must be a finger link with collision geometry: {', '.join(known)}",
                    )
            capsules = [c for c in capsules if c.link in set(links)]
        return cls(hand, capsules)

    def __reduce__(self) -> tuple[object, ...]:
        """Pickled as its capsules (the hand is rebuilt by its own pickle)."""
        return (_rebuilt, (self.capsules, self.table.copy(), self.support.copy()))

    # ------------------------------------------------------------------ geometry
    def segments(self, hand: HandModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each capsule's segment ends in the world (hand base) frame at ``q``: (L, 3) twice [m]."""
        model, data = hand.model, hand.model.createData()
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        starts, ends = np.zeros((self.n_links, 3)), np.zeros((self.n_links, 3))
        for i, j in enumerate(self._joints):
            m = data.oMi[j]
            starts[i] = m.act(self.table[i, 1:4])
            ends[i] = m.act(self.table[i, 4:7])
        return starts, ends

    def penetration(
        self, hand: HandModel, q: np.ndarray, obj: Any, position: Any, rotation: Any
    ) -> np.ndarray:
        """Each capsule's penetration into the object at a pose, (L,) [m] (> 0: touching)."""
        return self.contacts(hand, q, obj, position, rotation)[0]

    def contacts(
        self, hand: HandModel, q: np.ndarray, obj: Any, position: Any, rotation: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each capsule's penetration (L,) [m] and the object's outward normal there (L, 3)."""
        from multifinger.objects import kernels

        starts, ends = self.segments(hand, q)
        depth = np.zeros(self.n_links)
        out = np.zeros((3, self.n_links, 3))
        link_kernels.capsule_contacts(
            kernels.shape_parameters(obj),
            np.asarray(position, dtype=float),
            np.asarray(rotation, dtype=float),
            starts,
            ends,
            np.ascontiguousarray(self.table[:, 7]),
            depth,
            out[0],
            out[1],
            out[2],
        )
        return depth, out[1]

    def check_start(
        self, hand: HandModel, q: np.ndarray, obj: Any, position: Any, rotation: Any, field: str
    ) -> None:
        """Refuse a start where a link is more than :data:`START_TOLERANCE` inside the object.

        Raises:
            SpecError: On ``field``, naming the link and its depth.
        """
        if self.n_links == 0:
            return
        depth = self.penetration(hand, q, obj, position, rotation)
        worst = int(np.argmax(depth))
        if depth[worst] > START_TOLERANCE:
            raise SpecError(
                field,
                True,
                f"link {self.names[worst]!r} starts {depth[worst] * 1e3:.3g} mm inside the "
                f"object at q0 (at most {START_TOLERANCE * 1e3:g} mm): move q0 or the object, "
                "or set contact.links = false",
            )

    # ------------------------------------------------------------------ the kernel
    def kernel(
        self,
        hand: HandModel,
        obj: Any,
        law: np.ndarray,
        row: np.ndarray,
        v: np.ndarray,
        h: float,
        buffers: LinkBuffers,
    ) -> Callable[[], None]:
        """``f()``: every link's contact at the current state into ``buffers``.

        Reads the placements and the world-frame joint Jacobian the hand's
        kinematics left in ``hand.data`` (``computeJointJacobians``), so call
        it after them.

        Args:
            hand: The plant's hand (its ``data`` is read).
            obj: The object (its packed shape and bounding radius).
            law: The packed contact law.
            row: The world row.
            v: The joint velocities (a view the plant updates).
            h: Plant step [s].
            buffers: The world's link buffers (written).
        """
        from multifinger.objects import kernels

        shape = kernels.shape_parameters(obj)
        bound = float(obj.bounding_radius)
        data = hand.data  # held by the kernel: the placements alias its memory
        placements, refresh = joint_placements(hand)
        jac = data.J  # a view of Pinocchio's buffer (6, nv)
        table, support = np.ascontiguousarray(self.table), np.ascontiguousarray(self.support)
        b = buffers
        contacts = link_kernels.link_contacts

        def kernel() -> None:
            if refresh is not None or data is None:
                refresh()  # type: ignore[misc]
            contacts(
                shape,
                bound,
                law,
                row,
                placements,
                jac,
                v,
                table,
                support,
                b.slip,
                h,
                b.depth,
                b.points,
                b.normals,
                b.sliding,
                b.near,
                b.force,
                b.stiffness,
                b.damping,
                b.jacobian,
            )

        # the same call's arguments for the lockstep batch (None: placements copied from Python)
        kernel.batch_args = (  # type: ignore[attr-defined]
            None
            if refresh is not None
            else (
                shape, bound, law, row, placements, jac, v, table, support, b.slip, h, b.depth,
                b.points, b.normals, b.sliding, b.near, b.force, b.stiffness, b.damping, b.jacobian,
            )
        )  # fmt: skip
        return kernel


def _rebuilt(
    capsules: tuple[LinkCapsule, ...], table: np.ndarray, support: np.ndarray
) -> LinkContacts:
    links = LinkContacts.__new__(LinkContacts)
    links.capsules, links.n_links = capsules, len(capsules)
    links.table, links.support = table, support
    links.table.setflags(write=False)
    links.support.setflags(write=False)
    links.names = tuple(c.link for c in capsules)
    links._joints = tuple(int(j) for j in table[:, 0])
    return links


class LinkBuffers:
    r"""The world's per-link contact buffers (L links, nv joint velocities).

    Attributes:
        slip: Friction springs (L, 3) [m] (the contact memory).
        depth: Penetrations (L,) [m] (-inf: ruled out by the broad phase).
        points: Contact points on the object (L, 3) [m].
        normals: Outward normals there (L, 3).
        sliding: 1.0 where sliding (L,).
        near: 1.0 where touching (L,).
        force: Each link's force on the object (L, 3) [N]: after a plant
            step, the force applied over it.
        stiffness: :math:`\partial F/\partial x` (L, 3, 3) [N/m].
        damping: :math:`\partial F/\partial \dot x` (L, 3, 3) [N s/m].
        jacobian: The Jacobian of each touching link's point at its contact
            point (L, 3, nv) [m/rad].
    """

    def __init__(self, n_links: int, nv: int) -> None:
        self.slip = np.zeros((n_links, 3))
        self.depth = np.full(n_links, -np.inf)
        self.points = np.zeros((n_links, 3))
        self.normals = np.zeros((n_links, 3))
        self.sliding = np.zeros(n_links)
        self.near = np.zeros(n_links)
        self.force = np.zeros((n_links, 3))
        self.stiffness = np.zeros((n_links, 3, 3))
        self.damping = np.zeros((n_links, 3, 3))
        self.jacobian = np.zeros((n_links, 3, nv))

    def clear(self) -> None:
        """No contact, no spring (a reset)."""
        self.slip[:] = 0.0
        self.depth[:] = -np.inf
        self.near[:] = 0.0
        self.sliding[:] = 0.0
        self.force[:] = 0.0


def joint_placements(hand: HandModel) -> tuple[np.ndarray, Callable[[], None] | None]:
    """Every joint's world placement as one (njoints, 12) array, and how to refresh it.

    Pinocchio keeps ``data.oMi`` as one contiguous vector of SE3 (a rotation,
    column-major, then a translation: 12 doubles); the array is a view of it,
    so the kinematics' own update is all it needs (the refresh is None; the
    caller keeps ``hand.data`` alive while it uses the array). The
    layout is checked against ``data.oMi`` here; should a Pinocchio build lay
    it out otherwise, the array is a copy and the refresh fills it (per
    joint, from Python).
    """
    model, data = hand.model, hand.data
    n = model.njoints
    pin.forwardKinematics(model, data, pin.neutral(model) + 0.1)  # distinct placements
    try:
        start = data.oMi[0].rotation.__array_interface__["data"][0]
        view = np.ctypeslib.as_array((ctypes.c_double * (12 * n)).from_address(start)).reshape(
            n, 12
        )
        ok = all(
            np.array_equal(view[j, :9], data.oMi[j].rotation.reshape(-1, order="F"))
            and np.array_equal(view[j, 9:], data.oMi[j].translation)
            for j in range(n)
        )
    except (TypeError, ValueError, AttributeError):  # pragma: no cover - another layout
        ok = False
    if ok:
        return view, None
    log.info("Pinocchio's data.oMi is not one array here: the link kernel copies the placements")
    copy = np.zeros((n, 12))
    rotations = [data.oMi[j].rotation for j in range(n)]
    translations = [data.oMi[j].translation for j in range(n)]

    def refresh() -> None:
        for j in range(n):
            copy[j, :9] = rotations[j].reshape(-1, order="F")
            copy[j, 9:] = translations[j]

    return copy, refresh


# ---------------------------------------------------------------------- capsules
def _finger_links(hand: HandModel) -> dict[str, int]:
    """Body name -> joint for every body moved by a finger joint."""
    model = hand.model
    fingers: set[int] = set()
    for fid in hand.tip_frame_ids:
        fingers.update(j for j in model.supports[model.frames[fid].parentJoint] if j > 0)
    return {
        f.name: f.parentJoint
        for f in model.frames
        if f.type == pin.FrameType.BODY and f.parentJoint in fingers
    }


def _capsules(hand: HandModel, collision: Any, tip_radius: np.ndarray) -> list[LinkCapsule]:
    """Capsules of every finger geometry of a :class:`~multifinger.synthesis.HandCollision`."""
    model = hand.model
    tips: dict[int, list[tuple[np.ndarray, float]]] = {}
    for k, fid in enumerate(hand.tip_frame_ids):
        frame = model.frames[fid]
        tips.setdefault(frame.parentJoint, []).append(
            (np.array(frame.placement.translation), float(tip_radius[k]))
        )
    out: list[tuple[int, LinkCapsule]] = []
    for g, role in zip(collision.geometry.geometryObjects, collision.roles):
        if role.finger < 0:
            continue
        link = model.frames[g.parentFrame].name
        made = _capsule_of(g.geometry, g.placement)
        if made is None:
            log.warning("%s: a %s is not a link contact shape", g.name, type(g.geometry).__name__)
            continue
        a: np.ndarray | None
        b: np.ndarray | None
        a, b, radius, shape = made
        if collision.source == "capsules inferred":
            shape = "inferred"
        for centre, r_tip in tips.get(g.parentJoint, []):
            if shape == "sphere" and np.linalg.norm(a - centre) <= 1e-6 + abs(radius - r_tip):
                a = None  # the fingertip's own sphere
                break
            a, b = _clipped(a, b, centre, r_tip)  # type: ignore[arg-type]
            if a is None:
                break
        if a is None:
            continue
        out.append((g.parentJoint, LinkCapsule(link, tuple(a), tuple(b), radius, shape)))  # type: ignore[arg-type]
    return _knuckles_once(model, out)


def _knuckles_once(model: pin.Model, capsules: list[tuple[int, LinkCapsule]]) -> list[LinkCapsule]:
    """Cut a child capsule where it starts inside its parent's capsule end at their joint.

    Adjacent phalanges share a knuckle: the parent's segment ends at the
    child's joint where the child's begins, so the two end spheres coincide
    and a knuckle pressed on the object would count twice. The parent keeps
    it; the child's segment loses its part within the parent's radius of the
    joint (as a distal capsule loses its part inside the fingertip sphere).
    """
    out = []
    for joint, c in capsules:
        a: np.ndarray | None = np.array(c.start)
        b: np.ndarray | None = np.array(c.end)
        placement = model.jointPlacements[joint]  # parent joint frame -> this joint's (q = 0)
        for parent_joint, p in capsules:
            if parent_joint != model.parents[joint] or a is None:
                continue
            for end in (p.start, p.end):
                shared = placement.actInv(np.array(end))
                if np.linalg.norm(shared) < 1e-6:
                    a, b = _clipped(a, b, shared, p.radius)  # type: ignore[arg-type]
                    if a is None:
                        break
        if a is not None:
            out.append(LinkCapsule(c.link, tuple(a), tuple(b), c.radius, c.shape))  # type: ignore[arg-type]
    return out


def _capsule_of(shape: Any, placement: pin.SE3) -> tuple[np.ndarray, np.ndarray, float, str] | None:
    """(start, end, radius, kind) of a coal shape at ``placement`` (joint frame), or None."""
    if isinstance(shape, coal.Capsule):
        half, radius, kind = shape.halfLength, shape.radius, "capsule"
        axis = np.array([0.0, 0.0, half])
        return placement.act(-axis), placement.act(axis), float(radius), kind
    if isinstance(shape, coal.Cylinder):
        axis = np.array([0.0, 0.0, shape.halfLength])
        return placement.act(-axis), placement.act(axis), float(shape.radius), "cylinder"
    if isinstance(shape, coal.Sphere):
        centre = placement.act(np.zeros(3))
        return centre, centre.copy(), float(shape.radius), "sphere"
    if isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide, dtype=float)
        longest = int(np.argmax(half))
        axis = np.zeros(3)
        axis[longest] = half[longest]
        radius = float(np.hypot(*np.delete(half, longest)))
        return placement.act(-axis), placement.act(axis), radius, "box"
    if isinstance(shape, coal.ConvexBase):
        points = np.array([placement.act(p) for p in np.asarray(shape.points())])
        centre = points.mean(axis=0)
        _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
        axis = vt[0]
        s = (points - centre) @ axis
        perp = np.linalg.norm(points - centre - np.outer(s, axis), axis=1)
        radius = float(perp.max())
        room = np.sqrt(np.maximum(radius**2 - perp**2, 0.0))
        lo, hi = float(np.min(s + room)), float(np.max(s - room))
        if lo > hi:
            lo = hi = 0.5 * (lo + hi)
        return centre + lo * axis, centre + hi * axis, radius, "mesh"
    return None


def _clipped(
    a: np.ndarray, b: np.ndarray, centre: np.ndarray, r_tip: float
) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
    """The segment ``[a, b]`` without its points closer than ``r_tip`` to ``centre``.

    The fingertip sphere owns that part; a segment cut in two keeps its
    longer piece. (None, None) when nothing is left.
    """
    if r_tip <= 0.0:
        return a, b
    u = b - a
    uu = float(u @ u)
    w = a - centre
    if uu < 1e-18:
        return (None, None) if float(w @ w) < r_tip**2 else (a, b)
    # |a + t u - centre|^2 = r^2: uu t^2 + 2 (w.u) t + w.w - r^2 = 0
    bq, cq = float(w @ u), float(w @ w) - r_tip**2
    disc = bq * bq - uu * cq
    if disc <= 0.0:
        return a, b
    t0, t1 = (-bq - np.sqrt(disc)) / uu, (-bq + np.sqrt(disc)) / uu
    if t1 <= 0.0 or t0 >= 1.0:
        return a, b
    before, after = max(t0, 0.0), max(1.0 - t1, 0.0)  # the lengths (in t) left each side
    if before <= 1e-9 and after <= 1e-9:
        return None, None
    if before >= after:
        return a, a + t0 * u
    return a + t1 * u, b


__all__ = [
    "MAX_RADIUS",
    "START_TOLERANCE",
    "LinkBuffers",
    "LinkCapsule",
    "LinkContacts",
    "joint_placements",
]
