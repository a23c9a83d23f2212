r"""Turning the cube on the floor: the level-4 rotation split into tips, a yaw and a tilt.

A single TriFinger grasp turns the cube by a median 0.84 rad about the axis a
level-4 goal needs, while the goals ask for a median 2.26 rad
(docs/manipulation.md). The 2020 teams turned the cube on the floor first:
they tipped it over a bottom edge to change the face that is up and yawed it
by repeated regrasps, then lifted it and made the last partial turn in the
air. This module plans that.

**The decomposition** (:func:`decompose`). With :math:`R_0` the cube's
orientation now and :math:`R_g` the goal's (body to platform),

.. math::
    R_g = R_{air}\,R_z(\psi)\,T_k \cdots T_1\,R_0,

* the **up face**: the body axis :math:`b` (one of :math:`\pm x, \pm y, \pm z`)
  that the goal turns nearest to the vertical, :math:`\max_b (R_g b)_z`;
* the **tips** :math:`T_i`: 90° turns about horizontal axes (the cube rolling
  over a bottom edge), each bringing a side face up: none if :math:`b` is up
  already, one if :math:`b` is a side face now, two if it is the bottom face
  (the fewest: a 90° tip about a horizontal edge takes the up face to a
  side face, never to the bottom);
* the **yaw** :math:`\psi \in (-\pi, \pi]` about the vertical, once :math:`b`
  is up;
* the **in-air residual** :math:`R_{air} = R_g\,(R_z(\psi)\,T\,R_0)^{-1}`:
  the tilt from :math:`b` vertical to the goal's :math:`R_g b`, at most
  :math:`\arccos(1/\sqrt 3)` = 54.7° for a cube resting on a face (the goal's
  best face is that close to the vertical), made by the last grasp.

The composition is exact by construction (the residual takes up whatever
the tips and the yaw leave, a cube slightly off its face included).
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger.exceptions import SpecError
from multifinger.rrc.task import CUBE_EDGE, Pose

log = logging.getLogger(__name__)

#: The cube's body axes by index: +x, -x, +y, -y, +z, -z.
BODY_AXES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
)
#: Names of :data:`BODY_AXES`.
AXIS_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
#: Largest in-air residual for a cube resting on a face [rad]: arccos(1/sqrt(3)).
MAX_RESIDUAL = math.acos(1.0 / math.sqrt(3.0))

_UP = np.array([0.0, 0.0, 1.0])


def _rotation(r: Rotation | Pose) -> Rotation:
    if isinstance(r, Pose):
        return r.rotation
    if isinstance(r, Rotation) and r.single:
        return r
    raise SpecError("rotation", r, "must be a single scipy Rotation or a Pose")


def up_axis(rotation: Rotation | Pose) -> int:
    """Index into :data:`BODY_AXES` of the body axis nearest the vertical under ``rotation``."""
    world = _rotation(rotation).apply(BODY_AXES)
    return int(np.argmax(world[:, 2]))


def tip_rotation(rotation: Rotation | Pose, face: int) -> Rotation:
    r"""The 90° tip that brings body axis ``face`` (a side face now) up, a world rotation.

    The cube rolls over the bottom edge on the side opposite the face:
    about the horizontal axis :math:`w = \hat v \times \hat z`, with
    :math:`\hat v` the face's outward normal made horizontal, by +90°
    (:math:`\hat v \mapsto \hat z`).

    Raises:
        SpecError: ``face`` is the up or the bottom face (no 90° tip brings it up).
    """
    r = _rotation(rotation)
    v = r.apply(BODY_AXES[face])
    h = np.array([v[0], v[1], 0.0])
    norm = float(np.linalg.norm(h))
    if norm < 0.5:
        raise SpecError(
            "face",
            AXIS_NAMES[face],
            "must be a side face (horizontal normal): the up and bottom faces need 0 or 2 tips",
        )
    h /= norm
    w = np.cross(h, _UP)
    return Rotation.from_rotvec(w * (math.pi / 2))


@dataclass(frozen=True)
class TurnDecomposition:
    r"""A goal rotation split as :math:`R_g = R_{air} R_z(\psi) T_k \cdots T_1 R_0`.

    Attributes:
        up_face: Index into :data:`BODY_AXES` of the face the goal wants up.
        start_face: The face up now.
        tips: The tips :math:`T_1, \dots, T_k` in order, world rotations of 90°
            about horizontal axes (k = 0, 1 or 2).
        yaw: :math:`\psi` about the vertical [rad], in (-pi, pi].
        residual: :math:`R_{air}`, the in-air turn of the last grasp (world).
    """

    up_face: int
    start_face: int
    tips: tuple[Rotation, ...]
    yaw: float
    residual: Rotation

    @property
    def n_tips(self) -> int:
        """Number of 90° tips."""
        return len(self.tips)

    def floor_rotation(self) -> Rotation:
        r""":math:`R_z(\psi) T_k \cdots T_1`: everything done on the floor (world)."""
        out = Rotation.identity()
        for t in self.tips:
            out = t * out
        return Rotation.from_euler("z", self.yaw) * out

    def compose(self, initial: Rotation | Pose) -> Rotation:
        r""":math:`R_{air} R_z(\psi) T R_0`: the goal's orientation, recomposed."""
        return self.residual * self.floor_rotation() * _rotation(initial)

    def as_dict(self) -> dict[str, object]:
        """JSON form (faces by name, tips as rotation vectors [rad])."""
        return {
            "up_face": AXIS_NAMES[self.up_face],
            "start_face": AXIS_NAMES[self.start_face],
            "tips_rotvec": [[float(x) for x in t.as_rotvec()] for t in self.tips],
            "yaw_rad": float(self.yaw),
            "residual_rotvec": [float(x) for x in self.residual.as_rotvec()],
            "residual_rad": float(self.residual.magnitude()),
        }


def _align(v: np.ndarray) -> Rotation:
    """The smallest rotation taking the unit vector ``v`` (within 90 deg of up) to the vertical."""
    axis = np.cross(v, _UP)
    s = float(np.linalg.norm(axis))
    if s < 1e-15:
        return Rotation.identity()
    return Rotation.from_rotvec(axis / s * math.atan2(s, float(v @ _UP)))


def yaw_of(rotation: Rotation) -> float:
    """The angle about the vertical of a rotation that (nearly) keeps the vertical [rad]."""
    m = rotation.as_matrix()
    return math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])


def decompose(
    initial: Rotation | Pose, goal: Rotation | Pose, *, via: int | None = None
) -> TurnDecomposition:
    """Split the turn from ``initial`` to ``goal`` into tips, a yaw and an in-air residual.

    Args:
        initial: The cube's orientation now (resting on a face).
        goal: The goal orientation.
        via: For two tips, the side face (index into :data:`BODY_AXES`) that
            comes up after the first (default: the first side face in
            :data:`BODY_AXES` order); ignored otherwise.

    Returns:
        The decomposition (module docstring); :meth:`TurnDecomposition.compose`
        of ``initial`` equals ``goal``.

    Raises:
        SpecError: ``via`` is not a side face of the cube now.
    """
    r0, rg = _rotation(initial), _rotation(goal)
    want = up_axis(rg)
    start = up_axis(r0)
    tips: list[Rotation] = []
    current = r0
    if want != start:
        if want == (start ^ 1):  # the bottom face: through a side face
            sides = [k for k in range(6) if k // 2 != start // 2]
            if via is None:
                via = sides[0]
            if via not in sides:
                raise SpecError(
                    "via",
                    via,
                    f"must be a side face now: one of {[AXIS_NAMES[k] for k in sides]}",
                )
            t = tip_rotation(current, via)
            tips.append(t)
            current = t * current
        t = tip_rotation(current, want)
        tips.append(t)
        current = t * current
    up_now = current.apply(BODY_AXES[want])
    tilt_now = _align(up_now)  # up_now -> vertical
    goal_floor = _align(rg.apply(BODY_AXES[want])) * rg  # the goal with its face b set level
    yaw = yaw_of(goal_floor * (tilt_now * current).inv())
    floor = Rotation.from_euler("z", yaw)
    residual = rg * (floor * current).inv()
    return TurnDecomposition(want, start, tuple(tips), float(yaw), residual)


__all__ = [
    "AXIS_NAMES",
    "BODY_AXES",
    "MAX_RESIDUAL",
    "TurnDecomposition",
    "decompose",
    "tip_rotation",
    "up_axis",
    "yaw_of",
]


# ---------------------------------------------------------------------------------------
# The regrasp stage: grasp on the floor, lift, turn, put down, let go, back off, rise
# ---------------------------------------------------------------------------------------

#: Lift of a floor yaw [m]: the bottom face clears the floor's friction.
YAW_LIFT = 0.004
#: Clearance of the cube's corners above the floor during a tip [m] (its centre then
#: at a/sqrt(2) + this: the corners sweep a circle of radius a/sqrt(2) about the axis).
TIP_CLEARANCE = 0.006
#: Fraction of a grasp's quasi-static rotation range a regrasp turns.
TURN_MARGIN = 0.9
#: Shortest turn worth a floor-yaw stage [rad] (15 deg).
MIN_YAW_STEP = math.radians(15.0)
#: A yaw remainder this small is left to the last grasp's in-air turn [rad] (10 deg).
YAW_TOLERANCE = math.radians(10.0)
#: Distance the fingertips back off along the faces' normals after letting go [m]: on
#: the un-turn their centres stay >= a/2 + r + this from the turn's axis, clear of the
#: cube's vertical edges (a/sqrt(2) + r) by 11 mm for a yaw.
RETREAT = 0.025
#: Lowest fingertip centre above the floor while a tip's fingers turn back [m].
FLOOR_MARGIN = 0.003
#: Most grasps tried per regrasp stage (synthesis seeds / finger-to-face assignments).
MAX_GRASPS = 6
#: Nominal durations of a regrasp stage [s]; ``release`` is the force ramp onto the
#: floor, ``unturn`` the fingers' way back about the cube (the object target turned
#: back with the fingers away), ``settle`` the rest at the end.
REGRASP_TIMING = {
    "transit": 0.4,
    "descend": 0.3,
    "approach": 0.6,
    "settle_grasp": 0.2,
    "lift": 0.3,
    "turn": 1.0,
    "lower": 0.3,
    "release": 0.3,
    "backoff": 0.25,
    "away": 0.4,
    "unturn": 0.6,
    "rise": 0.4,
    "home": 0.4,
    "settle": 0.2,
}
#: The turn's peak rate is 15 theta / (8 T): 1.6 rad/s for a 90 deg tip in 1.0 s.

#: The kinds of regrasp stage.
_KINDS = ("yaw", "tip")


@dataclass(frozen=True)
class Regrasp:
    """A planned regrasp stage (all vectors in the platform frame).

    Attributes:
        kind: ``"yaw"`` (about the vertical) or ``"tip"`` (90 deg about a
            horizontal axis through the centre).
        fingers: Fingers of the grasp (0-based).
        axis: Unit turn axis (world).
        angle: The planned turn [rad] (about ``axis``; > 0).
        wanted: The turn asked for [rad].
        reachable: The grasp's quasi-static range about ``axis`` [rad].
        limit: What ends that range (:data:`~multifinger.control.rotation_range.STOP_REASONS`).
        lift: Height the cube is raised by before it turns [m].
        times: End of each phase from the stage's start [s].
        document: The stage's scenario document.
    """

    kind: str
    fingers: tuple[int, ...]
    axis: tuple[float, float, float]
    angle: float
    wanted: float
    reachable: float
    limit: str
    lift: float
    times: dict[str, float]
    document: dict[str, Any]

    @property
    def duration(self) -> float:
        """Length of the stage [s]."""
        return float(self.document["duration"])

    @property
    def rotation(self) -> Rotation:
        """The planned turn (world)."""
        return Rotation.from_rotvec(np.asarray(self.axis) * self.angle)

    def as_dict(self) -> dict[str, Any]:
        """The regrasp's description for a plan file (the knots are the scenario's)."""
        return {
            "kind": self.kind,
            "fingers": list(self.fingers),
            "axis": list(self.axis),
            "angle_rad": self.angle,
            "wanted_rad": self.wanted,
            "reachable_rad": self.reachable,
            "limit": self.limit,
            "lift_m": self.lift,
            "phases": [{"name": n, "until_s": t} for n, t in self.times.items()],
        }


def _bare_document(pose: Pose, hand: str, duration: float) -> dict[str, Any]:
    """The platform's physics for a stage on ``hand`` (no reference, no waypoints yet)."""
    from multifinger.rrc.plan import _scenario_document

    doc = _scenario_document(pose, duration)
    doc["hand"] = hand
    doc["description"] = f"a {hand} move-cube regrasp stage (multifinger rrc)"
    return doc


@functools.lru_cache(maxsize=4)
def _hand_tools(hand: str) -> tuple[Any, Any]:
    """The hand model of ``hand`` and its fingertip IK (once per process)."""
    from multifinger.model import resolve_hand
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.ik import TipIK

    doc = _bare_document(Pose((0.0, 0.0, CUBE_EDGE / 2)), hand, 8.0)
    nq = resolve_hand(hand).nq
    sc = scenario_from_dict({**doc, "q0": [0.0] * nq, "reference": {"type": "step", "final": 0}})
    model = sc.plant()
    return model, TipIK(model)


def raised(hand: str) -> np.ndarray:
    """The raised hand every stage starts and ends at [rad].

    The robot's :func:`multifinger.rrc.push.raised_configuration`, ``hand``
    being a robot's named hand (:data:`multifinger.rrc.robot.HANDS`).

    Raises:
        SpecError: If ``hand`` is not the named hand of a move-cube robot.
    """
    from multifinger.rrc import push
    from multifinger.rrc.robot import HANDS

    robots = {name: robot for robot, name in HANDS.items()}
    if hand not in robots:
        raise SpecError("hand", hand, f"must be one of {sorted(robots)} (a move-cube robot)")
    return np.asarray(push.raised_configuration(robots[hand]), dtype=float)


def _seek(hand: str, q: np.ndarray, targets: dict[int, np.ndarray]) -> tuple[np.ndarray, float]:
    """The fingertip IK of ``targets`` (finger -> point [m]) from ``q``: (q, largest miss [m])."""
    _, ik = _hand_tools(hand)
    fingers = sorted(targets)
    pts = np.array([targets[k] for k in fingers])
    q1 = ik.seek(q, fingers, pts, iterations=80, tolerance=2e-4)
    miss = np.linalg.norm(ik.tip_centers(q1)[fingers] - pts, axis=1)
    return q1, float(miss.max())


def tip_centers(hand: str, q: np.ndarray) -> np.ndarray:
    """Fingertip centres of ``hand`` at ``q`` (n_fingers, 3) [m]."""
    _, ik = _hand_tools(hand)
    return ik.tip_centers(np.asarray(q, dtype=float))


def _timeline(scale: float, kind: str) -> dict[str, float]:
    """End of each phase of :data:`REGRASP_TIMING` times ``scale``, from the stage's start [s].

    A yaw turns back at the floor: its ``away`` phase takes no time.
    """
    t, out = 0.0, {}
    for name, d in REGRASP_TIMING.items():
        t += 0.0 if (kind == "yaw" and name == "away") else d * scale
        out[name] = round(t, 4)
    return out


def _lift_height(kind: str) -> float:
    """How far a regrasp raises the cube before it turns [m]."""
    if kind == "yaw":
        return YAW_LIFT
    return CUBE_EDGE / math.sqrt(2.0) + TIP_CLEARANCE - CUBE_EDGE / 2.0


def _above(hand: str, q: np.ndarray, height: float) -> np.ndarray:
    """``q`` with every fingertip below ``height`` raised to it (as far as its limits allow)."""
    tips = tip_centers(hand, q)
    low = {k: np.array([p[0], p[1], height]) for k, p in enumerate(tips) if p[2] < height}
    return _seek(hand, q, low)[0] if low else np.asarray(q, dtype=float)


def _waypoint(t0: float, t1: float, position: Any, orientation: Any = None) -> dict[str, Any]:
    # on a 0.1 ms grid and 0.1 ms short, as the grasp stage's (plan._waypoints)
    wp = {"time": round(t1, 4), "duration": round(t1 - t0, 4) - 1e-4}
    wp["position"] = [float(x) for x in position]
    if orientation is not None:
        wp["orientation"] = [float(x) for x in orientation]
    return wp


def _retreat(hand: str, grasp: Any) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """The backed-off configuration (start frame) and its fingertip centres per used finger."""
    q = np.asarray(grasp.q, dtype=float)
    tips = tip_centers(hand, q)
    out = {k: tips[k] - RETREAT * grasp.normals[i] for i, k in enumerate(grasp.fingers)}
    back, _ = _seek(hand, q, out)
    return back, out


def _away_height(pose: Pose, grasp: Any, kind: str, out: dict[int, np.ndarray]) -> float:
    """How high the object target goes before it turns back, with the fingers riding on it [m].

    A yaw turns back about the vertical: the backed-off fingertips keep
    their height and stay :data:`RETREAT` + r off the cube's faces, clear of
    its vertical edges (0). A tip turns back about a horizontal axis: the
    fingertips circle the target's centre at their levers' length, so the
    target first rises until that circle is above the cube's top by
    :data:`FLOOR_MARGIN` + r.
    """
    if kind == "yaw":
        return 0.0
    p0 = np.array(pose.position, dtype=float)
    reach = max(float(np.linalg.norm(x - p0)) for x in out.values())
    radius = float(np.max(grasp.tip_radii))
    return CUBE_EDGE - p0[2] + radius + FLOOR_MARGIN + reach


def _stage_document(
    doc: dict[str, Any],
    pose: Pose,
    grasp: Any,
    times: dict[str, float],
    lift: float,
    turn: Rotation | None,
    hand: str,
    kind: str = "yaw",
) -> dict[str, Any] | None:
    """The regrasp stage's scenario document (module docstring), or None if a knot is out of reach.

    ``turn`` None: only the approach and the lift (for the range sweep).
    After the fingers let go, the grasp still moves their references with
    the object's target, so the target is brought back to the start pose
    with the fingers away from the cube: they back off along the faces'
    normals, the target rises by :func:`_away_height` (the fingertips with
    it), turns back, and comes down while the joint plan raises the
    fingertips by as much (they stay up); then the hand goes home.
    """
    from multifinger.rrc.benchmark import rounded
    from multifinger.rrc.push import TRANSIT_HEIGHT

    p0 = np.array(pose.position, dtype=float)
    lifted = p0 + np.array([0.0, 0.0, lift])
    home = raised(hand)
    q = np.asarray(grasp.q, dtype=float)
    pre = np.asarray(grasp.q_pregrasp, dtype=float)
    wps = [_waypoint(times["settle_grasp"], times["lift"], lifted)]
    knots = [_above(hand, pre, TRANSIT_HEIGHT), pre, q]
    ends = [times["transit"], times["descend"], times["approach"]]
    phases = []
    if turn is not None:
        back, out = _retreat(hand, grasp)
        up = _away_height(pose, grasp, kind, out)
        start_q = pose.rotation.as_quat()
        wps += [
            _waypoint(times["lift"], times["turn"], lifted, (turn * pose.rotation).as_quat()),
            _waypoint(times["turn"], times["lower"], p0),
        ]
        if up > 0.0:  # up, round, down, with the fingers riding on the target
            high = p0 + np.array([0.0, 0.0, up])
            wps += [
                _waypoint(times["backoff"], times["away"], high),
                _waypoint(times["away"], times["unturn"], high, start_q),
                _waypoint(times["unturn"], times["rise"], p0),
            ]
        else:  # round at the floor: the fingertips keep their height
            wps.append(_waypoint(times["backoff"], times["unturn"], p0, start_q))
        lifted_tips = {
            k: np.array([x[0], x[1], max(TRANSIT_HEIGHT, x[2] + up)]) for k, x in out.items()
        }
        rise, _ = _seek(hand, back, lifted_tips)
        # as far as the limits let them: the fingertips must clear the cube's top (and, on a
        # tip, stay that high as the target comes down while the plan raises them)
        low = min(float(tip_centers(hand, rise)[k][2]) for k in out)
        if low < CUBE_EDGE + float(np.max(grasp.tip_radii)) + FLOOR_MARGIN:
            log.info("a regrasp's fingertips rise to %.0f mm only (%.0f mm asked)", low * 1e3,
                     min(x[2] for x in lifted_tips.values()) * 1e3)  # fmt: skip
            return None
        knots += [q, back, back, rise, home]
        ends += [times["release"], times["backoff"], times["unturn"], times["rise"], times["home"]]
        phases = [
            {
                "time": round(times["lower"] + 1e-3, 4),
                "release": list(range(_hand_tools(hand)[0].n_fingers)),
                "ramp": round(times["release"] - times["lower"] - 2e-3, 4),
                "place": True,
            }
        ]
    grasp_section = {**doc["grasp"], "min_contacts": len(grasp.fingers), "waypoints": wps}
    if phases:
        grasp_section["phases"] = phases
    return rounded(
        {
            **doc,
            "duration": times["settle"],
            # as the grasp stage: the links' capsules are fatter than their meshes
            "contact": {**doc["contact"], "links": False},
            "q0": [float(x) for x in home],
            "reference": {
                "type": "joint_waypoints",
                "times": ends,
                "knots": [[float(x) for x in k] for k in knots],
            },
            "grasp": grasp_section,
        }
    )


def _grasps(
    kind: str, sc: Any, pose: Pose, turn: Rotation, lift: float, seed: int, hand: str
) -> Iterator[Any]:
    """Candidate grasps of the cube on the floor for a regrasp, best first (a generator).

    A yaw: the synthesis' best grasps whose fingertips follow the lift. A
    tip: one finger pinned to each side face but the one that ``turn``
    brings down onto the floor (every assignment of fingers to faces; the
    synthesis' own grasps use all four side faces). The regrasp then sweeps
    each one's rotation range about its axis.
    """
    from itertools import permutations

    from multifinger.exceptions import GraspNotFoundError
    from multifinger.rrc.plan import cube_synthesis_options
    from multifinger.synthesis import synthesize, synthesize_ranked

    model, _ = _hand_tools(hand)
    body = sc.object.body()
    common = cube_synthesis_options(sc, [np.array([0.0, 0.0, lift])], seed, raised(hand))
    if kind == "yaw":
        try:
            yield from synthesize_ranked(model, body, top=3, **common)
        except GraspNotFoundError as e:
            log.info("no yaw grasp: %s", " ".join(str(e).split()))
        return
    world = pose.rotation.apply(BODY_AXES)
    after = turn.apply(world)
    faces = [AXIS_NAMES[i] for i in range(6) if abs(world[i, 2]) < 0.5 and after[i, 2] > -0.5]
    n = model.n_fingers
    for pins in permutations(faces, n):
        try:
            yield synthesize(model, body, fingers=list(range(n)), contacts=list(pins), **common)
        except GraspNotFoundError as e:
            log.info("no tip grasp with %s: %s", pins, " ".join(str(e).split()))


def _lands_on_a_finger(grasp: Any, turn: Rotation) -> bool:
    """True if a contact's face ends facing the floor after ``turn`` (the finger under the cube)."""
    outward = turn.apply(-np.asarray(grasp.normals, dtype=float))
    return bool((outward[:, 2] < -0.7).any())


def plan_regrasp(
    pose: Pose,
    kind: str,
    axis: np.ndarray,
    wanted: float,
    *,
    hand: str = "trifingerpro",
    seed: int = 0,
    time_scale: float = 1.0,
) -> Regrasp | None:
    """A regrasp stage that turns the cube at ``pose`` about ``axis`` by up to ``wanted``.

    Args:
        pose: The cube's pose, resting on a face.
        kind: ``"yaw"``: about the vertical by as much of ``wanted`` as the
            grasp's rotation range allows (:data:`TURN_MARGIN` of it), at
            least :data:`MIN_YAW_STEP`; ``"tip"``: by ``wanted`` (90 deg) about
            a horizontal axis, or not at all.
        axis: Unit turn axis (world), through the cube's centre.
        wanted: The turn asked for [rad], > 0.
        hand: The hand's name (the scenario's ``hand``).
        seed: Seed of the grasp synthesis.
        time_scale: Factor on every duration of :data:`REGRASP_TIMING` (> 0).

    Returns:
        The stage, or None if no grasp turns the cube far enough.

    Raises:
        SpecError: A kind other than ``"yaw"`` and ``"tip"``, or a turn that is not > 0.
    """
    from multifinger.scenarios.grasp_range import grasp_rotation_range
    from multifinger.scenarios.toml_io import scenario_from_dict

    if kind not in _KINDS:
        raise SpecError("kind", kind, f"must be one of {', '.join(_KINDS)}")
    if not (isinstance(wanted, (int, float)) and math.isfinite(wanted) and wanted > 0.0):
        raise SpecError("wanted", wanted, "must be a turn > 0 [rad]")
    if not (math.isfinite(time_scale) and time_scale > 0.0):
        raise SpecError("time_scale", time_scale, "must be > 0")
    axis = np.asarray(axis, dtype=float) / float(np.linalg.norm(axis))
    times = _timeline(time_scale, kind)
    lift = _lift_height(kind)
    doc = _bare_document(pose, hand, times["settle"])
    bare = scenario_from_dict({**doc, "q0": [0.0] * len(raised(hand)),
                               "reference": {"type": "step", "final": 0}})  # fmt: skip
    best: tuple[float, Any, float, str, dict[str, Any]] | None = None
    for i, grasp in enumerate(
        _grasps(kind, bare, pose, Rotation.from_rotvec(axis * wanted), lift, seed, hand)
    ):
        if i >= MAX_GRASPS:
            break
        if kind == "tip" and _lands_on_a_finger(grasp, Rotation.from_rotvec(axis * wanted)):
            log.info("tip grasp %d: a contact's face would end on the floor", i)
            continue
        sweep_doc = _stage_document(doc, pose, grasp, times, lift, None, hand, kind)
        assert sweep_doc is not None  # (None only with a turn)
        swept = grasp_rotation_range(
            scenario_from_dict(sweep_doc), axis, at=times["lift"], max_angle=wanted
        )
        reach, limit = float(swept.positive.angle), swept.positive.reason
        angle = wanted if limit == "end of sweep" else TURN_MARGIN * reach
        if kind == "tip" and angle < wanted:
            log.info("tip grasp %d turns %.0f deg only (%s)", i, math.degrees(reach), limit)
            continue
        if best is not None and angle <= best[0] + 1e-9:
            continue
        document = _stage_document(
            doc, pose, grasp, times, lift, Rotation.from_rotvec(axis * angle), hand, kind
        )
        if document is None:
            continue
        best = (angle, grasp, reach, limit, document)
        if angle >= wanted:
            break
    if best is None or (kind == "yaw" and best[0] < min(MIN_YAW_STEP, wanted)):
        return None
    angle, grasp, reach, limit, document = best
    r7 = lambda xs: tuple(float(f"{x:.7g}") for x in xs)  # noqa: E731 - the plan file's digits
    return Regrasp(
        kind=kind,
        fingers=tuple(int(k) for k in grasp.fingers),
        axis=r7(axis),
        angle=float(f"{angle:.7g}"),
        wanted=float(f"{wanted:.7g}"),
        reachable=float(f"{reach:.7g}"),
        limit=limit,
        lift=float(f"{lift:.7g}"),
        times=dict(times),
        document=document,
    )


# ---------------------------------------------------------------------------------------
# The turn stages of a level-4 trial
# ---------------------------------------------------------------------------------------

#: Most regrasp stages (tips and yaws) per trial.
MAX_REGRASPS = 6
#: Slowest a regrasp stage may be sped up to fit the episode (factor on its durations).
MIN_TIME_SCALE = 0.6
#: Yaws tried before a tip that no grasp can make from where the cube lies [rad]: the
#: tip grasps exist only for some headings of the cube relative to the three fingers.
PRE_YAWS = tuple(math.radians(a) for a in (30.0, -30.0, 60.0, -60.0, 45.0, -45.0, 15.0, -15.0))
#: Time kept beyond the reserve for the stages after the turns [s].
RESERVE_MARGIN = 0.01
#: Most headings :func:`plan_pre_yaw` checks.
MAX_PRE_YAWS = 8
#: A tip ends with the wanted face this close to the vertical, else the turns stop [rad].
FACE_TOLERANCE = math.radians(5.0)


def nominal_duration(kind: str) -> float:
    """Length of a regrasp stage of ``kind`` at the nominal speed [s]."""
    return _timeline(1.0, kind)["settle"]


def _tip_axis(rotation: Rotation) -> np.ndarray:
    return rotation.as_rotvec() / rotation.magnitude()


def _turned(pose: Pose, yaw: float) -> Pose:
    """``pose`` turned by ``yaw`` about the vertical through its centre."""
    return Pose(pose.position, tuple((Rotation.from_euler("z", yaw) * pose.rotation).as_quat()))


def _tip_options(pose: Pose, goal: Pose) -> list[tuple[int | None, Rotation]]:
    """The first tip of each way to bring the goal's face up: ``(via, tip)``."""
    d = decompose(pose, goal)
    if d.n_tips == 1:
        return [(None, d.tips[0])]
    start = up_axis(pose)
    sides = [k for k in range(6) if k // 2 != start // 2]
    return [(k, decompose(pose, goal, via=k).tips[0]) for k in sides]


def plan_tip(pose: Pose, goal: Pose, *, hand: str, seed: int, time_scale: float) -> Regrasp | None:
    """The first tip towards the goal's face from ``pose``, or None if no grasp makes one."""
    for via, tip in _tip_options(pose, goal):
        rg = plan_regrasp(
            pose, "tip", _tip_axis(tip), math.pi / 2, hand=hand, seed=seed, time_scale=time_scale
        )
        if rg is not None:
            log.info("a tip (via %s) from %s", via, pose.quaternion)
            return rg
    return None


def plan_pre_yaw(
    pose: Pose, goal: Pose, *, hand: str, seed: int, time_scale: float
) -> Regrasp | None:
    """A yaw that puts the cube where a tip grasp exists (:data:`PRE_YAWS`), or None.

    The candidate headings, those that leave the least yaw after the tip
    first (at most :data:`MAX_PRE_YAWS`), are checked with the tip's own
    planner on the cube turned in place; the first whose tip can be planned
    and whose yaw a floor grasp can make is taken.
    """
    # the headings that leave the least yaw after the tip first
    order = sorted(PRE_YAWS, key=lambda a: abs(decompose(_turned(pose, a), goal).yaw))
    for delta in order[:MAX_PRE_YAWS]:
        if plan_tip(_turned(pose, delta), goal, hand=hand, seed=seed, time_scale=time_scale):
            rg = plan_regrasp(
                pose,
                "yaw",
                np.array([0.0, 0.0, math.copysign(1.0, delta)]),
                abs(delta),
                hand=hand,
                seed=seed,
                time_scale=time_scale,
            )
            if rg is not None and rg.angle >= abs(delta) - 1e-9:
                return rg
    return None


@dataclass
class TurnStages:
    """The turn stages of a trial as run.

    Attributes:
        stages: One record per stage (as :func:`multifinger.rrc.execute._record`'s,
            with ``regrasp``: :meth:`Regrasp.as_dict` and ``check``: what the
            stage achieved).
        final: The cube's pose after the last one (unrounded).
        time: Simulated time at the end [s].
        note: Why the turns stopped short ("" if the goal's face is up and
            the yaw is within :data:`YAW_TOLERANCE`).
        tips: Tips made.
        yaws: Yaw stages made.
    """

    stages: list[dict[str, Any]]
    final: Pose
    time: float
    note: str = ""
    tips: int = 0
    yaws: int = 0


def turn_on_floor(
    pose: Pose,
    goal: Pose,
    start: float,
    episode: float,
    reserve: float,
    *,
    hand: str = "trifingerpro",
    seed: int = 0,
    engine: str = "multifinger",
) -> TurnStages:
    """Tip and yaw the cube on the floor until the goal's face is up and the yaw is close.

    Each stage is planned on the cube where the previous one left it
    (:func:`decompose` again each time): a tip while the goal's face is not
    up (:func:`plan_tip`; where no grasp can tip the cube from its heading, a
    yaw first, :func:`plan_pre_yaw`), then yaws by as much as each grasp
    turns (:data:`TURN_MARGIN` of its range) until the remainder is within
    :data:`YAW_TOLERANCE`. After each stage the cube is checked: resting on
    a face (the tilt within :data:`~multifinger.rrc.execute.MAX_TILT`), a tip
    with the wanted face up (:data:`FACE_TOLERANCE`); a failed check stops the
    turns.

    Args:
        pose: The cube's pose (on the floor, rounded as a stage's start).
        goal: The goal pose.
        start: Simulated time so far [s].
        episode: The trial's length [s].
        reserve: Time to leave for the stages after these [s].
        hand: The hand's name.
        seed: Seed of the grasp synthesis.
        engine: The plant (:func:`~multifinger.rrc.execute.run_scenario`).
    """
    from multifinger.rrc.execute import MAX_TILT, _record, _rounded_pose, run_stage, tilt
    from multifinger.rrc.plan import final_pose

    out = TurnStages([], pose, start)
    t = start
    for _ in range(MAX_REGRASPS):
        d = decompose(pose, goal)
        if d.n_tips == 0 and abs(d.yaw) <= YAW_TOLERANCE:
            break
        kind = "tip" if d.n_tips else "yaw"
        # (a stage's recorded length may exceed its plan by a step's rounding)
        scale = min(1.0, (episode - t - reserve - RESERVE_MARGIN) / nominal_duration(kind))
        if scale < MIN_TIME_SCALE:
            out.note = f"no time left for a {kind} stage"
            break
        if kind == "tip":
            rg = plan_tip(pose, goal, hand=hand, seed=seed, time_scale=scale)
            if rg is None:
                kind = "pre-yaw"
                rg = plan_pre_yaw(pose, goal, hand=hand, seed=seed, time_scale=scale)
        else:
            axis = np.array([0.0, 0.0, math.copysign(1.0, d.yaw)])
            rg = plan_regrasp(pose, "yaw", axis, abs(d.yaw), hand=hand, seed=seed,
                              time_scale=scale)  # fmt: skip
        if rg is None:
            out.note = f"no grasp can make the {kind} from where the cube lies"
            break
        sc, result = run_stage(rg.document, engine)
        record = _record(rg.kind, t, rg.document, sc, result, pose)
        after = final_pose(result)
        turned = after.rotation * pose.rotation.inv()
        planned_up = up_axis(rg.rotation * pose.rotation)  # the face the stage should put up
        up = float(after.rotation.apply(BODY_AXES[planned_up])[2])
        check = {
            "tilt_rad": tilt(after),
            "turn_error_rad": float((rg.rotation.inv() * turned).magnitude()),
            "planned_up_face": AXIS_NAMES[planned_up],
            "up_face": AXIS_NAMES[up_axis(after)],
            "face_error_rad": math.acos(max(-1.0, min(1.0, up))),
        }
        record["regrasp"] = {**rg.as_dict(), "check": check}
        out.stages.append(record)
        t += record["duration_s"]
        out.final, out.time = after, t
        pose = _rounded_pose(after)
        if rg.kind == "tip":
            out.tips += 1
        else:
            out.yaws += 1
        if check["tilt_rad"] > MAX_TILT:
            out.note = (
                f"a {rg.kind} stage left the cube tilted {math.degrees(check['tilt_rad']):.0f} deg"
            )
            break
        if check["face_error_rad"] > FACE_TOLERANCE:
            out.note = (
                f"a {rg.kind} stage left face {check['up_face']} up, not {check['planned_up_face']}"
            )
            break
    else:
        d = decompose(pose, goal)
        if d.n_tips or abs(d.yaw) > YAW_TOLERANCE:
            out.note = f"{MAX_REGRASPS} regrasps leave {d.n_tips} tip(s) and {d.yaw:.2f} rad of yaw"
    return out
