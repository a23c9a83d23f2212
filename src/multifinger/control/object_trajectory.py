"""Desired motion of a grasped object: hold, then SE(3) minimum-jerk moves through waypoints."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from multifinger import validation as v
from multifinger.exceptions import SpecError

#: A waypoint quaternion whose norm is within this of 1 is normalised; others are
#: refused (the tolerance of :class:`~multifinger.objects.BodyState`).
_QUATERNION_TOLERANCE = 1e-3


def _unit_quaternion(value: object, field: str) -> tuple[float, float, float, float]:
    """``value`` as a unit quaternion (x, y, z, w); a near-unit one is normalised."""
    q = v.vector(value, field, 4, valid="must be a quaternion [x, y, z, w] of 4 numbers")
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > _QUATERNION_TOLERANCE:
        raise SpecError(
            field,
            value,
            f"must be a unit quaternion [x, y, z, w]; its norm is {norm:.6g}, more than "
            f"{_QUATERNION_TOLERANCE:g} from 1",
        )
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


@dataclass(frozen=True)
class ObjectWaypoint:
    r"""A pose the object should reach: its centre of mass, optionally its orientation.

    Args:
        time: When it is reached [s].
        position: Where, hand base frame [m].
        duration: How long the minimum-jerk move to it takes [s]; it starts
            at ``time - duration``.
        orientation: The body-to-hand-base orientation to reach, a unit
            quaternion ``(x, y, z, w)``; None (and no ``rpy``): the
            orientation of the previous waypoint (or the start) is held.
        rpy: The same orientation as roll, pitch, yaw [rad] about the fixed
            x, y, z axes, :math:`R = R_z(\text{yaw}) R_y(\text{pitch})
            R_x(\text{roll})` (the URDF convention). At most one of
            ``orientation`` and ``rpy``.

    Raises:
        SpecError: Naming the field: a time outside [0, 1e5] s, a duration
            <= 0, a non-unit quaternion, or both ``orientation`` and ``rpy``.
    """

    time: float
    position: tuple[float, float, float]
    duration: float = 1.0
    orientation: tuple[float, float, float, float] | None = None
    rpy: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", v.in_range(self.time, "time", 0.0, 1e5, "s"))
        object.__setattr__(self, "position", v.vector(self.position, "position", 3, "m"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))
        if self.orientation is not None and self.rpy is not None:
            raise SpecError(
                "rpy",
                self.rpy,
                "give the orientation once: either orientation (a quaternion [x, y, z, w]) "
                "or rpy [rad], not both",
            )
        if self.orientation is not None:
            object.__setattr__(
                self, "orientation", _unit_quaternion(self.orientation, "orientation")
            )
        if self.rpy is not None:
            object.__setattr__(self, "rpy", v.vector(self.rpy, "rpy", 3, "rad"))

    @property
    def rotation(self) -> np.ndarray | None:
        """The orientation to reach as a rotation matrix (3, 3), or None (held)."""
        if self.orientation is not None:
            return Rotation.from_quat(self.orientation).as_matrix()
        if self.rpy is not None:
            return Rotation.from_euler("xyz", self.rpy).as_matrix()  # extrinsic: Rz Ry Rx
        return None


class ObjectTrajectory:
    r"""The object's desired pose: hold the start, then move through the waypoints.

    Between consecutive positions :math:`P_{i-1}, P_i` the centre of mass
    follows a minimum-jerk profile :math:`P_{i-1} + (P_i - P_{i-1})\,\sigma(s)`,
    :math:`\sigma(s) = 10 s^3 - 15 s^4 + 6 s^5`, :math:`s = (t - t_i + d_i)/d_i`,
    over the move's duration :math:`d_i` ending at :math:`t_i`. The
    orientation follows the same timing by spherical linear interpolation
    (slerp) from :math:`R_{i-1}` to :math:`R_i`:

    .. math::
        R(t) = \exp(\sigma\,\theta\,[a]_\times)\,R_{i-1},\qquad
        \omega = \dot\sigma\,\theta\,a,\qquad \dot\omega = \ddot\sigma\,\theta\,a,

    with :math:`\theta a = \log(R_i R_{i-1}^T)` (world axes, the shortest
    way: :math:`\theta \le \pi`) constant over the move, so velocity and
    acceleration vanish at every waypoint. A waypoint without an orientation
    holds the previous one.

    Args:
        position: Start (and hold) position [m].
        rotation: Start (and hold) orientation (3, 3), body to hand base.
        waypoints: Later poses, in time order; moves may not overlap.

    Raises:
        SpecError: If moves overlap or start before t = 0.
    """

    def __init__(
        self,
        position: Sequence[float] | np.ndarray,
        rotation: np.ndarray,
        waypoints: Sequence[ObjectWaypoint] = (),
    ) -> None:
        self.position = np.array(v.vector(position, "position", 3, "m"))
        self.rotation = np.array(rotation, dtype=float)
        self.waypoints = tuple(waypoints)
        end = 0.0
        for i, w in enumerate(self.waypoints):
            if w.time - w.duration < end - 1e-12:
                raise SpecError(
                    f"waypoints[{i}].time",
                    w.time,
                    f"its move starts at {w.time - w.duration:g} s, before the previous one "
                    f"ends ({end:g} s): make time - duration >= {end:g}",
                )
            end = w.time
        # the orientation each move starts from and its rotation vector (world axes)
        start = Rotation.from_matrix(self.rotation)
        self._turns: list[tuple[Rotation, Rotation, np.ndarray]] = []
        for w in self.waypoints:
            goal = start if w.rotation is None else Rotation.from_matrix(w.rotation)
            self._turns.append((start, goal, (goal * start.inv()).as_rotvec()))
            start = goal

    @property
    def rotates(self) -> bool:
        """Whether any waypoint turns the object (False: the start orientation is held)."""
        return any(float(np.abs(turn).max()) > 0.0 for _, _, turn in self._turns)

    def final_rotation(self) -> np.ndarray:
        """The orientation after the last waypoint (3, 3), body to hand base."""
        return self._turns[-1][1].as_matrix() if self._turns else self.rotation.copy()

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position, velocity and acceleration at times ``t`` (K,), each (K, 3)."""
        t = np.asarray(t, dtype=float)
        p = np.tile(self.position, (len(t), 1))
        vel = np.zeros_like(p)
        acc = np.zeros_like(p)
        start = self.position
        for w in self.waypoints:
            goal = np.asarray(w.position)
            s = np.clip((t - (w.time - w.duration)) / w.duration, 0.0, 1.0)[:, None]
            if not (s > 0.0).any():  # not begun at any of these times: nothing changes
                start = goal
                continue
            moving = (s > 0.0) & (s < 1.0)
            shape = 10 * s**3 - 15 * s**4 + 6 * s**5
            rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / w.duration
            curve = (60 * s - 180 * s**2 + 120 * s**3) / w.duration**2
            delta = goal - start
            after = s > 0.0
            p = np.where(after, start + delta * shape, p)
            vel = np.where(moving, delta * rate, vel)
            acc = np.where(moving, delta * curve, acc)
            start = goal
        return p, vel, acc

    def sample_orientation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired orientation, angular velocity and acceleration at times ``t`` (K,).

        Returns:
            Rotations (K, 3, 3) body to hand base, angular velocities (K, 3)
            [rad/s] and angular accelerations (K, 3) [rad/s^2], world axes.
        """
        t = np.asarray(t, dtype=float)
        rot = np.tile(self.rotation, (len(t), 1, 1))
        omega = np.zeros((len(t), 3))
        alpha = np.zeros((len(t), 3))
        held = self.rotation  # the orientation the last move ended at
        for w, (start, goal, turn) in zip(self.waypoints, self._turns, strict=True):
            s = np.clip((t - (w.time - w.duration)) / w.duration, 0.0, 1.0)
            after = s > 0.0
            if float(np.abs(turn).max()) == 0.0:  # held: exactly the previous orientation
                rot[after] = held
                continue
            held = goal.as_matrix()
            if not after.any():
                continue
            slerp = Slerp([0.0, 1.0], Rotation.concatenate([start, goal]))
            shape = 10 * s**3 - 15 * s**4 + 6 * s**5
            rot[after] = slerp(np.clip(shape[after], 0.0, 1.0)).as_matrix()  # rounding
            moving = after & (s < 1.0)
            sm = s[moving][:, None]
            omega[moving] = turn * (30 * sm**2 - 60 * sm**3 + 30 * sm**4) / w.duration
            alpha[moving] = turn * (60 * sm - 180 * sm**2 + 120 * sm**3) / w.duration**2
        return rot, omega, alpha

    def turned(self, t: np.ndarray) -> np.ndarray:
        r"""How far the target has turned, in the start's axes, (K, 3) [rad].

        That is :math:`\int_0^t \Delta R^T \omega\,dt` with
        :math:`\Delta R = R_d R_d(0)^T`. Within a move about the world axis
        :math:`a_i` the integrand has the constant direction
        :math:`\Delta R_{i-1}^T a_i` (rate :math:`\dot\sigma\theta_i`), so the
        integral is :math:`\sum_i \sigma_i(t)\,\theta_i\,\Delta R_{i-1}^T a_i`:
        what a fingertip sphere that does not spin rolls by (see
        :meth:`~multifinger.control.grasp_controller.GraspController.follow`).
        """
        t = np.asarray(t, dtype=float)
        out = np.zeros((len(t), 3))
        for w, (start, _, turn) in zip(self.waypoints, self._turns, strict=True):
            if float(np.abs(turn).max()) == 0.0:
                continue
            s = np.clip((t - (w.time - w.duration)) / w.duration, 0.0, 1.0)[:, None]
            in_start_axes = self.rotation @ start.as_matrix().T @ turn  # Delta R_{i-1}^T turn
            out += (10 * s**3 - 15 * s**4 + 6 * s**5) * in_start_axes
        return out

    def rotations(self, t: np.ndarray) -> np.ndarray:
        """Desired orientations at times ``t`` (K, 3, 3); the held start without turns."""
        if not self.rotates:
            return np.broadcast_to(self.rotation, (len(np.asarray(t)), 3, 3))
        return self.sample_orientation(t)[0]


#: Distance from its target beyond which an object counts as dropped [m]:
#: ``object.dropped``, :class:`~multifinger.simulation.ObjectDropped` and the
#: grasp controller's ``release_distance`` all use it, with the Euclidean
#: distance :math:`\lVert p - p_d \rVert`.
DROP_DISTANCE = 0.03

__all__ = ["DROP_DISTANCE", "ObjectTrajectory", "ObjectWaypoint"]
