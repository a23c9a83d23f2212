"""Sinusoidal joint references (the paper's θ_d = 0.2 sin(πt) on every joint)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.trajectory.joint_trajectory import JointTrajectory, check_times, joint_vector


@dataclass(frozen=True)
class Sine(JointTrajectory):
    """Every joint follows ``q_d = offset + A sin(ω t + phase)``.

    Derivatives are exact: ``q̇_d = A ω cos(ω t + phase)`` and
    ``q̈_d = −A ω² sin(ω t + phase)``. The paper's reference is
    ``Sine.uniform(6, 0.2, math.pi)``.

    Args:
        amplitude: A, one per joint [rad] (negative values flip the sign).
        angular_frequency: ω > 0, shared by all joints [rad/s].
        offset: Mean position, one per joint [rad]; None means zeros.
        phase: Phase at t = 0, shared by all joints [rad].

    Raises:
        SpecError: If a value is not finite, ``angular_frequency <= 0``, or
            ``offset`` and ``amplitude`` differ in length.
    """

    amplitude: tuple[float, ...]
    angular_frequency: float
    offset: tuple[float, ...] | None = None
    phase: float = 0.0

    def __post_init__(self) -> None:
        amplitude = joint_vector(self.amplitude, "amplitude", unit="rad")
        n = len(amplitude)
        offset = (0.0,) * n if self.offset is None else joint_vector(self.offset, "offset", n)
        object.__setattr__(self, "amplitude", amplitude)
        object.__setattr__(self, "offset", offset)
        object.__setattr__(
            self,
            "angular_frequency",
            v.positive(self.angular_frequency, "angular_frequency", "rad/s"),
        )
        object.__setattr__(self, "phase", v.number(self.phase, "phase", "rad"))

    @classmethod
    def uniform(
        cls,
        n: int,
        amplitude: float,
        angular_frequency: float,
        offset: float = 0.0,
        phase: float = 0.0,
    ) -> Sine:
        """The same sine on all ``n`` joints.

        Args:
            n: Number of joints (>= 1).
            amplitude: A [rad].
            angular_frequency: ω > 0 [rad/s].
            offset: Mean position [rad].
            phase: Phase at t = 0 [rad].

        Raises:
            SpecError: If ``n`` is not a positive integer or a value is invalid.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise SpecError("n", n, "must be a positive integer (number of joints)")
        a = v.number(amplitude, "amplitude", "rad")
        c = v.number(offset, "offset", "rad")
        return cls((a,) * int(n), angular_frequency, (c,) * int(n), phase)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.amplitude)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at K times; see :meth:`JointTrajectory.sample`."""
        times = check_times(t)
        w = self.angular_frequency
        arg = (w * times + self.phase)[:, None]
        a = np.asarray(self.amplitude)
        s, c = np.sin(arg), np.cos(arg)
        return np.asarray(self.offset) + a * s, a * w * c, -a * w * w * s


__all__ = ["Sine"]
