r"""The grasp stage of a move-cube trial: grasp the cube where it lies, lift, turn, carry, place.

A trial runs pushes first when the cube lies out of the three fingers' reach
(:mod:`multifinger.rrc.execute`, :mod:`multifinger.rrc.push`); this module
plans the stage that grasps it.

:func:`plan_trial` turns an initial pose and a goal (:mod:`multifinger.rrc.task`)
into a :class:`~multifinger.scenarios.Scenario` of a TriFinger
(:mod:`multifinger.rrc.robot`: ``hand = "trifingerpro"``, the task's robot, or
``"trifinger"``, the Edu; the platform's joint limits and its 0.396 N m torque
limit, enforced by the plant's limit stage), with one grasp and no regrasp:

1. **Grasp.** :func:`~multifinger.synthesis.synthesize` finds a fingertip grasp
   of the cube at its initial pose on the floor (collision-free with the
   cube, the floor and the other fingers; forces inside the controller's
   friction pyramids; torques within the limits), whose tips can follow the
   planned displacements. If no grasp can follow the whole path to the goal,
   the path is cut short: the largest of :data:`PATH_FRACTIONS` of the
   horizontal move that a grasp can follow (the cube then ends short of the
   goal, and the trial is scored where it ends). No grasp even for the lift:
   the trial has no plan; the cube stays where it lies.
2. **Approach.** The hand starts raised
   (:func:`~multifinger.rrc.push.raised_configuration`), moves its fingertips
   above their pre-grasp points (:data:`TRANSIT`), down to the pre-grasp (tips
   15 mm off the faces), and closes along a minimum-jerk joint move.
3. **Lift** straight up to the carry height: :data:`CARRY_CLEARANCE` above the
   floor, or the goal's height if higher; at level 4 at least
   :data:`LEVEL4_CARRY_HEIGHT` so that the cube turns clear of the floor.
4. **Turn** (level 4): in place, about the axis of :math:`R_{goal} R_0^T`, by
   the angle :math:`\theta` of that rotation or as far as the grasp reaches,
   :data:`ROTATION_MARGIN` of its quasi-static rotation range about that axis
   (:func:`~multifinger.scenarios.grasp_rotation_range`: reach, contact,
   joint limits, friction, torque), of the one of the synthesis' best
   :data:`LEVEL4_GRASPS` grasps (per robot: 10 on the Pro, 1 on the Edu) that
   turns farthest. The regrasps on the floor before this stage
   (:mod:`multifinger.rrc.turn`) leave it the goal's tilt and a small yaw;
   what is beyond the grasp's range is left: the trial then ends
   :math:`\theta` minus the turn away from the goal's orientation.
5. **Carry** to above the goal, then **place** down to its height (level 1:
   on the floor), then hold until the episode ends.

The phases' durations are nominal ones (:data:`NOMINAL`) times a speed factor
that fits them into the episode with :data:`MIN_HOLD` to spare; the factor
is at most 1 (no slower than nominal) and at least :data:`MIN_SPEED_FACTOR`
(no faster than twice nominal), which sets the shortest episode of each level
(:func:`min_episode`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger.exceptions import GraspNotFoundError, SpecError
from multifinger.rrc.robot import DEFAULT_ROBOT, hand_name
from multifinger.rrc.task import (
    CUBE_EDGE,
    CUBE_MASS,
    MIN_HEIGHT,
    Goal,
    Pose,
    check_level,
)

log = logging.getLogger(__name__)

#: Longest episode [s] (issue 19: episodes of at most 30 s simulated).
MAX_EPISODE = 30.0
#: Default episode [s] (the 2020 simulation phase's length): room for two pushes and a grasp.
DEFAULT_EPISODE = 15.0
#: Default episode at level 4 [s] (the longest): room for pushes, a tip and yaws on the
#: floor (regrasp stages of 5.6-7.1 s, :mod:`multifinger.rrc.turn`) and the grasp.
LEVEL4_DEFAULT_EPISODE = MAX_EPISODE
#: Nominal phase durations [s]: approach (pre-grasp to grasp), settle, lift, turn
#: (level 4 only), carry, place.
NOMINAL = {"approach": 1.0, "settle": 0.5, "lift": 1.0, "turn": 1.5, "carry": 2.0, "place": 1.0}
#: The plan runs at most this much faster than nominal (speed factor >= 0.5).
MIN_SPEED_FACTOR = 0.5
#: Time kept at the end of every episode, the cube held at the goal [s].
MIN_HOLD = 0.5
#: Height of the cube's bottom face above the floor while it is carried [m].
CARRY_CLEARANCE = 0.025
#: Lowest carry height of the cube's centre at level 4 [m]: turned any way, its corners
#: clear the floor by 14 mm (half diagonal 56.3 mm).
LEVEL4_CARRY_HEIGHT = 0.07
#: Fraction of a grasp's quasi-static rotation range the plan uses.
ROTATION_MARGIN = 0.9
#: Grasps whose rotation ranges a level-4 plan compares, per robot: the one that turns
#: the cube farthest towards the goal is taken (the synthesis ranks grasps by their
#: quality, not their range). The Edu keeps the synthesis' best grasp (its runs stay
#: reproducible). On the Pro (level 4, seed 0, 50 trials) the synthesis' best grasp
#: brought 9 within 0.4 rad of the goal, the farthest-turning of its best 5 grasps 21,
#: of its best 10 26 (5.0 s CPU per trial instead of 2.6; docs/manipulation.md).
LEVEL4_GRASPS: dict[str, int] = {"pro": 10, "edu": 1}
#: Transit of the grasp stage from the raised hand [s]: above the pre-grasp, then down to it.
TRANSIT = {"transit": 0.6, "descend": 0.4}
#: Fractions of the horizontal move tried when a grasp cannot follow the whole path.
PATH_FRACTIONS = (1.0, 0.5, 0.0)
#: The platform's initial joint angles per finger [rad] (the synthesis' open hand).
INITIAL_JOINTS = (0.0, 0.9, -1.7)
#: The platform upright: gravity along -z of the platform frame.
PLATFORM_ROLL = -math.pi / 2

#: The platform's physics, as in the built-in ``trifinger-lift`` scenario.
_GROUND = {
    "point": [0.0, 0.0, 0.0],
    "normal": [0.0, 0.0, 1.0],
    "friction": 0.5,
    "stiffness": 1000.0,  # [N/m] per corner
    "damping": 5.0,  # [N s/m]
}
_CONTACT = {"model": "coulomb", "stiffness": 1000.0, "damping": 1.0, "friction": 0.8}
#: The controller's friction estimate and normal-force bounds [N].
_GRASP = {"allocation": "qp", "friction": 0.6, "min_normal_force": 0.5, "max_normal_force": 5.0}


def _phases(level: int) -> tuple[str, ...]:
    base = ("approach", "settle", "lift")
    return (*base, "turn", "carry", "place") if level == 4 else (*base, "carry", "place")


def min_episode(level: int) -> float:
    """The shortest episode of ``level`` that fits a plan at the fastest speed [s]."""
    nominal = sum(NOMINAL[p] for p in _phases(check_level(level)))
    return MIN_SPEED_FACTOR * (nominal + sum(TRANSIT.values())) + MIN_HOLD


def default_episode(level: int) -> float:
    """The episode a campaign of ``level`` runs without ``--episode`` [s]."""
    return LEVEL4_DEFAULT_EPISODE if check_level(level) == 4 else DEFAULT_EPISODE


def check_episode(episode: Any, level: int) -> float:
    """``episode`` [s] as a float, refused outside ``[min_episode(level), MAX_EPISODE]``.

    Raises:
        SpecError: Naming ``--episode``, its value and the valid range.
    """
    low = min_episode(level)
    if (
        isinstance(episode, bool)
        or not isinstance(episode, (int, float))
        or not math.isfinite(episode)
        or not low <= episode <= MAX_EPISODE
    ):
        raise SpecError(
            "--episode",
            episode,
            f"must be in [{low:g}, {MAX_EPISODE:g}] s at level {level}: the shortest plan "
            f"(transit, approach, lift, {'turn, ' if level == 4 else ''}carry and place at "
            f"{1 / MIN_SPEED_FACTOR:g}x the nominal speed, then {MIN_HOLD:g} s held) takes "
            f"{low:g} s, and episodes are at most {MAX_EPISODE:g} s",
        )
    return float(episode)


@dataclass(frozen=True)
class TrialPlan:
    """What a trial will do, and why it falls short where it does.

    Attributes:
        scenario: The scenario to run (None: no grasp, nothing moves).
        fingers: Fingers in the grasp (0-based).
        path_fraction: Fraction of the horizontal move the grasp follows (1: to the goal).
        rotation_needed: Angle of :math:`R_{goal} R_0^T` [rad] (level 4; else 0).
        rotation_reachable: The grasp's rotation range about that axis [rad]
            (level 4; None elsewhere).
        rotation_planned: The turn the plan commands [rad].
        rotation_limit: What stops the grasp's rotation range ("" if not level 4).
        note: Why the plan is short of the goal ("" if it is not).
        speed: The speed factor of the phases (1: nominal).
        document: The scenario as a document (``scenario_from_dict`` builds
            ``scenario`` from it), None without a grasp.
    """

    scenario: Any
    fingers: tuple[int, ...] = ()
    path_fraction: float = 0.0
    rotation_needed: float = 0.0
    rotation_reachable: float | None = None
    rotation_planned: float = 0.0
    rotation_limit: str = ""
    note: str = ""
    speed: float = 1.0
    document: dict[str, Any] | None = None


def _scenario_document(initial: Pose, episode: float, robot: str = DEFAULT_ROBOT) -> dict[str, Any]:
    """A trial's scenario before its grasp and waypoints (platform physics, ``robot``'s hand)."""
    return {
        "name": "rrc-trial",
        "description": "a TriFinger move-cube trial (multifinger rrc)",
        "hand": hand_name(robot),
        "duration": episode,
        "orientation": {"roll": PLATFORM_ROLL},
        "object": {
            "shape": "box",
            "size": [CUBE_EDGE] * 3,
            "mass": CUBE_MASS,
            "position": list(initial.position),
            "quaternion": list(initial.quaternion),
        },
        "ground": dict(_GROUND),
        "contact": dict(_CONTACT),
        "grasp": dict(_GRASP),
    }


def _timeline(level: int, speed: float) -> dict[str, tuple[float, float]]:
    """Each phase's (start, end) [s] at ``speed``, the transit from the raised hand first."""
    t, out = 0.0, {}
    for p, d in TRANSIT.items():
        out[p] = (t, t + d * speed)
        t += d * speed
    for p in _phases(level):
        d = NOMINAL[p] * speed
        out[p] = (t, t + d)
        t += d
    return out


def _waypoints(
    level: int,
    initial: Pose,
    goal: Goal,
    times: dict[str, tuple[float, float]],
    fraction: float,
    turn: Rotation | None,
) -> list[dict[str, Any]]:
    start = np.array(initial.position)
    target = np.array(goal.pose.position)
    carry = max(MIN_HEIGHT + CARRY_CLEARANCE, float(target[2]))
    if level == 4:
        carry = max(carry, LEVEL4_CARRY_HEIGHT)
    xy = start[:2] + fraction * (target[:2] - start[:2])
    lifted = [float(start[0]), float(start[1]), carry]
    above = [float(xy[0]), float(xy[1]), carry]
    end = [float(xy[0]), float(xy[1]), float(target[2])]

    def wp(phase: str, position: list[float]) -> dict[str, Any]:
        # on a 0.1 ms grid and 0.1 ms short, so that the plan file's 7 digits keep each
        # move starting after the previous one ends
        t0, t1 = times[phase]
        return {"time": round(t1, 4), "duration": round(t1 - t0, 4) - 1e-4, "position": position}

    out = [wp("lift", lifted)]
    if turn is not None:
        turned = wp("turn", lifted)
        turned["orientation"] = [float(c) for c in (turn * initial.rotation).as_quat()]
        out.append(turned)
    out += [wp("carry", above), wp("place", end)]
    return out


def cube_synthesis_options(
    sc: Any, displacements: list[np.ndarray], seed: int, q_start: np.ndarray
) -> dict[str, Any]:
    """The synthesis' keyword arguments for a stage's cube on the floor.

    The cube's pose, the ``[grasp]`` section's friction and force budget, the
    floor, the open hand ``q_start`` [rad] and the ``displacements`` [m] the
    fingertips must follow (the regrasp stages of :mod:`multifinger.rrc.turn`
    use the same).
    """
    assert sc.object is not None and sc.grasp is not None and sc.ground is not None
    return dict(
        position=sc.object.position,
        quaternion=sc.object.quaternion,
        friction=sc.grasp.friction,
        min_normal_force=sc.grasp.min_normal_force,
        max_normal_force=sc.grasp.max_force,
        seed=seed,
        ground=sc.ground.ground(),
        q_start=q_start,
        displacements=displacements,
    )


def _synthesize(sc: Any, displacements: list[np.ndarray], seed: int, top: int = 1) -> list[Any]:
    """The synthesis' best ``top`` grasps of the cube (best first; ``top = 1``: its grasp)."""
    from multifinger.synthesis import synthesize_ranked

    options = cube_synthesis_options(sc, displacements, seed, np.array(INITIAL_JOINTS * 3))
    return synthesize_ranked(sc.plant(), sc.object.body(), top=top, **options)


def _above(q: np.ndarray, robot: str = DEFAULT_ROBOT) -> np.ndarray:
    """``q`` with every fingertip raised to the transit height (as far as its limits allow)."""
    from multifinger.rrc.push import TRANSIT_HEIGHT, _seek, fingertip_centers

    tips = fingertip_centers(q, robot)
    out = np.array(q, dtype=float)
    for k in range(3):
        if tips[k][2] < TRANSIT_HEIGHT:
            out, _ = _seek(out, k, np.array([tips[k][0], tips[k][1], TRANSIT_HEIGHT]), robot)
    return out


def _grasp_document(
    doc: dict[str, Any],
    grasp: Any,
    times: dict[str, tuple[float, float]],
    waypoints: list,
    robot: str = DEFAULT_ROBOT,
) -> dict[str, Any]:
    """The grasp stage's scenario document, every number at the plan file's 7 digits.

    The hand starts raised (:func:`~multifinger.rrc.push.raised_configuration`),
    moves its fingertips above their pre-grasp points, down to them, and
    closes onto the grasp (``joint_waypoints``).
    """
    from multifinger.rrc.benchmark import rounded
    from multifinger.rrc.push import raised_configuration

    pre = np.asarray(grasp.q_pregrasp, dtype=float)
    knots = [_above(pre, robot), pre, np.asarray(grasp.q, dtype=float)]
    ends = [times["transit"][1], times["descend"][1], times["approach"][1]]
    return rounded(
        {
            **doc,
            # the link contacts' bounding capsules reach the cube at grasps whose link
            # meshes clear it (as in the built-in trifinger-lift; the synthesis checks the
            # meshes): the grasp stage's links stay out, the push stages' are simulated
            "contact": {**doc["contact"], "links": False},
            "q0": [float(x) for x in raised_configuration(robot)],
            "reference": {
                "type": "joint_waypoints",
                "times": ends,
                "knots": [[float(x) for x in k] for k in knots],
            },
            "grasp": {**doc["grasp"], "min_contacts": len(grasp.fingers), "waypoints": waypoints},
        }
    )


def plan_trial(
    level: int,
    initial: Pose,
    goal: Goal,
    episode: float,
    seed: int = 0,
    *,
    duration: float | None = None,
    robot: str = DEFAULT_ROBOT,
) -> TrialPlan:
    """The grasp stage of one trial (see the module docstring).

    Args:
        level: 1–4.
        initial: The cube's pose when the stage starts (on the floor).
        goal: The goal.
        episode: Simulated time of the whole trial [s], in
            ``[min_episode(level), MAX_EPISODE]``.
        seed: Seed of the grasp synthesis.
        duration: Time left for this stage [s] (default: the whole episode);
            at least :func:`min_episode` (the caller's check).
        robot: ``"pro"`` or ``"edu"`` (:mod:`multifinger.rrc.robot`).

    Raises:
        SpecError: A level, episode or robot out of range.
    """
    from multifinger.rrc.robot import check_robot
    from multifinger.scenarios.grasp_range import grasp_rotation_range
    from multifinger.scenarios.toml_io import scenario_from_dict

    level = check_level(level)
    episode = check_episode(episode, level)
    robot = check_robot(robot)
    stage = episode if duration is None else float(duration)
    nominal = sum(NOMINAL[p] for p in _phases(level)) + sum(TRANSIT.values())
    speed = max(MIN_SPEED_FACTOR, min(1.0, (stage - MIN_HOLD) / nominal))
    times = _timeline(level, speed)
    doc = _scenario_document(initial, stage, robot)
    bare = scenario_from_dict({**doc, "q0": [0.0] * 9, "reference": {"type": "step", "final": 0}})
    delta = goal.pose.rotation * initial.rotation.inv()  # world frame: R_goal R_0^T
    needed = float(delta.magnitude()) if level == 4 else 0.0
    grasp, grasps, fraction, why = None, [], 0.0, ""
    top = LEVEL4_GRASPS[robot] if level == 4 and needed > 0.0 else 1
    for fraction in PATH_FRACTIONS:
        wps = _waypoints(level, initial, goal, times, fraction, None)
        displacements = [np.asarray(w["position"]) - np.asarray(initial.position) for w in wps]
        try:
            grasps = _synthesize(bare, displacements, seed, top)
            grasp = grasps[0]
            break
        except GraspNotFoundError as e:
            why = why or " ".join(str(e).split())
            log.info("level %d: no grasp follows %.0f %% of the move: %s", level, 100 * fraction, e)
    if grasp is None:
        return TrialPlan(None, note=f"no grasp: {why}", rotation_needed=needed, speed=speed)
    note = "" if fraction == 1.0 else f"the grasp follows {fraction:.0%} of the move: {why}"
    turn, reachable, limit = None, None, ""
    if level == 4 and needed > 0.0:
        axis = delta.as_rotvec() / needed
        lift = _waypoints(level, initial, goal, times, fraction, None)[:1]
        for candidate in grasps:  # the grasp that turns farthest (the first among equals)
            lifted = scenario_from_dict(_grasp_document(doc, candidate, times, lift, robot))
            swept = grasp_rotation_range(lifted, axis, at=times["lift"][1], max_angle=needed)
            angle = float(swept.positive.angle)
            if reachable is None or angle > reachable + 1e-9:
                grasp, reachable, limit = candidate, angle, swept.positive.reason
            if limit == "end of sweep":
                break
        assert reachable is not None
        planned = needed if limit == "end of sweep" else ROTATION_MARGIN * reachable
        turn = Rotation.from_rotvec(axis * planned)
        if planned < needed:
            short = f"the grasp turns {math.degrees(planned):.0f} of {math.degrees(needed):.0f} deg"
            short += f" (its range ends at {math.degrees(reachable):.0f} deg: {limit})"
            note = f"{note}; {short}" if note else short
    wps = _waypoints(level, initial, goal, times, fraction, turn)
    document = _grasp_document(doc, grasp, times, wps, robot)
    return TrialPlan(
        scenario_from_dict(document),
        fingers=tuple(int(f) for f in grasp.fingers),
        path_fraction=fraction,
        rotation_needed=needed,
        rotation_reachable=reachable,
        rotation_planned=float(turn.magnitude()) if turn is not None else 0.0,
        rotation_limit=limit,
        note=note,
        speed=speed,
        document=document,
    )


def final_pose(result: Any) -> Pose:
    """The cube's pose at the end of a run."""
    o = result.objects
    return Pose(tuple(float(x) for x in o.position[-1]), tuple(float(x) for x in o.quaternion[-1]))


__all__ = [
    "DEFAULT_EPISODE",
    "LEVEL4_DEFAULT_EPISODE",
    "MAX_EPISODE",
    "NOMINAL",
    "TrialPlan",
    "check_episode",
    "default_episode",
    "final_pose",
    "min_episode",
    "plan_trial",
]
