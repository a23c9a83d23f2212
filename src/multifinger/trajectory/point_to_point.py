"""Minimum-jerk point-to-point joint references."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.trajectory.joint_trajectory import JointTrajectory, check_times, joint_vector


@dataclass(frozen=True)
class PointToPoint(JointTrajectory):
    """Minimum-jerk (quintic) move from ``initial`` to ``final``.

    With ``τ = (t − start_time) / duration`` clipped to [0, 1] and
    ``s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵``::

        q_d = initial + (final − initial) s(τ)

    so velocity and acceleration are zero at both ends, the position holds
    ``initial`` before ``start_time`` and ``final`` after
    ``start_time + duration``, and each joint moves monotonically with peak
    speed ``15/8 |final − initial| / duration`` at mid-time. Derivatives are
    exact. ``start_time`` and ``duration`` are keyword-only.

    Args:
        initial: Start positions, one per joint [rad].
        final: End positions, one per joint [rad].
        start_time: When the move starts [s].
        duration: How long the move takes, > 0 [s].

    Raises:
        SpecError: If a value is not finite, ``duration <= 0``, or ``initial``
            and ``final`` differ in length.
    """

    initial: tuple[float, ...]
    final: tuple[float, ...]
    start_time: float = field(default=0.0, kw_only=True)
    duration: float = field(kw_only=True)

    def __post_init__(self) -> None:
        initial = joint_vector(self.initial, "initial")
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "final", joint_vector(self.final, "final", len(initial)))
        object.__setattr__(self, "start_time", v.number(self.start_time, "start_time", "s"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.initial)

    @property
    def end_time(self) -> float:
        """When the move ends, ``start_time + duration`` [s]."""
        return self.start_time + self.duration

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at K times; see :meth:`JointTrajectory.sample`."""
        times = check_times(t)
        T = self.duration
        tau = np.clip((times - self.start_time) / T, 0.0, 1.0)[:, None]
        # s, ds/dτ and d²s/dτ² vanish (derivatives) at τ = 0 and 1, so the clip
        # gives exact rest before and after the move.
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        q0, q1 = np.asarray(self.initial), np.asarray(self.final)
        delta = q1 - q0
        # (1 − s) q0 + s q1 rather than q0 + s Δ: exactly q1 once the move is over.
        return (1.0 - s) * q0 + s * q1, delta * ds / T, delta * dds / (T * T)


__all__ = ["PointToPoint"]


@dataclass(frozen=True)
class JointWaypoints(JointTrajectory):
    """Minimum-jerk moves through a list of configurations, stopping at each.

    The reference starts at ``initial``; move ``i`` goes from knot ``i - 1``
    (``initial`` for ``i = 0``) to ``knots[i]`` over ``[times[i - 1], times[i]]``
    (``[0, times[0]]`` for the first) with the quintic profile of
    :class:`PointToPoint`, so every knot is reached at rest (zero velocity and
    acceleration) at its time, and the last knot is held afterwards.

    Args:
        initial: Start positions, one per joint [rad].
        times: Arrival times of the knots [s], strictly increasing, the first > 0.
        knots: One configuration per time [rad].

    Raises:
        SpecError: Naming ``times`` or ``knots[i]``: not finite, times not
            increasing or the first <= 0, a knot of the wrong length, or
            ``times`` and ``knots`` of different lengths.
    """

    initial: tuple[float, ...]
    times: tuple[float, ...]
    knots: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        initial = joint_vector(self.initial, "initial")
        object.__setattr__(self, "initial", initial)
        if not isinstance(self.times, (list, tuple)) or not self.times:
            raise SpecError("times", self.times, "must be a non-empty list of times [s]")
        times = tuple(v.number(t, f"times[{i}]", "s") for i, t in enumerate(self.times))
        if times[0] <= 0.0 or any(b <= a for a, b in pairwise(times)):
            raise SpecError("times", list(times), "must be strictly increasing and > 0 [s]")
        if not isinstance(self.knots, (list, tuple)) or len(self.knots) != len(times):
            raise SpecError(
                "knots",
                self.knots,
                f"must be a list of {len(times)} configurations (one per entry of times)",
            )
        knots = tuple(
            joint_vector(k, f"knots[{i}]", len(initial)) for i, k in enumerate(self.knots)
        )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "knots", knots)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.initial)

    @property
    def end_time(self) -> float:
        """When the last move ends [s]."""
        return self.times[-1]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at K times; see :meth:`JointTrajectory.sample`."""
        times = check_times(t)
        starts = np.array((0.0, *self.times[:-1]))
        ends = np.array(self.times)
        points = np.array((self.initial, *self.knots))
        # the move in progress (or the last one started): holds before and after
        i = np.clip(np.searchsorted(ends, times, side="left"), 0, len(ends) - 1)
        T = (ends - starts)[i][:, None]
        tau = np.clip((times - starts[i])[:, None] / T, 0.0, 1.0)
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        q0, q1 = points[i], points[i + 1]
        delta = q1 - q0
        return (1.0 - s) * q0 + s * q1, delta * ds / T, delta * dds / (T * T)
