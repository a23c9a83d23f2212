r"""A one-finger push on the floor: the primitive that brings a far cube within reach.

With the platform's joint limits each TriFinger finger reaches the cube's
mid-height over one side of the arena only, and the three overlap only within
about 60 mm of the centre (docs/manipulation.md). One finger, though, reaches
the far side of almost any cube in the arena and can stroke it 70–150 mm
towards the centre (the diagnosis in docs/manipulation.md). :func:`plan_push`
plans such a push from the cube's current pose towards a target on the floor:

* **Direction.** The cube rests on a face, so four of its faces are vertical
  with horizontal normals :math:`n_i`. The first candidate pushes the face
  most opposite the wanted displacement :math:`\hat u`, along :math:`\hat u`
  if the angle between :math:`\hat u` and :math:`-n` is at most
  :data:`PUSH_CONE`, else along :math:`-n` turned towards :math:`\hat u` by
  :data:`PUSH_CONE` (:func:`push_direction`). :data:`PUSH_CONE` (0.35 rad) is
  well inside the fingertip's friction cone (:math:`\arctan 0.6` = 0.54 rad
  for the controller's μ, 0.67 rad for the plant's 0.8), so the fingertip
  sticks on the face. Where no finger can make that push (its contact, its
  pre-push point or its stroke out of the finger's reach: with the platform's
  limits each finger reaches one side of the arena), the others are tried:
  every face whose inward normal is less than 90° from :math:`\hat u`,
  pushed straight along its normal or turned by :data:`PUSH_CONE`; the push
  that brings the cube closest to its target is taken, and the next push
  (planned where this one leaves the cube) does the rest, e.g. the second
  leg of an L.
* **Contact.** Where the line through the cube's centre along :math:`-d`
  leaves the pushed face, at :data:`PUSH_HEIGHT` above the floor: the push
  then passes through the centre of the floor's friction (uniform pressure),
  and no moment turns the cube. Tipping needs :math:`F h > m g a / 2`; with
  :math:`F = \mu_{floor} m g` that is :math:`h > a / (2 \mu_{floor})` = 65 mm,
  above the cube: a push at 25 mm slides it.
* **Stroke.** The projection of the displacement on :math:`d`, plus
  :data:`PUSH_LEAD` (the fingertip's lag behind its reference under the
  push stage's stiffer joint gains), in :data:`STROKE_STEP` steps, each a
  minimum-jerk move ending at rest (a quasi-static push: on the floor's
  friction the cube stops with the finger). If the finger cannot reach the
  whole stroke within its limits, or cannot back off and rise after it, the
  longest part it can (at least :data:`MIN_STROKE`) is planned.
* **Path.** From the raised hand (:func:`raised_configuration`) the pushing
  finger goes above its pre-push point (20 mm behind the face, at
  :data:`TRANSIT_HEIGHT`), down, onto the face, along the stroke, back
  20 mm, up, and home to the raised hand; the other fingers stay raised.

Every knot is a configuration from the fingertip IK of the synthesis
(:class:`~multifinger.synthesis.ik.TipIK`) inside the platform's joint limits,
accepted when its fingertip is within :data:`REACH_TOLERANCE` of the target.
The finger links' contacts with the cube are simulated (the plant's link
contacts), so a link that touches the cube shows in the run.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from multifinger.rrc.robot import DEFAULT_ROBOT, check_robot
from multifinger.rrc.task import CUBE_EDGE, Pose

#: Largest angle between the push direction and the pushed face's inward normal [rad].
PUSH_CONE = 0.35
#: Height of the fingertip centre above the floor during the push [m].
PUSH_HEIGHT = 0.025
#: Height of the fingertip centres while they move over the arena [m] (cube top + 30 mm).
TRANSIT_HEIGHT = CUBE_EDGE + 0.03
#: Distance of the pre-push fingertip (centre) from its contact position, behind the face [m].
BACKOFF = 0.02
#: How far the reference leads the stroke's end [m] (the fingertip lags by force / stiffness).
PUSH_LEAD = 0.004
#: The fingertip's reference goes this deep into the face when it touches [m].
PRESS_DEPTH = 0.002
#: Length of one quasi-static stroke step [m].
STROKE_STEP = 0.02
#: Shortest stroke worth a push [m].
MIN_STROKE = 0.01
#: A push must bring the cube's centre at least this much closer to its target [m].
MIN_PROGRESS = 0.005
#: A knot is reachable when the fingertip IK ends this close to its target [m].
REACH_TOLERANCE = 1.5e-3
#: Closest a finger link's capsule may come to the cube on a push's path [m] (the
#: plant simulates the links' contacts: a link landing on the cube tips it).
LINK_CLEARANCE = 0.001
#: How far the pushing finger's distal capsule may reach into the cube on the way down
#: to the pre-push point and up after the back-off [m] (its capsule is fatter than the
#: link's mesh; on the touch, the stroke and the back-off it may touch freely). Pushes
#: whose capsule reached 6-9 mm in slid the cube as planned (level 1 and 2, seed 0);
#: one at 24 mm (level 1, trial 5) landed on the cube and tipped it by 20 deg.
DISTAL_OVERLAP = 0.01
#: Configurations checked per joint move for the links' clearance.
PATH_SAMPLES = 6
#: Raise of each fingertip above the platform's initial pose [m] (the raised hand).
RAISE = 0.05
#: Joint gains of a push stage [1/s^2, 1/s]: critically damped at 50 rad/s, so the
#: fingertip is a 60-250 N/m spring (the grasp's default 100 1/s^2 gives 2-10 N/m,
#: which would lag the 0.46 N push by centimetres).
PUSH_GAINS = {"kp": 2500.0, "kv": 100.0}
#: Durations [s]: to above the pre-push point, down to it, onto the face, per stroke
#: step, back off, up, home, and the settle at the end of the stage.
TIMING = {
    "transit": 0.6,
    "descend": 0.4,
    "touch": 0.3,
    "step": 0.2,
    "backoff": 0.3,
    "rise": 0.3,
    "home": 0.5,
    "settle": 0.3,
}
#: The platform's initial joint angles per finger [rad].
INITIAL_JOINTS = (0.0, 0.9, -1.7)


@functools.lru_cache(maxsize=2)
def _tools(robot: str = DEFAULT_ROBOT) -> tuple[Any, Any]:
    """``robot``'s hand model and a fingertip IK (built once per process)."""
    from multifinger.rrc.plan import _scenario_document
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.ik import TipIK

    pose = Pose((0.0, 0.0, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0))
    doc = _scenario_document(pose, 8.0, check_robot(robot))
    sc = scenario_from_dict({**doc, "q0": [0.0] * 9, "reference": {"type": "step", "final": 0}})
    hand = sc.plant()
    return hand, TipIK(hand)


@functools.lru_cache(maxsize=2)
def _cube_and_links(robot: str = DEFAULT_ROBOT) -> tuple[Any, Any]:
    """The cube's body and the hand's link capsules (those the push stages simulate)."""
    from multifinger.rrc.plan import _scenario_document
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.simulation.link_contacts import LinkContacts

    hand, _ = _tools(robot)
    doc = _scenario_document(Pose((0.0, 0.0, CUBE_EDGE / 2), (0.0, 0.0, 0.0, 1.0)), 8.0, robot)
    sc = scenario_from_dict({**doc, "q0": [0.0] * 9, "reference": {"type": "step", "final": 0}})
    assert sc.object is not None
    return sc.object.body(), LinkContacts.of(hand)


def _link_contacts(
    q: np.ndarray, centre: np.ndarray, rotation: np.ndarray, robot: str = DEFAULT_ROBOT
) -> tuple[np.ndarray, np.ndarray]:
    """Each link capsule's penetration into the cube [m] and the cube's outward normal there."""
    hand, _ = _tools(robot)
    body, links = _cube_and_links(robot)
    return links.contacts(hand, q, body, centre, rotation)


def _path_clear(
    q_from: np.ndarray,
    q_to: np.ndarray,
    rotation: np.ndarray,
    centre_from: np.ndarray,
    centre_to: np.ndarray,
    pushing_link: list[int] | None = None,
    overlap: float = math.inf,
    robot: str = DEFAULT_ROBOT,
) -> bool:
    """True if no link capsule comes within :data:`LINK_CLEARANCE` of the cube on a move.

    The move is the joint-space segment ``q_from`` -> ``q_to`` (a minimum-jerk
    joint move follows it), sampled at :data:`PATH_SAMPLES` points; the cube
    (orientation ``rotation``) goes from ``centre_from`` to ``centre_to`` along
    it. ``pushing_link`` (indices of the capsules: the pushing finger's
    distal link, :func:`_distal_links`, whose capsule is fatter than the link:
    it meets the face a few mm before the fingertip does) may reach
    ``overlap`` into the cube [m] (default: touch freely, as it does when it
    pushes).
    """
    hand, _ = _tools(robot)
    body, links = _cube_and_links(robot)
    for j in range(1, PATH_SAMPLES + 1):
        f = j / PATH_SAMPLES
        depth = links.penetration(
            hand,
            q_from + f * (q_to - q_from),
            body,
            centre_from + f * (centre_to - centre_from),
            rotation,
        )
        if pushing_link is not None:
            if depth[pushing_link].max() > overlap:
                return False
            depth[pushing_link] = -np.inf
        if depth.max() > -LINK_CLEARANCE:
            return False
    return True


@functools.lru_cache(maxsize=8)
def _distal_links(finger: int, robot: str = DEFAULT_ROBOT) -> list[int]:
    """Indices of the link capsules on ``finger``'s fingertip joint (its distal link).

    The Edu has one there (the lower link), the Pro two (the lower link and
    the stem of its tip, which the URDF gives a mesh of its own).
    """
    hand, _ = _tools(robot)
    _, links = _cube_and_links(robot)
    joint = hand.model.frames[hand.tip_frame_ids[finger]].parentJoint
    return [i for i, j in enumerate(links.table[:, 0]) if int(j) == joint]


def _seek(
    q: np.ndarray, finger: int, target: np.ndarray, robot: str = DEFAULT_ROBOT
) -> tuple[np.ndarray, float]:
    """IK of one fingertip to ``target`` from ``q``: (configuration, miss [m])."""
    _, ik = _tools(robot)
    q1 = ik.seek(q, [finger], target[None, :], iterations=80, tolerance=2e-4)
    return q1, float(np.linalg.norm(ik.tip_centers(q1)[finger] - target))


@functools.lru_cache(maxsize=2)
def _raised(robot: str) -> tuple[float, ...]:
    q = np.array(INITIAL_JOINTS * 3)
    _, ik = _tools(robot)
    tips = ik.tip_centers(q)
    for k in range(3):
        q, miss = _seek(q, k, tips[k] + np.array([0.0, 0.0, RAISE]), robot)
        if miss > REACH_TOLERANCE:  # pragma: no cover - a property of the platform's model
            raise RuntimeError(f"finger {k} cannot rise {RAISE} m above the initial pose")
    return tuple(float(f"{x:.7g}") for x in q)


def raised_configuration(robot: str = DEFAULT_ROBOT) -> np.ndarray:
    """The raised hand [rad]: each fingertip :data:`RAISE` above the platform's initial pose.

    Derived by the fingertip IK from the initial pose (0, 0.9, -1.7) rad per
    finger. Its fingertips (centres 129 mm above the floor on the Pro, 122 mm
    on the Edu) clear the cube's top face (65 mm) wherever the cube is; every
    stage of a plan starts and ends there.

    Args:
        robot: ``"pro"`` or ``"edu"`` (:mod:`multifinger.rrc.robot`).
    """
    return np.array(_raised(check_robot(robot)))


def fingertip_centers(q: np.ndarray, robot: str = DEFAULT_ROBOT) -> np.ndarray:
    """Fingertip centres of ``robot`` at ``q`` in the platform frame, (3, 3) [m]."""
    _, ik = _tools(robot)
    return ik.tip_centers(np.asarray(q, dtype=float))


def robot_tip_radius(robot: str = DEFAULT_ROBOT) -> float:
    """``robot``'s fingertip radius [m] (the Pro's 10 mm, the Edu's 9.5 mm)."""
    hand, _ = _tools(robot)
    return float(hand.tip_radii[0])


def side_normals(pose: Pose) -> np.ndarray:
    """Outward normals of the cube's four vertical faces (rows), unit, horizontal."""
    axes = pose.rotation.as_matrix().T  # rows: the cube's axes in the platform frame
    out = []
    for a in axes:
        if abs(a[2]) < 0.5:
            h = np.array([a[0], a[1], 0.0])
            h /= np.linalg.norm(h)
            out += [h, -h]
    return np.array(out)


@dataclass(frozen=True)
class Push:
    """A planned push (all vectors in the platform frame).

    Attributes:
        finger: The pushing finger (0-based).
        normal: Outward normal of the pushed face (unit, horizontal).
        direction: Push direction (unit, horizontal).
        contact: Fingertip centre when it touches the face [m].
        stroke: Planned stroke, without the lead [m].
        wanted: The displacement's length asked for [m].
        times: Arrival time of each knot from the stage's start [s].
        knots: Joint configurations [rad].
        phases: Name of the move ending at each knot.
    """

    finger: int
    normal: tuple[float, float, float]
    direction: tuple[float, float, float]
    contact: tuple[float, float, float]
    stroke: float
    wanted: float
    times: tuple[float, ...]
    knots: tuple[tuple[float, ...], ...]
    phases: tuple[str, ...]

    @property
    def duration(self) -> float:
        """Length of the push stage, its final settle included [s]."""
        return self.times[-1] + TIMING["settle"]

    def as_dict(self) -> dict[str, Any]:
        """The push's description for a plan file (no joint knots: those are the scenario's)."""
        return {
            "finger": self.finger,
            "face_normal": list(self.normal),
            "direction": list(self.direction),
            "contact": list(self.contact),
            "stroke_m": self.stroke,
            "wanted_m": self.wanted,
            "phases": [
                {"name": n, "until_s": t} for n, t in zip(self.phases, self.times, strict=True)
            ],
        }


def push_direction(pose: Pose, displacement: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(normal, direction, stroke)`` of the push that best moves the cube by ``displacement``.

    Args:
        pose: The cube's pose (resting on a face).
        displacement: Wanted horizontal displacement (2 or 3 components; z ignored) [m].

    Returns:
        The pushed face's outward normal, the push direction (within
        :data:`PUSH_CONE` of the inward normal, as close to the displacement
        as that allows) and the stroke: the displacement's projection on it [m].
    """
    u = np.array([displacement[0], displacement[1], 0.0])
    dist = float(np.linalg.norm(u))
    if dist == 0.0:
        raise ValueError("a push needs a non-zero displacement")
    u /= dist
    normals = side_normals(pose)
    n = normals[int(np.argmin(normals @ u))]
    inward = -n
    angle = math.acos(max(-1.0, min(1.0, float(inward @ u))))
    if angle <= PUSH_CONE:
        d = u
    else:  # turn the inward normal towards u by PUSH_CONE, about the vertical
        sign = 1.0 if float(np.cross(inward, u)[2]) >= 0.0 else -1.0
        c, s = math.cos(sign * PUSH_CONE), math.sin(sign * PUSH_CONE)
        d = np.array([c * inward[0] - s * inward[1], s * inward[0] + c * inward[1], 0.0])
    return n, d, dist * float(d @ u)


def _directions(pose: Pose, displacement: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Candidate pushes ``(normal, direction, stroke)`` towards ``displacement``, best guess first.

    First :func:`push_direction`'s (the face most opposite the displacement,
    within :data:`PUSH_CONE`); then, for every vertical face whose inward
    normal makes less than 90 deg with the displacement, most opposite
    first: the push straight along its inward normal, and (if that is more
    than :data:`PUSH_CONE` off) the normal turned towards the displacement
    by :data:`PUSH_CONE`. Each stroke is the displacement's projection on
    the direction [m].
    """
    u = np.array([displacement[0], displacement[1], 0.0])
    dist = float(np.linalg.norm(u))
    u /= dist
    out = [push_direction(pose, displacement)]
    normals = side_normals(pose)
    for i in np.argsort(normals @ u, kind="stable"):
        n = normals[i]
        inward = -n
        c = float(inward @ u)
        if c <= 1e-9:
            continue
        dirs = [inward]
        if math.acos(min(1.0, c)) > PUSH_CONE:
            sign = 1.0 if float(np.cross(inward, u)[2]) >= 0.0 else -1.0
            cs, sn = math.cos(sign * PUSH_CONE), math.sin(sign * PUSH_CONE)
            dirs.append(
                np.array([cs * inward[0] - sn * inward[1], sn * inward[0] + cs * inward[1], 0.0])
            )
        for d in dirs:
            if not any(np.allclose(n, m) and np.allclose(d, e) for m, e, _ in out):
                out.append((n, d, dist * float(d @ u)))
    return out


def _finger_push(
    k: int,
    pose: Pose,
    contact: np.ndarray,
    n: np.ndarray,
    d: np.ndarray,
    along: list[float],
    robot: str = DEFAULT_ROBOT,
) -> tuple[float, list[np.ndarray], list[str]] | None:
    """Finger ``k``'s knots for a push from ``contact`` along ``d``: (stroke, knots, names).

    The longest stroke of ``along`` (less the lead) whose knots, and whose
    back-off and rise after it, are reachable, and whose moves keep every
    link capsule clear of the cube (:func:`_path_clear`; the pushing
    finger's distal link may reach :data:`DISTAL_OVERLAP` into it on the
    descent and the rise, and touch it from the touch to the back-off); None
    if none reaches :data:`MIN_STROKE`.
    """
    rotation = pose.rotation.as_matrix()
    centre = np.array(pose.position, dtype=float)
    distal = _distal_links(k, robot)
    pre = contact + BACKOFF * n
    above = np.array([pre[0], pre[1], TRANSIT_HEIGHT])
    home = raised_configuration(robot)
    q, knots, names = home, [], []
    start = contact - PRESS_DEPTH * n

    def leg(q, target, cube_from, cube_to, link=None, overlap=math.inf):
        """The move to ``target`` [m] if reachable and clear of the cube, else None."""
        q1, miss = _seek(q, k, target, robot)
        clear = miss <= REACH_TOLERANCE and _path_clear(
            q, q1, rotation, cube_from, cube_to, link, overlap, robot
        )
        return q1 if clear else None

    for name, target in (("transit", above), ("descend", pre), ("touch", start)):
        link = None if name == "transit" else distal
        q1 = leg(q, target, centre, centre, link, DISTAL_OVERLAP if name == "descend" else math.inf)
        if q1 is None:
            return None
        q = q1
        knots.append(q)
        names.append(name)
    strokes: list[tuple[float, np.ndarray]] = []
    moved = lambda s: centre + max(0.0, s - PUSH_LEAD) * d  # noqa: E731 - the cube, pushed by s
    previous = 0.0
    for s in along:
        q1 = leg(q, start + s * d, moved(previous), moved(s), distal)
        if q1 is None:
            break
        q, previous = q1, s
        strokes.append((s, q))
    # the longest stroke whose back-off, rise and way home are clear and reachable
    for j in range(len(strokes), 0, -1):
        reached, q = strokes[j - 1]
        if reached - PUSH_LEAD < MIN_STROKE:
            return None
        end = start + reached * d
        cube = moved(reached)
        tail, tail_names = [], []
        for name, target in (
            ("backoff", end + BACKOFF * n - 0.002 * d),
            ("rise", np.array([end[0] + BACKOFF * n[0], end[1] + BACKOFF * n[1], TRANSIT_HEIGHT])),
        ):
            q1 = leg(
                q, target, cube, cube, distal, math.inf if name == "backoff" else DISTAL_OVERLAP
            )
            if q1 is None:
                break
            q = q1
            tail.append(q)
            tail_names.append(name)
        else:
            if not _path_clear(q, home, rotation, cube, cube, robot=robot):
                continue
            return (
                reached - PUSH_LEAD,
                [*knots, *(qs for _, qs in strokes[:j]), *tail, home],
                [*names, *["stroke"] * j, *tail_names, "home"],
            )
    return None


def plan_push(
    pose: Pose,
    target_xy: np.ndarray,
    tip_radius: float | None = None,
    time_scale: float = 1.0,
    robot: str = DEFAULT_ROBOT,
) -> Push | None:
    """A push of the cube at ``pose`` towards ``target_xy``, or None if no finger can.

    The candidates of :func:`_directions` are tried in order, each with every
    finger (:func:`_finger_push`: the longest reachable stroke, a shorter
    one if the finger cannot back off and rise after the longest). The first
    candidate's push is taken when a finger strokes its whole length;
    otherwise the push that brings the cube's centre closest to the target
    (among equals the earliest candidate, then the lowest finger index),
    if it gets at least :data:`MIN_PROGRESS` closer.

    Args:
        pose: The cube's pose (on the floor).
        target_xy: Where its centre should go [m] (x, y).
        tip_radius: Fingertip radius [m] (default the robot's, :func:`robot_tip_radius`).
        time_scale: Factor on every duration of :data:`TIMING` (> 0).
        robot: ``"pro"`` or ``"edu"`` (:mod:`multifinger.rrc.robot`).

    Returns:
        The push, or None if no candidate gets the cube :data:`MIN_PROGRESS` closer.
    """
    robot = check_robot(robot)
    radius = robot_tip_radius(robot) if tip_radius is None else float(tip_radius)
    p = np.array(pose.position, dtype=float)
    target = np.asarray(target_xy, dtype=float)
    gap = float(np.linalg.norm(target - p[:2]))
    best: tuple[float, int, np.ndarray, np.ndarray, np.ndarray, float, float, list, list] | None
    best = None
    for ci, (n, d, stroke) in enumerate(_directions(pose, target - p[:2])):
        # the line through the centre along -d leaves the pushed face (plane n.x = a/2) here
        face = p + (CUBE_EDGE / 2) / float(-(n @ d)) * (-d)
        contact = np.array([face[0], face[1], PUSH_HEIGHT]) + radius * n
        steps = max(1, math.ceil((stroke + PUSH_LEAD) / STROKE_STEP))
        along = [(stroke + PUSH_LEAD) * (j + 1) / steps for j in range(steps)]
        full = False
        for k in range(3):
            found = _finger_push(k, pose, contact, n, d, along, robot)
            if found is None:
                continue
            stroke_k, knots, names = found
            progress = gap - float(np.linalg.norm(target - (p[:2] + stroke_k * d[:2])))
            if best is None or progress > best[0] + 1e-9:
                best = (progress, k, n, d, contact, stroke_k, stroke, knots, names)
            if ci == 0 and stroke_k >= stroke - 1e-9:
                full = True
                break
        if full:
            break
    if best is None or best[0] < MIN_PROGRESS:
        return None
    progress, k, n, d, contact, stroke_k, wanted, knots, names = best
    durations = [TIMING["step" if nm == "stroke" else nm] * time_scale for nm in names]
    times = list(np.cumsum(durations))
    r7 = lambda xs: tuple(float(f"{x:.7g}") for x in xs)  # noqa: E731 - the plan file's digits
    return Push(
        finger=k,
        normal=r7(n),
        direction=r7(d),
        contact=r7(contact),
        stroke=float(f"{stroke_k:.7g}"),
        wanted=float(f"{wanted:.7g}"),
        times=r7(times),
        knots=tuple(r7(q) for q in knots),
        phases=tuple(names),
    )
