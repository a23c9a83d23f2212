"""External pushes on the free object over time windows."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.resource_limits import MAX_RANDOM_PUSHES


@dataclass(frozen=True)
class Disturbance:
    """An external force and torque on the object during a time window.

    Constant over the window, or (``fade``) falling linearly from its full
    value at ``start`` to zero at ``start + duration``: a support that hands
    the object over (``known`` then lets the grasp controller take the load
    as the support lets go).

    Args:
        start: When it begins [s].
        duration: How long it lasts [s], > 0.
        force: Force at the centre of mass, hand base frame (3,) [N].
        torque: Torque about the centre of mass (3,) [N m].
        known: Whether the grasp controller knows it (feeds it forward) or
            must reject it by feedback.
        fade: Whether it falls linearly to zero over the window (False:
            constant).
    """

    start: float
    duration: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    known: bool = False
    fade: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", v.in_range(self.start, "start", 0.0, 1e5, "s"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))
        object.__setattr__(self, "force", v.vector(self.force, "force", 3, "N"))
        object.__setattr__(self, "torque", v.vector(self.torque, "torque", 3, "N m"))
        if not isinstance(self.known, bool):
            raise SpecError("known", self.known, "must be true or false")
        if not isinstance(self.fade, bool):
            raise SpecError("fade", self.fade, "must be true or false")

    def active(self, t: np.ndarray) -> np.ndarray:
        """Whether it acts at times ``t`` (window [start, start + duration))."""
        t = np.asarray(t, dtype=float)
        return (t >= self.start - 1e-12) & (t < self.start + self.duration - 1e-12)

    def scale(self, t: np.ndarray) -> np.ndarray:
        """The factor of its force and torque at times ``t``: 1 or 0, or the fade's ramp."""
        t = np.asarray(t, dtype=float)
        on = self.active(t).astype(float)
        if not self.fade:
            return on
        return on * np.clip(1.0 - (t - self.start) / self.duration, 0.0, 1.0)


@dataclass(frozen=True)
class RandomPushes:
    """Pushes on the object at random times and in random directions (seeded).

    ``count`` pushes of ``duration`` each start at times drawn uniformly in
    ``[start, end - duration]``; each has a magnitude drawn uniformly in
    ``[magnitude_low, magnitude_high]`` and a direction uniform on the sphere
    (``direction = "any"``) or on the circle perpendicular to gravity
    (``"horizontal"``). None is known to the controller.

    Args:
        count: Number of pushes, in [1, 100]
            (:data:`~multifinger.resource_limits.MAX_RANDOM_PUSHES`).
        magnitude_low: Smallest force magnitude [N], >= 0.
        magnitude_high: Largest force magnitude [N], >= ``magnitude_low``.
        duration: Length of each push [s], > 0.
        start: Earliest start [s].
        end: Latest end [s], >= ``start + duration``.
        direction: ``"any"`` or ``"horizontal"``.
        seed: Seed of the draws, >= 0.
    """

    count: int = 1
    magnitude_low: float = 0.0
    magnitude_high: float = 0.5
    duration: float = 0.1
    start: float = 0.0
    end: float = 1.0
    direction: str = "any"
    seed: int = 0

    def __post_init__(self) -> None:
        v.integer(
            self.count,
            "count",
            1,
            maximum=MAX_RANDOM_PUSHES,
            valid=f"must be an integer in [1, {MAX_RANDOM_PUSHES}] (every push is summed at "
            "every step)",
        )
        lo = v.non_negative(self.magnitude_low, "magnitude_low", "N")
        hi = v.non_negative(self.magnitude_high, "magnitude_high", "N")
        if hi < lo:
            raise SpecError("magnitude_high", hi, f"must be >= magnitude_low = {lo:g} N")
        d = v.positive(self.duration, "duration", "s")
        a = v.non_negative(self.start, "start", "s")
        b = v.number(self.end, "end", "s")
        if b < a + d:
            raise SpecError("end", b, f"must be >= start + duration = {a + d:g} s")
        if self.direction not in ("any", "horizontal"):
            raise SpecError("direction", self.direction, "must be 'any' or 'horizontal'")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SpecError("seed", self.seed, "must be an integer >= 0")

    def draw(self, gravity: Sequence[float] | np.ndarray) -> tuple[Disturbance, ...]:
        """The pushes, as unknown :class:`Disturbance` windows.

        Args:
            gravity: The gravity vector (for ``"horizontal"``) [m/s^2].
        """
        rng = np.random.default_rng(self.seed)
        starts = rng.uniform(self.start, self.end - self.duration, self.count)
        magnitudes = rng.uniform(self.magnitude_low, self.magnitude_high, self.count)
        directions = rng.normal(size=(self.count, 3))
        g = np.asarray(gravity, dtype=float)
        if self.direction == "horizontal" and np.linalg.norm(g) > 0:
            up = g / np.linalg.norm(g)
            directions -= (directions @ up)[:, None] * up
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        return tuple(
            Disturbance(float(t), self.duration, tuple(float(x) for x in m * u))
            for t, m, u in zip(starts, magnitudes, directions)
        )


def disturbance_wrench(
    disturbances: Sequence[Disturbance], t: np.ndarray, *, known_only: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Summed force and torque of ``disturbances`` at times ``t`` (K,): (K, 3) each."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    force, torque = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    for d in disturbances:
        if known_only and not d.known:
            continue
        on = d.scale(t)[:, None]
        force += on * np.asarray(d.force)
        torque += on * np.asarray(d.torque)
    return force, torque


__all__ = ["Disturbance", "RandomPushes", "disturbance_wrench"]
