"""Step joint references (the paper's 20° step)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.trajectory.joint_trajectory import JointTrajectory, check_times, joint_vector


@dataclass(frozen=True)
class Step(JointTrajectory):
    """Jump from ``initial`` to ``final`` at ``time``.

    ``q_d = initial`` for ``t < time`` and ``final`` for ``t >= time``; the
    desired velocity and acceleration are zero everywhere (the impulse at the
    jump is not represented).

    Args:
        initial: Positions before the step, one per joint [rad].
        final: Positions from the step on, one per joint [rad].
        time: Instant of the step [s].

    Raises:
        SpecError: If a value is not finite or ``initial`` and ``final``
            differ in length.
    """

    initial: tuple[float, ...]
    final: tuple[float, ...]
    time: float = 0.0

    def __post_init__(self) -> None:
        initial = joint_vector(self.initial, "initial")
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "final", joint_vector(self.final, "final", len(initial)))
        object.__setattr__(self, "time", v.number(self.time, "time", "s"))

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.initial)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at K times; see :meth:`JointTrajectory.sample`."""
        times = check_times(t)
        before = (times < self.time)[:, None]
        q = np.where(before, np.asarray(self.initial), np.asarray(self.final))
        zeros = np.zeros((times.size, self.n_joints))
        return q, zeros, zeros.copy()


__all__ = ["Step"]
