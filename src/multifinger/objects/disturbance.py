"""External pushes on the free object over time windows."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError


@dataclass(frozen=True)
class Disturbance:
    """A constant external force and torque on the object during a time window.

    Args:
        start: When it begins [s].
        duration: How long it lasts [s], > 0.
        force: Force at the centre of mass, hand base frame (3,) [N].
        torque: Torque about the centre of mass (3,) [N m].
        known: Whether the grasp controller knows it (feeds it forward) or
            must reject it by feedback.
    """

    start: float
    duration: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    known: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", v.in_range(self.start, "start", 0.0, 1e5, "s"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))
        object.__setattr__(self, "force", v.vector(self.force, "force", 3, "N"))
        object.__setattr__(self, "torque", v.vector(self.torque, "torque", 3, "N m"))
        if not isinstance(self.known, bool):
            raise SpecError("known", self.known, "must be true or false")

    def active(self, t: np.ndarray) -> np.ndarray:
        """Whether it acts at times ``t`` (window [start, start + duration))."""
        t = np.asarray(t, dtype=float)
        return (t >= self.start - 1e-12) & (t < self.start + self.duration - 1e-12)


def disturbance_wrench(
    disturbances: Sequence[Disturbance], t: np.ndarray, *, known_only: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Summed force and torque of ``disturbances`` at times ``t`` (K,): (K, 3) each."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    force, torque = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    for d in disturbances:
        if known_only and not d.known:
            continue
        on = d.active(t)[:, None]
        force += on * np.asarray(d.force)
        torque += on * np.asarray(d.torque)
    return force, torque


__all__ = ["Disturbance", "disturbance_wrench"]
