r"""Link collisions of a grasp, with coal (Pinocchio's collision library).

The hand's collision geometry is a :class:`pinocchio.GeometryModel`:

* a hand generated from a :class:`~multifinger.spec.HandSpec`: its URDF's
  palm box and fingertip spheres, and a **capsule** per phalanx (the
  phalanx radius swept along its length; the URDF's cylinder made round at
  the ends, whose distance coal computes exactly);
* a URDF hand (Allegro, TriFinger, a user's file): the URDF's own
  ``<collision>`` shapes and meshes, loaded by Pinocchio; each mesh is
  replaced by its **convex hull** (coal's GJK/EPA then gives signed
  distances, a penetration depth too, and TriFinger's eleven meshes cost
  0.6 ms for every pair instead of 72 ms as triangle soups, which coal
  reports only as "touching" once they overlap); the hull is conservative:
  it may see a collision in a concave pocket that the mesh does not have;
  each ``<box>`` is cut to the extent of its link's visual meshes
  (:func:`trim_boxes_to_visuals`: the Allegro hand's distal boxes reach
  11 mm past the distal link, their corners 4.9 mm outside the fingertip
  sphere, and refused 19 of 60 random objects for collisions);
* a URDF without collision geometry on its fingers: capsules inferred from
  the kinematic chain (joint to joint, the last one to the fingertip frame,
  radius the tip radius or :data:`INFERRED_RADIUS`), with a logged warning.

The object (a coal sphere, box or cylinder at its pose) and the ground
(a coal half-space) are added as fixed geometries. Signed distances
(negative: penetration) are computed for these pairs:

============  ===========================================================
``object``    every finger geometry against the object; the **distal**
              geometries (on the joint that carries the fingertip) may
              press in by ``distal_allowance`` (the fingertip touches), the
              others by nothing
``palm``      finger geometries against the palm (or platform) geometry,
              except those on the finger's first joint (adjacent to it)
``ground``    every finger geometry against the ground
``finger``    geometries of two different fingers
============  ===========================================================
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multifinger.model.hand_model import HandModel, _quiet_stderr
from multifinger.objects import Ground
from multifinger.synthesis.candidates import PosedObject

log = logging.getLogger(__name__)

#: Radius of the capsules inferred for a URDF without collision geometry [m]
#: (when the hand's tip radius is 0).
INFERRED_RADIUS = 0.005
#: Pair kinds, in the order of :attr:`CollisionScene.finger_penetration`'s columns.
KINDS = ("object", "palm", "ground")


@dataclass(frozen=True)
class _Role:
    finger: int  # -1: palm / base (not moved by any finger)
    distal: bool
    first: bool


def _finger_of_joint(hand: HandModel) -> dict[int, tuple[int, bool, bool]]:
    """Joint index -> (finger, is distal, is first) for every finger joint."""
    out: dict[int, tuple[int, bool, bool]] = {}
    model = hand.model
    for k, fid in enumerate(hand.tip_frame_ids):
        tip_joint = model.frames[fid].parentJoint
        chain = [j for j in model.supports[tip_joint] if j != 0]
        for j in chain:
            out[j] = (k, j == tip_joint, j == chain[0])
    return out


def _spec_geometry(hand: HandModel) -> pin.GeometryModel:
    """The generated URDF's collision shapes, each phalanx cylinder made a capsule."""
    from multifinger.urdf.generator import exact_urdf_string

    assert hand.spec is not None
    with _quiet_stderr():
        geometry = pin.buildGeomFromUrdfString(
            hand.model, exact_urdf_string(hand.spec), pin.COLLISION
        )
    for g in geometry.geometryObjects:
        shape = g.geometry
        if isinstance(shape, coal.Cylinder):
            g.geometry = coal.Capsule(shape.radius, 2.0 * shape.halfLength)
    return geometry


_GEOMETRY_CACHE: dict[tuple[object, ...], pin.GeometryModel] = {}


def _urdf_geometry(
    hand: HandModel, source: str, is_text: bool, package_dirs: Sequence[str]
) -> pin.GeometryModel:
    """A URDF's collision geometry (cached: TriFinger's meshes take a quarter second to load).

    The cache key is the URDF (file name or text), the mesh folders and the
    model's frame names (the geometry refers to frames by index).
    """
    frames = tuple(f.name for f in hand.model.frames)
    key = (source, is_text, tuple(package_dirs), frames)
    geometry = _GEOMETRY_CACHE.get(key)
    if geometry is None:
        with _quiet_stderr():
            if is_text:
                geometry = pin.buildGeomFromUrdfString(
                    hand.model, source, pin.COLLISION, package_dirs=list(package_dirs)
                )
            else:
                geometry = pin.buildGeomFromUrdf(
                    hand.model, source, pin.COLLISION, package_dirs=list(package_dirs)
                )
        for g in geometry.geometryObjects:  # meshes as their convex hulls (see the docstring)
            if isinstance(g.geometry, coal.BVHModelBase):
                g.geometry.buildConvexRepresentation(False)
                g.geometry = g.geometry.convex
        if any(isinstance(g.geometry, coal.Box) for g in geometry.geometryObjects):
            visual = _visual_points(hand, source, is_text, package_dirs)
            if visual:  # boxes no larger than their links (trim_boxes_to_visuals)
                trim_boxes_to_visuals(geometry, visual)
        if len(_GEOMETRY_CACHE) >= 8:
            _GEOMETRY_CACHE.pop(next(iter(_GEOMETRY_CACHE)))
        _GEOMETRY_CACHE[key] = geometry
    return pin.GeometryModel(geometry)  # a copy: scenes add their object to it


def _visual_points(
    hand: HandModel, source: str, is_text: bool, package_dirs: Sequence[str]
) -> dict[int, NDArray]:
    """Each link's visual mesh vertices in its joint's frame [m]: body frame index -> (N, 3).

    Empty when the URDF has no visual meshes or they cannot be loaded (then
    nothing is trimmed; logged).
    """
    try:
        with _quiet_stderr():
            if is_text:
                visual = pin.buildGeomFromUrdfString(
                    hand.model, source, pin.VISUAL, package_dirs=list(package_dirs)
                )
            else:
                visual = pin.buildGeomFromUrdf(
                    hand.model, source, pin.VISUAL, package_dirs=list(package_dirs)
                )
    except (ValueError, RuntimeError, OSError) as e:
        log.info("visual meshes not loaded (%s): collision boxes kept as written", e)
        return {}
    out: dict[int, list[NDArray]] = {}
    for g in visual.geometryObjects:
        if not isinstance(g.geometry, coal.BVHModelBase) or g.geometry.num_vertices == 0:
            continue
        local = np.asarray(g.geometry.vertices(), dtype=float) * np.asarray(g.meshScale)
        rotation = np.asarray(g.placement.rotation)
        points = local @ rotation.T + np.asarray(g.placement.translation)
        out.setdefault(int(g.parentFrame), []).append(points)
    return {frame: np.vstack(p) for frame, p in out.items()}


def trim_boxes_to_visuals(geometry: pin.GeometryModel, visual: dict[int, NDArray]) -> list[str]:
    r"""Cut each collision box down to the extent of its link's visual mesh, in the box's axes.

    A URDF's collision box may reach past the link it stands for: the
    Allegro hand's distal boxes run from the distal joint to the fingertip
    centre, 26.7 mm, where the distal link's mesh ends at 15.7 mm and the
    fingertip's 12 mm sphere takes over; the box's far corners stand
    :math:`\sqrt{9.8^2 + 13.75^2} - 12 = 4.9` mm outside that sphere, a
    part of no link. Each box becomes its intersection with the
    axis-aligned bounding box (in the box's frame) of the vertices of the
    visual meshes on the same link (frame): every point of a mesh the box
    covered stays covered, and nothing is added.

    Args:
        geometry: The collision geometry, changed in place.
        visual: Visual mesh vertices per link frame (:func:`_visual_points`) [m].

    Returns:
        ``"name: (x, y, z) mm -> (x, y, z) mm"`` per trimmed box (for the log).
    """
    trimmed = []
    for g in geometry.geometryObjects:
        points = visual.get(int(g.parentFrame))
        if points is None or not isinstance(g.geometry, coal.Box):
            continue
        half = np.asarray(g.geometry.halfSide, dtype=float)
        local = (points - np.asarray(g.placement.translation)) @ np.asarray(g.placement.rotation)
        low = np.maximum(-half, local.min(axis=0))
        high = np.minimum(half, local.max(axis=0))
        misses = bool(np.any(high - low <= 1e-6))
        fills = np.allclose(low, -half, atol=1e-7) and np.allclose(high, half, atol=1e-7)
        if misses or fills:
            continue
        before, after = np.round(2e3 * half, 2).tolist(), np.round(1e3 * (high - low), 2).tolist()
        g.geometry = coal.Box(*(high - low))
        g.placement = g.placement * pin.SE3(np.eye(3), 0.5 * (low + high))
        trimmed.append(f"{g.name}: {before} mm -> {after} mm")
    if trimmed:
        log.info("collision boxes trimmed to their links' visual meshes: %s", "; ".join(trimmed))
    return trimmed


def _rotation_z_to(direction: NDArray) -> NDArray:
    """A rotation taking e_z onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    s, c = float(np.linalg.norm(axis)), float(z @ direction)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return pin.exp3(axis / s * np.arctan2(s, c))


def inferred_capsules(hand: HandModel) -> pin.GeometryModel:
    """Capsules along each finger's chain: joint to joint, the last to the fingertip frame.

    Args:
        hand: The hand.

    Returns:
        A geometry model with one capsule per non-degenerate segment (radius:
        the finger's tip radius, or :data:`INFERRED_RADIUS` for a point tip).
    """
    geometry = pin.GeometryModel()
    model = hand.model
    for k, fid in enumerate(hand.tip_frame_ids):
        radius = float(hand.tip_radii[k]) or INFERRED_RADIUS
        tip_joint = model.frames[fid].parentJoint
        chain = [j for j in model.supports[tip_joint] if j != 0]
        for i, j in enumerate(chain):
            if i + 1 < len(chain):
                end = model.jointPlacements[chain[i + 1]].translation
            else:
                end = model.frames[fid].placement.translation
            length = float(np.linalg.norm(end))
            if length < 1e-6:
                continue
            rotation = _rotation_z_to(end / length)
            placement = pin.SE3(rotation, 0.5 * np.asarray(end))
            geometry.addGeometryObject(
                pin.GeometryObject(
                    f"{model.names[j]}_capsule", j, placement, coal.Capsule(radius, length)
                )
            )
    return geometry


class HandCollision:
    """A hand's collision geometry and which finger each shape belongs to.

    Build it with :meth:`of`; :meth:`scene` adds an object (and a ground).

    Args:
        hand: The hand.
        geometry: Its collision geometry.
        source: Where the geometry came from (``"capsules (spec)"``,
            ``"URDF"``, ``"capsules inferred"``), for reports.
    """

    def __init__(self, hand: HandModel, geometry: pin.GeometryModel, source: str) -> None:
        self.hand = hand
        self.geometry = geometry
        self.source = source
        joints = _finger_of_joint(hand)
        self.roles = []
        for g in geometry.geometryObjects:
            finger, distal, first = joints.get(g.parentJoint, (-1, False, False))
            self.roles.append(_Role(finger, distal, first))

    @classmethod
    def of(
        cls,
        hand: HandModel,
        *,
        urdf: str | Path | None = None,
        urdf_text: str | None = None,
        package_dirs: Sequence[str | Path] = (),
    ) -> HandCollision:
        """The collision geometry of a hand (see the module docstring for the choice).

        Args:
            hand: The hand.
            urdf: The URDF file it was loaded from (a URDF hand).
            urdf_text: Or its URDF text (a hand composed in memory, e.g. TriFinger).
            package_dirs: Folders resolving ``package://`` mesh paths.
        """
        if hand.spec is not None and urdf is None and urdf_text is None:
            return cls(hand, _spec_geometry(hand), "capsules (spec)")
        geometry = None
        if urdf is not None or urdf_text is not None:
            source = str(urdf) if urdf_text is None else urdf_text
            geometry = _urdf_geometry(
                hand, source, urdf_text is not None, [str(p) for p in package_dirs]
            )
            joints = _finger_of_joint(hand)
            if any(g.parentJoint in joints for g in geometry.geometryObjects):
                return cls(hand, geometry, "URDF")
        name = hand.model.name or "the hand"
        log.warning(
            "%s: no collision geometry on the fingers%s; capsules inferred from the joint "
            "chain (radius %s) for the link collision checks",
            name,
            "" if geometry is not None else " known (no URDF given)",
            ", ".join(f"{(r or INFERRED_RADIUS) * 1e3:g} mm" for r in hand.tip_radii),
        )
        inferred = inferred_capsules(hand)
        if geometry is not None:  # keep the URDF's palm shapes
            for g in geometry.geometryObjects:
                if g.parentJoint == 0:
                    inferred.addGeometryObject(g)
        return cls(hand, inferred, "capsules inferred")

    def scene(
        self,
        obj: PosedObject,
        ground: Ground | None = None,
        *,
        distal_allowance: float = 0.0,
        q_reference: NDArray | None = None,
    ) -> CollisionScene:
        """The hand with ``obj`` (and ``ground``) as fixed geometries.

        Args:
            obj: The posed object.
            ground: A ground plane, or None.
            distal_allowance: How far the distal geometries may press into the object [m].
            q_reference: A configuration of the open hand: hand–hand pairs
                (palm–finger, finger–finger) that already collide there are
                not checked (the URDF's shapes overlap by design, as MoveIt's
                setup assistant disables the pairs in collision at the
                default pose); None checks every pair.
        """
        return CollisionScene(self, obj, ground, distal_allowance, q_reference)


def _object_shape(obj: PosedObject) -> coal.CollisionGeometry:
    body = obj.body
    if body.kind == "sphere":
        return coal.Sphere(body.radius)  # type: ignore[attr-defined]
    if body.kind == "box":
        return coal.Box(*body.size)  # type: ignore[attr-defined]
    if body.kind == "cylinder":
        return coal.Cylinder(body.radius, body.length)  # type: ignore[attr-defined]
    if body.kind == "capsule":  # coal's lz: the segment's length, as ours
        return coal.Capsule(body.radius, body.length)  # type: ignore[attr-defined]
    if body.kind == "mesh":  # the convex hull, in body axes (origin at the COM)
        points, triangles = coal.StdVec_Vec3s(), coal.StdVec_Triangle()
        for p in body.hull_vertices:  # type: ignore[attr-defined]
            points.append(np.array(p, dtype=float))
        for a, b, c in body.hull_faces:  # type: ignore[attr-defined]
            triangles.append(coal.Triangle(int(a), int(b), int(c)))
        return coal.Convex(points, triangles)
    raise ValueError(f"no collision shape for a {body.kind}")  # pragma: no cover


class CollisionScene:
    """Signed distances between a hand's links, an object and a ground (coal).

    Args:
        collision: The hand's geometry.
        obj: The posed object.
        ground: A ground plane, or None.
        distal_allowance: How far the distal geometries may press into the
            object [m] (the contact depth plus a margin).
    """

    def __init__(
        self,
        collision: HandCollision,
        obj: PosedObject,
        ground: Ground | None,
        distal_allowance: float,
        q_reference: NDArray | None = None,
    ) -> None:
        self.hand = collision.hand
        self.distal_allowance = float(distal_allowance)
        geometry = pin.GeometryModel(collision.geometry)
        roles = list(collision.roles)
        n_hand = len(roles)
        placement = pin.SE3(np.asarray(obj.rotation), np.asarray(obj.position))
        self._object = geometry.addGeometryObject(
            pin.GeometryObject("object", 0, placement, _object_shape(obj))
        )
        self._ground = -1
        if ground is not None:
            normal = np.asarray(ground.normal, dtype=float)
            shape = coal.Halfspace(normal, float(normal @ np.asarray(ground.point, dtype=float)))
            self._ground = geometry.addGeometryObject(
                pin.GeometryObject("ground", 0, pin.SE3.Identity(), shape)
            )
        # (pair index, finger, kind column, distal: may touch the object) per finger pair
        per_finger: list[tuple[int, int, int, bool]] = []
        between: list[tuple[int, int, int]] = []  # (pair index, finger a, finger b)
        pairs: list[tuple[int, int]] = []

        def add(a: int, b: int) -> int:
            geometry.addCollisionPair(pin.CollisionPair(a, b))
            pairs.append((a, b))
            return len(pairs) - 1

        for a in range(n_hand):
            ra = roles[a]
            if ra.finger < 0:
                continue
            per_finger.append((add(a, self._object), ra.finger, 0, ra.distal))
            for b in range(n_hand):
                if roles[b].finger < 0 and not ra.first:
                    per_finger.append((add(a, b), ra.finger, 1, False))
            if self._ground >= 0:
                per_finger.append((add(a, self._ground), ra.finger, 2, False))
            for b in range(a + 1, n_hand):
                rb = roles[b]
                if rb.finger >= 0 and rb.finger != ra.finger:
                    between.append((add(a, b), ra.finger, rb.finger))
        self.geometry = geometry
        self.data = pin.GeometryData(geometry)
        self._model = self.hand.model
        self._kin = self._model.createData()
        self._pairs = pairs
        self._per_finger = per_finger
        self._between = between
        self.names = [g.name for g in geometry.geometryObjects]
        if q_reference is not None:
            self._disable_colliding(np.asarray(q_reference, dtype=float))

    def _disable_colliding(self, q: NDArray) -> None:
        """Drop the palm and finger–finger pairs that collide at ``q`` (the open hand)."""
        self._place(q)
        dropped = []
        keep_finger = []
        for entry in self._per_finger:
            pair, _, kind, _ = entry
            if kind == 1 and -self._distance(pair) > 0.0:
                dropped.append(pair)
            else:
                keep_finger.append(entry)
        keep_between = []
        for entry in self._between:
            if -self._distance(entry[0]) > 0.0:
                dropped.append(entry[0])
            else:
                keep_between.append(entry)
        self._per_finger, self._between = keep_finger, keep_between
        for pair in dropped:
            a, b = self._pairs[pair]
            log.info(
                "%s and %s overlap in the open hand: their pair is not checked",
                self.names[a],
                self.names[b],
            )

    @contextlib.contextmanager
    def object_moved(self, offset: NDArray) -> Iterator[None]:
        """The object translated by ``offset`` [m] inside the block (back afterwards)."""
        geometry = self.geometry.geometryObjects[self._object]
        saved = geometry.placement.copy()
        moved = saved.copy()
        moved.translation = saved.translation + np.asarray(offset, dtype=float)
        geometry.placement = moved
        try:
            yield
        finally:
            geometry.placement = saved

    def set_distal_allowance(self, allowance: float) -> None:
        """Change how far the distal geometries may press into the object [m] (0: not at all)."""
        self.distal_allowance = float(allowance)

    def _distance(self, pair: int) -> float:
        result = pin.computeDistance(self.geometry, self.data, pair)
        return float(result.min_distance)

    def _place(self, q: NDArray) -> None:
        pin.updateGeometryPlacements(self._model, self._kin, self.geometry, self.data, q)

    def finger_penetration(self, q: NDArray) -> NDArray:
        """Worst excess penetration per finger and kind at ``q``.

        Returns:
            (n_fingers, 3) array, columns :data:`KINDS` (object, palm,
            ground): the largest ``-distance - allowance`` over the finger's
            pairs of that kind [m]; > 0 is a collision, -inf a kind without pairs.
        """
        self._place(q)
        out = np.full((self.hand.n_fingers, len(KINDS)), -np.inf)
        touch = self.distal_allowance
        for pair, finger, kind, distal in self._per_finger:
            excess = -self._distance(pair) - (touch if distal else 0.0)
            if excess > out[finger, kind]:
                out[finger, kind] = excess
        return out

    def between_fingers(self, q: NDArray, fingers: Sequence[int] | None = None) -> float:
        """Largest penetration between geometries of two different fingers at ``q`` [m].

        Args:
            q: Configuration [rad].
            fingers: Only pairs whose both fingers are listed (None: all).

        Returns:
            ``max(-distance)`` over the pairs (> 0: two fingers collide); -inf without pairs.
        """
        self._place(q)
        keep = None if fingers is None else set(fingers)
        worst = -np.inf
        for pair, a, b in self._between:
            if keep is not None and (a not in keep or b not in keep):
                continue
            worst = max(worst, -self._distance(pair))
        return worst

    def collisions(self, q: NDArray, tolerance: float = 1e-6) -> list[str]:
        """Every pair in collision at ``q`` (beyond its allowance), as ``"a-b: x mm"`` lines."""
        self._place(q)
        allowance = {
            pair: self.distal_allowance for pair, _, _, distal in self._per_finger if distal
        }
        lines = []
        for pair, (a, b) in enumerate(self._pairs):
            excess = -self._distance(pair) - allowance.get(pair, 0.0)
            if excess > tolerance:
                lines.append(f"{self.names[a]}-{self.names[b]}: {excess * 1e3:.3g} mm")
        return lines


__all__ = [
    "INFERRED_RADIUS",
    "KINDS",
    "CollisionScene",
    "HandCollision",
    "inferred_capsules",
    "trim_boxes_to_visuals",
]
