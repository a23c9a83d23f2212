"""Minimum-jerk point-to-point joint references."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from multifinger import validation as v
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
