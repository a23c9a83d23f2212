r"""The Real Robot Challenge 2020 move-cube task: the cube, the arena, goals, cost and success.

The definitions follow trifinger_simulation's ``tasks/move_cube`` (the task of
RRC 2020 phase 1–3), in the platform frame: z up, the origin at the arena's
centre on the floor, quaternions ``(x, y, z, w)``, SI units.

* The cube: 65 mm edge, 94 g; its half diagonal :math:`a\sqrt3/2` = 56.3 mm.
* Positions :math:`(x, y)` are drawn uniformly in the circle of radius
  :math:`0.195 - 0.065\sqrt3/2` = 0.1387 m (the cube stays inside the arena
  of radius 0.195 m in any orientation): :math:`r = R\sqrt u`,
  :math:`\phi \sim U[0, 2\pi)`.
* Initial pose: on the floor (z = 32.5 mm), one of the six face-up base
  orientations drawn uniformly, then a yaw :math:`\psi \sim U[0, 2\pi)`
  about the vertical: :math:`R = R_z(\psi) R_{face}`.
* Goals: level 1, a random position on the floor (orientation ignored);
  level 2, (0, 0, 0.0825) m; level 3, a random position with
  :math:`z \sim U[0.0325, 0.1]` m; level 4, a random position with
  :math:`z \sim U[0.0563, 0.1]` m and a uniformly random orientation (Haar
  measure; at that height every corner is above the floor). Levels 1–3
  carry the identity orientation, which their cost ignores.
* Cost: :math:`c_p = (\lVert\Delta_{xy}\rVert / 0.39 + |\Delta z| / 0.1) / 2`
  at levels 1–3; at level 4 :math:`(c_p + \theta / \pi) / 2`, :math:`\theta`
  the angle of :math:`R_{goal}^{-1} R`.
* Success (the common rule of Allshire et al. 2021; the challenge itself
  ranked by cost): :math:`\lVert\Delta p\rVert \le` 2 cm, and at level 4
  :math:`\theta \le` 0.4 rad.

Randomness comes only from the :class:`numpy.random.Generator` passed in
(:func:`make_rng` for a seed): the same seed gives the same trials. The
draws are not those of trifinger_simulation's global ``RandomState``
(different generator), only their distributions are the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger import validation as v
from multifinger.exceptions import ArgumentError, InvalidGoalError, SpecError

#: The cube's edge [m].
CUBE_EDGE = 0.065
#: The cube's mass [kg].
CUBE_MASS = 0.094
#: Radius of the arena (its floor) [m].
ARENA_RADIUS = 0.195
#: The cube's half diagonal, centre to corner [m] (0.0563 m).
CUBE_HALF_DIAGONAL = CUBE_EDGE * math.sqrt(3.0) / 2.0
#: Largest distance of the cube's centre from the arena's centre axis [m] (0.1387 m).
MAX_CENTRE_RADIUS = ARENA_RADIUS - CUBE_HALF_DIAGONAL
#: Height of the centre of a cube resting on a face [m] (the lowest goal height).
MIN_HEIGHT = CUBE_EDGE / 2.0
#: Highest goal height of the centre [m].
MAX_HEIGHT = 0.1
#: The level-2 goal position [m]: 5 cm above the resting height.
LEVEL2_POSITION = (0.0, 0.0, MIN_HEIGHT + 0.05)
#: The difficulty levels.
LEVELS = (1, 2, 3, 4)
#: Normalisers of the cost's position terms [m]: the arena's diameter and the height range.
COST_XY_RANGE = 2.0 * ARENA_RADIUS
COST_Z_RANGE = MAX_HEIGHT
#: Success thresholds: position error [m] and, at level 4, rotation error [rad].
SUCCESS_POSITION = 0.02
SUCCESS_ROTATION = 0.4
#: Software torque limit of every joint of the platform [N m].
TORQUE_LIMIT = 0.396
#: Episode length of the 2020 task on the real robot [s] (2 minutes at 1 kHz).
EPISODE_DURATION = 120.0
#: Corners may lie this far below the floor before a goal is refused [m] (rounding).
FLOOR_TOLERANCE = 1e-10

_H = math.sqrt(0.5)
#: The six face-up base orientations (x, y, z, w): identity, +-90 deg about x,
#: 180 deg about x, +-90 deg about y (each puts a different body axis up).
BASE_ORIENTATIONS: tuple[tuple[float, float, float, float], ...] = (
    (0.0, 0.0, 0.0, 1.0),
    (_H, 0.0, 0.0, _H),
    (1.0, 0.0, 0.0, 0.0),
    (-_H, 0.0, 0.0, _H),
    (0.0, -_H, 0.0, _H),
    (0.0, _H, 0.0, _H),
)

#: The cube's corners in its body frame (8, 3) [m].
CUBE_CORNERS = (
    np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    * CUBE_EDGE
    / 2.0
)


def check_level(level: Any) -> int:
    """``level`` as an int in :data:`LEVELS`.

    Raises:
        SpecError: Naming ``level``, its value and the valid levels.
    """
    if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or level not in LEVELS:
        raise SpecError(
            "level", level, "must be one of 1, 2, 3, 4 (the move-cube difficulty levels)"
        )
    return int(level)


def make_rng(seed: int | None) -> np.random.Generator:
    """The generator every sampler draws from: :func:`numpy.random.default_rng` of ``seed``."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise ArgumentError("seed", seed, "an integer >= 0 or None")
    if seed is not None and seed < 0:
        raise ArgumentError("seed", seed, "an integer >= 0 or None")
    return np.random.default_rng(seed)


def _generator(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ArgumentError("rng", rng, "a numpy.random.Generator (see make_rng(seed))")
    return rng


@dataclass(frozen=True)
class Pose:
    """A pose of the cube in the platform frame.

    Args:
        position: Its centre [m], (3,).
        quaternion: Body-to-platform orientation ``(x, y, z, w)``; a norm within
            1e-3 of 1 is normalised, others are refused.

    Raises:
        SpecError: A non-finite entry or a non-unit quaternion, naming the field.
    """

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", v.vector(self.position, "position", 3, "m"))
        q = v.vector(self.quaternion, "quaternion", 4)
        norm = math.sqrt(sum(c * c for c in q))
        if abs(norm - 1.0) > 1e-3:
            raise SpecError(
                "quaternion",
                self.quaternion,
                f"must be a unit quaternion (x, y, z, w); its norm is {norm:.6g}",
            )
        object.__setattr__(self, "quaternion", tuple(c / norm for c in q))

    @property
    def rotation(self) -> Rotation:
        """The orientation as a :class:`scipy.spatial.transform.Rotation`."""
        return Rotation.from_quat(self.quaternion)

    def corners(self) -> np.ndarray:
        """The cube's eight corners in the platform frame (8, 3) [m]."""
        return self.rotation.apply(CUBE_CORNERS) + np.asarray(self.position)

    def as_dict(self) -> dict[str, list[float]]:
        """``{"position": [...], "quaternion": [x, y, z, w]}`` (JSON form)."""
        return {"position": list(self.position), "quaternion": list(self.quaternion)}

    @classmethod
    def from_dict(cls, data: Any) -> Pose:
        """The pose of an :meth:`as_dict` (a JSON object with exactly those two keys).

        Raises:
            SpecError: Not such an object, or an invalid entry (naming it).
        """
        if not isinstance(data, dict) or set(data) != {"position", "quaternion"}:
            raise SpecError(
                "pose", data, 'must be {"position": [x, y, z], "quaternion": [x, y, z, w]}'
            )
        return cls(data["position"], data["quaternion"])


def check_goal_pose(pose: Pose) -> Pose:
    """Refuse a goal the task cannot ask for; return it otherwise.

    The rules of the task's goal validation: the centre within
    :data:`MAX_CENTRE_RADIUS` of the arena's axis, its height in
    [:data:`MIN_HEIGHT`, :data:`MAX_HEIGHT`], and no corner below the floor
    (by more than :data:`FLOOR_TOLERANCE`).

    Raises:
        InvalidGoalError: Naming ``goal.position`` or ``goal.quaternion``, the
            value and the valid range.
    """
    x, y, z = pose.position
    radius = math.hypot(x, y)
    fields = {"position": pose.position, "quaternion": pose.quaternion}
    if radius > MAX_CENTRE_RADIUS:
        raise InvalidGoalError(
            "goal.position",
            pose.position,
            f"is {radius:.4g} m from the arena's centre: the centre must be within "
            f"{MAX_CENTRE_RADIUS:.4g} m (arena radius {ARENA_RADIUS} m less the cube's half "
            "diagonal)",
            **fields,
        )
    if not MIN_HEIGHT <= z <= MAX_HEIGHT:
        raise InvalidGoalError(
            "goal.position",
            pose.position,
            f"its height {z:.4g} m must be in [{MIN_HEIGHT:g}, {MAX_HEIGHT:g}] m",
            **fields,
        )
    lowest = float(pose.corners()[:, 2].min())
    if lowest < -FLOOR_TOLERANCE:
        raise InvalidGoalError(
            "goal.quaternion",
            pose.quaternion,
            f"puts a corner {-lowest * 1e3:.3g} mm below the floor at height {z:.4g} m: raise "
            f"the goal to at least {CUBE_HALF_DIAGONAL:.4g} m or turn it face up",
            **fields,
        )
    return pose


@dataclass(frozen=True)
class Goal:
    """A move-cube goal: its level and its pose (checked by :func:`check_goal_pose`).

    Args:
        level: 1–4.
        pose: The goal pose; levels 1–3 ignore its orientation.

    Raises:
        SpecError: A level out of range (field ``level``).
        InvalidGoalError: A pose outside the task's goal space.
    """

    level: int
    pose: Pose

    def __post_init__(self) -> None:
        object.__setattr__(self, "level", check_level(self.level))
        check_goal_pose(self.pose)

    def as_dict(self) -> dict[str, Any]:
        """``{"level": n, "position": [...], "quaternion": [...]}`` (JSON form)."""
        return {"level": self.level, **self.pose.as_dict()}

    @classmethod
    def from_dict(cls, data: Any) -> Goal:
        """The goal of an :meth:`as_dict`, checked as any goal.

        Raises:
            SpecError: A malformed object or level (naming the field).
            InvalidGoalError: A pose outside the task's goal space.
        """
        if not isinstance(data, dict) or "level" not in data:
            raise SpecError(
                "goal", data, 'must be {"level": 1-4, "position": [...], "quaternion": [...]}'
            )
        rest = {k: val for k, val in data.items() if k != "level"}
        return cls(check_level(data["level"]), Pose.from_dict(rest))

    def cost(self, actual: Pose) -> float:
        """The task's cost of ``actual`` (:func:`cost`)."""
        return cost(self.pose, actual, self.level)

    def evaluate(self, actual: Pose) -> Score:
        """Cost, errors and success of ``actual`` (:func:`evaluate`)."""
        return evaluate(self.pose, actual, self.level)


@dataclass(frozen=True)
class Score:
    r"""How close a final pose is to its goal.

    Attributes:
        cost: The task's cost (lower is better, 0 on the goal).
        position_error: :math:`\lVert p - p_{goal}\rVert` [m].
        rotation_error: Angle between the orientations [rad], in [0, pi].
        success: Within :data:`SUCCESS_POSITION`, and at level 4 within
            :data:`SUCCESS_ROTATION`.
    """

    cost: float
    position_error: float
    rotation_error: float
    success: bool


def _xy(rng: np.random.Generator) -> tuple[float, float]:
    """A point uniform in the circle of radius :data:`MAX_CENTRE_RADIUS`."""
    radius = MAX_CENTRE_RADIUS * math.sqrt(rng.random())
    phi = rng.uniform(0.0, 2.0 * math.pi)
    return radius * math.cos(phi), radius * math.sin(phi)


def sample_initial_pose(rng: np.random.Generator) -> Pose:
    """The cube's initial pose: on the floor, a random face up, a uniform yaw, a random place.

    Args:
        rng: The generator to draw from.
    """
    rng = _generator(rng)
    x, y = _xy(rng)
    face = Rotation.from_quat(BASE_ORIENTATIONS[int(rng.integers(len(BASE_ORIENTATIONS)))])
    yaw = Rotation.from_euler("z", rng.uniform(0.0, 2.0 * math.pi))
    return Pose((x, y, MIN_HEIGHT), tuple((yaw * face).as_quat()))


def sample_goal(level: int, rng: np.random.Generator) -> Goal:
    """A goal of ``level`` as the task draws it (see the module docstring).

    Args:
        level: 1–4.
        rng: The generator to draw from.

    Raises:
        SpecError: A level out of range.
    """
    level = check_level(level)
    rng = _generator(rng)
    identity = (0.0, 0.0, 0.0, 1.0)
    if level == 1:
        x, y = _xy(rng)
        return Goal(1, Pose((x, y, MIN_HEIGHT), identity))
    if level == 2:
        return Goal(2, Pose(LEVEL2_POSITION, identity))
    if level == 3:
        x, y = _xy(rng)
        return Goal(3, Pose((x, y, rng.uniform(MIN_HEIGHT, MAX_HEIGHT)), identity))
    x, y = _xy(rng)
    z = rng.uniform(CUBE_HALF_DIAGONAL, MAX_HEIGHT)
    return Goal(4, Pose((x, y, z), tuple(Rotation.random(random_state=rng).as_quat())))


def rotation_error(goal: Pose, actual: Pose) -> float:
    """Angle of :math:`R_{goal}^{-1} R` [rad], in [0, pi]."""
    return float((goal.rotation.inv() * actual.rotation).magnitude())


def position_cost(goal: Pose, actual: Pose) -> float:
    r""":math:`(\lVert\Delta_{xy}\rVert / 0.39 + |\Delta z| / 0.1) / 2`."""
    d = np.asarray(actual.position) - np.asarray(goal.position)
    return float((math.hypot(d[0], d[1]) / COST_XY_RANGE + abs(d[2]) / COST_Z_RANGE) / 2.0)


def cost(goal: Pose, actual: Pose, level: int) -> float:
    """The task's cost of ``actual`` for ``goal`` at ``level`` (lower is better).

    Raises:
        SpecError: A level out of range.
    """
    level = check_level(level)
    position = position_cost(goal, actual)
    if level < 4:
        return position
    return (position + rotation_error(goal, actual) / math.pi) / 2.0


def evaluate(goal: Pose, actual: Pose, level: int) -> Score:
    """Cost, position and rotation error, and the success verdict of ``actual``.

    Raises:
        SpecError: A level out of range.
    """
    level = check_level(level)
    error = float(np.linalg.norm(np.asarray(actual.position) - np.asarray(goal.position)))
    angle = rotation_error(goal, actual)
    ok = error <= SUCCESS_POSITION and (level < 4 or angle <= SUCCESS_ROTATION)
    return Score(cost(goal, actual, level), error, angle, bool(ok))


__all__ = [
    "ARENA_RADIUS",
    "BASE_ORIENTATIONS",
    "COST_XY_RANGE",
    "COST_Z_RANGE",
    "CUBE_CORNERS",
    "CUBE_EDGE",
    "CUBE_HALF_DIAGONAL",
    "CUBE_MASS",
    "EPISODE_DURATION",
    "FLOOR_TOLERANCE",
    "LEVEL2_POSITION",
    "LEVELS",
    "MAX_CENTRE_RADIUS",
    "MAX_HEIGHT",
    "MIN_HEIGHT",
    "SUCCESS_POSITION",
    "SUCCESS_ROTATION",
    "TORQUE_LIMIT",
    "Goal",
    "Pose",
    "Score",
    "check_goal_pose",
    "check_level",
    "cost",
    "evaluate",
    "make_rng",
    "position_cost",
    "rotation_error",
    "sample_goal",
    "sample_initial_pose",
]
