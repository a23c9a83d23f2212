"""Desired motion of a grasped object: hold, then minimum-jerk moves through waypoints."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError


@dataclass(frozen=True)
class ObjectWaypoint:
    """A position the object's centre of mass should reach.

    Args:
        time: When it is reached [s].
        position: Where, hand base frame [m].
        duration: How long the minimum-jerk move to it takes [s]; it starts
            at ``time - duration``.
    """

    time: float
    position: tuple[float, float, float]
    duration: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", v.in_range(self.time, "time", 0.0, 1e5, "s"))
        object.__setattr__(self, "position", v.vector(self.position, "position", 3, "m"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))


class ObjectTrajectory:
    r"""The object's desired pose: hold the start, then move through the waypoints.

    Between consecutive positions :math:`P_{i-1}, P_i` the centre of mass
    follows a minimum-jerk profile :math:`P_{i-1} + (P_i - P_{i-1})
    (10 s^3 - 15 s^4 + 6 s^5)`, :math:`s = (t - t_i + d_i)/d_i`, over the
    move's duration :math:`d_i` ending at :math:`t_i`; the orientation is held.

    Args:
        position: Start (and hold) position [m].
        rotation: Orientation held throughout (3, 3), body to hand base.
        waypoints: Later positions, in time order; moves may not overlap.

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


#: Distance from its target beyond which an object counts as dropped [m]:
#: ``object.dropped``, :class:`~multifinger.simulation.ObjectDropped` and the
#: grasp controller's ``release_distance`` all use it, with the Euclidean
#: distance :math:`\lVert p - p_d \rVert`.
DROP_DISTANCE = 0.03

__all__ = ["DROP_DISTANCE", "ObjectTrajectory", "ObjectWaypoint"]
