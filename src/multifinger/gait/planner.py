r"""The in-air finger-gait planner: turn a held cube about the vertical, one finger at a time.

:func:`plan_gait` plans, from a hand, a cube and a target yaw, the phases of
:mod:`multifinger.gait.plan`:

1. **The first grasp**: every finger on the face its base looks at, at the
   point where the horizontal ray from the cube's centre towards the finger's
   base (at the base's height) leaves the cube, synthesized with those
   contacts pinned (:func:`~multifinger.synthesis.synthesize`).
2. **A turn** by a step :math:`\delta = \min(\text{max\_step}, \text{rest})`
   about the vertical axis :math:`a` (up, :math:`-g/|g|`), checked every
   :data:`CHECK_STEP` along the way as the grasp controller would run it:
   the fingertips roll (:func:`~multifinger.control.grasp_controller.rolling_levers`),
   each sample's IK must reach within :data:`REACH_TOLERANCE` inside the joint
   limits, the links must clear the cube (the distal links may touch by the
   contact depth) and each other, and the allocation must hold the weight
   (times ``mass_margin``) inside the friction pyramids and normal-force
   bounds. Where a sample fails, the step ends at the last one that passed
   (at least ``min_step``, else :class:`~multifinger.exceptions.GaitPlanningError`
   naming ``target_yaw``, the angle reached and why).
3. **A regrip cycle** (when some turn is left): every finger once, one at a
   time. A finger may be released only if the **others alone** hold the
   weight times ``mass_margin`` (the allocation, checked before the release
   and written into the phase's ``check``); otherwise the next finger is
   tried. Its new contact is the point of the turned cube in the direction
   :math:`w^* = -\delta_{next}/2` from the finger's home direction (so the next
   turn runs symmetrically about home), or the nearest direction on a
   :data:`ANGLE_GRID` grid whose contact is at most ``max_contact_angle``
   from its face's normal (clear of the edges), reachable, collision-free,
   and gives a grasp the synthesis accepts with every contact pinned. The
   finger lifts ``standoff`` off along its normal, moves in joint space to
   ``standoff`` above the new contact (through a via point
   ``standoff`` beyond the cube's corners if the straight joint path would
   come within ``clearance`` of the cube), approaches along the new normal
   to ``press`` into the planned surface (a guarded move: the join starts
   at the touch, so a cube that slipped by up to about ``press`` is still
   met) and joins; the phases after it hold the grasp at ``depth``.
4. Repeat 2–3 until the target yaw is reached.

Everything is a function of the arguments (no randomness): the same call
gives the same plan.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from multifinger import validation as v
from multifinger.control.grasp_controller import rolling_levers
from multifinger.exceptions import (
    ArgumentError,
    GaitPlanningError,
    GraspNotFoundError,
    InfeasibleGraspError,
)
from multifinger.gait.plan import GaitPhase, GaitPlan
from multifinger.grasp import make_allocator
from multifinger.model import resolve_hand
from multifinger.model.hand_model import HandModel
from multifinger.objects import Box
from multifinger.synthesis import synthesize
from multifinger.synthesis.candidates import PosedObject
from multifinger.synthesis.search import collision_for
from multifinger.trajectory import solve_fingertips

log = logging.getLogger(__name__)

#: Angle between the checked samples of a turn [rad].
CHECK_STEP = math.radians(5.0)
#: Largest fingertip miss of a planned configuration [m].
REACH_TOLERANCE = 1e-4
#: Spacing of the candidate contact directions around w* [rad], and their reach.
ANGLE_GRID = math.radians(2.5)
ANGLE_SPAN = math.radians(60.0)
#: Joint-space samples checked along each leg of a reposition.
PATH_SAMPLES = 12
#: Joint limits kept clear by planned configurations [rad].
LIMIT_MARGIN = 0.02


@dataclass(frozen=True)
class GaitTiming:
    """Durations of the phases [s].

    Args:
        turn_rate: Mean angular speed of a turn [rad/s] (the turn's duration
            is ``|step| / turn_rate``, at least ``min_turn``).
        min_turn: Shortest turn [s].
        settle: Hold after a turn [s].
        release_ramp: A release's force ramp [s].
        join_ramp: A join's force ramp [s].
        lift: Lift off the surface [s].
        transfer: Each transfer leg (to the via point, to above the new contact) [s].
        approach: Down to the new contact [s].
        timeout: Longest wait for a release or a join to be done [s].
    """

    turn_rate: float = 0.8
    min_turn: float = 0.6
    settle: float = 0.2
    release_ramp: float = 0.2
    join_ramp: float = 0.2
    lift: float = 0.15
    transfer: float = 0.3
    approach: float = 0.25
    timeout: float = 1.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            object.__setattr__(
                self, name, v.positive(value, name, "s" if name != "turn_rate" else "rad/s")
            )


def _rotation(axis: NDArray, angle: float) -> NDArray:
    return Rotation.from_rotvec(axis * angle).as_matrix()


def _quaternion(r: NDArray) -> list[float]:
    return [float(x) for x in Rotation.from_matrix(r).as_quat()]


class _Planner:
    """The state of one planning call (hand, cube, checks)."""

    def __init__(
        self,
        hand: HandModel,
        body: Box,
        position: NDArray,
        *,
        friction: float,
        facets: int,
        min_normal_force: float,
        max_normal_force: float,
        mass_margin: float,
        depth: float,
        press: float,
        standoff: float,
        clearance: float,
        max_contact_angle: float,
    ) -> None:
        self.hand, self.body, self.p = hand, body, position
        g = hand.gravity_vector
        if not np.linalg.norm(g) > 0:
            raise GaitPlanningError("hand", "gravity 0", "a hand with gravity (the vertical)")
        self.up = -g / np.linalg.norm(g)
        self.radii = hand.tip_radii.copy()
        self.n = hand.n_fingers
        self.depth, self.standoff, self.clearance = depth, standoff, clearance
        self.press = press
        self.max_contact_angle = max_contact_angle
        self.mass_check = body.mass * mass_margin
        self.alloc_options = dict(
            friction=friction,
            facets=facets,
            min_normal_force=min_normal_force,
            max_normal_force=max_normal_force,
        )
        self.allocator = make_allocator("qp", self.n, **self.alloc_options)
        self.collision = collision_for(hand)
        self.lower = hand.model.lowerPositionLimit + LIMIT_MARGIN
        self.upper = hand.model.upperPositionLimit - LIMIT_MARGIN
        # each finger's home direction (horizontal, from the cube's centre to its base) and height
        bases = (
            np.array([hand.spec.fingers[k].base_position for k in range(self.n)])
            if (hand.spec is not None)
            else hand.fingertip_positions(np.zeros(hand.nq))
        )
        rel = bases - position
        self.height = rel @ self.up
        horizontal = rel - np.outer(self.height, self.up)
        norm = np.linalg.norm(horizontal, axis=1)
        if np.any(norm < 1e-6):
            raise GaitPlanningError(
                "position", position.tolist(), "a cube centre beside every finger base"
            )
        self.home = horizontal / norm[:, None]
        self.height = np.clip(self.height, -0.3 * float(body.size[1]), 0.3 * float(body.size[1]))
        self._scenes: dict[tuple[float, bool], Any] = {}

    # ---------------------------------------------------------------- geometry
    def pose(self, yaw: float) -> NDArray:
        return _rotation(self.up, yaw)

    def contact_along(self, rot: NDArray, finger: int, w: float) -> tuple[NDArray, NDArray, float]:
        """Where the horizontal ray at angle ``w`` from the finger's home direction leaves the cube.

        Returns the contact point [m], the outward normal and the angle
        between the ray and that normal [rad].
        """
        d = _rotation(self.up, w) @ self.home[finger]
        origin = rot.T @ (self.height[finger] * self.up)
        db = rot.T @ d
        half = np.asarray(self.body.size, dtype=float) / 2
        exits = np.full(3, np.inf)
        moving = np.abs(db) > 1e-12
        exits[moving] = (np.sign(db[moving]) * half[moving] - origin[moving]) / db[moving]
        i = int(np.argmin(exits))
        point_b = origin + exits[i] * db
        normal_b = np.zeros(3)
        normal_b[i] = np.sign(db[i])
        normal = rot @ normal_b
        angle = math.acos(min(1.0, abs(float(d @ normal))))
        # distance of the point from the face's edges along the face (margin for the tip)
        edge = min(half[j] - abs(point_b[j]) for j in range(3) if j != i)
        if edge < self.radii[finger] + 2e-3:
            angle = math.pi / 2  # too near an edge: refused by the caller
        return self.p + rot @ point_b, normal, angle

    def scene(self, yaw: float, touching: bool) -> Any:
        """The collision scene with the cube at ``yaw`` (distal links may touch if ``touching``)."""
        key = (round(yaw, 12), touching)
        if key not in self._scenes:
            posed = PosedObject(self.body, self.p, self.pose(yaw))
            allowance = self.depth + 5e-4 if touching else 0.0
            self._scenes[key] = self.collision.scene(posed, distal_allowance=allowance)
        return self._scenes[key]

    def ik(self, q_guess: NDArray, targets: NDArray) -> tuple[NDArray, float]:
        q = solve_fingertips(
            self.hand, q_guess, targets, tolerance=1e-10, iterations=60, strict=False
        )
        miss = float(np.abs(self.hand.fingertip_positions(q) - targets).max())
        return q, miss

    def inside(self, q: NDArray) -> str:
        bad = np.flatnonzero((q < self.lower) | (q > self.upper))
        if bad.size:
            j = int(bad[0])
            name = self.hand.joint_names[j]
            low, high = self.lower[j] - LIMIT_MARGIN, self.upper[j] + LIMIT_MARGIN
            return f"joint limit: {name} at {q[j]:.3f} rad (limits [{low:.3f}, {high:.3f}])"
        return ""

    def hold(self, rot: NDArray, q: NDArray, fingers: Sequence[int]) -> tuple[NDArray, str]:
        """Forces of ``fingers`` holding the checked weight at ``q`` (or the reason they cannot)."""
        centres = self.hand.fingertip_positions(q)
        _, points, normals = self.body.sphere_contact(self.p, rot, centres, self.radii)
        active = np.zeros(self.n, dtype=bool)
        active[list(fingers)] = True
        wrench = np.concatenate([-self.mass_check * self.hand.gravity_vector, np.zeros(3)])
        try:
            forces = self.allocator.solve(
                points, -normals, wrench, center=self.p, active=active, diagnose=False
            )
        except InfeasibleGraspError as e:
            return (
                np.zeros((self.n, 3)),
                f"friction: fingers {list(fingers)} cannot hold {self.mass_check:.3g} kg "
                f"({e.constraint})",
            )
        return forces, ""

    # ---------------------------------------------------------------- turns
    def rolled(self, q: NDArray, yaw0: float, angle: float) -> tuple[NDArray, float]:
        """The grasp ``q`` (cube at ``yaw0``) after the cube turned by ``angle``, rolling."""
        rot0 = self.pose(yaw0)
        centres = self.hand.fingertip_positions(q)
        _, _, normals = self.body.sphere_contact(self.p, rot0, centres, self.radii)
        relative = _rotation(self.up, angle)[None]
        lever, _, _ = rolling_levers(
            relative,
            (self.up * angle)[None],
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            (centres - self.p)[None],
            normals[None],
            self.radii,
        )
        return self.ik(q, self.p + lever[0])

    def turn(
        self, q: NDArray, yaw0: float, step: float, min_step: float
    ) -> tuple[float, NDArray, str]:
        """The largest part of ``step`` (from ``yaw0``) the grasp ``q`` can turn, its end grasp."""
        n_samples = max(1, math.ceil(abs(step) / CHECK_STEP - 1e-9))
        good, q_good, reason = 0.0, q, ""
        fingers = list(range(self.n))
        for j in range(1, n_samples + 1):
            angle = step * j / n_samples
            q_j, miss = self.rolled(q, yaw0, angle)
            if miss > REACH_TOLERANCE:
                reason = f"reach: the fingertips miss by {miss * 1e3:.2f} mm"
            else:
                reason = self.inside(q_j)
            if not reason:
                hits = self.scene(yaw0 + angle, True).collisions(q_j)
                reason = f"collision: {hits[0]}" if hits else ""
            if not reason:
                reason = self.hold(self.pose(yaw0 + angle), q_j, fingers)[1]
            if reason:
                reason = f"{reason} at {math.degrees(angle):.1f} deg"
                break
            good, q_good = angle, q_j
        if reason and abs(good) < min_step:
            return 0.0, q, reason
        return good, q_good, reason

    # ---------------------------------------------------------------- regrips
    def path_clear(self, yaw: float, finger: int, q_a: NDArray, q_b: NDArray) -> bool:
        """Finger ``finger`` moves from ``q_a`` to ``q_b`` (joint-linear) clear of the cube."""
        scene = self.scene(yaw, False)
        rot = self.pose(yaw)
        for s in np.linspace(0.0, 1.0, PATH_SAMPLES):
            q = (1 - s) * q_a + s * q_b
            if scene.finger_penetration(q)[finger].max() > -self.clearance:
                return False
            if scene.between_fingers(q) > -self.clearance:
                return False
            tip = self.hand.fingertip_positions(q)[finger]
            depth = self.body.sphere_contact(self.p, rot, tip[None], self.radii[finger])[0][0]
            if depth > -self.clearance:
                return False
        return True

    def offset_ik(self, q: NDArray, finger: int, centre: NDArray) -> tuple[NDArray, str]:
        targets = self.hand.fingertip_positions(q)
        targets[finger] = centre
        q_new, miss = self.ik(q, targets)
        if miss > REACH_TOLERANCE:
            return q_new, f"reach: misses by {miss * 1e3:.2f} mm"
        return q_new, self.inside(q_new)

    def regrip(
        self, q: NDArray, yaw: float, finger: int, w_star: float, seed: int
    ) -> tuple[dict[str, Any] | None, str]:
        """A new contact and the moves to it for ``finger`` (cube at ``yaw``), or why none."""
        rot = self.pose(yaw)
        hand = self.hand
        centres = hand.fingertip_positions(q)
        _, old_point, old_normal = self.body.sphere_contact(self.p, rot, centres, self.radii)
        q_lift, why = self.offset_ik(
            q, finger, centres[finger] + self.standoff * old_normal[finger]
        )
        if why:
            return None, f"lift: {why}"
        offsets = sorted(
            (
                w_star + j * ANGLE_GRID
                for j in range(-round(ANGLE_SPAN / ANGLE_GRID), round(ANGLE_SPAN / ANGLE_GRID) + 1)
            ),
            key=lambda w: (abs(w - w_star), w),
        )
        reasons: dict[str, int] = {}
        others = [k for k in range(self.n) if k != finger]
        for w in offsets:
            point, normal, angle = self.contact_along(rot, finger, w)
            if angle > self.max_contact_angle:
                reasons["contact angle"] = reasons.get("contact angle", 0) + 1
                continue
            r = self.radii[finger]
            q_touch, why = self.offset_ik(q, finger, point + (r - self.depth) * normal)
            if not why:
                q_pre, why = self.offset_ik(q_touch, finger, point + (r + self.standoff) * normal)
            if not why:
                hits = self.scene(yaw, True).collisions(q_touch)
                why = f"collision: {hits[0]}" if hits else ""
            if not why:
                why = self.hold(rot, q_touch, range(self.n))[1]
            if why:
                key = why.split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
                continue
            via: NDArray | None = None
            if not self.path_clear(yaw, finger, q_lift, q_pre):
                mid = 0.5 * (self._angle(centres[finger]) + self._angle(point))
                out = math.sqrt(2.0) * float(self.body.size[0]) / 2 + r + self.standoff
                d = self._direction(mid)
                centre = self.p + self.height[finger] * self.up + out * d
                q_via, why = self.offset_ik(q_lift, finger, centre)
                if why or not (
                    self.path_clear(yaw, finger, q_lift, q_via)
                    and self.path_clear(yaw, finger, q_via, q_pre)
                ):
                    reasons["path"] = reasons.get("path", 0) + 1
                    continue
                via = q_via
            # the synthesis, every contact pinned in the cube's frame, must accept the grasp
            new_centres = hand.fingertip_positions(q_touch)
            _, pts, _ = self.body.sphere_contact(self.p, rot, new_centres, self.radii)
            pins = [[float(x) for x in rot.T @ (pts[k] - self.p)] for k in range(self.n)]
            try:
                grasp = synthesize(
                    hand,
                    PosedObject(self.body, self.p, rot),
                    fingers=list(range(self.n)),
                    contacts=pins,
                    q_start=q_touch,
                    seed=seed,
                    depth=self.depth,
                    **self.alloc_options,
                )
            except GraspNotFoundError as e:
                reasons[f"synthesis ({e.requirement})"] = (
                    reasons.get(f"synthesis ({e.requirement})", 0) + 1
                )
                continue
            q_new = q.copy()
            sl = hand.finger_slices[finger]
            q_new[sl] = q_touch[sl]
            q_press, why = self.offset_ik(q_new, finger, point + (r - self.press) * normal)
            if why:
                reasons["press"] = reasons.get("press", 0) + 1
                continue
            return {
                "q_press": q_press,
                "q_lift": q_lift,
                "q_via": via,
                "q_pre": q_pre,
                "q_touch": q_new,
                "point": point,
                "normal": normal,
                "w": w,
                "contact_angle": angle,
                "old_point": old_point[finger],
                "synthesis": grasp.summary(),
                "others": others,
            }, ""
        return None, "no new contact: " + ", ".join(f"{k} {n}" for k, n in sorted(reasons.items()))

    def _angle(self, x: NDArray) -> float:
        """Angle of a point about the axis through the centre, from the +first-home direction."""
        rel = x - self.p
        rel = rel - (rel @ self.up) * self.up
        e1 = self.home[0]
        e2 = np.cross(self.up, e1)
        return math.atan2(float(rel @ e2), float(rel @ e1))

    def _direction(self, angle: float) -> NDArray:
        e1 = self.home[0]
        e2 = np.cross(self.up, e1)
        return math.cos(angle) * e1 + math.sin(angle) * e2


def plan_gait(
    hand: str | Path,
    *,
    position: Sequence[float],
    edge: float = 0.05,
    mass: float = 0.05,
    target_yaw: float = math.pi / 2,
    max_step: float = math.radians(30.0),
    min_step: float = math.radians(5.0),
    friction: float = 0.6,
    facets: int = 8,
    min_normal_force: float = 0.3,
    max_normal_force: float = 5.0,
    mass_margin: float = 1.2,
    q_start: Sequence[float] | None = None,
    depth: float = 5e-4,
    press: float = 2e-3,
    standoff: float = 0.01,
    clearance: float = 1e-3,
    max_contact_angle: float = math.radians(20.0),
    timing: GaitTiming | None = None,
    contact: dict[str, float] | None = None,
    seed: int = 0,
) -> GaitPlan:
    r"""Plan a finger gait that turns a held cube by ``target_yaw`` about the vertical.

    Args:
        hand: A hand TOML path (or a preset name) with at least 4 fingers.
        position: The cube's centre [m], hand base frame (held there throughout).
        edge: The cube's edge [m], in [1 cm, 20 cm].
        mass: Its nominal mass [kg] (the controller's belief).
        target_yaw: The turn [rad] about the vertical (up), signed; |.| <= 2 pi.
        max_step: Largest turn per grasp [rad], in (0, pi/2].
        min_step: Smallest turn worth a grasp [rad]: a step the grasp cannot
            turn this far ends the plan with an error.
        friction: The controller's μ (the allocator's pyramids).
        facets: Pyramid facets.
        min_normal_force: Smallest normal force of a loaded contact [N].
        max_normal_force: Largest [N].
        mass_margin: Every allocation check holds ``mass * mass_margin``
            (1.2: a cube up to 20 % heavier than believed).
        q_start: Where the first grasp's IK starts (nq,) [rad] (default the
            hand's zero, clipped into its limits).
        depth: How far a planned fingertip presses into the cube [m].
        press: How far into the planned surface a joining finger's ``touch``
            knot reaches [m] (a guarded approach: it touches a cube that has
            slipped by up to about this much; the join starts at the touch,
            and the phases after it hold the grasp at ``depth``).
        standoff: How far a moving finger lifts off, and stands above its new contact [m].
        clearance: How close a moving finger may come to the cube [m].
        max_contact_angle: Largest angle between a new contact's ray and its
            face normal [rad] (keeps contacts off the edges).
        timing: Phase durations.
        contact: The plant's contact written into the plan (``stiffness``
            [N/m], ``damping`` [N s/m], ``friction``); default 1000, 1, 0.8.
        seed: The synthesis' seed.

    Returns:
        The plan (phases as data).

    Raises:
        GaitPlanningError: A bad argument (naming it and its valid range), a
            hand with fewer than 4 fingers, a first grasp the synthesis cannot
            find, a turn the hand cannot make (``target_yaw``: the angle
            reached and the limit that stopped it), or a regrip with no
            finger that can be released or no new contact.
    """
    timing = timing or GaitTiming()
    target = v.in_range(
        target_yaw, "target_yaw", -2 * math.pi, 2 * math.pi, "rad", error=GaitPlanningError
    )
    if target == 0.0:
        raise GaitPlanningError("target_yaw", target_yaw, "a non-zero turn in [-2 pi, 2 pi] rad")
    step_cap = v.in_range(max_step, "max_step", 1e-3, math.pi / 2, "rad", error=GaitPlanningError)
    min_step = v.in_range(min_step, "min_step", 1e-3, step_cap, "rad", error=GaitPlanningError)
    edge = v.in_range(edge, "edge", 0.01, 0.2, "m", error=GaitPlanningError)
    mass = v.in_range(mass, "mass", 1e-3, 10.0, "kg", error=GaitPlanningError)
    mass_margin = v.in_range(mass_margin, "mass_margin", 1.0, 10.0, "", error=GaitPlanningError)
    p = np.array(v.vector(position, "position", 3, "m", error=GaitPlanningError), dtype=float)
    model = resolve_hand(str(hand))
    if model.n_fingers < 4:
        raise GaitPlanningError(
            "hand",
            str(hand),
            f"a hand with >= 4 fingers (this one has {model.n_fingers}): three hold while "
            "one moves",
        )
    body = Box(size=(edge, edge, edge), mass=mass)
    planner = _Planner(
        model,
        body,
        p,
        friction=friction,
        facets=facets,
        min_normal_force=min_normal_force,
        max_normal_force=max_normal_force,
        mass_margin=mass_margin,
        depth=depth,
        press=v.in_range(press, "press", 0.0, 0.01, "m", error=GaitPlanningError),
        standoff=standoff,
        clearance=clearance,
        max_contact_angle=max_contact_angle,
    )
    n = model.n_fingers
    # 1. the first grasp: every finger where its home ray leaves the cube
    rot = planner.pose(0.0)
    pins = []
    for k in range(n):
        point, _, _ = planner.contact_along(rot, k, 0.0)
        pins.append([float(x) for x in rot.T @ (point - p)])
    start = np.zeros(model.nq) if q_start is None else np.asarray(q_start, dtype=float)
    if start.shape != (model.nq,):
        raise GaitPlanningError("q_start", list(start), f"{model.nq} joint angles [rad]")
    try:
        first = synthesize(
            model,
            PosedObject(body, p, rot),
            fingers=list(range(n)),
            contacts=pins,
            q_start=start,
            seed=seed,
            depth=depth,
            **planner.alloc_options,
        )
    except (GraspNotFoundError, ArgumentError) as e:
        raise GaitPlanningError(
            "position", p.tolist(), f"a cube the hand can grasp with every finger ({e})"
        ) from None
    q = first.q.copy()
    sign = 1.0 if target > 0 else -1.0
    yaw, phases = 0.0, []
    all_fingers = tuple(range(n))
    measured: list[dict[str, Any]] = []
    while abs(target - yaw) > 1e-9:
        want = sign * min(step_cap, abs(target - yaw))
        step, q_end, reason = planner.turn(q, yaw, want, min_step)
        if step == 0.0:
            raise GaitPlanningError(
                "target_yaw",
                target_yaw,
                f"a turn this hand can make: it reached {math.degrees(yaw):.1f} deg, the next "
                f"step stops at {reason} (smaller than min_step = "
                f"{math.degrees(min_step):.1f} deg)",
            )
        measured.append({"yaw_start": yaw, "step": step, "limit": reason or "end of step"})
        log.info(
            "turn from %.1f deg by %.1f deg (%s)",
            math.degrees(yaw),
            math.degrees(step),
            reason or "end of step",
        )
        pose = {"position": p.tolist(), "quaternion": _quaternion(planner.pose(yaw))}
        phases.append(
            GaitPhase(
                kind="turn",
                contacts=all_fingers,
                exit="time",
                q=tuple(q),
                pose=pose,
                duration=max(timing.min_turn, abs(step) / timing.turn_rate),
                yaw_start=yaw,
                yaw_end=yaw + step,
                settle=timing.settle,
            )
        )
        yaw += step
        q = q_end
        if abs(target - yaw) <= 1e-9:
            break
        next_step = min(step_cap, abs(target - yaw))
        w_star = -sign * next_step / 2
        pose = {"position": p.tolist(), "quaternion": _quaternion(planner.pose(yaw))}
        rot = planner.pose(yaw)
        left = list(range(n))
        while left:
            chosen, refusals = None, []
            for k in left:
                forces, why = planner.hold(rot, q, [j for j in range(n) if j != k])
                if why:
                    refusals.append(f"finger {k}: {why}")
                    continue
                move, why = planner.regrip(q, yaw, k, w_star, seed)
                if move is None:
                    refusals.append(f"finger {k}: {why}")
                    continue
                chosen = (k, forces, move)
                break
            if chosen is None:
                raise GaitPlanningError(
                    "target_yaw",
                    target_yaw,
                    f"a regrip at {math.degrees(yaw):.1f} deg: no finger can move "
                    f"({'; '.join(refusals)})",
                )
            k, forces, move = chosen
            log.info(
                "regrip at %.1f deg: finger %d to %.1f deg from home (%s)",
                math.degrees(yaw),
                k,
                math.degrees(move["w"]),
                "via" if move["q_via"] is not None else "direct",
            )
            left.remove(k)
            others = tuple(j for j in range(n) if j != k)
            centres = model.fingertip_positions(q)
            _, _, normals = body.sphere_contact(p, rot, centres, planner.radii)
            normal_forces = [float(-(forces[j] @ normals[j])) for j in range(n)]
            support = float(forces[list(others)].sum(axis=0) @ planner.up)
            phases.append(
                GaitPhase(
                    kind="release",
                    contacts=others,
                    exit="ramp done",
                    q=tuple(q),
                    pose=pose,
                    finger=k,
                    ramp=timing.release_ramp,
                    timeout=timing.timeout,
                    check={
                        "holding": list(others),
                        "mass_checked_kg": planner.mass_check,
                        "normal_forces_N": normal_forces,
                        "support_N": support,
                        "weight_N": planner.mass_check
                        * float(np.linalg.norm(model.gravity_vector)),
                    },
                )
            )
            knots = [{"name": "lift", "time": timing.lift, "q": move["q_lift"].tolist()}]
            t = timing.lift
            if move["q_via"] is not None:
                t += timing.transfer
                knots.append({"name": "via", "time": t, "q": move["q_via"].tolist()})
            t += timing.transfer
            knots.append({"name": "above", "time": t, "q": move["q_pre"].tolist()})
            t += timing.approach
            knots.append({"name": "touch", "time": t, "q": move["q_press"].tolist()})
            phases.append(
                GaitPhase(
                    kind="reposition",
                    contacts=others,
                    exit="time",
                    q=tuple(q),
                    pose=pose,
                    finger=k,
                    knots=tuple(knots),
                    check={
                        "new_point": move["point"].tolist(),
                        "new_normal": move["normal"].tolist(),
                        "old_point": move["old_point"].tolist(),
                        "direction_from_home_rad": move["w"],
                        "contact_angle_rad": move["contact_angle"],
                        "synthesis": move["synthesis"],
                    },
                )
            )
            q = move["q_touch"]
            phases.append(
                GaitPhase(
                    kind="join",
                    contacts=all_fingers,
                    exit="touch and ramp done",
                    q=tuple(q),
                    pose=pose,
                    finger=k,
                    ramp=timing.join_ramp,
                    timeout=timing.timeout,
                )
            )
    log.info(
        "gait planned: %d phases, %.1f deg in %d turns",
        len(phases),
        math.degrees(yaw),
        len(measured),
    )
    return GaitPlan(
        hand=str(hand),
        cube={"edge": edge, "mass": mass, "position": p.tolist(), "yaw": 0.0},
        axis=(float(planner.up[0]), float(planner.up[1]), float(planner.up[2])),
        target_yaw=target,
        controller={
            **planner.alloc_options,
            "min_contacts": 3,
            "mass": mass,
        },
        contact=dict(contact or {"stiffness": 1000.0, "damping": 1.0, "friction": 0.8}),
        phases=tuple(phases),
        planner={
            "max_step": step_cap,
            "min_step": min_step,
            "mass_margin": mass_margin,
            "depth": depth,
            "press": press,
            "standoff": standoff,
            "clearance": clearance,
            "max_contact_angle": max_contact_angle,
            "timing": asdict(timing),
            "turns": measured,
            "first_grasp": first.summary(),
            "seed": seed,
        },
    )


__all__ = ["GaitTiming", "plan_gait"]
