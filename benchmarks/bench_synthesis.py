"""Grasp synthesis per hand: how often a grasp is found, held and lifted, and how fast.

Two modes. The default (issue 18's goals table) draws ``--objects`` random
objects per hand from one seeded stream per hand and, for each one,
synthesizes a grasp (:func:`multifinger.synthesis.synthesize`, the lift given
as a displacement the tips must follow), simulates the scenario
``multifinger grasp`` writes (multifinger.synthesis.scenario_file: hold 1 s,
lift 1-5 cm over 1 s, hold 2 s at the top; TriFinger closes from the
pre-grasp over 1 s first; plant mu 0.8, controller mu 0.6, normal forces
0.5-5 N) and checks every refusal independently (:func:`refusal_check`):

* objects: sphere, box, cylinder in turn; half-size uniform in the hand's
  range (:data:`HANDS`), 10-200 g, a uniformly random orientation (boxes and
  cylinders), the centre uniform within +-10 mm of the hand's nominal one
  (placed so that the middle of the lift is there: the start and the top
  both within reach; the five-finger preset, whose joint ranges let its
  fingertips follow about 1 cm at the nominal object, draws again until
  every fingertip can reach the object and follow its lift, by a Monte
  Carlo of its fingertips within the joint limits, :class:`Reach`);
  TriFinger and the TriFingerPro: the RRC cube (65 mm, 94 g) anywhere on
  the arena floor at any yaw and face up
  (``multifinger.rrc.task.sample_initial_pose``; the same cubes for both);
* held: the object's verdict is ``held`` (within 3 cm of its target to the end);
* a refusal is **confirmed** when an independent search finds no
  collision-free grasp: each finger's inverse kinematics onto the object's
  surface by scipy's bounded least squares (not pink) from 40 random starts
  within the limits, each contact kept only if the tip can follow the lift;
  then a linear programme (scipy ``linprog``) for forces in the friction
  pyramids with normal forces in [0.5, 5] N that carry the weight, over up
  to 400 choices of contacts for every set of two or more fingers (with
  ``--load-margin m``: mu (1 - m) and normal forces up to 5 (1 - m) N, the
  synthesis' own requirement then). Its
  ``basis``: ``"no grasp"`` (none even with collisions ignored), or
  ``"every grasp found collides"`` (the same search with each finger's
  contacts clear of the object, palm and ground and the fingers of a choice
  clear of each other, by coal on the hand's collision shapes in a
  ``GeometryModel`` of its own, :class:`_Collisions`). A collision-free
  grasp found means the synthesis missed one, or refused it for its
  approach, which the check does not try: *unconfirmed*.

One JSON line per object goes to ``--json`` (default
``results/bench_synthesis/HAND.jsonl``); a run finds the objects already in
the file and goes on after them (resumable), and ``--table`` prints the
Markdown table of docs/synthesis.md from the files alone.

    python benchmarks/bench_synthesis.py --hand three --objects 200
    python benchmarks/bench_synthesis.py --table --hand three five allegro trifinger trifingerpro
    python benchmarks/bench_synthesis.py --legacy --hands three five --hold --check-refusals

The scenarios start an object without a ground on a support that hands its
weight over in ``--handover`` seconds (0.3; 0: none), and the synthesis lets
an open finger that cannot follow the lift hold still (``hold_open``;
``--follow-open``: every open finger follows). ``--reuse DIR`` takes from
``DIR/HAND.jsonl`` the records this run would reproduce (:func:`_reused`);
``--retries K --redo-refused`` searches the refused objects again;
``--mujoco-sample N`` writes MuJoCo's verdicts on the first N returned
grasps of ``--out``'s records to ``HAND-mujoco.jsonl``.

    python benchmarks/bench_synthesis.py --hand allegro --objects 200 --load-margin 0.1
    python benchmarks/bench_synthesis.py --hand allegro --out DIR --mujoco-sample 30

``--legacy`` keeps the earlier benchmark (objects around the built-in
scenario's object, sizes x0.8-1.2, a 1 cm lift; ``--hold``, ``--mujoco``,
``--check-refusals`` as before).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from multifinger.exceptions import GraspNotFoundError, SimulationDivergedError
from multifinger.model import Orientation, resolve_hand
from multifinger.objects import Box, Cylinder, Ground, Sphere
from multifinger.synthesis import synthesize

ROOT = Path(__file__).resolve().parent
#: The 4-finger hand written as a TOML spec (examples/custom_hand.py's hand, saved).
FOUR_FINGER = ROOT / "hands" / "four_finger.toml"
FLOOR = Ground((0, 0, 0), (0, 0, 1), 0.5, 1000.0, 5.0)
MU_BELIEF, MU_PLANT, F_MIN, F_MAX = 0.6, 0.8, 0.5, 5.0
#: The synthesis' load margin (``synthesize(load_margin=)``): set by ``--load-margin``.
LOAD_MARGIN = 0.0
#: The synthesis' retries (``synthesize(retries=)``): set by ``--retries``.
RETRIES = 0
#: Without a ground, the support's hand-over of the object's weight to the grasp [s]
#: (``grasp_scenario(handover=)``, docs/synthesis.md "The hand-over"): set by ``--handover``.
DEFAULT_HANDOVER = HANDOVER = 0.3
#: Whether an open finger that cannot follow the object may hold still instead
#: (``synthesize(hold_open=)``; ``--follow-open`` clears it).
HOLD_OPEN = True


@dataclass(frozen=True)
class HandCase:
    """A hand of the benchmark and where its objects are drawn.

    Attributes:
        hand: The name (or TOML path) :func:`resolve_hand` loads.
        orientation: The hand's orientation (None: upright).
        centre: The nominal object centre in the hand base frame [m].
        half_size: (low, high) of the object's half-size [m].
        jitter: Axes the centre is jittered along, by up to +-10 mm.
        ground: The floor the object rests on, or None.
        within_reach: Draw only objects whose start and top every fingertip
            can reach (:class:`Reach`, a Monte Carlo of the fingertips within
            the joint limits); others are drawn again.
    """

    hand: str
    orientation: Orientation | None
    centre: tuple[float, float, float]
    half_size: tuple[float, float]
    jitter: tuple[int, ...] = (0, 1, 2)
    ground: Ground | None = None
    within_reach: bool = False


HANDS = {
    "three": HandCase("three", None, (0.0, 0.17, -0.035), (0.018, 0.032)),
    # its joint ranges let the fingertips follow about 1 cm at the nominal object: objects
    # (and lifts) are drawn from what every fingertip reaches
    "five": HandCase("five", None, (0.0, 0.16, -0.04), (0.018, 0.032), within_reach=True),
    "four": HandCase(str(FOUR_FINGER), None, (0.0, 0.15, -0.04), (0.018, 0.032)),
    # the paper hand's fingers move in one plane: no jitter out of it
    "paper": HandCase("paper", None, (0.0, 0.17, -0.025), (0.014, 0.02), (0, 1)),
    "allegro": HandCase("allegro", Orientation(yaw=-math.pi / 2), (0.1, 0.0, 0.02), (0.02, 0.032)),
    "trifinger": HandCase("trifinger", None, (0.0, 0.0, 0.0325), (0.0325, 0.0325), (), FLOOR),
    "trifingerpro": HandCase("trifingerpro", None, (0.0, 0.0, 0.0325), (0.0325, 0.0325), (), FLOOR),
}
#: Hands that draw RRC cubes on the arena floor; the Pro draws the Edu's stream (the
#: same cubes, a direct comparison).
RRC_HANDS = ("trifinger", "trifingerpro")


def _rotation_quaternion(rng: np.random.Generator) -> tuple[float, ...]:
    """A uniformly random unit quaternion (x, y, z, w) (Shoemake's method)."""
    u1, u2, u3 = rng.random(3)
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    return (
        a * math.sin(2 * math.pi * u2),
        a * math.cos(2 * math.pi * u2),
        b * math.sin(2 * math.pi * u3),
        b * math.cos(2 * math.pi * u3),
    )


class Reach:
    """Where each fingertip centre can be within the joint limits: a Monte Carlo per finger.

    ``samples`` joint configurations uniform within the limits (seeded); each
    finger's tip centres form a cloud (a k-d tree, scipy). About 1.7 mm between
    neighbouring samples for a 3-joint finger at 100 000 samples.

    Args:
        hand: The hand.
        samples: Configurations drawn.
        seed: Their seed.
    """

    def __init__(self, hand, samples: int = 100_000, seed: int = 0) -> None:
        from scipy.spatial import cKDTree

        rng = np.random.default_rng(seed)
        lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
        tips = np.array(
            [hand.fingertip_positions(q) for q in rng.uniform(lo, hi, (samples, hand.nq))]
        )
        self.clouds = [np.ascontiguousarray(tips[:, k]) for k in range(hand.n_fingers)]
        self.trees = [cKDTree(c) for c in self.clouds]

    def followers(self, posed, radii, lift, depth: float = 5e-4, tolerance: float = 2e-3) -> int:
        """How many fingers have a tip centre on the object (within ``tolerance`` of the
        offset surface at signed distance ``radius - depth``) whose point moved by
        ``lift`` [m] they also reach (within ``tolerance``)."""
        count = 0
        reach = posed.body.bounding_radius + float(np.max(radii)) + tolerance
        for k, (cloud, tree) in enumerate(zip(self.clouds, self.trees)):
            near = cloud[tree.query_ball_point(np.asarray(posed.position), reach)]
            if not len(near):
                continue
            d, _, _ = posed.surface(near)
            on = near[np.abs(d - (radii[k] - depth)) < tolerance]
            if not len(on):
                continue
            moved, _ = tree.query(on + lift, distance_upper_bound=tolerance)
            count += bool(np.isfinite(moved).any())
        return count


_REACH: dict[str, Reach] = {}


def draw_objects(name: str, n: int, seed: int, hand) -> list[dict]:
    """The first ``n`` objects of hand ``name``'s stream: shape, sizes, mass, pose, lift.

    An object that would start within 2 mm of a generated hand's palm is drawn
    again (pose and all): it is not a graspable object there. With
    ``within_reach`` (:class:`HandCase`) so is one that some fingertip cannot
    reach at the start and follow through the lift (:class:`Reach`).
    """
    from multifinger.objects.body_state import quaternion_to_rotation
    from multifinger.scenarios.plausibility import palm_overlap
    from multifinger.synthesis.candidates import PosedObject

    case = HANDS[name]
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    out = []
    stream = "trifinger" if name in RRC_HANDS else name
    rng = np.random.default_rng([seed, sum(map(ord, stream))])
    reach = None
    if case.within_reach:
        reach = _REACH.get(name) or _REACH.setdefault(name, Reach(hand))
    while len(out) < n:
        obj = _draw(name, len(out), rng, up)
        rot = quaternion_to_rotation(np.asarray(obj["quaternion"]))
        clear = hand.spec is None or (  # a URDF hand: its palm is in the synthesis' collisions
            palm_overlap(hand, body_of(obj), np.asarray(obj["position"]), rot) < -2e-3
        )
        if not clear:
            continue
        if reach is not None:
            posed = PosedObject.at(body_of(obj), obj["position"], obj["quaternion"])
            if reach.followers(posed, hand.tip_radii, obj["lift"] * up) < hand.n_fingers:
                continue
        out.append(obj)
    return out


def _draw(name: str, i: int, rng: np.random.Generator, up: np.ndarray) -> dict:
    """Object ``i`` of hand ``name`` from ``rng``."""
    case = HANDS[name]
    lift = float(rng.uniform(0.01, 0.05))
    if name in RRC_HANDS:
        from multifinger.rrc.task import CUBE_EDGE, CUBE_MASS, sample_initial_pose

        pose = sample_initial_pose(rng)
        return {"shape": "box", "size": [CUBE_EDGE] * 3, "mass": CUBE_MASS,
                "position": list(pose.position), "quaternion": list(pose.quaternion),
                "lift": lift}  # fmt: skip
    s = float(rng.uniform(*case.half_size))
    mass = float(rng.uniform(0.01, 0.2))
    shape = ("sphere", "box", "cylinder")[i % 3]
    quat = (0.0, 0.0, 0.0, 1.0) if shape == "sphere" else _rotation_quaternion(rng)
    obj: dict = {"shape": shape, "mass": mass}
    if shape == "sphere":
        obj["radius"] = s
    elif shape == "box":
        obj["size"] = [2 * s, 2 * s * float(rng.uniform(0.8, 1.2)), 2 * s]
    else:
        obj["radius"] = 0.8 * s
        obj["length"] = 2 * s * float(rng.uniform(0.9, 1.3))
    p = np.array(case.centre) - 0.5 * lift * up
    for axis in case.jitter:
        p[axis] += rng.uniform(-0.01, 0.01)
    if name == "paper":  # planar: the old +-5 mm in x and y
        p[:2] = np.array(case.centre[:2]) + rng.uniform(-0.005, 0.005, 2)
    obj.update(position=[float(x) for x in p], quaternion=[float(x) for x in quat],
               lift=lift)  # fmt: skip
    return obj


def body_of(obj: dict):
    """The :mod:`multifinger.objects` body of a drawn object."""
    if obj["shape"] == "sphere":
        return Sphere(mass=obj["mass"], radius=obj["radius"])
    if obj["shape"] == "box":
        return Box(mass=obj["mass"], size=tuple(obj["size"]))
    return Cylinder(mass=obj["mass"], radius=obj["radius"], length=obj["length"])


# ---------------------------------------------------------------- the independent check


def _finger_contacts(hand, posed, finger: int, radius: float, lift, ground, rng, starts=40):
    """Contacts finger ``finger`` reaches within its limits (scipy least squares) and can follow.

    Returns:
        ``(contacts, angles)``: (M, 2, 3) contact point and outward normal per
        reachable contact, and (M, n) the finger's joint angles there [rad].
    """
    from scipy.optimize import least_squares

    sl = hand.finger_slices[finger]
    lo = hand.model.lowerPositionLimit[sl].copy()
    hi = hand.model.upperPositionLimit[sl].copy()
    q = np.zeros(hand.nq)
    offset = radius - 5e-4  # the tip's centre sits at this signed distance

    def tip(x):
        q[sl] = x
        return hand.fingertip_positions(q)[finger]

    def jac(x):
        q[sl] = x
        return hand.fingertip_jacobians(q)[finger][:, sl]

    def on_surface(x):
        d, _, _ = posed.surface(tip(x)[None])
        return [d[0] - offset]

    def on_surface_jac(x):
        _, _, normal = posed.surface(tip(x)[None])
        return normal[0][None] @ jac(x)

    found, angles = [], []
    for _ in range(starts):
        x0 = rng.uniform(lo, hi)
        r = least_squares(on_surface, x0, jac=on_surface_jac, bounds=(lo, hi), xtol=1e-12,
                          ftol=1e-12, gtol=1e-12, max_nfev=60)  # fmt: skip
        if abs(r.fun[0]) > 5e-5:
            continue
        centre = tip(r.x)
        _, point, normal = posed.surface(centre[None])
        if ground is not None and centre[2] < radius + 1e-4:  # a tip below the floor
            continue
        target = centre + lift
        f = least_squares(
            lambda x, target=target: tip(x) - target, r.x, jac=jac, bounds=(lo, hi), max_nfev=60
        )
        if np.linalg.norm(f.fun) > 2e-4:
            continue  # cannot follow the lift from there
        if all(np.linalg.norm(point[0] - c[0]) > 2e-3 for c in found):
            found.append((point[0], normal[0]))
            angles.append(r.x.copy())
    return np.array(found).reshape(-1, 2, 3), np.array(angles).reshape(len(found), len(lo))


class _Collisions:
    """Signed distances of the hand's own collision shapes, pair by pair (coal via Pinocchio).

    Independent of the synthesis' :class:`~multifinger.synthesis.collision.CollisionScene`
    (its pair bookkeeping, allowances and search): the same shapes (the
    hand's collision geometry: a generated hand's capsules, a URDF's shapes),
    a fresh ``GeometryModel`` with the object and the ground, and
    ``pin.computeDistance`` per pair. Allowances are the synthesis' stated ones
    (docs/synthesis.md, "Collision"): a finger's distal shapes may press into
    the object by the contact depth plus 0.5 mm (generated) or 2 mm (URDF),
    nothing else may touch; shapes on a finger's first joint are not checked
    against the palm; pairs of hand shapes that already overlap at the start
    configuration are not checked (more permissive than stricter, so that a
    grasp this check finds collision-free is one the synthesis could have
    returned).
    """

    def __init__(self, hand, posed, ground, depth: float = 5e-4) -> None:
        import coal
        import pinocchio as pin

        from multifinger.synthesis.collision import _finger_of_joint, _object_shape
        from multifinger.synthesis.search import collision_for

        self.pin, self.hand = pin, hand
        geometry = pin.GeometryModel(collision_for(hand).geometry)
        joints = _finger_of_joint(hand)
        roles = [joints.get(g.parentJoint, (-1, False, False)) for g in geometry.geometryObjects]
        n = len(roles)
        placement = pin.SE3(np.asarray(posed.rotation), np.asarray(posed.position))
        obj = geometry.addGeometryObject(
            pin.GeometryObject("object", 0, placement, _object_shape(posed))
        )
        floor = -1
        if ground is not None:
            normal = np.asarray(ground.normal, dtype=float)
            shape = coal.Halfspace(normal, float(normal @ np.asarray(ground.point, dtype=float)))
            floor = geometry.addGeometryObject(
                pin.GeometryObject("ground", 0, pin.SE3.Identity(), shape)
            )
        allowance = depth + (5e-4 if hand.urdf_text is None else 2e-3)
        self.alone: dict[int, list[tuple[int, float]]] = {}  # finger -> (pair, allowance)
        self.between: dict[tuple[int, int], list[int]] = {}  # (finger a < b) -> pairs
        pairs = []

        def add(a: int, b: int) -> int:
            geometry.addCollisionPair(pin.CollisionPair(a, b))
            pairs.append((a, b))
            return len(pairs) - 1

        for a in range(n):
            fa, distal, first = roles[a]
            if fa < 0:
                continue
            self.alone.setdefault(fa, []).append((add(a, obj), allowance if distal else 0.0))
            if floor >= 0:
                self.alone[fa].append((add(a, floor), 0.0))
            for b in range(n):
                if roles[b][0] < 0 and not first:
                    self.alone[fa].append((add(a, b), -1.0))  # -1: a hand pair
            for b in range(n):
                fb = roles[b][0]
                if fb > fa:
                    self.between.setdefault((fa, fb), []).append(add(a, b))
        self.geometry, self.data = geometry, pin.GeometryData(geometry)
        self.model, self.kin = hand.model, hand.model.createData()
        # hand pairs overlapping at the start configuration are not checked
        from multifinger.synthesis.ik import inside_limits

        self.q_rest = inside_limits(hand, np.zeros(hand.nq))
        self._place(self.q_rest)
        rest = {k for k in range(len(pairs)) if self._distance(k) < 0.0}
        for f, items in self.alone.items():
            self.alone[f] = [(k, max(a, 0.0)) for k, a in items if not (a < 0 and k in rest)]
        for key, items in self.between.items():
            self.between[key] = [k for k in items if k not in rest]

    def _place(self, q) -> None:
        self.pin.updateGeometryPlacements(self.model, self.kin, self.geometry, self.data, q)

    def _distance(self, pair: int) -> float:
        return float(self.pin.computeDistance(self.geometry, self.data, pair).min_distance)

    def finger_clear(self, finger: int, angles) -> bool:
        """Whether the finger at ``angles`` [rad] clears the object, palm and ground."""
        q = self.q_rest.copy()
        q[self.hand.finger_slices[finger]] = angles
        self._place(q)
        return all(-self._distance(k) - a <= 1e-6 for k, a in self.alone.get(finger, []))

    def pair_clear(self, a: int, qa, b: int, qb) -> bool:
        """Whether fingers ``a`` and ``b`` at their angles [rad] clear each other."""
        q = self.q_rest.copy()
        q[self.hand.finger_slices[a]] = qa
        q[self.hand.finger_slices[b]] = qb
        self._place(q)
        key = (min(a, b), max(a, b))
        return all(self._distance(k) >= -1e-6 for k in self.between.get(key, []))


def _carries_weight(points, normals, centre, weight, mu, fmin, fmax, facets=8) -> bool:
    """Whether forces in the inscribed pyramids, normals in [fmin, fmax], carry ``weight`` (LP)."""
    from scipy.optimize import linprog

    k = len(points)
    mu_in = mu * math.cos(math.pi / facets)
    a_eq, a_ub, b_ub = np.zeros((6, 3 * k)), [], []
    for i, (c, n) in enumerate(zip(points, normals)):
        inward = -n
        a_eq[:3, 3 * i : 3 * i + 3] = np.eye(3)
        r = c - centre
        a_eq[3:, 3 * i : 3 * i + 3] = np.array(
            [[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]
        )
        t1 = np.cross(inward, [1.0, 0, 0] if abs(inward[0]) < 0.9 else [0, 1.0, 0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(inward, t1)
        for j in range(facets):
            phi = 2 * math.pi * j / facets
            row = np.zeros(3 * k)  # (cos t1 + sin t2) . f <= mu_in inward . f
            row[3 * i : 3 * i + 3] = math.cos(phi) * t1 + math.sin(phi) * t2 - mu_in * inward
            a_ub.append(row)
            b_ub.append(0.0)
        for sign, bound in ((-1.0, -fmin), (1.0, fmax)):
            row = np.zeros(3 * k)
            row[3 * i : 3 * i + 3] = sign * inward
            a_ub.append(row)
            b_ub.append(bound)
    b_eq = np.concatenate([-weight, np.zeros(3)])  # the tips' forces balance the weight
    res = linprog(np.zeros(3 * k), A_ub=np.array(a_ub), b_ub=b_ub, A_eq=a_eq, b_eq=b_eq,
                  bounds=[(None, None)] * (3 * k), method="highs")  # fmt: skip
    return res.status == 0


def _picks(sizes, rng, compatible=None, limit=400, enumerate_up_to=20000):
    """Up to ``limit`` choices (one contact index per finger), a seeded sample.

    ``compatible``: {(a, b): bool matrix} over positions a < b of the fingers
    (None: every choice fits). Every fitting choice is enumerated when there
    are at most ``enumerate_up_to`` choices in all, else 50 ``limit`` random
    ones are tried.
    """

    def fits(p) -> bool:
        return compatible is None or all(m[p[a], p[b]] for (a, b), m in compatible.items())

    total = math.prod(sizes)
    if total <= enumerate_up_to:
        picks = [p for p in itertools.product(*(range(n) for n in sizes)) if fits(p)]
        if len(picks) > limit:
            idx = rng.choice(len(picks), limit, replace=False)
            picks = [picks[j] for j in idx]
        return picks
    seen, picks = set(), []
    for _ in range(50 * limit):
        p = tuple(int(rng.integers(n)) for n in sizes)
        if p not in seen:
            seen.add(p)
            if fits(p):
                picks.append(p)
                if len(picks) >= limit:
                    break
    return picks


def _search(hand, posed, contacts, weight, rng, pair_clear=None):
    """The first finger set whose choice of contacts carries ``weight`` (LP), or None.

    ``pair_clear(a, i, b, j)``: whether finger a's contact i and finger b's
    contact j clear each other (None: collisions ignored).
    """
    usable = [i for i in range(hand.n_fingers) if len(contacts[i])]
    matrices: dict[tuple[int, int], np.ndarray] = {}
    for size in range(len(usable), 1, -1):
        for fingers in itertools.combinations(usable, size):
            compatible = None
            if pair_clear is not None:
                compatible = {}
                for (x, a), (y, b) in itertools.combinations(enumerate(fingers), 2):
                    if (a, b) not in matrices:
                        matrices[(a, b)] = np.array(
                            [[pair_clear(a, i, b, j) for j in range(len(contacts[b]))]
                             for i in range(len(contacts[a]))]
                        )  # fmt: skip
                    compatible[(x, y)] = matrices[(a, b)]
            for pick in _picks([len(contacts[i]) for i in fingers], rng, compatible):
                pts = np.array([contacts[i][j][0] for i, j in zip(fingers, pick)])
                nrm = np.array([contacts[i][j][1] for i, j in zip(fingers, pick)])
                keep = 1.0 - LOAD_MARGIN  # the synthesis' own requirement, its margin included
                mu, f_max = MU_BELIEF * keep, max(F_MIN, F_MAX * keep)
                if _carries_weight(pts, nrm, posed.position, weight, mu, F_MIN, f_max):
                    return [hand.tip_frames[i] for i in fingers]
    return None


def refusal_check(hand, obj: dict, radii, ground, seed: int = 0) -> dict:
    """The independent check of a refusal: does any grasp exist, and any collision-free one?

    First collisions ignored: no grasp at all confirms the refusal
    (``basis`` ``"no grasp"``). Else the same contacts and choices with
    :class:`_Collisions` (each finger's contacts clear of the object, palm
    and ground; the fingers of a choice clear of each other): none
    collision-free also confirms it (``"every grasp found collides"``); one
    found leaves it unconfirmed (the synthesis missed it, or refused it for
    its approach, which this check does not try).

    Returns:
        ``{"confirmed": bool, "basis": str, "reachable": [contacts per finger],
        "clear": [collision-free contacts per finger], "exists": fingers or None,
        "exists_collision_free": fingers or None}``.
    """
    from multifinger.synthesis.candidates import PosedObject

    posed = PosedObject.at(body_of(obj), obj["position"], obj["quaternion"])
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    lift = obj["lift"] * up
    rng = np.random.default_rng(seed)
    found = [
        _finger_contacts(hand, posed, i, float(radii[i]), lift, ground, rng)
        for i in range(hand.n_fingers)
    ]
    contacts = [c for c, _ in found]
    weight = obj["mass"] * hand.gravity_vector
    out = {"reachable": [len(c) for c in contacts], "clear": None, "exists": None,
           "exists_collision_free": None}  # fmt: skip
    out["exists"] = _search(hand, posed, contacts, weight, rng)
    if out["exists"] is None:
        return {"confirmed": True, "basis": "no grasp", **out}
    check = _Collisions(hand, posed, ground)
    keep = []  # per finger, its contacts clear of the object, the palm and the ground
    for i, (_, angles_i) in enumerate(found):
        keep.append([j for j, q in enumerate(angles_i) if check.finger_clear(i, q)])
    clear = [contacts[i][keep[i]] for i in range(hand.n_fingers)]
    angles = [found[i][1][keep[i]] for i in range(hand.n_fingers)]
    out["clear"] = [len(c) for c in clear]

    def pair_clear(a: int, i: int, b: int, j: int) -> bool:
        return check.pair_clear(a, angles[a][i], b, angles[b][j])

    out["exists_collision_free"] = _search(hand, posed, clear, weight, rng, pair_clear)
    if out["exists_collision_free"] is None:
        return {"confirmed": True, "basis": "every grasp found collides", **out}
    return {"confirmed": False, "basis": "a collision-free grasp exists", **out}


# ---------------------------------------------------------------- one object


def _scenario(name, hand, obj, grasp, ground, lift):
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.scenario_file import grasp_scenario

    fields = {k: obj[k] for k in ("shape", "mass", "radius", "size", "length") if k in obj}
    fields["position"] = tuple(obj["position"])
    fields["quaternion"] = tuple(obj["quaternion"])
    radius = float(grasp.tip_radii[0]) if not np.any(hand.tip_radii > 0) else None
    approach = 1.0 if ground is not None else 0.0
    doc = grasp_scenario(
        grasp, hand=HANDS[name].hand, obj=ObjectSpec(**fields), min_normal_force=F_MIN,
        max_normal_force=F_MAX, orientation=hand.orientation, ground=ground,
        plant_friction=MU_PLANT, tip_radius=radius, duration=approach + 4.0, lift=lift,
        gravity_vector=hand.gravity_vector, links=hand.urdf_text is None,
        handover=HANDOVER if ground is None else 0.0,
    )  # fmt: skip
    return scenario_from_dict(doc), approach


def run_object(name: str, hand, obj: dict, index: int) -> dict:
    """Synthesize, simulate or check the refusal of one object: its JSON record."""
    case = HANDS[name]
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    record = {"hand": name, "index": index, "object": obj, "retries": RETRIES}
    if HOLD_OPEN:
        record["hold_open"] = True
    t0 = time.perf_counter()
    try:
        grasp = synthesize(
            hand, body_of(obj), position=obj["position"], quaternion=obj["quaternion"],
            friction=MU_BELIEF, min_normal_force=F_MIN, max_normal_force=F_MAX,
            ground=case.ground, displacements=[obj["lift"] * up], load_margin=LOAD_MARGIN,
            retries=RETRIES, hold_open=HOLD_OPEN,
        )  # fmt: skip
    except GraspNotFoundError as e:
        record["synthesis_s"] = time.perf_counter() - t0
        record["refused"] = e.requirement
        from multifinger.synthesis.search import _tip_radii, collision_for

        radii = _tip_radii(hand, collision_for(hand), None)
        record["check"] = refusal_check(hand, obj, radii, case.ground)
        return record
    record["synthesis_s"] = time.perf_counter() - t0
    record["fingers"] = list(grasp.tip_frames)
    if grasp.parked:
        record["parked"] = list(grasp.parked)
    record["epsilon"] = float(grasp.quality.epsilon)
    sc, approach = _scenario(name, hand, obj, grasp, case.ground, obj["lift"])
    try:
        result = sc.run(stop_on_drop=True)
    except SimulationDivergedError as e:
        record.update(verdict="diverged", held=False, detail=str(e)[:200])
        return record
    summary = sc.summary(result)["object"]
    record["verdict"] = summary["verdict"]
    record["held"] = summary["verdict"] == "held"
    record["drop_time_s"] = summary.get("drop_time_s")
    record["max_position_error_mm"] = float(summary["max_position_error_mm"])
    record["lift_starts_s"] = approach + 1.0
    return record


def _phase(r: dict) -> str:
    """When a dropped object went: during the hold, the lift, or at the top."""
    t = r.get("drop_time_s")
    if r["verdict"] == "diverged" or t is None:
        return r["verdict"]
    start = r["lift_starts_s"]
    return "hold" if t < start else "lift" if t < start + 1.0 else "top"


def table(names: list[str], files: dict[str, Path]) -> str:
    """The Markdown table of docs/synthesis.md from the JSON files."""
    lines = [
        "| hand | objects | returned | held (% of returned) | refused (%) | refusals confirmed "
        "| synthesis p50 [s] | p90 [s] | not held: when | refused: why |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        rs = [json.loads(x) for x in files[name].read_text().splitlines() if '"index"' in x]
        rs = sorted({r["index"]: r for r in rs}.values(), key=lambda r: r["index"])
        if not rs:
            continue
        got = [r for r in rs if "refused" not in r]
        ref = [r for r in rs if "refused" in r]
        held = sum(r["held"] for r in got)
        conf = sum(r["check"]["confirmed"] for r in ref)
        t = np.array([r["synthesis_s"] for r in rs])
        drops = Counter(_phase(r) for r in got if not r["held"])
        why = Counter(r["refused"] for r in ref)
        lines.append(
            f"| {name} | {len(rs)} | {len(got)} | {held} ({100 * held / max(len(got), 1):.1f} %) "
            f"| {len(ref)} ({100 * len(ref) / len(rs):.1f} %) | {conf} of {len(ref)} "
            f"| {np.percentile(t, 50):.2f} | {np.percentile(t, 90):.2f} "
            f"| {', '.join(f'{k} {v}' for k, v in sorted(drops.items())) or '–'} "
            f"| {', '.join(f'{k} {v}' for k, v in sorted(why.items())) or '–'} |"
        )
    return "\n".join(lines)


def goals(args) -> int:
    """The goals-table mode: run (resumably) and print the table."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = {name: out / f"{name}.jsonl" for name in args.hand}
    config = {"seed": args.seed, "version": 5, "load_margin": args.load_margin,
              "handover_s": args.handover, "hold_open": not args.follow_open}  # fmt: skip
    if not args.table:
        for name in args.hand:
            case = HANDS[name]
            hand = resolve_hand(case.hand, orientation=case.orientation)
            path = files[name]
            lines = path.read_text().splitlines() if path.exists() else []
            if lines and json.loads(lines[0]) != {"config": config}:
                print(f"{path}: written with another configuration ({lines[0]}); "
                      "use another --out", file=sys.stderr)  # fmt: skip
                return 2
            done = {json.loads(x)["index"] for x in lines[1:]}
            if args.redo_refused:  # refused with fewer retries: run again (the last record counts)
                latest = {r["index"]: r for r in map(json.loads, lines[1:])}
                done -= {i for i, r in latest.items()
                         if "refused" in r and r.get("retries", 0) < args.retries}  # fmt: skip
            todo = [
                (i, o) for i, o in enumerate(draw_objects(name, args.objects, args.seed, hand))
                if i not in done
            ]  # fmt: skip
            reused = _reused(args.reuse / f"{name}.jsonl", config, todo) if (
                args.reuse is not None) else {}  # fmt: skip
            if todo:  # a first call pays the imports and the geometry loading, untimed
                warm = draw_objects(name, 1, args.seed + 1, hand)[0]
                try:
                    synthesize(hand, body_of(warm), position=warm["position"],
                               quaternion=warm["quaternion"], friction=MU_BELIEF,
                               ground=case.ground)  # fmt: skip
                except GraspNotFoundError:
                    pass
            with path.open("a", encoding="utf-8") as f:
                if not lines:
                    f.write(json.dumps({"config": config}) + "\n")
                for i, obj in todo:
                    record = reused.get(i) or run_object(name, hand, obj, i)
                    f.write(json.dumps(record) + "\n")
                    f.flush()
                    if args.verbose:
                        print(json.dumps({k: v for k, v in record.items() if k != "object"}))
    print(table(args.hand, files))
    return 0


def _reused(path: Path, config: dict, todo: list[tuple[int, dict]]) -> dict[int, dict]:
    """The records of an earlier run (``--reuse``) this run would reproduce, by index.

    A record stands for this run's when this run would compute the same one
    (the same objects, seed and load margin; each object compared):

    * a refusal depends only on the synthesis, not on the scenario that
      simulates a returned grasp: it is reused if searched with at least
      this run's ``--retries`` and with ``hold_open`` if this run has it
      (holding open fingers still only adds options);
    * a returned grasp is reused if simulated with this run's hand-over and
      found with this run's ``hold_open``, or without it when this run has
      it (a grasp whose open fingers follow is found first either way).

    Each reused record is kept as written, with ``"reused_from"`` naming the file.
    """
    lines = path.read_text(encoding="utf-8").splitlines()
    theirs = json.loads(lines[0]).get("config", {})
    for key in ("seed", "load_margin"):
        if theirs.get(key) != config[key]:
            raise SystemExit(f"{path}: {key} = {theirs.get(key)} there, {config[key]} here")
    their_hold, our_hold = theirs.get("hold_open", False), config["hold_open"]
    same_handover = theirs.get("handover_s", 0.0) == config["handover_s"]
    latest = {r["index"]: r for r in map(json.loads, lines[1:])}
    out = {}
    for i, obj in todo:
        r = latest.get(i)
        if r is None:
            continue
        if r["object"] != json.loads(json.dumps(obj)):
            raise SystemExit(f"{path}: object {i} is another object there")
        if "refused" in r:
            ok = r.get("retries", 0) >= RETRIES and their_hold >= our_hold
        else:
            ok = same_handover and (their_hold == our_hold or (our_hold and not their_hold))
        if ok:
            out[i] = {**r, "reused_from": str(path)}
    return out


def mujoco_sample(name: str, path: Path, n: int) -> list[dict]:
    """MuJoCo's verdicts on the first ``n`` returned grasps of a goals run's records.

    Each grasp is synthesized again from its record's object (the synthesis
    is deterministic: the record's fingers are checked), its scenario built
    as :func:`run_object` builds it, and both engines judged by the
    cross-check's rule (:func:`multifinger.crosscheck.our_grasp_run`,
    :class:`multifinger.crosscheck.MujocoGrasp`: hold, slip or drop from
    the object's path; the same controller, driver stages and pushes, the
    hand-over's support included).
    """
    from multifinger.crosscheck import MujocoGrasp, our_grasp_run

    case = HANDS[name]
    hand = resolve_hand(case.hand, orientation=case.orientation)
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    records = [json.loads(x) for x in path.read_text(encoding="utf-8").splitlines()[1:]]
    latest = sorted({r["index"]: r for r in records}.values(), key=lambda r: r["index"])
    out = []
    for r in [r for r in latest if "refused" not in r][:n]:
        obj = r["object"]
        grasp = synthesize(
            hand, body_of(obj), position=obj["position"], quaternion=obj["quaternion"],
            friction=MU_BELIEF, min_normal_force=F_MIN, max_normal_force=F_MAX,
            ground=case.ground, displacements=[obj["lift"] * up], load_margin=LOAD_MARGIN,
            retries=r.get("retries", 0), hold_open=r.get("hold_open", False),
        )  # fmt: skip
        if list(grasp.tip_frames) != r["fingers"]:
            raise SystemExit(f"{path}: object {r['index']}: another grasp than recorded")
        sc, _ = _scenario(name, hand, obj, grasp, case.ground, obj["lift"])
        ours = our_grasp_run(sc).outcome().verdict
        theirs = MujocoGrasp(sc).run().outcome().verdict
        out.append({"index": r["index"], "held": r["held"], "ours": str(ours),
                    "mujoco": str(theirs), "agree": ours == theirs})  # fmt: skip
        print(json.dumps(out[-1]), flush=True)
    return out


# ---------------------------------------------------------------- the earlier benchmark


def legacy_objects(hand: str, n: int, rng: np.random.Generator) -> list[tuple[object, np.ndarray]]:
    """``n`` objects around the hand's scenario object: (body, position)."""
    case = HANDS[hand]
    size = {"three": 0.025, "five": 0.025, "four": 0.025, "paper": 0.017, "allegro": 0.025,
            "trifinger": 0.0325, "trifingerpro": 0.0325}[hand]  # fmt: skip
    out = []
    for i in range(n):
        s = size * rng.uniform(0.8, 1.2)
        mass = float(rng.uniform(0.01, 0.2))
        shape = ("sphere", "box", "cylinder")[i % 3]
        if hand in RRC_HANDS:
            shape = "box"
        if shape == "sphere":
            body = Sphere(mass=mass, radius=s)
            half_height = s
        elif shape == "box":
            body = Box(mass=mass, size=(2 * s, 2 * s * rng.uniform(0.8, 1.2), 2 * s))
            half_height = s
        else:
            body = Cylinder(mass=mass, radius=s * 0.8, length=2 * s * rng.uniform(0.9, 1.3))
            half_height = s * 0.8
        p = np.array(case.centre, dtype=float)
        p[:2] += rng.uniform(-0.005, 0.005, 2)
        if case.ground is not None:
            p[2] = half_height
        out.append((body, p))
    return out


def legacy(args) -> int:
    print(
        f"{'hand':10} {'found':>5} {'refused':>7} {'p50 [s]':>8} {'p90 [s]':>8}"
        + (f" {'held':>5}" if args.hold else "")
        + (f" {'confirmed':>9}" if args.check_refusals else "")
        + (f" {'agree':>5}" if args.mujoco else "")
        + "  refusals"
    )
    for name in args.hand:
        case = HANDS[name]
        ground = case.ground
        hand = resolve_hand(case.hand, orientation=case.orientation)
        rng = np.random.default_rng(args.seed)
        times, found, refused, held, confirmed, agree = [], 0, Counter(), 0, 0, 0
        body, p = legacy_objects(name, 1, np.random.default_rng(99))[0]
        try:  # a first call pays the imports and the geometry loading once
            synthesize(hand, body, position=p, friction=0.6, ground=ground)
        except GraspNotFoundError:
            pass
        for body, p in legacy_objects(name, args.objects, rng):
            t0 = time.perf_counter()
            lift = args.lift * -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
            follow = [lift] if args.hold else None
            try:
                grasp = synthesize(
                    hand, body, position=p, friction=0.6, ground=ground, displacements=follow
                )
                found += 1
            except GraspNotFoundError as e:
                times.append(time.perf_counter() - t0)
                refused[e.requirement] += 1
                if args.check_refusals:
                    confirmed += all(
                        _refused(hand, body, p, ground, seed, follow) for seed in (1, 2, 3)
                    )
                continue
            times.append(time.perf_counter() - t0)
            if args.hold:
                ok, same = _holds(name, hand, body, p, ground, grasp, args.lift, args.mujoco)
                held, agree = held + ok, agree + same
        t = np.array(times)
        print(
            f"{name:10} {found:5d} {sum(refused.values()):7d} {np.percentile(t, 50):8.3f} "
            f"{np.percentile(t, 90):8.3f}"
            + (f" {held:5d}" if args.hold else "")
            + (f" {confirmed:9d}" if args.check_refusals else "")
            + (f" {agree:5d}" if args.mujoco else "")
            + f"  {dict(refused) or ''}"
        )
    return 0


def _refused(hand, body, p, ground, seed: int, follow) -> bool:
    try:
        synthesize(
            hand, body, position=p, friction=0.6, ground=ground, seed=seed, samples=48,
            displacements=follow,
        )  # fmt: skip
    except GraspNotFoundError:
        return True
    return False


def _holds(
    name, hand, body, p, ground, grasp, lift: float = 0.01, mujoco: bool = False
) -> tuple[bool, bool]:
    """Simulate the scenario `multifinger grasp` would write: hold, then lift.

    Returns:
        (held, the engines agree): with ``mujoco``, whether MuJoCo's verdict
        is ours (else False).
    """
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.scenario_file import grasp_scenario

    fields = {"shape": body.kind, "mass": body.mass, "position": tuple(p)}
    for key in ("radius", "size", "length"):
        if hasattr(body, key):
            fields[key] = getattr(body, key)
    radius = float(grasp.tip_radii[0]) if not np.any(hand.tip_radii > 0) else None
    doc = grasp_scenario(
        grasp, hand=HANDS[name].hand, obj=ObjectSpec(**fields), min_normal_force=0.5,
        max_normal_force=5.0, orientation=hand.orientation, ground=ground, plant_friction=0.8,
        tip_radius=radius, duration=3.0, lift=lift, gravity_vector=hand.gravity_vector,
        links=hand.urdf_text is None,
    )  # fmt: skip
    sc = scenario_from_dict(doc)
    try:
        result = sc.run(stop_on_drop=True)
    except SimulationDivergedError as e:  # counted as not held
        print(f"  {name} {body.kind}: the simulation diverged: {e}")
        return False, False
    held = not sc.summary(result)["object"]["dropped"]
    if not mujoco:
        return held, False
    from multifinger.crosscheck import MujocoGrasp, our_grasp_run

    ours = our_grasp_run(sc).outcome().verdict
    theirs = MujocoGrasp(sc).run().outcome().verdict
    if ours != theirs:
        print(f"  {name} {body.kind} {body.mass * 1e3:.0f} g: ours {ours}, MuJoCo {theirs}")
    return held, ours == theirs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10, help="objects per hand (10)")
    parser.add_argument(
        "--hand", "--hands", nargs="+", default=list(HANDS), choices=list(HANDS), dest="hand"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/bench_synthesis", help="JSON lines folder")
    parser.add_argument("--table", action="store_true", help="print the table from --out only")
    parser.add_argument("--verbose", action="store_true", help="print each record")
    parser.add_argument(
        "--load-margin", type=float, default=0.0,
        help="the synthesis' load_margin (0): the friction and force budget left unused",
    )  # fmt: skip
    parser.add_argument(
        "--retries", type=int, default=0,
        help="the synthesis' retries (0): searches again with the next seeds after a refusal",
    )  # fmt: skip
    parser.add_argument(
        "--redo-refused", action="store_true",
        help="run the objects refused with fewer --retries again (appended; the last counts)",
    )  # fmt: skip
    parser.add_argument(
        "--handover", type=float, default=DEFAULT_HANDOVER,
        help=f"without a ground, the support's hand-over time [s] ({DEFAULT_HANDOVER:g}; 0: none)",
    )  # fmt: skip
    parser.add_argument(
        "--reuse", type=Path, default=None, metavar="DIR",
        help="take the records this run would reproduce from DIR/HAND.jsonl (see _reused)",
    )  # fmt: skip
    parser.add_argument(
        "--follow-open", action="store_true",
        help="every open finger must follow the object (synthesize(hold_open=False))",
    )  # fmt: skip
    parser.add_argument(
        "--mujoco-sample", type=int, default=0, metavar="N",
        help="MuJoCo's verdicts on the first N returned grasps of --out's records "
        "(writes HAND-mujoco.jsonl there)",
    )  # fmt: skip
    parser.add_argument("--legacy", action="store_true", help="the earlier benchmark")
    parser.add_argument("--hold", action="store_true", help="--legacy: simulate each grasp")
    parser.add_argument("--lift", type=float, default=0.01, help="--legacy --hold: lift [m]")
    parser.add_argument("--check-refusals", action="store_true", help="--legacy: search again")
    parser.add_argument("--mujoco", action="store_true", help="--legacy --hold: MuJoCo too")
    args = parser.parse_args(argv)
    if args.objects < 1:
        parser.error(f"--objects = {args.objects} is invalid: must be >= 1")
    if not 0.0 <= args.load_margin <= 0.5:
        parser.error(f"--load-margin = {args.load_margin} is invalid: must be in [0, 0.5]")
    if not 0 <= args.retries <= 10:
        parser.error(f"--retries = {args.retries} is invalid: must be in [0, 10]")
    if not 0.0 <= args.handover < 1.0:
        parser.error(f"--handover = {args.handover} is invalid: must be in [0, 1) s")
    global LOAD_MARGIN, RETRIES, HANDOVER, HOLD_OPEN
    LOAD_MARGIN, RETRIES, HANDOVER = args.load_margin, args.retries, args.handover
    HOLD_OPEN = not args.follow_open
    if args.mujoco_sample > 0:
        for name in args.hand:
            rows = mujoco_sample(name, Path(args.out) / f"{name}.jsonl", args.mujoco_sample)
            agree = sum(r["agree"] for r in rows)
            (Path(args.out) / f"{name}-mujoco.jsonl").write_text(
                "".join(json.dumps(r) + "\n" for r in rows), encoding="utf-8"
            )
            print(f"{name}: MuJoCo agrees with {agree} of {len(rows)} verdicts")
        return 0
    return legacy(args) if args.legacy else goals(args)


if __name__ == "__main__":
    raise SystemExit(main())
