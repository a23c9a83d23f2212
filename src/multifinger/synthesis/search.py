r"""Grasp synthesis: from a hand and a posed object to ranked fingertip grasps.

The search (``docs/synthesis.md`` has the measured numbers):

1. **Seeds.** For each finger, ``samples`` points on the object's surface
   (:func:`~multifinger.synthesis.candidates.seed_points`: half around the
   direction of the finger's base, half anywhere), from one seeded random
   stream: the result is a function of ``seed``. A finger whose contact is
   pinned (``contacts``) is seeded at its point, or at its face's centre and
   over that face (:class:`~multifinger.synthesis.candidates.ContactPin`), and
   keeps only candidates that meet the pin.
2. **Reach (IK within the joint limits).** Seed set ``s`` sends every finger
   to its ``s``-th seed at once (:class:`~multifinger.synthesis.ik.TipIK`,
   pink: ``seek``), then slides each tip onto the surface at signed
   distance ``r - depth`` (``settle``). A tip that ends farther than
   :data:`REACH_TOLERANCE` from there has no contact near that seed.
3. **Collision.** Each finger's links against the object (the distal link may
   touch), the palm and the ground (coal,
   :mod:`~multifinger.synthesis.collision`). Each surviving finger pose is
   a candidate contact of its finger; candidates closer than
   :data:`DUPLICATE_DISTANCE` to one already kept are dropped.
4. **Combinations.** The fingers' joints are disjoint, so any choice of one
   candidate per finger is a configuration. Up to :data:`MAX_COMBINATIONS`
   choices (all of them, or a seeded sample) are checked: fingers against
   each other, contact forces for the weight and every wrench of the wrench
   set (:class:`~multifinger.synthesis.ranking.LoadCheck`: the QP the grasp
   controller solves), and the joint torques ``g(q) + Jᵀf`` against the
   effort limits.
5. **Ranking.** The :data:`SHORTLIST` best by (σmin, friction margin) get
   their Ferrari–Canny ε; all are sorted by the key of
   :meth:`~multifinger.synthesis.ranking.GraspQuality.key`.
6. **Following.** With ``displacements`` (e.g. a planned lift), the tips must
   follow the object through them within the joint limits (IK at the middle
   and the end of each leg), else the grasp is rejected (``reach``).
7. **Pre-grasp.** Down the ranking, each grasp gets a pre-grasp: the tips
   lifted off the surface along its normals to a stand-off of ``clearance``
   (half of it if that is out of reach; at least half of the one tried),
   nothing touching, and a collision-free straight joint-space path
   to the grasp (checked at a quarter, half and three quarters). A grasp
   without one is rejected (``collision``).

No grasp → :class:`~multifinger.exceptions.GraspNotFoundError` naming the
requirement that removed the last candidates.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import (
    ArgumentError,
    GraspNotFoundError,
    InfeasibleGraspError,
)
from multifinger.grasp import min_singular_value
from multifinger.model.hand_model import HandModel
from multifinger.objects import Ground, RigidObject
from multifinger.synthesis.candidates import ContactPin, PosedObject, contact_pins, seed_points
from multifinger.synthesis.collision import CollisionScene, HandCollision
from multifinger.synthesis.grasp import Grasp
from multifinger.synthesis.ik import TipIK, inside_limits
from multifinger.synthesis.ranking import GraspQuality, LoadCheck, why_lost

log = logging.getLogger(__name__)

#: A tip counts as on the surface when its centre is this close to the offset surface [m].
REACH_TOLERANCE = 5e-5
#: Candidates of one finger closer than this are duplicates [m].
DUPLICATE_DISTANCE = 2e-3
#: At most this many combinations (one candidate per finger) are checked.
MAX_COMBINATIONS = 200
#: A finger with fewer candidates than this after a round gets another round of
#: seeds (at most :data:`EXTRA_ROUNDS` more).
MIN_CANDIDATES = 3
EXTRA_ROUNDS = 2
#: Choices of one candidate per finger up to this many are enumerated (more: sampled).
ENUMERATE_LIMIT = 20000
#: At least this many of the feasible combinations get their Ferrari–Canny ε
#: (``top + 1`` if more: the runner-up of the last grasp returned needs one).
SHORTLIST = 4
#: How closely the tips must follow the object's displacements [m].
FOLLOW_TOLERANCE = 2e-4
#: Where along each leg of the displacements a held open finger is checked clear of
#: the object (fractions of the leg; the start is checked too).
HOLD_SAMPLES = (0.25, 0.5, 0.75, 1.0)
#: Parking poses tried per open finger (its first contact candidates).
PARKING_OPTIONS = 4
#: Shortlists of one finger set gone through for pre-grasps before the next set is tried.
MAX_SHORTLISTS = 5
#: Most grasps :func:`synthesize_ranked` returns.
MAX_TOP = 10
#: How far the distal links may press into the object beyond the contact depth [m]
#: (a fingertip sphere is part of its distal link: it touches the object by design).
#: A generated hand's: with the contact depth (0.5 mm) it stays within the plant's
#: start tolerance for its link contacts (1 mm, ``link_contacts.START_TOLERANCE``),
#: whose distal capsule is the synthesis' one without the fingertip's end.
DISTAL_MARGIN = 0.5e-3
#: A URDF hand's: its distal meshes are bulkier than the tip sphere (the Allegro's
#: tips found no grasp at 0.5 mm), and its plant scenarios leave the links out
#: (``contact.links = false``: their capsules only bound the meshes).
URDF_DISTAL_MARGIN = 2e-3
#: Penetration counted as a collision [m].
COLLISION_TOLERANCE = 1e-6
#: IK iterations: seek (to the seeds), settle (onto the surface), pre-grasp.
SEEK_ITERATIONS = 8
SETTLE_ITERATIONS = 14
PREGRASP_ITERATIONS = 12
#: Order in which the requirements are checked (and named when nothing is left).
REQUIREMENTS = ("reach", "collision", "quality", "torque")
#: Most searches again (``retries``) after a search finds no grasp.
MAX_RETRIES = 10


@dataclass(frozen=True)
class _Candidate:
    finger: int
    q: NDArray  # the finger's joints
    point: NDArray  # contact point on the surface
    normal: NDArray  # outward surface normal there
    center: NDArray  # tip centre


@dataclass
class _Ranked:
    quality: GraspQuality
    combo: tuple[_Candidate, ...]
    q: NDArray
    held: tuple[int, ...] = ()  # open fingers holding still (``hold_open``), not following


class _Batches:
    """The feasible choices of one finger set, one shortlist at a time.

    Choices are taken in σmin order; a shortlist is the next ``need``
    feasible ones (and any more with the same σmin as its last: two-finger
    grasps all have σmin = 0), with ε computed and sorted by the ranking key.
    """

    def __init__(
        self, search: _Search, used: tuple[int, ...], staged: list[Any], need: int
    ) -> None:
        self._search, self._used, self._staged, self._need = search, used, staged, need
        self._next = 0

    def next(self) -> list[_Ranked]:
        """The next shortlist ([] when the choices are used up)."""
        batch: list[_Ranked] = []
        while self._next < len(self._staged):
            sigma, combo, points = self._staged[self._next]
            if len(batch) >= self._need and sigma < batch[-1].quality.sigma_min:
                break
            self._next += 1
            ranked = self._search.evaluate(self._used, combo, points)
            if ranked is not None:
                batch.append(ranked)
        loads = self._search.loads
        for r in batch:
            points = np.array([c.point for c in r.combo])
            normals = -np.array([c.normal for c in r.combo])
            r.quality = loads.with_epsilon(r.quality, points, normals)
        batch.sort(key=lambda r: r.quality.key(), reverse=True)  # stable: ties keep order
        return batch


# ---------------------------------------------------------------------- arguments
def _number(value: object, name: str, low: float, high: float, valid: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ArgumentError(name, value, valid)
    x = float(value)
    if not (low <= x <= high) or math.isnan(x):
        raise ArgumentError(name, value, valid)
    return x


def _integer(value: object, name: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ArgumentError(name, value, f"an integer in [{low}, {high}]")
    if not low <= int(value) <= high:
        raise ArgumentError(name, value, f"an integer in [{low}, {high}]")
    return int(value)


def _fingers(hand: HandModel, fingers: Sequence[int | str] | None) -> tuple[int, ...]:
    return tuple(sorted(_finger_order(hand, fingers)))


def _finger_order(hand: HandModel, fingers: Sequence[int | str] | None) -> tuple[int, ...]:
    """The finger indices of ``fingers`` in the order given (None: all, in the hand's order)."""
    if fingers is None:
        return tuple(range(hand.n_fingers))
    valid = (
        f"a list of distinct finger indices in [0, {hand.n_fingers - 1}] or fingertip frame "
        f"names ({', '.join(hand.tip_frames)}), at least 2"
    )
    if isinstance(fingers, (str, bytes)) or not isinstance(fingers, (list, tuple)):
        raise ArgumentError("fingers", fingers, valid)
    out = []
    for f in fingers:
        if isinstance(f, str) and f in hand.tip_frames:
            out.append(hand.tip_frames.index(f))
        elif (
            isinstance(f, (int, np.integer)) and not isinstance(f, bool) and 0 <= f < hand.n_fingers
        ):
            out.append(int(f))
        else:
            raise ArgumentError("fingers", fingers, valid)
    if len(set(out)) != len(out) or len(out) < 2:
        raise ArgumentError("fingers", fingers, valid)
    return tuple(out)


def _wrenches(wrenches: ArrayLike | None) -> NDArray:
    if wrenches is None:
        return np.zeros((0, 6))
    w = np.asarray(wrenches, dtype=float) if not isinstance(wrenches, str) else None
    if w is not None and w.ndim == 1 and w.shape == (6,):
        w = w[None]
    if w is None or w.ndim != 2 or w.shape[1] != 6 or not np.all(np.isfinite(w)):
        raise ArgumentError(
            "wrenches",
            wrenches,
            "a (K, 6) array of finite external wrenches on the object: force [N], torque "
            "about its centre of mass [N m]",
        )
    return w


def _tip_radii(
    hand: HandModel, collision: HandCollision, tip_radius: float | Sequence[float] | None
) -> NDArray:
    """The tip radii: the argument, the hand's, or a URDF sphere centred on each tip frame."""
    if tip_radius is not None:
        r = np.broadcast_to(np.asarray(tip_radius, dtype=float), (hand.n_fingers,)).copy()
        if not np.all(np.isfinite(r)) or np.any(r < 0.0) or np.any(r > 0.1):
            raise ArgumentError(
                "tip_radius", tip_radius, "radii in [0, 0.1] [m], one or one per finger"
            )
        return r
    r = np.asarray(hand.tip_radii, dtype=float).copy()
    model = hand.model
    for k, fid in enumerate(hand.tip_frame_ids):
        if r[k] > 0.0:
            continue
        frame = model.frames[fid]
        for g in collision.geometry.geometryObjects:
            if (
                isinstance(g.geometry, coal.Sphere)
                and g.parentJoint == frame.parentJoint
                and np.allclose(g.placement.translation, frame.placement.translation, atol=1e-6)
            ):
                r[k] = float(g.geometry.radius)
                log.info(
                    "%s: tip radius %g m from the URDF's collision sphere", hand.tip_frames[k], r[k]
                )
    return r


def collision_for(
    hand: HandModel,
    *,
    urdf: str | Path | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> HandCollision:
    """The collision geometry of a hand: its spec, a URDF, the named hands', or inferred.

    Args:
        hand: The hand.
        urdf: The URDF it was loaded from (None: known for generated hands,
            TriFinger, the TriFingerPro and Allegro; other hands get inferred capsules, with a
            logged warning).
        package_dirs: Folders resolving ``package://`` mesh paths of ``urdf``.
    """
    if urdf is not None:
        return HandCollision.of(hand, urdf=urdf, package_dirs=package_dirs)
    if hand.spec is not None:
        return HandCollision.of(hand)
    from multifinger.model.allegro import ALLEGRO_TIP_FRAMES
    from multifinger.model.trifinger import (
        PRO_ROBOT_NAME,
        TRIFINGER_TIP_FRAMES,
        TRIFINGERPRO_TIP_FRAMES,
        mesh_package_dirs,
        pro_mesh_package_dirs,
        trifinger_urdf_string,
        trifingerpro_urdf_string,
    )

    name = hand.model.name
    if name == "trifinger" and hand.tip_frames == TRIFINGER_TIP_FRAMES:
        return HandCollision.of(
            hand, urdf_text=trifinger_urdf_string(), package_dirs=mesh_package_dirs()
        )
    if name == PRO_ROBOT_NAME and hand.tip_frames == TRIFINGERPRO_TIP_FRAMES:
        return HandCollision.of(
            hand, urdf_text=trifingerpro_urdf_string(), package_dirs=pro_mesh_package_dirs()
        )
    if name.startswith("allegro") and hand.tip_frames == ALLEGRO_TIP_FRAMES:
        from multifinger.model.resolve import allegro_urdf

        return HandCollision.of(
            hand,
            urdf=allegro_urdf("left" if "left" in name else "right"),
            package_dirs=mesh_package_dirs(),  # its visual meshes trim its boxes
        )
    return HandCollision.of(hand)


# ---------------------------------------------------------------------- the search
class _Search:
    def __init__(
        self,
        hand: HandModel,
        obj: PosedObject,
        collision: HandCollision,
        *,
        friction: float,
        min_normal_force: float,
        max_normal_force: float,
        fingers: tuple[int, ...],
        explicit_fingers: bool,
        wrenches: NDArray,
        seed: int,
        facets: int,
        depth: float,
        clearance: float,
        samples: int,
        radii: NDArray,
        ground: Ground | None,
        q_start: NDArray,
        top: int,
        displacements: NDArray,
        pins: dict[int, ContactPin] | None = None,
        load_margin: float = 0.0,
        hold_open: bool = False,
    ) -> None:
        self.hand, self.obj = hand, obj
        self.hold_open = hold_open
        self.pins = pins or {}
        self.top = top
        self.displacements = displacements
        self.unfollowed = 0  # feasible grasps whose tips cannot follow the displacements
        self.no_pregrasp = 0  # feasible grasps without a pre-grasp
        self.fingers, self.explicit = fingers, explicit_fingers
        self.radii, self.depth, self.clearance = radii, depth, clearance
        self.samples, self.friction = samples, friction
        self.rng = np.random.default_rng(seed)
        self.q_rest = inside_limits(hand, q_start)
        self.ik = TipIK(hand)
        margin = DISTAL_MARGIN if hand.urdf_text is None else URDF_DISTAL_MARGIN
        self.scene: CollisionScene = collision.scene(
            obj, ground, distal_allowance=depth + margin, q_reference=self.q_rest
        )
        self.loads = LoadCheck(
            hand,
            mass=obj.mass,
            center=obj.position,
            wrenches=wrenches,
            friction=friction,
            facets=facets,
            min_normal_force=min_normal_force,
            max_normal_force=max_normal_force,
            load_margin=load_margin,
        )
        self.counts: Counter[str] = Counter()
        self._pairs: dict[tuple[int, int], NDArray] = {}  # finger pair -> compatible candidates
        self.closest = math.inf  # the nearest a rejected tip came to the offset surface [m]

    # -- 1-3: candidate contacts per finger
    def candidates(self) -> dict[int, list[_Candidate]]:
        hand = self.hand
        fingers = list(self.fingers)
        offsets = self.radii[fingers] - self.depth
        pin_data = hand.model.createData()
        import pinocchio as pin

        pin.forwardKinematics(hand.model, pin_data, self.q_rest)
        anchors = []
        for k in fingers:
            first = hand.finger_slices[k].start
            joint = next(
                j for j in range(1, hand.model.njoints) if hand.model.joints[j].idx_v == first
            )
            anchors.append(np.array(pin_data.oMi[joint].translation))
        out: dict[int, list[_Candidate]] = {k: [] for k in fingers}
        active = list(range(len(fingers)))  # positions in `fingers` still searching
        for _round in range(1 + EXTRA_ROUNDS):
            self._round(out, [fingers[i] for i in active], [anchors[i] for i in active],
                        offsets[active])  # fmt: skip
            active = [  # a pinned point has one candidate
                i
                for i in active
                if len(out[fingers[i]]) < MIN_CANDIDATES
                and not (fingers[i] in self.pins and self.pins[fingers[i]].face is None
                         and out[fingers[i]])
            ]  # fmt: skip
            if not active:
                break
        return out

    def _round(
        self,
        out: dict[int, list[_Candidate]],
        fingers: list[int],
        anchors: list[NDArray],
        offsets: NDArray,
    ) -> None:
        """One round of ``samples`` seed sets for ``fingers``; new candidates go to ``out``."""
        hand, obj = self.hand, self.obj
        seeds = [
            self.pins[k].seeds(self.samples, self.rng)
            if k in self.pins
            else seed_points(obj, a, self.samples, self.rng, hand.gravity_vector)
            for k, a in zip(fingers, anchors)
        ]
        lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
        for s in range(self.samples):
            targets = np.array([p[s] + o * n[s] for (p, n), o in zip(seeds, offsets)])
            # seed sets 0, 1 start from the open hand, 2, 3 from a random configuration
            # (another elbow, another side of the object), and so on
            random_start = inside_limits(hand, self.rng.uniform(lo, hi))
            start = self.q_rest if (s // 2) % 2 == 0 else random_start
            q1 = self.ik.seek(start, fingers, targets, iterations=SEEK_ITERATIONS)
            q2, error = self.ik.settle(q1, fingers, obj, offsets, iterations=SETTLE_ITERATIONS)
            penetration = self.scene.finger_penetration(q2)
            centers = self.ik.tip_centers(q2)
            _, points, normals = obj.surface(centers)
            for i, k in enumerate(fingers):
                if not error[i] <= REACH_TOLERANCE:
                    self.counts["reach"] += 1
                    self.closest = min(self.closest, float(error[i]))
                    continue
                if k in self.pins and not self.pins[k].met(points[k], normals[k]):
                    self.counts["reach"] += 1  # a contact, but not the pinned one
                    continue
                if penetration[k].max() > COLLISION_TOLERANCE:
                    self.counts["collision"] += 1
                    continue
                if any(np.linalg.norm(c.point - points[k]) < DUPLICATE_DISTANCE for c in out[k]):
                    continue
                sl = hand.finger_slices[k]
                out[k].append(_Candidate(k, q2[sl].copy(), points[k], normals[k], centers[k]))

    def _fail(self, stage: str, detail: str) -> GraspNotFoundError:
        return GraspNotFoundError(stage, detail, dict(self.counts))

    def _usable(self, found: dict[int, list[_Candidate]]) -> tuple[int, ...]:
        names = self.hand.tip_frames
        empty = [k for k in self.fingers if not found[k]]
        if not empty:
            return self.fingers
        if self.explicit or len(self.fingers) - len(empty) < 2:
            reached = self.counts["collision"] > 0
            which = ", ".join(names[k] for k in empty)
            tries = self.counts["collision"] + self.counts["reach"]
            pinned = [names[k] for k in empty if k in self.pins]
            if pinned and not reached:
                raise self._fail(
                    "reach",
                    f"unreachable within the joint limits: no fingertip of {', '.join(pinned)} "
                    f"reaches its pinned contact (grasp.contacts) from "
                    f"{(1 + EXTRA_ROUNDS) * self.samples} seeds; pin another contact or move "
                    "the object",
                )
            if not reached:
                raise self._fail(
                    "reach",
                    f"unreachable within the joint limits: no fingertip of {which} reaches the "
                    f"{self.obj.body.kind}'s surface from {(1 + EXTRA_ROUNDS) * self.samples} "
                    "seeds (the closest came "
                    f"{self.closest * 1e3:.3g} mm from it); move the object into the hand's "
                    "workspace",
                )
            raise self._fail(
                "collision",
                f"{which}: every pose touching the {self.obj.body.kind} puts a link into it, "
                f"the palm or the ground ({self.counts['collision']} of {tries} tries)",
            )
        log.info("fingers without a contact, left open: %s", ", ".join(names[k] for k in empty))
        rest = self.scene.finger_penetration(self.q_rest)
        for k in empty:
            if rest[k].max() > COLLISION_TOLERANCE:
                raise self._fail(
                    "collision",
                    f"{names[k]} reaches no contact and collides with the object at its start "
                    "configuration",
                )
        return tuple(k for k in self.fingers if found[k])

    # -- 4-5: combinations, ranking
    def combinations(
        self, found: dict[int, list[_Candidate]], used: tuple[int, ...]
    ) -> tuple[list[_Ranked], _Batches]:
        """The first shortlist of the finger set ``used``, and the source of the next ones.

        Raises:
            GraspNotFoundError: No choice survives (fingers colliding, no
                admissible forces, torques beyond the limits).
        """
        lists = [found[k] for k in used]
        choices = self._compatible(lists, used)
        before = Counter(self.counts)
        # sigma_min first (cheap: one SVD); the force QPs then run in its order, a
        # shortlist at a time (_Batches)
        staged = []
        for pick in choices:
            combo = tuple(c[i] for c, i in zip(lists, pick))
            points = np.array([c.point for c in combo])
            staged.append((min_singular_value(points, self.obj.position), combo, points))
        staged.sort(key=lambda item: item[0], reverse=True)  # stable: ties keep their order
        batches = _Batches(self, used, staged, max(SHORTLIST, self.top + 1))
        first = batches.next()
        if not first:
            last = Counter(
                {r: self.counts[r] - before[r] for r in ("collision", "quality", "torque")}
            )
            stage = max(("collision", "quality", "torque"), key=lambda r: last[r])
            what = {
                "collision": "an open finger collides with a closed one",
                "quality": (
                    f"no contact forces within the friction pyramids (mu = {self.friction:g}) and "
                    f"the normal-force bounds [{self.loads.min_normal_force:g}, "
                    f"{self.loads.max_normal_force:g}] N resist the weight"
                    + (" and the wrench set" if self.loads.cases.shape[0] > 1 else "")
                    + (
                        f" with a load margin of {self.loads.load_margin:g} (mu x "
                        f"{1 - self.loads.load_margin:g}, forces up to "
                        f"{self.loads.max_normal_force * (1 - self.loads.load_margin):g} N)"
                        if self.loads.load_margin > 0.0
                        else ""
                    )
                ),
                "torque": "the joint torques g(q) + J^T f exceed the effort limits",
            }[stage]
            raise self._fail(
                stage,
                f"{what} in all {len(staged)} combinations of the reachable contacts "
                f"(rejected: {dict(self.counts)})",
            )
        return first, batches

    def evaluate(
        self, used: tuple[int, ...], combo: tuple[_Candidate, ...], points: NDArray
    ) -> _Ranked | None:
        """The figures of one choice (ε left out), or None (rejection counted)."""
        q = self.q_rest.copy()
        for cand in combo:
            q[self.hand.finger_slices[cand.finger]] = cand.q
        if len(used) < self.hand.n_fingers and (
            self.scene.between_fingers(q) > COLLISION_TOLERANCE
        ):  # an open finger in the way
            self.counts["collision"] += 1
            return None
        normals = -np.array([c.normal for c in combo])
        try:
            quality = self.loads.evaluate(q, used, points, normals)
        except InfeasibleGraspError:
            self.counts["quality"] += 1
            return None
        if quality.torque_ratio > 1.0:
            self.counts["torque"] += 1
            return None
        return _Ranked(quality, combo, q)

    def _compatible(
        self, lists: list[list[_Candidate]], used: tuple[int, ...]
    ) -> list[tuple[int, ...]]:
        """Up to :data:`MAX_COMBINATIONS` choices of one candidate per finger, no two colliding.

        Two fingers' candidates are checked against each other once
        (pairwise), then the choices are enumerated depth-first, each
        finger's candidates in a seeded random order (the first choices
        found are a fair sample when there are more than the cap).
        """
        n = len(used)
        compatible: dict[tuple[int, int], NDArray] = {}
        for a, b in itertools.combinations(range(n), 2):
            cached = self._pairs.get((used[a], used[b]))
            if cached is not None:
                compatible[(a, b)] = cached
                continue
            ok = np.ones((len(lists[a]), len(lists[b])), dtype=bool)
            for i, ca in enumerate(lists[a]):
                for j, cb in enumerate(lists[b]):
                    q = self.q_rest.copy()
                    q[self.hand.finger_slices[ca.finger]] = ca.q
                    q[self.hand.finger_slices[cb.finger]] = cb.q
                    worst = self.scene.between_fingers(q, (ca.finger, cb.finger))
                    ok[i, j] = worst <= COLLISION_TOLERANCE
            compatible[(a, b)] = ok
            self._pairs[(used[a], used[b])] = ok
            self.counts["collision"] += int((~ok).sum())
        total = math.prod(len(c) for c in lists)

        def fits(pick: tuple[int, ...]) -> bool:
            return all(compatible[(a, b)][pick[a], pick[b]] for a, b in compatible)

        if total <= ENUMERATE_LIMIT:  # every compatible choice, then a seeded sample of them
            out = [p for p in itertools.product(*[range(len(c)) for c in lists]) if fits(p)]
            if len(out) > MAX_COMBINATIONS:
                keep = self.rng.choice(len(out), MAX_COMBINATIONS, replace=False)
                out = [out[i] for i in sorted(keep)]
        else:  # seeded rejection sampling
            seen: set[tuple[int, ...]] = set()
            out = []
            for _ in range(50 * MAX_COMBINATIONS):
                pick = tuple(int(self.rng.integers(len(c))) for c in lists)
                if pick in seen:
                    continue
                seen.add(pick)
                if fits(pick):
                    out.append(pick)
                    if len(out) >= MAX_COMBINATIONS:
                        break
        if not out:
            raise self._fail(
                "collision",
                "the fingers collide with each other in every choice of one reachable contact "
                f"per finger (pairs of finger poses rejected: {self.counts['collision']})",
            )
        return out

    def finger_sets(
        self, found: dict[int, list[_Candidate]], usable: tuple[int, ...]
    ) -> Iterator[list[tuple[list[_Ranked], _Batches, tuple[int, ...]]]]:
        """Finger sets with feasible choices, largest size first, best first within a size.

        With ``fingers`` given, only that set; otherwise all of ``usable``,
        then (for the sizes the caller asks for) every subset with one finger
        fewer, down to two. Each item: ``(first shortlist, the next ones, set)``.

        Raises:
            GraspNotFoundError: No set of any size has a feasible choice.
        """
        sizes = [len(usable)] if self.explicit else range(len(usable), 1, -1)
        error: GraspNotFoundError | None = None
        yielded = False
        for size in sizes:
            options = []
            for subset in itertools.combinations(usable, size):
                try:
                    first, batches = self.combinations(found, subset)
                except GraspNotFoundError as e:
                    error = error or e
                    continue
                options.append((first, batches, subset))
            if options:
                if size < len(usable):
                    log.info("no grasp with all %d fingers; trying %d", len(usable), size)
                options.sort(key=lambda o: o[0][0].quality.key(), reverse=True)
                yielded = True
                yield options
        if not yielded:
            assert error is not None
            raise error

    def accept(
        self,
        first: list[_Ranked],
        batches: _Batches,
        used: tuple[int, ...],
        parked: dict[int, list[tuple[NDArray, bool]]],
    ) -> list[tuple[_Ranked, NDArray, float]]:
        """Grasps of one finger set with a pre-grasp: ``top + 1`` at most, best key first.

        Goes down the shortlists (at most :data:`MAX_SHORTLISTS`) until
        enough have a collision-free pre-grasp and approach.
        """
        accepted: list[tuple[_Ranked, NDArray, float]] = []
        batch = first
        for _ in range(MAX_SHORTLISTS):
            for r in batch:
                if parked:  # the open fingers at their parking poses
                    placed = self.with_parked(r.q, parked)
                    if placed is None:
                        self.counts["collision"] += 1
                        self.no_pregrasp += 1
                        continue
                    r.q, r.held = placed
                moving = [k for k in parked if k not in r.held]
                if not self.follows(r.q, list(used) + moving):
                    self.counts["reach"] += 1
                    self.unfollowed += 1
                    continue
                pre = self.pregrasp(r, used)
                if pre is None:
                    self.counts["collision"] += 1
                    self.no_pregrasp += 1
                    continue
                accepted.append((r, pre[0], pre[1]))
                if len(accepted) > self.top:  # one more than asked: the runner-up of the last
                    break
            if len(accepted) > self.top:
                break
            batch = batches.next()
            if not batch:
                break
        accepted.sort(key=lambda item: item[0].quality.key(), reverse=True)
        return accepted

    def follows(self, q: NDArray, fingers: Sequence[int]) -> bool:
        """Whether the fingertips of ``fingers`` can follow the object through ``displacements``.

        The path runs from ``q`` through each displacement in turn; at the
        middle and the end of each leg every tip, moved with the object (a
        translation: the contacts stay where they are on it), must be reached
        within :data:`FOLLOW_TOLERANCE` inside the joint limits (IK). The grasp
        controller moves every fingertip with the object, touching or not, so
        the open fingers are checked too.
        """
        if not len(self.displacements) or not len(fingers):
            return True
        idx = list(fingers)
        centers = self.ik.tip_centers(q)[idx]
        previous = np.zeros(3)
        for d in self.displacements:
            for s in (0.5, 1.0):
                targets = centers + previous + s * (d - previous)
                q = self.ik.seek(q, idx, targets, iterations=PREGRASP_ITERATIONS, tolerance=1e-5)
                error = np.abs(self.ik.tip_centers(q)[idx] - targets).max()
                if error > FOLLOW_TOLERANCE:
                    return False
            previous = d
        return True

    def park(
        self, found: dict[int, list[_Candidate]], used: tuple[int, ...]
    ) -> dict[int, list[tuple[NDArray, bool]]] | None:
        """Poses for the fingers left open: finger -> ``(pose, holds)`` options, best first.

        Without ``displacements`` an open finger stays at the start
        configuration (out of the way). With them it must follow the object
        too (the grasp controller moves every fingertip with it), and a
        generated finger at rest is stretched, a singular pose the
        controller's least-squares IK cannot follow from: its options are
        then its contact poses lifted to the stand-off ``clearance``
        (collision-free with the object, able to follow), then the start
        configuration if that can follow. With ``hold_open``, the options
        that follow come first, then poses that hold still while the object
        moves (``holds``: the start configuration, then the lifted contact
        poses), each clear of the object along its whole motion
        (:meth:`clear_along`); the scenario parks those fingers
        (``[grasp] parked``). None when an open finger has no option.
        """
        options: dict[int, list[tuple[NDArray, bool]]] = {}
        if not len(self.displacements):
            return options
        saved = self.scene.distal_allowance
        for k in (k for k in range(self.hand.n_fingers) if k not in used):
            sl = self.hand.finger_slices[k]
            offset = np.array([self.radii[k] + self.clearance])
            poses: list[tuple[NDArray, bool]] = []
            lifted = []  # the lifted contact poses clear of the object at the start
            for cand in found.get(k, [])[:PARKING_OPTIONS]:
                q = self.q_rest.copy()
                q[sl] = cand.q
                q, _ = self.ik.settle(q, [k], self.obj, offset, iterations=PREGRASP_ITERATIONS)
                standoff = self.obj.surface(self.ik.tip_centers(q)[[k]])[0][0] - self.radii[k]
                if standoff < 0.5 * self.clearance:
                    continue
                try:
                    self.scene.set_distal_allowance(0.0)
                    clear = self.scene.finger_penetration(q)[k].max() <= COLLISION_TOLERANCE
                finally:
                    self.scene.set_distal_allowance(saved)
                if clear:
                    lifted.append(q[sl].copy())
                if clear and self.follows(q, [k]):
                    poses.append((q[sl].copy(), False))
            if self.follows(self.q_rest, [k]):
                poses.append((self.q_rest[sl].copy(), False))
            if self.hold_open:
                for pose in [self.q_rest[sl].copy(), *lifted]:
                    if self.clear_along(k, pose):
                        poses.append((pose, True))
            if not poses:
                return None
            options[k] = poses
        return options

    def clear_along(self, finger: int, pose: NDArray) -> bool:
        """Whether ``finger`` held at ``pose`` stays clear of the object along its motion.

        The object is placed at its start and at :data:`HOLD_SAMPLES` points of
        each leg of ``displacements``; no geometry of the finger, its distal
        ones included, may be in it (:data:`COLLISION_TOLERANCE`).
        """
        q = self.q_rest.copy()
        q[self.hand.finger_slices[finger]] = pose
        saved = self.scene.distal_allowance
        previous = np.zeros(3)
        offsets = [previous]
        for d in self.displacements:
            offsets += [previous + s * (d - previous) for s in HOLD_SAMPLES]
            previous = d
        try:
            self.scene.set_distal_allowance(0.0)
            for offset in offsets:
                with self.scene.object_moved(offset):
                    if self.scene.finger_penetration(q)[finger, 0] > COLLISION_TOLERANCE:
                        return False
        finally:
            self.scene.set_distal_allowance(saved)
        return True

    def with_parked(
        self, q: NDArray, parked: dict[int, list[tuple[NDArray, bool]]]
    ) -> tuple[NDArray, tuple[int, ...]] | None:
        """``q`` with the open fingers at the first poses that collide with no finger.

        Returns:
            ``(q, held)``: the configuration and the open fingers whose pose
            holds still (not following the object), or None.
        """
        fingers = list(parked)
        following = [[i for i, (_, holds) in enumerate(parked[k]) if not holds] for k in fingers]
        every = [range(len(parked[k])) for k in fingers]
        # the choices where every open finger follows first (as without hold_open), in order
        first = list(itertools.product(*following))
        seen = set(first)
        rest = (c for c in itertools.product(*every) if c not in seen)
        for choice in itertools.chain(first, rest):
            trial = q.copy()
            for k, i in zip(fingers, choice):
                trial[self.hand.finger_slices[k]] = parked[k][i][0]
            if self.scene.between_fingers(trial) <= COLLISION_TOLERANCE:
                held = tuple(k for k, i in zip(fingers, choice) if parked[k][i][1])
                return trial, held
        return None

    # -- 6: pre-grasp
    def pregrasp(self, ranked: _Ranked, used: tuple[int, ...]) -> tuple[NDArray, float] | None:
        """A collision-free pre-grasp with a collision-free straight path to the grasp.

        The tips are lifted off the surface to the signed distance
        ``r + clearance`` (:meth:`TipIK.settle` with that offset: each tip
        moves along the surface normal as far as its joints let it), then
        half that clearance is tried. Returns ``(q_pregrasp, stand-off)``,
        or None.
        """
        radii = self.radii[list(used)]
        scene = self.scene
        for clearance in (self.clearance, 0.5 * self.clearance):
            qp, _ = self.ik.settle(
                ranked.q, used, self.obj, radii + clearance, iterations=PREGRASP_ITERATIONS
            )
            tips = self.ik.tip_centers(qp)[list(used)]
            standoff = self.obj.surface(tips)[0] - radii
            if standoff.min() < 0.5 * clearance:
                continue
            saved = scene.distal_allowance
            try:  # at the pre-grasp nothing may touch
                scene.set_distal_allowance(0.0)
                clear = scene.finger_penetration(qp).max() <= COLLISION_TOLERANCE
            finally:
                scene.set_distal_allowance(saved)
            if not clear or scene.between_fingers(qp, used) > COLLISION_TOLERANCE:
                continue
            path_clear = all(
                scene.finger_penetration(qp + s * (ranked.q - qp)).max() <= COLLISION_TOLERANCE
                and scene.between_fingers(qp + s * (ranked.q - qp), used) <= COLLISION_TOLERANCE
                for s in (0.25, 0.5, 0.75)
            )
            if path_clear:
                return qp, float(standoff.min())
        return None


def synthesize_ranked(
    hand: HandModel,
    obj: RigidObject | PosedObject,
    *,
    friction: float,
    position: ArrayLike | None = None,
    quaternion: ArrayLike = (0.0, 0.0, 0.0, 1.0),
    min_normal_force: float = 0.5,
    max_normal_force: float = 5.0,
    fingers: Sequence[int | str] | None = None,
    wrenches: ArrayLike | None = None,
    seed: int = 0,
    top: int = 5,
    facets: int = 8,
    depth: float = 5e-4,
    clearance: float = 0.015,
    samples: int = 12,
    tip_radius: float | Sequence[float] | None = None,
    ground: Ground | None = None,
    q_start: ArrayLike | None = None,
    displacements: ArrayLike | None = None,
    urdf: str | Path | None = None,
    package_dirs: Sequence[str | Path] = (),
    contacts: Sequence[Any] | None = None,
    load_margin: float = 0.0,
    retries: int = 0,
    hold_open: bool = False,
) -> list[Grasp]:
    """The best ``top`` grasps of ``hand`` on ``obj``, best first (see :func:`synthesize`).

    With ``retries`` k, a search that finds no grasp is run again with seeds
    ``seed + 1`` … ``seed + k`` (other seed points, other random IK starts)
    before the first search's :class:`GraspNotFoundError` is raised (its
    message then says how many more searches refused); a grasp the first
    search finds is returned as without retries.
    """
    options = dict(
        friction=friction, position=position, quaternion=quaternion,
        min_normal_force=min_normal_force, max_normal_force=max_normal_force, fingers=fingers,
        wrenches=wrenches, top=top, facets=facets, depth=depth, clearance=clearance,
        samples=samples, tip_radius=tip_radius, ground=ground, q_start=q_start,
        displacements=displacements, urdf=urdf, package_dirs=package_dirs, contacts=contacts,
        load_margin=load_margin, hold_open=hold_open,
    )  # fmt: skip
    if not isinstance(hold_open, bool):
        raise ArgumentError("hold_open", hold_open, "True or False")
    more = _integer(retries, "retries", 0, MAX_RETRIES)
    seed_ = _integer(seed, "seed", 0, 2**63 - 1 - more)
    first: GraspNotFoundError | None = None
    for k in range(more + 1):
        try:
            return _synthesize_once(hand, obj, seed=seed_ + k, **options)  # type: ignore[arg-type]
        except GraspNotFoundError as e:
            first = first or e
            if k < more:
                log.info("no grasp with seed %d (%s); searching again", seed_ + k, e.requirement)
    assert first is not None
    if not more:
        raise first
    raise GraspNotFoundError(
        first.requirement,
        f"{first.detail}; {more} more search(es) with seeds {seed_ + 1}-{seed_ + more} found "
        "none either",
        first.counts,
    )


def _synthesize_once(
    hand: HandModel,
    obj: RigidObject | PosedObject,
    *,
    friction: float,
    position: ArrayLike | None,
    quaternion: ArrayLike,
    min_normal_force: float,
    max_normal_force: float,
    fingers: Sequence[int | str] | None,
    wrenches: ArrayLike | None,
    seed: int,
    top: int,
    facets: int,
    depth: float,
    clearance: float,
    samples: int,
    tip_radius: float | Sequence[float] | None,
    ground: Ground | None,
    q_start: ArrayLike | None,
    displacements: ArrayLike | None,
    urdf: str | Path | None,
    package_dirs: Sequence[str | Path],
    contacts: Sequence[Any] | None,
    load_margin: float,
    hold_open: bool,
) -> list[Grasp]:
    """One search of :func:`synthesize_ranked` with one seed."""
    t0 = time.perf_counter()
    if not isinstance(hand, HandModel):
        raise ArgumentError("hand", hand, "a HandModel (multifinger.model.resolve_hand(name))")
    if isinstance(obj, PosedObject):
        posed = obj
    elif isinstance(obj, RigidObject):
        if position is None:
            raise ArgumentError("position", None, "the object's centre of mass [m] (3 numbers)")
        posed = PosedObject.at(obj, position, quaternion)
    else:
        raise ArgumentError("obj", obj, "a Sphere, Box or Cylinder (multifinger.objects)")
    from multifinger.scenarios.plausibility import PALM_TOLERANCE, palm_overlap

    inside = palm_overlap(hand, posed.body, posed.position, posed.rotation)
    if inside > PALM_TOLERANCE:  # a grasp found there would be of an object that cannot be
        raise ArgumentError(
            "position",
            [float(x) for x in posed.position],
            f"an object clear of the palm: the {posed.body.kind} is {inside * 1e3:.3g} mm inside "
            f"it (at most {PALM_TOLERANCE * 1e3:g} mm)",
        )
    mu = _number(friction, "friction", 0.0, 10.0, "a coefficient of friction in [0, 10]")
    fmin = _number(min_normal_force, "min_normal_force", 0.0, 1e4, "a force in [0, 1e4] [N]")
    fmax = _number(
        max_normal_force,
        "max_normal_force",
        fmin,
        math.inf,
        f"a force >= min_normal_force = {fmin:g} N",
    )
    used = _fingers(hand, fingers)
    pins: dict[int, ContactPin] = {}
    if contacts is not None:  # in the order of `fingers`
        order = _finger_order(hand, fingers)
        pins = dict(zip(order, contact_pins(posed, contacts, len(order))))
    w = _wrenches(wrenches)
    seed_ = _integer(seed, "seed", 0, 2**63 - 1)
    top_ = _integer(top, "top", 1, MAX_TOP)
    facets_ = _integer(facets, "facets", 3, 64)
    samples_ = _integer(samples, "samples", 1, 200)
    clearance_ = _number(clearance, "clearance", 1e-4, 0.2, "a distance in [0.1 mm, 20 cm] [m]")
    collision = collision_for(hand, urdf=urdf, package_dirs=package_dirs)
    radii = _tip_radii(hand, collision, tip_radius)
    depth_ = _number(depth, "depth", 0.0, 5e-3, "a depth in [0, 5 mm] [m]")
    margin_ = _number(load_margin, "load_margin", 0.0, 0.5, "a fraction in [0, 0.5]")
    start = np.zeros(hand.nq) if q_start is None else np.asarray(q_start, dtype=float)
    if start.shape != (hand.nq,) or not np.all(np.isfinite(start)):
        raise ArgumentError("q_start", q_start, f"{hand.nq} finite joint angles [rad]")
    moves = np.zeros((0, 3)) if displacements is None else np.asarray(displacements, float)
    if moves.ndim == 1 and moves.shape == (3,):
        moves = moves[None]
    if moves.ndim != 2 or moves.shape[1] != 3 or not np.all(np.isfinite(moves)):
        raise ArgumentError(
            "displacements", displacements, "a (K, 3) array of object displacements [m]"
        )
    if ground is not None and not isinstance(ground, Ground):
        raise ArgumentError("ground", ground, "a multifinger.objects.Ground or None")
    search = _Search(
        hand,
        posed,
        collision,
        friction=mu,
        min_normal_force=fmin,
        max_normal_force=fmax,
        fingers=used,
        explicit_fingers=fingers is not None or contacts is not None,
        wrenches=w,
        seed=seed_,
        facets=facets_,
        depth=depth_,
        clearance=clearance_,
        samples=samples_,
        radii=radii,
        ground=ground,
        q_start=start,
        top=top_,
        displacements=moves,
        pins=pins,
        load_margin=margin_,
        hold_open=hold_open,
    )
    found = search.candidates()
    usable = search._usable(found)
    accepted: list[tuple[_Ranked, NDArray, float]] = []
    used = usable
    for options in search.finger_sets(found, usable):
        for first, batches, subset in options:
            parked = search.park(found, subset)
            if parked is None:  # an open finger could not follow the object
                search.counts["reach"] += 1
                search.unfollowed += 1
                continue
            accepted = search.accept(first, batches, subset, parked)
            if accepted:
                used = subset
                break
        if accepted:
            break
    if not accepted and search.unfollowed >= search.no_pregrasp:
        raise search._fail(
            "reach",
            f"unreachable within the joint limits along the motion: in {search.unfollowed} "
            "feasible grasps the fingertips cannot follow the object through the "
            f"displacements {np.round(moves, 4).tolist()} m",
        )
    if not accepted:
        raise search._fail(
            "collision",
            "no feasible grasp has a collision-free pre-grasp and approach "
            f"(clearance {clearance_ * 1e3:g} mm or half of it)",
        )
    elapsed = time.perf_counter() - t0
    log.info(
        "synthesized %d grasp(s) in %.3f s (%d IK iterations; rejected %s)",
        len(accepted),
        elapsed,
        search.ik.iterations,
        dict(search.counts),
    )
    grasps = []
    for i, (r, qp, standoff) in enumerate(accepted[:top_]):
        runner = ""
        if i + 1 < len(accepted):
            other = accepted[i + 1][0]
            runner = (
                f"runner-up ({', '.join(hand.tip_frames[c.finger] for c in other.combo)}) lost on "
                f"{why_lost(r.quality, other.quality)}"
            )
        grasps.append(
            Grasp(
                fingers=used,
                tip_frames=tuple(hand.tip_frames[k] for k in used),
                points=np.array([c.point for c in r.combo]),
                normals=-np.array([c.normal for c in r.combo]),
                q=r.q.copy(),
                q_pregrasp=qp,
                clearance=standoff,
                quality=r.quality,
                rank=i,
                runner_up=runner,
                rejected=dict(search.counts),
                tip_radii=radii[list(used)].copy(),
                depth=depth_,
                friction=mu,
                object_position=np.array(posed.position),
                elapsed_s=elapsed,
                parked=tuple(hand.tip_frames[k] for k in sorted(r.held)),
            )
        )
    return grasps


def synthesize(
    hand: HandModel,
    obj: RigidObject | PosedObject,
    *,
    friction: float,
    min_normal_force: float = 0.5,
    max_normal_force: float = 5.0,
    fingers: Sequence[int | str] | None = None,
    wrenches: ArrayLike | None = None,
    seed: int = 0,
    **options: object,
) -> Grasp:
    """The best fingertip grasp of ``hand`` on ``obj`` (the method: the module docstring).

    Args:
        hand: Any :class:`~multifinger.model.HandModel`: generated (a preset or
            a TOML spec), a URDF hand, TriFinger, Allegro. Its orientation
            sets the direction of the object's weight.
        obj: The object: a :class:`~multifinger.objects.Sphere`,
            :class:`~multifinger.objects.Box` or
            :class:`~multifinger.objects.Cylinder` (then ``position=`` and
            optionally ``quaternion=`` say where), or a
            :class:`~multifinger.synthesis.PosedObject`.
        friction: μ the contact forces may use (the controller's estimate).
        min_normal_force: Smallest normal force per contact [N].
        max_normal_force: Largest normal force per contact [N].
        fingers: Fingers that must touch (indices or fingertip frame names);
            None: every finger that reaches a contact (at least two).
        wrenches: (K, 6) external wrenches on the object the grasp must resist
            besides gravity: force [N], torque about the centre of mass [N m].
        seed: Seed of the search's one random stream: the same seed gives the
            same grasp.
        **options: ``position``, ``quaternion`` (x, y, z, w), ``facets`` (8),
            ``depth`` (tip depth into the object at ``q``, 0.5 mm),
            ``clearance`` (pre-grasp stand-off, 15 mm), ``samples`` (seeds
            per finger, 12), ``tip_radius`` (default: the hand's, or the
            URDF's collision sphere on each tip frame), ``ground`` (a
            :class:`~multifinger.objects.Ground`), ``q_start`` (the open
            hand, default 0 clipped into the limits), ``displacements``
            ((K, 3) object displacements from its start [m], e.g. a lift, that
            the tips must be able to follow within the limits: the path
            through them is checked by IK), ``urdf`` and ``package_dirs`` (a
            URDF hand's collision geometry), ``contacts`` (one pinned
            contact per used finger, in the order of ``fingers``: an
            object-frame point [m] on the surface within
            :data:`~multifinger.synthesis.candidates.CONTACT_PIN_TOLERANCE`,
            met within ``CONTACT_PIN_REACH``, or a box's face ``"+x"`` ...
            ``"-z"``, the point on it chosen by the search; every finger
            pinned must touch), ``retries`` (0: searches again with seeds
            ``seed + 1`` … ``seed + retries`` when a search finds no grasp),
            ``load_margin`` (0: the fraction of the
            friction and force budget the load cases must leave unused: they
            are allocated with ``friction * (1 - m)`` and normal forces up to
            ``max_normal_force * (1 - m)``; ε and the friction margin are
            still those of ``friction``), ``hold_open`` (False: with
            ``displacements`` every open finger must follow the object, as
            the grasp controller moves every fingertip; True: an open finger
            that cannot follow may instead hold still, clear of the object
            along its motion, listed in :attr:`Grasp.parked` for the
            scenario's ``[grasp] parked``).

    Returns:
        The best :class:`~multifinger.synthesis.Grasp`.

    Raises:
        ArgumentError: An argument out of range (naming it).
        GraspNotFoundError: No grasp meets every requirement; ``requirement``
            is ``reach``, ``collision``, ``torque`` or ``quality``.
    """
    return synthesize_ranked(
        hand,
        obj,
        friction=friction,
        min_normal_force=min_normal_force,
        max_normal_force=max_normal_force,
        fingers=fingers,
        wrenches=wrenches,
        seed=seed,
        top=1,
        **options,  # type: ignore[arg-type]
    )[0]


__all__ = [
    "MAX_COMBINATIONS",
    "REACH_TOLERANCE",
    "SHORTLIST",
    "collision_for",
    "synthesize",
    "synthesize_ranked",
]
